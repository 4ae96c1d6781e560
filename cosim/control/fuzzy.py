"""The paper's Mamdani fuzzy logic controller (section 2.3, Fig. 4), vectorized with numpy.

Input: the error e = y - setpoint in ADC counts, fuzzified by generalized bell sets
mu(e) = 1 / (1 + |(e - c) / a|^(2 b)): negative large (NL), negative small (NS), zero (Z), positive small (PS),
positive large (PL). The small sets cover the precise-control zone x1 .. x2 (-26 .. 13 counts, the grid's
-10 % .. +5 %), each reaching 1/2 at its ends; the large sets reach 1/2 at x1 and x2, and their bells are
centred `far` beyond them, so that over every error an 8-bit ADC can give (|e| <= 255) they rise to 1.

Output: a DAC code 0..255. Five rules map NL, NS, Z, PS, PL to counter-clockwise fast, counter-clockwise
slow, stop, clockwise slow, clockwise fast (a positive error, the output too high, turns the brush back:
codes below the dead zone). As in the paper, the output range is [1, y1) and (y2, 254], with
1 <= y1 < 100 and 155 < y2 <= 254 next to the dead zone 100..155 (where the motor does not move; "stop" is
1 there). The output sets are linear (Fig. 4b) ramps that rise away from the dead zone: "clockwise slow"
from 0 at y1 to 1 at the slow code, a fraction `slow_fraction` of the way from y1 to 1, and "clockwise
fast" from 0 there to 1 at code 1; mirrored on (y2, 254]. The fastest codes are fixed; what adaptation
moves is y1 and y2: lowering y1 (raising y2) makes the precise-control actions stronger, for a plant that
has become slower, and leaves less Adaptive Space. A rule fired more strongly moves the mean of maximum
further from the dead zone. Min implication, max aggregation,
Middle-of-Maximum defuzzification (the mean of the codes where the aggregate is largest, as scikit-fuzzy's
'mom'). Every function takes a batch: one error per controller, each controller with its own (y1, y2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CODES = np.arange(256, dtype=float)


@dataclass(frozen=True)
class FuzzyDesign:
    """The sets' geometry; y1 and y2 (the ends of the output range next to the dead zone) are what
    adaptation moves."""

    x1: float = -26.0
    x2: float = 13.0
    zero_width: float = 2.0  # Z is 1/2 at +-zero_width counts
    slope: float = 2.0  # the bells' exponent b
    far: float = 255.0  # the large sets' bells are centred this far beyond x1 and x2
    dead_zone: tuple[float, float] = (100.0, 155.0)
    slow_fraction: float = 0.05  # where the slow codes lie, from y1 or y2 (0) to code 1 or 254 (1)

    def __post_init__(self):
        if not self.x1 < 0 < self.x2 or self.zero_width <= 0 or self.slope <= 0 or not 0 < self.slow_fraction < 1:
            raise ValueError("the design needs x1 < 0 < x2, zero_width > 0, slope > 0 and 0 < slow_fraction < 1")

    def bells(self) -> tuple[np.ndarray, np.ndarray]:
        """Centres c and widths a of NL, NS, Z, PS, PL."""
        centres = np.array([self.x1 - self.far, self.x1 / 2, 0.0, self.x2 / 2, self.x2 + self.far])
        widths = np.array([self.far, -self.x1 / 2, self.zero_width, self.x2 / 2, self.far])
        return centres, widths

    def slow_codes(self, y1, y2):
        return y1 - self.slow_fraction * (y1 - 1), y2 + self.slow_fraction * (254 - y2)

    def check_range(self, y1, y2) -> None:
        low, high = self.dead_zone
        y1, y2 = np.asarray(y1, float), np.asarray(y2, float)
        if np.any(y1 < 1) or np.any(y1 >= low) or np.any(y2 <= high) or np.any(y2 > 254):
            raise ValueError(f"the output range needs 1 <= y1 < {low:g} and {high:g} < y2 <= 254")


def input_memberships(errors: np.ndarray, design: FuzzyDesign) -> np.ndarray:
    """Firing strengths, shape (n, 5) for n errors."""
    centres, widths = design.bells()
    errors = np.asarray(errors, float).reshape(-1, 1)
    return 1.0 / (1.0 + np.abs((errors - centres) / widths) ** (2 * design.slope))


def output_sets(y1: np.ndarray, y2: np.ndarray, design: FuzzyDesign) -> np.ndarray:
    """The five output sets over the codes, shape (m, 5, 256) for m output ranges."""
    design.check_range(y1, y2)
    low, high = design.dead_zone
    y1 = np.asarray(y1, float).reshape(-1, 1)
    y2 = np.asarray(y2, float).reshape(-1, 1)
    slow_cw, slow_ccw = design.slow_codes(y1, y2)

    shape = (len(y1), len(CODES))

    def ramp(zero, one):  # 0 at `zero`, 1 at `one`, linear between, 0 outside; a spike where they meet
        with np.errstate(divide="ignore", invalid="ignore"):
            rising = np.where(zero == one, (CODES == one).astype(float), (CODES - zero) / (one - zero))
        return np.broadcast_to(np.where((rising >= 0) & (rising <= 1), rising, 0.0), shape)

    stop = np.broadcast_to(((CODES >= low) & (CODES <= high)).astype(float), shape)
    return np.stack([ramp(slow_ccw, 254.0), ramp(y2, slow_ccw), stop, ramp(y1, slow_cw), ramp(slow_cw, 1.0)],
                    axis=1)


def infer(errors: np.ndarray, sets: np.ndarray, design: FuzzyDesign) -> np.ndarray:
    """One Mamdani inference per controller: errors (m,), sets (m, 5, 256) -> codes (m,)."""
    strengths = input_memberships(errors, design)  # (m, 5)
    aggregate = np.minimum(sets, strengths[:, :, None]).max(axis=1)  # (m, 256)
    at_maximum = aggregate == aggregate.max(axis=1, keepdims=True)
    return (at_maximum * CODES).sum(axis=1) / at_maximum.sum(axis=1)


class FuzzyController:
    """A controller with a fixed output range: `controller(error) -> code`."""

    def __init__(self, y1: float, y2: float, design: FuzzyDesign = FuzzyDesign()):
        self.design, self.y1, self.y2 = design, float(y1), float(y2)
        self.sets = output_sets(self.y1, self.y2, design)

    def __call__(self, error: float) -> float:
        return float(infer(np.array([error]), self.sets, self.design)[0])

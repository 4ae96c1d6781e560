"""Adaptation of the FLC's output range to the identified plant (the paper's Eq. 12) and the Adaptive Space.

As the plant degrades, y1 is lowered and y2 raised by a factor gamma in [0, 100]:
    y1(gamma) = y1_0 - gamma / 100 (y1_0 - 1),    y2(gamma) = y2_0 + gamma / 100 (254 - y2_0)
so gamma = 0 keeps the nominal range next to the dead zone and gamma = 100 leaves only the codes 1 and
254, full speed either way (bang-bang). gamma is chosen by simulating the closed loop (this FLC on the
currently identified ARX model) for a reference step and comparing the predicted rise time, settling time,
overshoot and steady-state error m(j) with the required s(j) (python-control's step_info), for reference
steps in both directions. Eq. (12) asks to
minimize the distance sum_j s(j) - m(j); we read it as a distance that only a shortfall adds to,
J(gamma) = sum_j max(0, m(j) / s(j) - 1): the least gamma with J = 0 meets the requirement with the least
actuation (the least stress on a degrading actuator); when none does, the gamma of least J is taken (the
smallest among equals).

The Adaptive Space AS is the room left between 0 and y1 (or 255 and y2): 100 at gamma = 0, 1 at gamma = 100,
AS = round(100 - 0.99 gamma).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import control
import numpy as np

from cosim.control.fuzzy import FuzzyDesign, infer, output_sets
from cosim.control.motor_driver import beyond_dead_zone
from cosim.identification.arx import ArxModel

#: the gammas the adaptation tries
GAMMAS = np.linspace(0.0, 100.0, 21)


@dataclass(frozen=True)
class Performance:
    rise_time: float  # s, 10 % -> 90 %
    settling_time: float  # s, last entry into +-2 %
    overshoot: float  # %
    steady_state_error: float  # counts

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass(frozen=True)
class Requirement:
    """Upper limits of the four figures; a response meets it when every figure is at or below its limit."""

    rise_time: float = 2.0
    settling_time: float = 3.0
    overshoot: float = 1.0
    steady_state_error: float = 2.0

    def __post_init__(self):
        if not all(np.isfinite(v) and v > 0 for v in asdict(self).values()):
            raise ValueError("every limit of the performance requirement must be a positive number")

    def violations(self, performance: Performance) -> dict[str, tuple[float, float]]:
        """The figures above their limit: name -> (value, limit). NaN (never settled) counts as above."""
        limits, values = asdict(self), performance.as_dict()
        return {k: (values[k], limits[k]) for k in limits if not values[k] <= limits[k]}

    def shortfall(self, performance: Performance) -> float:
        """J of Eq. (12): the summed relative excess over the limits, 0 when met, large when unmeasurable."""
        limits, values = asdict(self), performance.as_dict()
        return float(sum(max(0.0, values[k] / limits[k] - 1.0) if np.isfinite(values[k]) else 1e3
                         for k in limits))


def output_range(gamma, y1_nominal: float, y2_nominal: float) -> tuple[np.ndarray, np.ndarray]:
    gamma = np.asarray(gamma, float)
    return y1_nominal - gamma / 100 * (y1_nominal - 1), y2_nominal + gamma / 100 * (254 - y2_nominal)


def adaptive_space(gamma: float) -> int:
    return int(np.clip(round(100 - 0.99 * gamma), 1, 100))


def performance_of(time: np.ndarray, response: np.ndarray, target: float) -> Performance:
    """The four figures of a step response from 0 towards `target` (of either sign).

    Rise time, settling time and overshoot come from python-control's step_info; a response that never
    reaches 90 % of the target has infinite rise and settling times (step_info cannot measure it).
    """
    response, target = np.sign(target) * np.asarray(response, float), abs(target)  # step_info wants a rise
    tail = response[int(0.9 * len(response)):]
    error = float(abs(np.mean(tail) - target))
    if np.max(response) < 0.9 * target:
        return Performance(np.inf, np.inf, 0.0, error)
    info = control.step_info(response, T=time, yfinal=target)
    settling = float(info["SettlingTime"])
    return Performance(float(info["RiseTime"]), settling if np.isfinite(settling) else np.inf,
                       float(info["Overshoot"]), error)


def predict(model: ArxModel, gammas: np.ndarray, y1_nominal: float, y2_nominal: float, step: float,
            horizon: float, design: FuzzyDesign = FuzzyDesign()) -> list[Performance]:
    """Closed-loop step responses of the FLC with each gamma on the ARX model, whose input is the code's
    distance from the dead zone (as the identification slave's with `dead_zone`); all gammas at once."""
    y1, y2 = output_range(gammas, y1_nominal, y2_nominal)
    sets = output_sets(y1, y2, design)
    m, na, nb, d = len(gammas), len(model.a), len(model.b), model.d
    samples = int(round(horizon / model.dt))
    y_past, u_past = np.zeros((m, na)), np.zeros((m, nb + d))
    responses = np.zeros((m, samples))
    for t in range(samples):
        y = u_past[:, d:] @ model.b - y_past @ model.a
        responses[:, t] = y
        code = infer(y - step, sets, design)
        if na:
            y_past[:, 1:] = y_past[:, :-1]
            y_past[:, 0] = y
        u_past[:, 1:] = u_past[:, :-1]
        u_past[:, 0] = beyond_dead_zone(code, design.dead_zone)
    time = np.arange(samples) * model.dt
    return [performance_of(time, response, step) for response in responses]


def choose_gamma(model: ArxModel, requirement: Requirement, y1_nominal: float, y2_nominal: float,
                 steps: tuple[float, ...] = (100.0, -100.0), horizon: float = 8.0,
                 design: FuzzyDesign = FuzzyDesign()) -> tuple[float, list[Performance]]:
    """The gamma of Eq. (12) on the grid 0, 5, .., 100, and the performances predicted with it, one per step.

    J(gamma) sums the shortfalls over reference steps in both directions: the precise-control zone is
    asymmetric (x1 = -26, x2 = 13), so a range that suits rising steps may overshoot falling ones. The steps
    default to 100 counts, so that the 2 % settling band (2 counts) is wider than the FLC's stop zone.
    """
    predictions = [predict(model, GAMMAS, y1_nominal, y2_nominal, step, horizon, design) for step in steps]
    costs = [sum(requirement.shortfall(p) for p in per_step) for per_step in zip(*predictions)]
    best = int(np.argmin(costs))  # the first, i.e. the least gamma, among equals
    return float(GAMMAS[best]), [per_step[best] for per_step in predictions]

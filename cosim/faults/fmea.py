"""The paper's FMEA as data: the failure modes of Table 2 and the severity classes of Table 5, in one place.

Class 1 is the healthy plant; each failure mode has a fault class (between the healthy value and its fail
limit) and a fail class (at or beyond the limit): 21/22 armature resistance up, 31/32 armature resistance
down, 41/42 bearing friction Bm up, 51/52 shaft Bs and ks down, 61/62 load friction Bl up.

Table 2 and Table 5 disagree on the shaft: Table 2 says a cracking shaft's B_s and k_s increase, Table 5 puts
the shaft's fault and fail bands below the healthy values (Bs 0.2 -> 2.5e-3, ks 1 -> 1.25e-2). The project
follows Table 5: a crack makes the shaft softer, and only Table 5 gives numbers.

A fault's *severity* s places the parameters on a geometric path from healthy (s = 0) to the fail limit
(s = 1), p(s) = p_healthy (p_limit / p_healthy)^s; s >= 1 is the fail class. Geometric, because the shaft's
band spans two decades and the armature's down band must stay positive past its limit. Table 5's fail
bands are open-ended; the project samples them up to s = FAIL_BAND_END (e.g. Ra 3.2, Bm 2.5, Bl 2.1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Table 1's parameters of the healthy plant (Table 5's "Healthy" column)
HEALTHY: dict[str, float] = {"Ra": 0.8, "La": 0.01, "Km": 1.0, "Ke": 1e-4, "Jm": 0.01, "Bm": 0.1,
                             "Bs": 0.2, "ks": 1.0, "Jl": 0.02, "Bl": 0.4}
HEALTHY_CLASS = 1
#: how far past the fail limit the open-ended fail bands are taken, in severity
FAIL_BAND_END = 1.5


@dataclass(frozen=True)
class FailureMode:
    """One row of Table 2 with its bands from Table 5."""

    name: str
    subsystem: str
    failure: str
    effect: str
    fail_limits: dict[str, float] = field(hash=False)  # parameter -> its value at the fail limit
    fault_class: int
    fail_class: int

    def parameters(self, severity: float) -> dict[str, float]:
        """The faulty parameters at `severity` (the others keep their healthy values)."""
        if not severity >= 0:
            raise ValueError(f"a severity must be >= 0, not {severity}")
        return {p: HEALTHY[p] * (limit / HEALTHY[p]) ** severity for p, limit in self.fail_limits.items()}

    def class_of(self, severity: float) -> int:
        return HEALTHY_CLASS if severity == 0 else self.fault_class if severity < 1 else self.fail_class

    def severity_band(self, class_id: int) -> tuple[float, float]:
        """The severities of `class_id`: (0, 1) for the fault class, [1, FAIL_BAND_END] for the fail class."""
        if class_id == self.fault_class:
            return 0.0, 1.0
        if class_id == self.fail_class:
            return 1.0, FAIL_BAND_END
        raise ValueError(f"class {class_id} is not a class of failure mode '{self.name}'")

    def _deviates(self, values: dict[str, float]) -> bool:
        """Every parameter of the mode moved from healthy towards its limit (Table 5's bands are open)."""
        return all((values[p] - HEALTHY[p]) * (limit - HEALTHY[p]) > 0 for p, limit in self.fail_limits.items())

    def _failed(self, values: dict[str, float]) -> bool:
        """Table 5's fail band: at or beyond the limit (for the shaft, both Bs and ks)."""
        return all((values[p] - limit) * np.sign(limit - HEALTHY[p]) >= -1e-12 * limit
                   for p, limit in self.fail_limits.items())


MODES: tuple[FailureMode, ...] = (
    FailureMode("armature-wear", "Armature", "Coil wears out leading to a break",
                "Increased rise time and steady state error", {"Ra": 2.0}, 21, 22),
    FailureMode("armature-short", "Armature", "Coil insulation melts and windings are starting to short together",
                "Decreased rise time, increased overshoot percentage and steady state error. Erratic rotations "
                "when coils are shorted.", {"Ra": 0.3}, 31, 32),
    FailureMode("bearing", "Motor", "Bearing is damaged leading to a complete seizure",
                "Increased rise time and steady state error", {"Bm": 0.85}, 41, 42),
    FailureMode("shaft-crack", "Shaft", "Shaft cracks leading to fracture",
                "Increased rise time, overshoot percentage and settling time", {"Bs": 2.5e-3, "ks": 1.25e-2}, 51, 52),
    FailureMode("load-friction", "Load", "Dust and rubble fragments builds up on top of transformer's coil and "
                "increases friction between coil and rotating brush", "Increased rise time and steady state error",
                {"Bl": 1.2}, 61, 62),
)
#: the 11 classes of Table 4 and 5, in their order
CLASSES: tuple[int, ...] = (HEALTHY_CLASS,) + tuple(c for m in MODES for c in (m.fault_class, m.fail_class))
#: the parameters some failure mode changes: what a fault injector drives
FAULT_PARAMETERS: tuple[str, ...] = tuple(dict.fromkeys(p for m in MODES for p in m.fail_limits))


def mode_named(name: str) -> FailureMode:
    for mode in MODES:
        if mode.name == name:
            return mode
    raise ValueError(f"no failure mode '{name}' (the modes are {', '.join(m.name for m in MODES)})")


def mode_number(name: str) -> int:
    """A mode's number as slaves output it: 1 + its index in Table 2's order (0 stands for none)."""
    return 1 + MODES.index(mode_named(name))


def mode_numbered(number: int) -> FailureMode:
    """The mode of a number `mode_number` gave."""
    if not 1 <= number <= len(MODES):
        raise ValueError(f"no failure mode numbered {number} (the modes are numbered 1 to {len(MODES)})")
    return MODES[number - 1]


def mode_of_class(class_id: int) -> FailureMode | None:
    """The failure mode a class belongs to; None for the healthy class."""
    if class_id == HEALTHY_CLASS:
        return None
    for mode in MODES:
        if class_id in (mode.fault_class, mode.fail_class):
            return mode
    raise ValueError(f"no class {class_id} in Table 5 (the classes are {', '.join(map(str, CLASSES))})")


def classify(values: dict[str, float]) -> int:
    """Table 5 applied to parameter values (missing ones healthy): the class a plant belongs to."""
    values = {**HEALTHY, **values}
    active = [m for m in MODES if m._deviates(values)]
    untouched = [p for p in FAULT_PARAMETERS if not any(p in m.fail_limits for m in active)]
    if len(active) > 1 or any(not np.isclose(values[p], HEALTHY[p], rtol=1e-12, atol=0) for p in untouched):
        raise ValueError(f"the parameters {values} match no single class of Table 5")
    if not active:
        return HEALTHY_CLASS
    return active[0].fail_class if active[0]._failed(values) else active[0].fault_class

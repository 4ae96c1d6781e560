"""Prognostics in the closed loop: once per operating cycle the Adaptive Space updates a filter on the
degradation HMM of the diagnosed failure mode, which predicts the remaining useful life (the paper's
section 2.5: "the fault diagnosis module identified the active failure mode from which the prognostics module
continuously updated the predictions").

Inputs: `AS` (the FLC's Adaptive Space at the cycle's end) and `class` (the diagnosed class of Table 5; 0
undecided). `models` is a folder of learnt HMMs, one JSON file per failure mode (`<mode>.json`, as the
lifetime study writes them). While no class with a model has been diagnosed the slave uses `mode` (none by
default: it then predicts nothing and `mode_predicted` reads 0); when the diagnosis names another mode, that mode's
filter starts again on the AS seen so far. `filter` is the paper's particle filter (`particles`, `seed`) or
the exact forward filter. Outputs: the RUL's mean, median and 97 % bounds (`rul_lower`, `rul_upper`, in
cycles), `p_fail` (the probability of failing within `horizon` cycles) and `mode_predicted` (1 + the mode's
index in Table 2's order, 0 for none).
"""

from __future__ import annotations

from pathlib import Path

from cosim.errors import SimulationError
from cosim.faults.fmea import MODES, mode_number, mode_of_class
from cosim.prognostics.exact_filter import ExactFilter
from cosim.prognostics.hmm_file import load_hmm
from cosim.prognostics.mode_switching import ModeSwitchingFilter
from cosim.prognostics.particle_filter import ParticleFilter
from cosim.slaves.base import Causality
from cosim.slaves.parameters import Parameter
from cosim.slaves.python_slave import PythonSlave, register

FILTERS = ("particle", "exact")
OUTPUTS = {"rul_mean": "expected remaining life (cycles)", "rul_median": "median remaining life (cycles)",
           "rul_lower": "lower 97 % bound of the remaining life (cycles)",
           "rul_upper": "upper 97 % bound of the remaining life (cycles)",
           "p_fail": "probability of failing within `horizon` cycles",
           "mode_predicted": "the failure mode predicted for: 1 + its index in Table 2's order, 0 none"}


@register("prognostics")
class Prognostics(PythonSlave):
    PARAMETERS = (
        Parameter("models", "path", description="folder of learnt HMMs, <mode>.json each (cosim lifetime's hmm/)"),
        Parameter("mode", "string", None, choices=tuple(m.name for m in MODES),
                  description="the mode predicted for while no class with a model is diagnosed"),
        Parameter("filter", "string", "particle", choices=FILTERS, description="the particle or the exact filter"),
        Parameter("particles", "integer", 1000, minimum=1, maximum=10 ** 7, description="particles of the filter"),
        Parameter("seed", "integer", 0, minimum=0, description="seed of the particle filter"),
        Parameter("horizon", "integer", 10, minimum=1, unit="cycles", description="horizon of p_fail"),
        Parameter("cycle", "real", 24.0, above=0, unit="s", description="length of an operating cycle"),
    )

    def __init__(self, name: str, **parameters):
        super().__init__(name, **parameters)
        p = self.parameters
        self.folder = Path(p.models)
        if not self.folder.is_dir():
            raise self.fail("models", f"no folder {self.folder} (the lifetime study writes one HMM per failure "
                                      f"mode there)")
        self.fallback = p.mode
        self.kind, self.particles, self.seed, self.horizon, self.cycle = p.filter, p.particles, p.seed, p.horizon, \
            p.cycle
        self._as = self.declare("AS", Causality.INPUT, start=100.0, description="the FLC's Adaptive Space")
        self._class = self.declare("class", Causality.INPUT, description="the diagnosed class (0 undecided)")
        for output, text in OUTPUTS.items():
            self.declare(output, Causality.OUTPUT, depends_on=["AS", "class"], description=text)
        self._outputs = self.index(list(OUTPUTS))
        self._hmms: dict[str, object] = {}

    def setup(self, start_time: float, stop_time: float, start_values: dict[str, float]) -> None:
        super().setup(start_time, stop_time, start_values)
        self._cycle_end = start_time + self.cycle
        self._filter = ModeSwitchingFilter(self._new_filter)

    def _hmm(self, mode: str):
        """The learnt HMM of `mode`, read once; None when the folder has none for it."""
        if mode not in self._hmms:
            path = self.folder / f"{mode}.json"
            self._hmms[mode] = load_hmm(path, mode) if path.exists() else None
        return self._hmms[mode]

    def _predicted_mode(self) -> str | None:
        """The diagnosed mode when it has a model, else the one predicted for so far, else the fallback."""
        try:
            diagnosed = mode_of_class(int(self.values[self._class])) if self.values[self._class] else None
        except ValueError:
            diagnosed = None
        if diagnosed is not None and self._hmm(diagnosed.name) is not None:
            return diagnosed.name
        if self._filter.mode is not None:
            return self._filter.mode
        return self.fallback if self.fallback is not None and self._hmm(self.fallback) is not None else None

    def _new_filter(self, mode: str):
        hmm = self._hmm(mode)
        return ParticleFilter(hmm, self.particles, self.seed) if self.kind == "particle" else ExactFilter(hmm)

    def do_step(self, time: float, step: float) -> None:
        if time + step < self._cycle_end - 1e-9 * self.cycle:
            return
        self._cycle_end += self.cycle
        mode = self._predicted_mode()
        try:
            prognosis = self._filter.update(float(self.values[self._as]), mode)
        except ValueError as error:  # an AS the learnt HMM holds impossible
            raise SimulationError(f"slave '{self.name}': the {mode} HMM cannot follow this life at cycle "
                                  f"{len(self._filter.history)}: {error}") from None
        if prognosis is not None:
            self.values[self._outputs] = [prognosis.rul_mean, prognosis.rul_median, prognosis.rul_lower,
                                          prognosis.rul_upper, prognosis.p_fail_within(self.horizon),
                                          mode_number(mode)]

    def summary(self) -> str | None:
        if self._filter.mode is None:
            return f"no prediction in {len(self._filter.history)} cycles (no learnt HMM for the diagnosed class)"
        mean, _, lower, upper, p_fail = (float(v) for v in self.values[self._outputs[:5]])
        return (f"after {len(self._filter.history)} cycles ({self._filter.mode}): RUL {mean:.0f} cycles, 97 % band "
                f"{lower:.0f}-{upper:.0f}; P(failure within {self.horizon} cycles) {p_fail:.2f}")

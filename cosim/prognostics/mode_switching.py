"""Prognostics of the diagnosed failure mode: a filter on that mode's HMM, started again on every AS seen so
far whenever the diagnosis names another mode (the paper's section 2.5: the diagnosis identifies the active
failure mode, from which the prognostics continuously update the predictions). The prognostics slave runs it
online, the lifetime study replays it offline for the RUL distributions: one logic, so the two agree.
"""

from __future__ import annotations

from collections.abc import Callable

from cosim.prognostics.exact_filter import ExactFilter
from cosim.prognostics.particle_filter import ParticleFilter
from cosim.prognostics.prognosis import Prognosis


class ModeSwitchingFilter:
    def __init__(self, new_filter: Callable[[str], ParticleFilter | ExactFilter]):
        """`new_filter(mode)`: a fresh filter on the mode's HMM (the same seed each time: a replay agrees)."""
        self.new_filter = new_filter
        self.mode: str | None = None
        self.history: list[float] = []
        self._filter = None

    def update(self, adaptive_space: float, mode: str | None) -> Prognosis | None:
        """Take one cycle's AS and the mode to predict for (None: none yet, nothing predicted)."""
        self.history.append(adaptive_space)
        if mode is None:
            return None
        if mode != self.mode:
            self.mode, self._filter = mode, self.new_filter(mode)
            for value in self.history[:-1]:
                self._filter.update(value)
        return self._filter.update(adaptive_space)

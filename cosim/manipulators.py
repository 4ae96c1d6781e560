"""Manipulators: changes of slave variables at given times, declared in a scenario's [[changes]]."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.master import Manipulator, Master


@dataclass(frozen=True)
class Change:
    """At `time`, set `slave.variable` to `value` (a parameter step, an input override, ...)."""

    time: float
    slave: str
    variable: str
    value: float


class ScheduledChanges(Manipulator):
    """Applies each change before the first communication step that starts at or after its time."""

    def __init__(self, changes: list[Change]):
        self.changes = sorted(changes, key=lambda c: c.time)

    def start(self, master: Master, time: float) -> None:
        self._writers = [master.slaves[c.slave].writer([c.variable]) for c in self.changes]
        self._next = 0
        self.manipulate(-1, time)

    def manipulate(self, step_index: int, time: float) -> None:
        while self._next < len(self.changes) and self.changes[self._next].time <= time + 1e-9:
            self._writers[self._next](np.array([self.changes[self._next].value]))
            self._next += 1

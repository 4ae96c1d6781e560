"""The online diagnosis's decision, in two stages: the forest's class probabilities averaged over the last
few classifications (`VoteAverage`), and a class named from that average when it holds enough of the votes
(`Naming`); both read the identification's gain resets.

A model identified online is noisy, and after a fault it is for a while a blend of the plant before and
after that no class describes: the average damps the noise, the threshold keeps a blend from being named as
a third class. A reset of the identification's gain (it detected a change of the plant) starts a new model:
the votes cast before it are for the plant before, and the model's first seconds after it are too short a
record for any class (`settle`). Before the reset, the model drifts from the plant before toward the plant
after, and the forest may read the drift as some other fault: with `fault_after_reset`, a fault is named
only once the identification has reset since the diagnosis last named healthy (detection by the
identification's change tests, isolation by the forest). The fault-diagnosis slave decides with them, and
so does the online study's replay of the forest on recorded identified models: one rule, one decision,
whichever applies it (from the model at a slightly different instant: the replay reads the recorded second).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cosim.faults.fmea import HEALTHY_CLASS

UNDECIDED = 0
Vote = tuple[int, float]  # the most probable class of the average and its mean share of the votes


class VoteAverage:
    """Average the last `average_of` probability vectors (over `classes`, in order). With `settle` (s), a
    change of the identification's reset count clears the votes, and none is cast for `settle` seconds (with
    `settle` 0, a reset changes nothing here)."""

    def __init__(self, classes: Sequence[int], average_of: int, settle: float = 0.0):
        self.classes = [int(c) for c in classes]
        self.average_of, self.settle = average_of, settle
        self._recent: list[np.ndarray] = []
        self._resets: float | None = None  # the reset count at the last classification time
        self._quiet_until = -np.inf

    def vote(self, time: float, probabilities: np.ndarray | None, resets: float) -> Vote | None:
        """The average's vote after classification `time`: None when nothing is new (no model to classify,
        `probabilities` None, or settling), (UNDECIDED, 0) when the reset count `resets` has just changed and
        the votes are cleared (never at the first call: there is no count before it to change from)."""
        changed = self._resets is not None and resets != self._resets
        self._resets = resets
        if self.settle and changed:
            self._recent, self._quiet_until = [], time + self.settle
            return UNDECIDED, 0.0
        if probabilities is None or time + 1e-9 < self._quiet_until:
            return None
        self._recent = (self._recent + [np.asarray(probabilities)])[-self.average_of:]
        mean = np.mean(self._recent, axis=0)
        best = int(np.argmax(mean))
        return self.classes[best], float(mean[best])


class Naming:
    """Name the average's class when its share reaches `min_probability`, else UNDECIDED; with
    `fault_after_reset`, a fault only once the reset count has changed since healthy was last named (until
    then, what was named holds)."""

    def __init__(self, min_probability: float, fault_after_reset: bool = False):
        self.min_probability, self.fault_after_reset = min_probability, fault_after_reset
        self._healthy_at: float | None = None  # the reset count when healthy was last named
        self.named, self.share = UNDECIDED, 0.0

    def name(self, vote: Vote | None, resets: float) -> tuple[int, float]:
        """The class named after `vote` (None keeps what was named) and its share of the votes; `resets` is
        the count the average was given."""
        if vote is None:
            return self.named, self.share
        named, share = vote
        if share < self.min_probability:
            named = UNDECIDED
        if self.fault_after_reset and named not in (UNDECIDED, HEALTHY_CLASS) and resets == self._healthy_at:
            return self.named, self.share  # no change detected yet: the forest reads a drift
        if named == HEALTHY_CLASS:
            self._healthy_at = resets
        self.named, self.share = named, share
        return self.named, self.share

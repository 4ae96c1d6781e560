"""The online diagnosis's decision: the forest's class probabilities averaged over the last few
classifications, a class named only when it holds enough of the votes.

A model identified online is noisy, and after a fault it is for a while a blend of the plant before and
after that no class describes: the average damps the noise, the threshold keeps a blend from being named as
a third class. The fault-diagnosis slave decides with it, and so does the online study's replay of the forest
on recorded identified models: one rule, one decision, whichever applies it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

UNDECIDED = 0


class VoteAverage:
    """Average the last `average_of` probability vectors (over `classes`, in order); name the most probable
    class when its mean share reaches `min_probability`, else UNDECIDED."""

    def __init__(self, classes: Sequence[int], average_of: int, min_probability: float):
        self.classes = [int(c) for c in classes]
        self.average_of, self.min_probability = average_of, min_probability
        self._recent: list[np.ndarray] = []

    def decide(self, probabilities: np.ndarray) -> tuple[int, float]:
        """The class decided after this classification, and its mean share of the votes."""
        self._recent = (self._recent + [np.asarray(probabilities)])[-self.average_of:]
        mean = np.mean(self._recent, axis=0)
        best = int(np.argmax(mean))
        return (self.classes[best] if mean[best] >= self.min_probability else UNDECIDED), float(mean[best])

"""Detection of an abrupt change of the plant from the estimator's a-priori errors, for covariance resetting.

A recursive estimator with forgetting follows a plant that has changed only as fast as it forgets: with
lambda = 0.999 the old plant still weighs 5 % after 3000 samples, and for that long the model is a blend of
two plants. When the mean square of the a-priori error over the last `short` samples rises above `ratio`
times its mean over the last `long` samples, the plant has changed; resetting the adaptation gain F to its
start value (Landau's covariance resetting) lets the estimate converge again as from the start.
"""

from __future__ import annotations


class ChangeDetector:
    """Exponentially weighted mean squares of the error, short and long; flags a lasting rise, then waits
    `long` samples before it can flag again (the long mean has to learn the new level)."""

    def __init__(self, ratio: float, short: int = 20, long: int = 500):
        if not ratio > 1 or not 1 <= short < long:
            raise ValueError("change detection needs a ratio above 1 and 1 <= short < long samples")
        self.ratio, self.short, self.long = float(ratio), int(short), int(long)
        self._fast = self._slow = 0.0
        self._quiet = long  # samples before the next flag may come (the long mean's warm-up)

    def __call__(self, error: float) -> bool:
        squared = error * error
        self._fast += (squared - self._fast) / self.short
        self._slow += (squared - self._slow) / self.long
        self._quiet -= 1
        if self._quiet > 0 or self._fast <= self.ratio * self._slow:
            return False
        self._slow = self._fast
        self.restart()
        return True

    def restart(self) -> None:
        """Wait `long` samples before the next flag, as after any reset of the estimator: the errors of an
        estimate restarting from a reset gain are large for a few samples."""
        self._quiet = self.long

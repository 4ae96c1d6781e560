"""Detection of a small change of the plant from the estimator's a-priori errors, for covariance resetting.

A change too small to raise the error power threefold (ChangeDetector) still leaves its mark on the errors:
a model that no longer fits makes its a-priori error eps0 = y - theta^T psi correlate with the regressor psi
(E[psi eps0] = R dtheta), while the errors of a model that fits are uncorrelated with it, however noisy.
Over each window of N samples the errors are regressed on the regressors; N R^2 of that regression (the
score, or Lagrange-multiplier, test of "theta still fits"; R^2 uncentred, which makes the statistic free of
the noise level, which the grid scaling and the ADC change) is chi-square with n = dim(theta) degrees of
freedom while the model fits. The error power, by contrast, hardly moves: after a mild fault of the
regulator (armature wear 0.2) it rises by half, as much as it wanders on a healthy plant, while N R^2 of
the first window after it is 40-60 against a healthy mean of 8.

Page's one-sided CUSUM over the windows, S = max(0, S + N R^2 - 2 n), accumulates what exceeds twice the
mean under no change (the reference halfway to a change that doubles it, the usual choice for a shift of
that size; M. Basseville and I. Nikiforov, *Detection of Abrupt Changes*, 1993, section 2.2); it flags when
S exceeds `threshold`. With n = 8 and a threshold of 20, chi-square windows raise a false flag once in
3.4e4 windows (a Monte Carlo estimate: 94 h at 10-s windows), and a window with N R^2 above 36 flags at
once. After a flag, and after any other reset of the estimator, one window's statistic is not summed: the
estimate restarting from a reset gain is still converging, its errors still correlated. Written here with
numpy: the window regression and the CUSUM are a few lines, and no library offers the test on a running
estimator.
"""

from __future__ import annotations

import numpy as np


class DriftDetector:
    """Page's CUSUM over windows of `window` samples of the score statistic N R^2 of the errors regressed on
    the regressors (`parameters` of them)."""

    def __init__(self, parameters: int, threshold: float, window: int = 100):
        if not threshold > 0 or window <= parameters:
            raise ValueError(f"drift detection needs a positive threshold and a window of more than {parameters} "
                             f"samples (the parameters)")
        self.threshold, self.window, self.reference = float(threshold), int(window), 2.0 * parameters
        self._cross = np.zeros((parameters, parameters))  # sum of psi psi^T over the window
        self._score = np.zeros(parameters)  # sum of psi eps0
        self.statistic = 0.0  # N R^2 of the last window
        self.restart()

    def restart(self) -> None:
        """Start anew, as after a reset of the estimator: an empty window, S = 0, one window not summed."""
        self._cross[:], self._score[:] = 0.0, 0.0
        self._power, self._samples = 0.0, 0
        self.sum, self._converging = 0.0, True

    def __call__(self, error: float, psi: np.ndarray) -> bool:
        """Take the a-priori error and the regressor of one sample; True when the CUSUM flags a change."""
        self._cross += np.outer(psi, psi)
        self._score += psi * error
        self._power += error * error
        self._samples += 1
        if self._samples < self.window:
            return False
        explained = self._score @ np.linalg.lstsq(self._cross, self._score, rcond=None)[0]
        self.statistic = self.window * explained / self._power if self._power > 0 else 0.0
        self._cross[:], self._score[:], self._power, self._samples = 0.0, 0.0, 0.0, 0
        if self._converging:
            self._converging = False
            return False
        self.sum = max(0.0, self.sum + self.statistic - self.reference)
        if self.sum <= self.threshold:
            return False
        self.restart()
        return True

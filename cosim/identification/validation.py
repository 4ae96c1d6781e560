"""Validation of an identified model by its residuals: the paper's Eq. (9)-(11).

    NCC(i) = R(i) / sqrt[(1/N sum yhat^2) (1/N sum eps^2)],   R(i) = 1/N sum eps(t) yhat(t-i)   (Eq. 9)
    ZC     = (tau - N/2) / (N/2),  tau = the number of zero crossings of eps                    (Eq. 10)
    accept when max_i |NCC(i)| <= 2.17 / sqrt(N) and |ZC| <= 2.17 / sqrt(N)                    (Eq. 11)

The paper prints Eq. (9) with eps(t) eps(t-i) in the numerator but yhat in its denominator. We follow the
test's name, normalized cross-correlation, which is the uncorrelation test of Landau's `olvalid.m`
(residuals against the predicted output, lags i = 1 .. max(na, nb + d)); the zero-crossing test is the
whiteness test. Divided by the output's energy, the paper's printed autocorrelation would pass any model.
2.17 is the two-sided 97 % quantile (3 % significance). Under whiteness the number of sign changes is
Binomial(N - 1, 1/2), so ZC has a standard deviation of about 1/sqrt(N) and the same bound applies.
eps and yhat are one-step-ahead prediction residuals and predictions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.identification.arx import ArxModel

QUANTILE_97 = 2.17


@dataclass(frozen=True)
class Validation:
    ncc: float  # max_i |NCC(i)|
    zc: float  # ZC (signed)
    bound: float  # 2.17 / sqrt(N)
    samples: int

    @property
    def ncc_passed(self) -> bool:
        return self.ncc <= self.bound

    @property
    def zc_passed(self) -> bool:
        return abs(self.zc) <= self.bound

    @property
    def passed(self) -> bool:
        return self.ncc_passed and self.zc_passed

    @property
    def failures(self) -> int:
        return (not self.ncc_passed) + (not self.zc_passed)

    @property
    def score(self) -> float:
        """The worse of the two statistics relative to the bound (<= 1 passes both)."""
        return max(self.ncc, abs(self.zc)) / self.bound


def ncc(residuals: np.ndarray, predictions: np.ndarray, lags: int) -> float:
    """max over i = 1 .. lags of |NCC(i)| (Eq. 9)."""
    eps, yhat = np.asarray(residuals, float), np.asarray(predictions, float)
    n = len(eps)
    scale = np.sqrt(np.mean(yhat ** 2) * np.mean(eps ** 2))
    if scale == 0.0:
        return 0.0
    return max(abs(float(np.dot(eps[i:], yhat[: n - i]) / n)) / scale for i in range(1, lags + 1))


def zero_crossings(residuals: np.ndarray) -> float:
    """ZC of Eq. (10): the relative excess of sign changes over N/2."""
    signs = np.sign(np.asarray(residuals, float))
    signs = signs[signs != 0]
    n = len(signs)
    crossings = int(np.count_nonzero(signs[1:] != signs[:-1]))
    return (crossings - n / 2) / (n / 2) if n else 0.0


def validate_residuals(residuals: np.ndarray, predictions: np.ndarray, lags: int) -> Validation:
    n = len(residuals)
    return Validation(ncc(residuals, predictions, lags), zero_crossings(residuals), QUANTILE_97 / np.sqrt(n), n)


def validate(model: ArxModel, u: np.ndarray, y: np.ndarray) -> Validation:
    """The NCC and ZC tests of `model` on data (u, y), on its one-step-ahead prediction residuals."""
    lags = model.order.lags
    predictions = model.predict(u, y)[lags:]
    return validate_residuals(np.asarray(y, float)[lags:] - predictions, predictions, lags)

"""Saxena et al.'s offline metrics of prognostic performance ("Metrics for offline evaluation of prognostic
performance", IJPHM 2010), over one life: prediction times t_i, a predicted RUL distribution at each, and the
true end of life t_EoL, so the true RUL is r*(t) = t_EoL - t.

A prediction is a `RulDistribution`: a pmf over RUL = 0, 1, .. (what the filters give) or samples.
- RUL error Delta(t) = r*(t) - E[r(t)] (positive: predicted too early);
- relative accuracy RA(t) = 1 - |r*(t) - E[r(t)]| / r*(t); cumulative RA = the mean RA over the predictions;
- alpha-lambda: at t_lambda = t_P + lambda (t_EoL - t_P), with t_P the first prediction, the prediction made at
  t_lambda (or the first after it) must hold a mass >= beta within [r*(1 - alpha), r*(1 + alpha)], bounds included;
- prognostic horizon PH = t_EoL - t_i: t_i the first prediction time whose prediction meets that alpha-beta
  criterion and, with `sustained` (the default), after which every prediction meets it (progpy's
  `prognostic_horizon` stops at the first time it is met: `sustained=False`); None when never;
- convergence of a metric M(t_i): the distance from (t_P, 0) to the centroid of the area under M (piecewise
  constant between predictions);
- the PHM08 score, d = predicted - true: exp(-d / 13) - 1 for d < 0 and exp(d / 10) - 1 for d >= 0 (late costs more);
- coverage: the share of predictions whose interval holds the true RUL;
- the log score: the mean log probability the predictions gave the true RUL (not Saxena's: a proper scoring
  rule, Gneiting and Raftery 2007, best in expectation for the true law, so it rewards calibration as well as
  sharpness; -inf when a prediction held the truth impossible).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class RulDistribution:
    values: np.ndarray  # increasing RUL values
    probabilities: np.ndarray

    @classmethod
    def from_pmf(cls, pmf: np.ndarray) -> RulDistribution:
        """Pr(RUL = k) for k = 0, 1, .."""
        pmf = np.asarray(pmf, dtype=float)
        return cls(np.arange(len(pmf)), pmf / pmf.sum())

    @classmethod
    def from_samples(cls, samples: np.ndarray) -> RulDistribution:
        values, counts = np.unique(np.asarray(samples, dtype=float), return_counts=True)
        return cls(values, counts / counts.sum())

    @property
    def mean(self) -> float:
        return float(self.values @ self.probabilities)

    def mass_within(self, low: float, high: float) -> float:
        """Pr(low <= RUL <= high)."""
        return float(self.probabilities[(self.values >= low) & (self.values <= high)].sum())


def true_rul(times: np.ndarray, end_of_life: float) -> np.ndarray:
    return end_of_life - np.asarray(times, dtype=float)


def rul_error(times: np.ndarray, predictions: Sequence[RulDistribution], end_of_life: float) -> np.ndarray:
    return true_rul(times, end_of_life) - np.array([p.mean for p in predictions])


def relative_accuracy(times: np.ndarray, predictions: Sequence[RulDistribution], end_of_life: float) -> np.ndarray:
    truth = true_rul(times, end_of_life)
    if np.any(truth <= 0):
        raise ValueError("relative accuracy needs prediction times before the end of life")
    return 1.0 - np.abs(truth - np.array([p.mean for p in predictions])) / truth


def cumulative_relative_accuracy(times: np.ndarray, predictions: Sequence[RulDistribution],
                                 end_of_life: float) -> float:
    return float(relative_accuracy(times, predictions, end_of_life).mean())


def alpha_mass(prediction: RulDistribution, truth: float, alpha: float) -> float:
    """The predicted mass within the alpha bounds r*(1 - alpha) .. r*(1 + alpha)."""
    return prediction.mass_within(truth * (1.0 - alpha), truth * (1.0 + alpha))


def alpha_lambda(times: np.ndarray, predictions: Sequence[RulDistribution], end_of_life: float,
                 alpha: float = 0.2, beta: float = 0.5, lam: float = 0.5) -> bool:
    """Whether the prediction at t_lambda holds a mass >= beta within the alpha bounds."""
    times = np.asarray(times, dtype=float)
    t_lambda = times[0] + lam * (end_of_life - times[0])
    at = int(np.searchsorted(times, t_lambda))
    if at == len(times):
        raise ValueError(f"no prediction at or after t_lambda = {t_lambda}")
    return alpha_mass(predictions[at], end_of_life - times[at], alpha) >= beta


def prognostic_horizon(times: np.ndarray, predictions: Sequence[RulDistribution], end_of_life: float,
                       alpha: float = 0.2, beta: float = 0.5, sustained: bool = True) -> float | None:
    times = np.asarray(times, dtype=float)
    met = np.array([alpha_mass(p, end_of_life - t, alpha) >= beta for t, p in zip(times, predictions)])
    if sustained:
        failing = np.flatnonzero(~met)
        first = failing[-1] + 1 if len(failing) else 0
        if first == len(met):
            return None
    elif met.any():
        first = int(np.argmax(met))
    else:
        return None
    return float(end_of_life - times[first])


def convergence(times: np.ndarray, metric: np.ndarray) -> float:
    """Distance from (t_P, 0) to the centroid of the area under `metric` over [t_i, t_i+1)."""
    times, metric = np.asarray(times, dtype=float), np.asarray(metric, dtype=float)
    width = np.diff(times)
    area = (width * metric[:-1]).sum()
    x = ((times[1:] ** 2 - times[:-1] ** 2) * metric[:-1]).sum() / (2.0 * area)
    y = (width * metric[:-1] ** 2).sum() / (2.0 * area)
    return float(np.hypot(x - times[0], y))


def phm08_score(predicted: np.ndarray, truth: np.ndarray) -> float:
    d = np.asarray(predicted, dtype=float) - np.asarray(truth, dtype=float)
    return float(np.where(d < 0, np.expm1(-d / 13.0), np.expm1(d / 10.0)).sum())


def coverage(lower: np.ndarray, upper: np.ndarray, truth: np.ndarray) -> float:
    truth = np.asarray(truth)
    return float(np.mean((np.asarray(lower) <= truth) & (truth <= np.asarray(upper))))


def log_score(times: np.ndarray, predictions: Sequence[RulDistribution], end_of_life: float) -> float:
    """The mean over the predictions of log Pr(RUL = r*(t))."""
    truth = true_rul(times, end_of_life)
    probabilities = np.array([p.mass_within(r, r) for p, r in zip(predictions, truth)])
    with np.errstate(divide="ignore"):
        return float(np.log(probabilities).mean())

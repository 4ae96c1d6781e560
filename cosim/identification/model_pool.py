"""The paper's model pool: every recursive estimator on the same data, the best-validated model wins.

Ranking, best first: fewer failed tests (NCC, ZC); then the lower score max(|NCC|, |ZC|) / bound; then the
lower residual variance; a tie after that goes to the estimator listed first (RLS, IVAM, OEFC, OEAC).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.identification.arx import ArxModel, ArxOrder, SAMPLE_TIME
from cosim.identification.recursive import ESTIMATORS
from cosim.identification.validation import Validation, validate


@dataclass
class Candidate:
    method: str
    model: ArxModel
    validation: Validation
    variance: float

    @property
    def rank_key(self) -> tuple:
        return self.validation.failures, round(self.validation.score, 12), self.variance


def run_pool(u: np.ndarray, y: np.ndarray, order: ArxOrder, methods=tuple(ESTIMATORS),
             validation_samples: int | None = None, dt: float = SAMPLE_TIME, **options) -> list[Candidate]:
    """Run each method over (u, y); validate on the last `validation_samples` (default: all) samples.

    Returns the candidates ranked best first.
    """
    u, y = np.asarray(u, float), np.asarray(y, float)
    start = 0 if validation_samples is None else max(0, len(y) - validation_samples)
    candidates = []
    for position, method in enumerate(methods):
        estimator = ESTIMATORS[method](order, dt=dt, **options)
        for uk, yk in zip(u, y):
            estimator.update(uk, yk)
        model = estimator.model
        check = validate(model, u[start:], y[start:])
        residuals = y[start:] - model.predict(u[start:], y[start:])
        candidates.append((Candidate(method, model, check, float(np.var(residuals))), position))
    candidates.sort(key=lambda pair: (pair[0].rank_key, pair[1]))
    return [candidate for candidate, _ in candidates]

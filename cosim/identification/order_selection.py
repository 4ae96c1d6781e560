"""Batch least squares and the choice of the ARX order by AIC (Eq. 4) and FPE (Eq. 5).

    AIC(p) = log(sigma^2) + 2 p / N        FPE(p) = sigma^2 (1 + p / N)

with sigma^2 the variance of the least-squares residuals, p = na + nb and N the number of samples. The
paper's rule: take the order at which FPE is minimal, provided AIC does not drop significantly further at
higher orders (FPE may underestimate, AIC overestimate the order). The paper reads the minimum off a plot;
with Eq. (5)'s mild penalty p/N the FPE of orders above the true one differ by chance in the fifth digit,
so "minimal" here means within a relative `significance` of the minimum, and the lowest such order is taken.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from cosim.identification.arx import ArxModel, ArxOrder, SAMPLE_TIME, regressors


def least_squares(u: np.ndarray, y: np.ndarray, order: ArxOrder, dt: float = SAMPLE_TIME
                  ) -> tuple[ArxModel, np.ndarray]:
    """The least-squares ARX model and its one-step residuals (numpy's lstsq)."""
    phi, target = regressors(u, y, order)
    theta, *_ = np.linalg.lstsq(phi, target, rcond=None)
    return ArxModel.from_theta(theta, order, dt), target - phi @ theta


@dataclass
class OrderScan:
    """AIC and FPE per order (na = nb = n), and the order the paper's rule picks."""

    table: pd.DataFrame  # columns: order, parameters, variance, AIC, FPE
    chosen: int
    significance: float

    def explain(self) -> str:
        best_fpe = int(self.table.loc[self.table["FPE"].idxmin(), "order"])
        return (f"FPE is lowest at order {best_fpe}; order {self.chosen} is the lowest within "
                f"{self.significance:.0%} of that minimum beyond which AIC drops by no more than "
                f"{self.significance:g}")


def scan_orders(u: np.ndarray, y: np.ndarray, orders=range(1, 9), d: int = 0,
                significance: float = 0.01) -> OrderScan:
    """Fit na = nb = n for each n and apply the rule.

    The chosen order starts at the lowest order whose FPE is within `significance` (relative) of the
    minimum. "AIC drops significantly" is a drop by more than `significance` (AIC is a log-variance, so
    0.01 means the residual variance falls by about 1 % beyond the penalty); while a higher order shows
    such a drop, the chosen order moves to the lowest of them.
    """
    orders = list(orders)
    n = len(y) - max(orders) - d  # the same samples for every order
    rows = []
    for order in orders:
        arx = ArxOrder(order, order, d)
        offset = max(orders) + d - arx.lags
        _, residuals = least_squares(u[offset:], y[offset:], arx)
        variance = float(np.mean(residuals ** 2))
        p = arx.n_parameters
        rows.append({"order": order, "parameters": p, "variance": variance,
                     "AIC": np.log(variance) + 2 * p / n, "FPE": variance * (1 + p / n)})
    table = pd.DataFrame(rows)
    aic = dict(zip(table["order"], table["AIC"]))
    near_minimum = table["FPE"] <= table["FPE"].min() * (1 + significance)
    chosen = int(table.loc[near_minimum, "order"].min())
    while True:
        better = [m for m in orders if m > chosen and aic[chosen] - aic[m] > significance]
        if not better:
            break
        chosen = better[0]
    return OrderScan(table, chosen, significance)

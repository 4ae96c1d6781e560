"""The HMM of the paper's Fig. 7 in plain arrays: hidden degradation states, the Adaptive Space observed.

Whatever learnt it (Baum-Welch in `baum_welch.py`) or wherever it came from (the true chain of a synthetic
fault growth, for the oracle), the filters need the same five things: the start law, the transition matrix,
the emission pmf of each state over the AS values the model knows (its `alphabet`), which states are failed
(absorbing), and the DS each state stands for (its level for a learnt model, several states a level with
substates or stress regimes; several states share a DS in the true joint (DS, stress walk) chain too). An AS
value between two alphabet values counts as the nearer one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sparse

from cosim.prognostics.first_passage import expected_cycles_to_failure, first_passage_pmf

#: the values of the Adaptive Space (100 healthy, 1 failed)
ADAPTIVE_SPACE = np.arange(1, 101)


def bin_edges(alphabet: np.ndarray) -> np.ndarray:
    """The midpoints between alphabet values: value m stands for the AS values between edges m - 1 and m."""
    alphabet = np.asarray(alphabet, dtype=float)
    return (alphabet[1:] + alphabet[:-1]) / 2.0


def symbols(adaptive_space: float | np.ndarray, alphabet: np.ndarray) -> np.ndarray:
    """The alphabet index of each AS value: the nearest alphabet value (ties to the upper one)."""
    return np.searchsorted(bin_edges(alphabet), np.asarray(adaptive_space), side="right")


@dataclass(frozen=True, eq=False)
class DegradationHmm:
    startprob: np.ndarray  # (K,)
    transmat: np.ndarray  # (K, K), rows sum to 1
    emission: np.ndarray  # (K, M): Pr(AS = alphabet[m] | state k)
    failed: np.ndarray  # (K,) bool; failed states absorb
    alphabet: np.ndarray = field(default_factory=lambda: ADAPTIVE_SPACE.copy())  # (M,) increasing AS values
    ds_of_state: np.ndarray | None = None  # (K,) int, default: the state's index
    metadata: dict = field(default_factory=dict)

    def __post_init__(self):
        k = len(self.startprob)
        set_ = object.__setattr__
        for name in ("startprob", "transmat", "emission"):
            set_(self, name, np.asarray(getattr(self, name), dtype=float))
        set_(self, "failed", np.asarray(self.failed, dtype=bool))
        set_(self, "alphabet", np.asarray(self.alphabet, dtype=int))
        set_(self, "ds_of_state", np.arange(k) if self.ds_of_state is None else np.asarray(self.ds_of_state, int))
        shapes = {"transmat": (k, k), "emission": (k, len(self.alphabet)), "failed": (k,), "ds_of_state": (k,)}
        for name, shape in shapes.items():
            if getattr(self, name).shape != shape:
                raise ValueError(f"the HMM's {name} has shape {getattr(self, name).shape}, not {shape}")
        for name in ("startprob", "transmat", "emission"):
            values = getattr(self, name)
            if np.any(values < 0) or not np.allclose(values.sum(axis=-1), 1.0, atol=1e-8):
                raise ValueError(f"the HMM's {name} is not a probability (rows must be >= 0 and sum to 1)")
        if np.any(np.diff(self.alphabet) <= 0):
            raise ValueError("the HMM's alphabet must be increasing")
        if not self.failed.any():
            raise ValueError("the HMM has no failed state")
        if not np.allclose(self.transmat[np.ix_(self.failed, self.failed)].sum(axis=1), 1.0):
            raise ValueError("the HMM's failed states must absorb")

    @property
    def states(self) -> int:
        return len(self.startprob)

    def symbol(self, adaptive_space: float) -> int:
        """The alphabet index of an AS value (the nearest alphabet value)."""
        return int(symbols(adaptive_space, self.alphabet))

    def symbols(self, adaptive_space: np.ndarray) -> np.ndarray:
        return symbols(adaptive_space, self.alphabet)

    @cached_property
    def _transposed(self) -> sparse.csr_matrix:
        return sparse.csr_matrix(self.transmat.T)

    def propagate(self, belief: np.ndarray) -> np.ndarray:
        """belief P: the law one cycle later (sparse: a chain of 1000 joint states has a few nonzeros a row)."""
        return self._transposed @ belief

    @cached_property
    def cycles_to_failure(self) -> np.ndarray:
        """E[cycles until failure] from each state."""
        return expected_cycles_to_failure(self.transmat, self.failed)

    @cached_property
    def rul_pmf_by_state(self) -> np.ndarray:
        """F[i, k] = Pr(RUL = k | state i)."""
        return first_passage_pmf(self.transmat, self.failed)

    def failure_posterior(self, symbol: int) -> np.ndarray | None:
        """The belief after an observation only failed states show (AS = 1: failure by definition), whatever
        came before; None for an observation a healthy state can show. A filter whose belief held the failure
        impossible one cycle earlier then still ends where the life did, instead of stopping."""
        likelihood = self.emission[:, symbol]
        if likelihood[~self.failed].any() or not likelihood[self.failed].any():
            return None
        return likelihood * self.failed / (likelihood * self.failed).sum()

    def expected_cycles_to_failure(self) -> float:
        """The expected life of a new component."""
        return float(self.startprob @ self.cycles_to_failure)

    def log_likelihood(self, sequence: np.ndarray) -> float:
        """log Pr(AS sequence), the exact forward algorithm."""
        observed = self.emission[:, self.symbols(sequence)].T
        belief, total = self.startprob, 0.0
        for k, likelihood in enumerate(observed):
            belief = (self.propagate(belief) if k else belief) * likelihood
            scale = belief.sum()
            if scale == 0.0:
                return -np.inf
            total += np.log(scale)
            belief = belief / scale
        return float(total)

"""The degradation HMM learnt from run-to-failure AS sequences by Baum-Welch (hmmlearn), as the paper does.

Structure: left-right, as faults never heal (Eq. 16): start in state 0, from state i only to i .. i + max_jump
(clipped at the last state), and the last state is the failure, absorbing (with stress regimes, below, each
level is several states: the life starts in one of level 0's and the failed level's all absorb). hmmlearn's
EM keeps the zeros of the initial transition matrix, so the structure survives learning. Every life ends at
its failure, and the failure is observed: AS = 1 is the paper's definition of it, so the failed states show
AS = 1 and only they do (in the learnt tables; without it EM may end the lives in a transient state that it
makes absorbing).

Emission models (the free 100 x 100 table of a 100-state HMM has more parameters than 10 lives have cycles):
- "gaussian": one normal density per state (two parameters each), learnt by hmmlearn's GaussianHMM and then
  discretized onto the AS alphabet (each AS value takes the mass between the midpoints to its neighbours), so
  that every model is judged and filtered as a pmf over the same values;
- "categorical": a free pmf per state (hmmlearn's CategoricalHMM, maximum likelihood, so the zeros that keep
  AS = 1 to the failed state survive), mixed afterwards with a little of the uniform pmf, so that an AS value
  unseen in a state in training is unlikely rather than impossible.
Fewer hidden states than the truth's 100 is the third lever; the held-out log-likelihood of the AS picks among
them (`cosim/studies/synthetic_prognostics.py`), and the defaults are its choice. That study then chooses each
growth law's HMM, its sojourns included, by the log score of its RUL predictions on validation lives.

Sojourns: a state of a first-order chain is left after a geometric time, whose spread (sd about its mean) is
wider than that of the true chain's many small steps, so the learnt life is too uncertain. `substates=k` makes
each of the `states` levels (but the failed one) a series of k hidden sub-states with tied parameters: one
emission per level and one jump pmf per level (the jump counted in sub-states, so a fast late fault still
crosses a level within a cycle). A level's sojourn is then a sum of up to k geometric times: the same mean,
less spread. hmmlearn has no tying of its own: the M-step pools each level's expected statistics
(`_TiedLevels`), which is the exact maximization of the tied model. The DS a sub-state stands for is its level.

Stress regimes: with a bounded stress the environment remembers (a random walk), so DS alone is not a Markov
chain and a chain on levels alone predicts lives less spread than they are. `regimes=r` makes each level r
hidden states (level, regime): in each cycle the regime moves by one r x r matrix shared by all levels, then the
level jumps by a pmf of (level, new regime), as the true chain's walk moves before DS does. The emission is the
level's. The complete-data likelihood of this factored chain separates into the switch and the jump terms, so
the M-step (`_TiedRegimes`) is exact: the switch from all levels' expected counts pooled, each jump pmf from its
(level, new regime)'s. The failed level has r states too (each absorbing, all showing AS = 1), so that every
transition, the one into failure included, is such a product.

`homogeneous=True` learns the baseline: a chain whose transition probabilities are the same in every state
(tied in the M-step), so the life is a sum of identical sojourns and cannot accelerate as the fault grows.

Initial guess: each life cut into segments, one per transient state (by AS level, or by time: see
`_segmentation`), the failure observation to the failed state; the segment statistics start the emissions
and the cycles spent in each segment the transitions. EM has local optima: of the restarts, the best
training log-likelihood is kept.
"""

from __future__ import annotations

import logging
from contextlib import contextmanager
from importlib.metadata import version

import numpy as np
from hmmlearn.hmm import CategoricalHMM, GaussianHMM
from scipy.stats import norm
from sklearn.isotonic import IsotonicRegression

from cosim.prognostics.degradation_hmm import ADAPTIVE_SPACE, DegradationHmm, bin_edges, symbols

EMISSIONS = ("gaussian", "categorical")
#: the share of the uniform pmf mixed into a learnt categorical emission
CATEGORICAL_SMOOTHING = 0.01
#: the mass added to every AS value of a discretized gaussian: an outlier 40 standard deviations out is unlikely,
#: not impossible (which would stop a filter)
GAUSSIAN_FLOOR = 1e-12
#: Dirichlet prior of the transitions: a hair above 1 keeps a state that no life visited from absorbing
TRANSITION_PRIOR = 1.0 + 1e-3
#: the variance floor of a gaussian emission (AS units squared): a state that only ever showed one value
MIN_VARIANCE = 0.01
#: the initial guess of the stress regimes: each stays with this probability a cycle, and their paces (the
#: factor on the probability of leaving a level that the segmentation gives) run evenly over this range,
#: slowest first
INITIAL_REGIME_STAY = 0.98
INITIAL_REGIME_PACE = (0.5, 1.5)


def fit_hmm(sequences: list[np.ndarray], states: int = 50, emission: str = "gaussian", max_jump: int = 2,
            homogeneous: bool = False, alphabet: np.ndarray = ADAPTIVE_SPACE, restarts: int = 2,
            n_iter: int = 200, tol: float = 1.0, seed: int = 0, mode: str | None = None,
            substates: int = 1, regimes: int = 1) -> DegradationHmm:
    """Baum-Welch on run-to-failure AS sequences (each ending at its failure) -> the degradation HMM.

    `states` levels (DS classes, the last the failure), each but the last of `substates` hidden states, or each
    of `regimes` stress regimes."""
    if emission not in EMISSIONS:
        raise ValueError(f"no emission model '{emission}' (the models are {', '.join(EMISSIONS)})")
    if states < 2 or max_jump < 1 or restarts < 1 or substates < 1 or regimes < 1:
        raise ValueError("an HMM needs >= 2 states, max_jump >= 1, restarts >= 1, substates >= 1 and regimes >= 1")
    if regimes > 1 and (substates > 1 or homogeneous):
        raise ValueError("stress regimes combine with neither substates nor the homogeneous chain")
    sequences = [np.asarray(s) for s in sequences]
    alphabet = np.asarray(alphabet)
    failure = alphabet[0]
    if any(s[-1] != failure or np.any(s[:-1] == failure) for s in sequences):
        raise ValueError(f"every life must end at its failure, AS = {failure}, and show it only there")
    if any(len(s) < states for s in sequences):
        raise ValueError(f"every life must last at least {states} cycles to visit the {states} states")
    lengths = [len(s) for s in sequences]
    rng = np.random.default_rng(seed)
    observed = _observations(sequences, emission, alphabet)
    best, best_score, best_restart = None, -np.inf, 0
    for restart in range(restarts):
        segments = [_segmentation(s, states, restart, rng) for s in sequences]
        model = _initial_model(sequences, segments, states, substates, regimes, emission, max_jump, homogeneous,
                               alphabet, n_iter, tol)
        with _quiet_hmmlearn():
            model.fit(observed, lengths)
        score = model.score(observed, lengths)
        if score > best_score:
            best, best_score, best_restart = model, score, restart
    level = _level_of_state(states, substates, regimes)
    failed = level == states - 1
    metadata = {"mode": mode, "emission_model": emission, "levels": states, "substates": substates,
                "regimes": regimes, "states": len(level),
                "max_jump": max_jump,
                "homogeneous": homogeneous, "lives": len(sequences), "observations": int(sum(lengths)),
                "training_log_likelihood": float(best_score), "iterations": int(best.monitor_.iter),
                "converged": bool(best.monitor_.converged), "restarts": restarts, "best_restart": best_restart,
                "seed": seed, "hmmlearn": version("hmmlearn")}
    return DegradationHmm(best.startprob_, _renormalized(best.transmat_),
                          _emission_table(best, emission, alphabet, failed), failed, alphabet, ds_of_state=level,
                          metadata=metadata)


def _level_of_state(states: int, substates: int, regimes: int = 1) -> np.ndarray:
    """The level (DS class) of each hidden state: `substates` per level, one for the failed last level; or
    `regimes` per level, the failed one included (state level * regimes + regime)."""
    if regimes > 1:
        return np.repeat(np.arange(states), regimes)
    return np.append(np.arange((states - 1) * substates) // substates, states - 1)


@contextmanager
def _quiet_hmmlearn():
    """hmmlearn logs a warning that counts the structural zeros among the free parameters, and one when a
    step's gain is below rounding; the convergence is kept in the model's metadata instead."""
    logger = logging.getLogger("hmmlearn")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)


def _segmentation(sequence: np.ndarray, states: int, restart: int, rng: np.random.Generator) -> np.ndarray:
    """The initial state of each cycle of a life; its last cycle is the failed state's.

    Restart 0 cuts the life by its AS level: the AS fitted by a non-increasing curve (isotonic regression),
    cut into bands of equal width from its top down to the failure value, so a fault that grows fast late
    passes its last states fast. Restart 1 cuts it into equal time segments. Later restarts jitter the level
    bands by up to half a band."""
    cycles, transient = len(sequence) - 1, states - 1
    if restart == 1:
        return np.append(np.arange(cycles) * transient // cycles, states - 1)
    level = IsotonicRegression(increasing=False).fit_transform(np.arange(cycles), sequence[:-1].astype(float))
    top, bottom = float(level.max()), float(sequence[-1])
    edges = np.linspace(top, bottom, transient + 1)[1:-1]
    if restart > 1:
        edges = np.sort(edges + rng.uniform(-0.5, 0.5, len(edges)) * (top - bottom) / transient)[::-1]
    return np.append(np.searchsorted(-edges, -level, side="right"), states - 1)


def _left_right(jump_pmf: np.ndarray, states: int) -> np.ndarray:
    """The transition matrix in which transient state i jumps by 0, 1, .. with jump_pmf[i] (one row, or one for
    all), jumps past the end landing on the failed state."""
    rows = np.arange(states - 1)
    jump_pmf = np.broadcast_to(jump_pmf, (states - 1, np.shape(jump_pmf)[-1]))
    matrix = np.zeros((states, states))
    for jump in range(jump_pmf.shape[1]):
        np.add.at(matrix, (rows, np.minimum(rows + jump, states - 1)), jump_pmf[:, jump])
    matrix[-1, -1] = 1.0
    return matrix


def _initial_model(sequences, segments, states, substates, regimes, emission, max_jump, homogeneous, alphabet,
                   n_iter, tol):
    values = np.concatenate(sequences).astype(float)
    state = np.concatenate(segments)
    level = _level_of_state(states, substates, regimes)
    # each sub-state's stay probability from the cycles the segmentation spends in its level, shared by its
    # sub-states (the mean jump is (max_jump + 1) / 2 sub-states); a state no life visited gets one cycle
    cycles = np.maximum(np.bincount(state, minlength=states)[:-1] / len(sequences) / substates, 1.0)
    stay = 1.0 - 1.0 / cycles / ((max_jump + 1) / 2)
    params = ("tmc" if emission == "gaussian" else "te") + ("s" if regimes > 1 else "")
    common = dict(n_components=len(level), transmat_prior=TRANSITION_PRIOR, init_params="",
                  params=params, n_iter=n_iter, tol=tol, implementation="scaling")
    classes = {"gaussian": (GaussianHMM, _TiedGaussianHMM, _TiedRegimesGaussianHMM),
               "categorical": (CategoricalHMM, _TiedCategoricalHMM, _TiedRegimesCategoricalHMM)}[emission]
    model_class = classes[2] if regimes > 1 else classes[1] if homogeneous or substates > 1 else classes[0]
    if emission == "gaussian":
        model = model_class(covariance_type="diag", min_covar=MIN_VARIANCE, **common)
        seen = np.bincount(state, minlength=states) > 0  # a state no segment reached takes its neighbours' mean
        means = np.array([values[state == k].mean() if seen[k] else np.nan for k in range(states)])
        means[~seen] = np.interp(np.flatnonzero(~seen), np.flatnonzero(seen), means[seen])
        model.means_ = means[level, None]
        model.covars_ = np.array([[max(values[state == k].var(), 1.0) if seen[k] else 1.0] for k in level])
    else:
        model = model_class(n_features=len(alphabet), emissionprob_prior=1.0, **common)
        counts = np.zeros((states, len(alphabet)))
        np.add.at(counts, (state, symbols(values, alphabet)), 1.0)
        model.emissionprob_ = _failure_observed(counts + 1.0, np.arange(states) == states - 1)[level]
    model.startprob_ = np.where(np.arange(len(level)) < regimes, 1.0 / regimes, 0.0)  # level 0's first state(s)
    model.max_jump, model.level = max_jump, level
    if regimes > 1:
        model.regimes = regimes
        model.transmat_ = _regime_chain(_initial_switch(regimes), _initial_regime_jumps(stay, regimes, max_jump))
    else:
        stay = stay[level[:-1]]
        model.transmat_ = _left_right(np.column_stack([stay] + [(1.0 - stay) / max_jump] * max_jump), len(level))
        model.transition_group = np.zeros(len(level) - 1, dtype=int) if homogeneous else level[:-1]
    return model


def _initial_switch(regimes: int) -> np.ndarray:
    leave = (1.0 - INITIAL_REGIME_STAY) / (regimes - 1)
    return np.full((regimes, regimes), leave) + np.eye(regimes) * (INITIAL_REGIME_STAY - leave)


def _initial_regime_jumps(stay: np.ndarray, regimes: int, max_jump: int) -> np.ndarray:
    """[level, new regime, jump]: each regime's move probability the level's scaled by its pace (EM needs the
    regimes apart to tell them apart), shared by the jumps 1 .. max_jump."""
    pace = np.linspace(*INITIAL_REGIME_PACE, regimes)
    move = np.minimum((1.0 - stay)[:, None] * pace[None, :], 0.95)
    return np.concatenate([(1.0 - move)[..., None]] + [(move / max_jump)[..., None]] * max_jump, axis=-1)


def _regime_chain(switch: np.ndarray, jumps: np.ndarray) -> np.ndarray:
    """The transition matrix of states level * regimes + regime: Pr((l, g) -> (l + j, g')) = switch[g, g'] *
    jumps[l, g', j] for the transient levels l (jumps past the last level landing on it); the failed level's
    states absorb."""
    transient, regimes, width = jumps.shape
    levels = transient + 1
    matrix = np.zeros((levels * regimes, levels * regimes))
    level = np.arange(transient)[:, None, None]
    regime, new_regime = np.arange(regimes)[None, :, None], np.arange(regimes)[None, None, :]
    for jump in range(width):
        target = np.minimum(level + jump, transient)
        np.add.at(matrix, (level * regimes + regime, target * regimes + new_regime),
                  switch[None] * jumps[:, None, :, jump])
    failed = np.arange(transient * regimes, levels * regimes)
    matrix[failed, failed] = 1.0
    return matrix


def _observations(sequences, emission, alphabet):
    values = np.concatenate(sequences)
    if emission == "gaussian":
        return values.astype(float)[:, None]
    return symbols(values, alphabet)[:, None]


def _emission_table(model, emission, alphabet, failed) -> np.ndarray:
    if emission == "categorical":
        uniform = np.full(len(alphabet), 1.0 / len(alphabet))
        return _failure_observed((1 - CATEGORICAL_SMOOTHING) * model.emissionprob_ + CATEGORICAL_SMOOTHING * uniform,
                                 failed)
    edges = np.concatenate(([-np.inf], bin_edges(alphabet), [np.inf]))
    z = (edges[None, :] - model.means_) / np.sqrt(np.diagonal(model.covars_, axis1=1, axis2=2))
    mass = np.where(z[:, :-1] > 0, norm.sf(z[:, :-1]) - norm.sf(z[:, 1:]), norm.cdf(z[:, 1:]) - norm.cdf(z[:, :-1]))
    return _failure_observed(mass + GAUSSIAN_FLOOR, failed)


def _failure_observed(weights: np.ndarray, failed: np.ndarray) -> np.ndarray:
    """Emission pmfs in which the lowest AS value (1) is the failed states' alone."""
    table = np.array(weights, dtype=float)
    table[~failed, 0] = 0.0
    table[failed] = 0.0
    table[failed, 0] = 1.0
    return table / table.sum(axis=1, keepdims=True)


def _renormalized(matrix: np.ndarray) -> np.ndarray:
    return matrix / matrix.sum(axis=1, keepdims=True)


class _TiedLevels:
    """The M-step of tied parameters: one emission per level, one jump pmf per transition group.

    The emission statistics of a level's sub-states are pooled before hmmlearn's M-step, so they all get the
    level's estimate. A group's jump pmf (jumps 0 .. max_jump, in hidden states) is its rows' expected jump
    counts pooled (the rows far enough from the end that no jump is clipped, when the group has any), then
    applied to each of its rows, jumps past the end landing on the failed state. The groups: a level's
    sub-states (`substates` > 1), or all transient states (`homogeneous`: a chain whose life is a sum of
    identical sojourns and cannot accelerate as the fault grows)."""

    max_jump: int
    level: np.ndarray  # (n_components,) the level of each hidden state
    transition_group: np.ndarray  # (n_components - 1,) the group of each transient state's row

    def _do_mstep(self, stats):
        for name in ("post", "obs", "obs**2"):
            if name in stats:
                pooled = np.zeros((self.level.max() + 1, *np.shape(stats[name])[1:]))
                np.add.at(pooled, self.level, stats[name])
                stats[name] = pooled[self.level]
        super()._do_mstep(stats)
        self.transmat_ = self._tied_transitions(stats["trans"])

    def _tied_transitions(self, trans: np.ndarray) -> np.ndarray:
        states = self.n_components
        rows = np.arange(states - 1)
        targets = rows[:, None] + np.arange(self.max_jump + 1)[None, :]
        counts = np.where(targets < states, trans[rows[:, None], np.minimum(targets, states - 1)], 0.0)
        whole = targets[:, -1] < states - 1
        groups = self.transition_group.max() + 1
        pooled, pooled_whole = np.zeros((groups, self.max_jump + 1)), np.zeros((groups, self.max_jump + 1))
        np.add.at(pooled, self.transition_group, counts)
        np.add.at(pooled_whole, self.transition_group[whole], counts[whole])
        has_whole = np.bincount(self.transition_group[whole], minlength=groups) > 0
        pmf = np.where(has_whole[:, None], pooled_whole, pooled) + (TRANSITION_PRIOR - 1.0)
        return _left_right((pmf / pmf.sum(axis=1, keepdims=True))[self.transition_group], states)


class _TiedRegimes(_TiedLevels):
    """The M-step of the stress regimes (`_regime_chain`): the emissions pooled per level as above; the switch
    matrix from the expected counts of every transient level's (g -> g') transitions, and each (level, new
    regime)'s jump pmf from its own counts. A jump into the failed level counts once, as the shortest jump that
    reaches it (the longer ones land there too, so the likelihood only sees their sum)."""

    regimes: int

    def _tied_transitions(self, trans: np.ndarray) -> np.ndarray:
        regimes, width = self.regimes, self.max_jump + 1
        transient = self.level.max()
        level = np.arange(transient)[:, None, None, None]
        regime = np.arange(regimes)[None, :, None, None]
        new_regime = np.arange(regimes)[None, None, :, None]
        jump = np.arange(width)[None, None, None, :]
        target = level + jump
        counts = np.where(target <= transient, trans[level * regimes + regime,
                                                     np.minimum(target, transient) * regimes + new_regime], 0.0)
        switch = counts.sum(axis=(0, 3)) + (TRANSITION_PRIOR - 1.0)
        jumps = counts.sum(axis=1) + (TRANSITION_PRIOR - 1.0)
        return _regime_chain(switch / switch.sum(axis=1, keepdims=True), jumps / jumps.sum(axis=-1, keepdims=True))


class _TiedGaussianHMM(_TiedLevels, GaussianHMM):
    pass


class _TiedCategoricalHMM(_TiedLevels, CategoricalHMM):
    pass


class _TiedRegimesGaussianHMM(_TiedRegimes, GaussianHMM):
    pass


class _TiedRegimesCategoricalHMM(_TiedRegimes, CategoricalHMM):
    pass

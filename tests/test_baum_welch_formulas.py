"""The Baum-Welch learning of the degradation HMM against independent computations on tiny data (issue 17): the
initial guess and the tied M-step against counts worked out by hand, the whole fit against hmmlearn's own EM
from the same start, the discretized gaussian against a quadrature of its density, and the banded structure
kept through learning. Each takes milliseconds (the 50-state fits of tests/test_degradation_hmm.py take seconds)."""

from __future__ import annotations

import logging
import warnings
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest
from hmmlearn.hmm import CategoricalHMM, GaussianHMM
from scipy.integrate import quad
from scipy.stats import norm

from cosim.prognostics.baum_welch import (
    CATEGORICAL_SMOOTHING, GAUSSIAN_FLOOR, MIN_VARIANCE, TRANSITION_PRIOR, _emission_table, _initial_model,
    _left_right, _level_of_state, _regime_chain, _segmentation, _TiedCategoricalHMM, _TiedGaussianHMM,
    _TiedRegimesGaussianHMM, fit_hmm)
from cosim.prognostics.degradation_hmm import DegradationHmm

#: three short lives, strictly decreasing, so that the isotonic fit of restart 0 is the life itself
LIVES = [np.array([100, 97, 93, 71, 66, 64, 30, 22, 1]), np.array([98, 95, 70, 68, 35, 28, 25, 1]),
         np.array([99, 96, 94, 90, 69, 40, 33, 1])]
#: their cycles' initial states for 3 levels: restart 0 by AS band (edges at 67 and 34 of 100 .. 1 for the first
#: life, 66.33 and 32.67 of 99 .. 1 for the third, and so on), restart 1 by equal time (cycle * 3 // cycles)
BY_LEVEL = [[0, 0, 0, 0, 1, 1, 2, 2, 3], [0, 0, 0, 0, 1, 2, 2, 3], [0, 0, 0, 0, 0, 1, 2, 3]]
BY_TIME = [[0, 0, 0, 1, 1, 1, 2, 2, 3], [0, 0, 0, 1, 1, 2, 2, 3], [0, 0, 0, 1, 1, 2, 2, 3]]
LAST_FAILED_OF_3, LAST_FAILED_OF_4 = np.arange(3) == 2, np.arange(4) == 3


def test_the_segmentations_by_hand():
    rng = np.random.default_rng(0)
    for life, by_level, by_time in zip(LIVES, BY_LEVEL, BY_TIME):
        assert _segmentation(life, 4, 0, rng).tolist() == by_level
        assert _segmentation(life, 4, 1, rng).tolist() == by_time


def test_the_level_segmentation_fits_a_falling_curve_and_counts_a_level_on_an_edge_as_above_it():
    """[100, 45, 80, 40, 20] falls as [100, 62.5, 62.5, 40, 20] (the pool of 45 and 80); the edges of 4 states over
    100 .. 1 are 67 and 34, and a level of exactly 67 is the second band's."""
    rng = np.random.default_rng(0)
    assert _segmentation(np.array([100, 45, 80, 40, 20, 1]), 3, 0, rng).tolist() == [0, 0, 0, 1, 1, 2]
    assert _segmentation(np.array([100, 67, 50, 34, 20, 1]), 4, 0, rng).tolist() == [0, 1, 1, 2, 2, 3]


def test_later_restarts_jitter_each_band_edge_by_up_to_half_a_band():
    life = np.arange(100, 0, -1)  # 99 cycles at AS 100 .. 2, then the failure
    shift = np.random.default_rng(7).uniform(-0.5, 0.5, 3) * 99 / 4
    edges = np.sort(np.array([75.25, 50.5, 25.75]) + shift)[::-1]
    expected = [int(np.sum(edges >= level)) for level in life[:-1]] + [4]
    assert _segmentation(life, 5, 2, np.random.default_rng(7)).tolist() == expected
    assert expected != _segmentation(life, 5, 0, np.random.default_rng(7)).tolist()


def test_a_life_of_as_many_cycles_as_states_is_learnt_and_a_failure_before_its_end_refused():
    assert fit_hmm(LIVES, states=8, restarts=1, n_iter=1).states == 8  # the shortest life has 8 cycles
    with pytest.raises(ValueError, match="at least 9 cycles"):
        fit_hmm(LIVES, states=9, restarts=1, n_iter=1)
    with pytest.raises(ValueError, match="show it only there"):
        fit_hmm([*LIVES[:2], np.array([100, 90, 70, 50, 30, 20, 1, 1])], states=4)


def test_the_levels_of_the_hidden_states():
    assert _level_of_state(3, 1).tolist() == [0, 1, 2]
    assert _level_of_state(3, 2).tolist() == [0, 0, 1, 1, 2]
    assert _level_of_state(4, 3).tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 2, 3]
    assert _level_of_state(3, 1, regimes=2).tolist() == [0, 0, 1, 1, 2, 2]


def test_a_jump_pmf_per_row_by_hand():
    matrix = _left_right(np.array([[0.5, 0.5], [0.9, 0.1], [0.2, 0.8]]), 4)
    assert matrix.tolist() == [[0.5, 0.5, 0.0, 0.0], [0.0, 0.9, 0.1, 0.0], [0.0, 0.0, 0.2, 0.8], [0.0, 0.0, 0.0, 1.0]]


def test_the_initial_gaussian_model_from_the_segments_by_hand():
    """Per state: the mean of its cycles' AS and their variance (at least 1); the stay probability from the cycles a
    life spends there on average, c, as 1 - 1 / c / mean jump ((max_jump + 1) / 2); the other jumps share the rest."""
    values = np.concatenate(LIVES).astype(float)
    state = np.concatenate(BY_LEVEL)
    model = _initial_model(LIVES, [np.array(s) for s in BY_LEVEL], 4, 1, 1, "gaussian", 2, False, np.arange(1, 101),
                           17, 0.5)
    assert type(model) is GaussianHMM and model.n_components == 4 and model.covariance_type == "diag"
    assert (model.n_iter, model.tol, model.params, model.init_params, model.implementation) == \
        (17, 0.5, "tmc", "", "scaling")
    assert model.transmat_prior == TRANSITION_PRIOR and model.min_covar == MIN_VARIANCE
    assert model.means_[:, 0].tolist() == [values[state == k].mean() for k in range(4)]
    assert model._covars_[:, 0] == pytest.approx([values[state == k].var() for k in range(3)] + [1.0])
    assert model.startprob_.tolist() == [1.0, 0.0, 0.0, 0.0]
    cycles = np.array([13, 4, 5]) / 3  # cycles in states 0, 1, 2 over the three lives
    stay = 1 - 1 / cycles / 1.5
    expected = np.array([[stay[0], (1 - stay[0]) / 2, (1 - stay[0]) / 2, 0.0],
                         [0.0, stay[1], (1 - stay[1]) / 2, (1 - stay[1]) / 2],
                         [0.0, 0.0, stay[2], 1 - stay[2]], [0.0, 0.0, 0.0, 1.0]])
    assert model.transmat_ == pytest.approx(expected, rel=1e-12)
    assert model.max_jump == 2 and model.level.tolist() == [0, 1, 2, 3]


def test_an_unvisited_state_starts_between_its_neighbours_and_stays_one_cycle():
    """State 2 in no life takes the mean halfway between states 1 and 3 (and no warning of an empty mean); state 1,
    in one cycle of one life, keeps that cycle's AS."""
    segments = [np.array([0, 0, 0, 0, 0, 0, 0, 0, 3]), np.array([0, 0, 0, 0, 0, 0, 1, 3]),
                np.array([0, 0, 0, 0, 0, 0, 0, 3])]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model = _initial_model(LIVES, segments, 4, 1, 1, "gaussian", 1, False, np.arange(1, 101), 5, 1.0)
    means = model.means_[:, 0]
    assert means[1] == 25.0 and means[2] == pytest.approx((25.0 + 1.0) / 2) and model._covars_[1:3, 0].tolist() == \
        [1.0, 1.0]
    assert model.transmat_[2, 2:].tolist() == [0.0, 1.0]  # max(0 cycles, 1): stay 1 - 1 / 1 / 1
    assert model.transmat_[0, :2] == pytest.approx([1 - 3 / 21, 3 / 21])  # 21 cycles over 3 lives


def test_the_initial_model_of_sub_states_and_of_the_homogeneous_chain():
    """Each level's cycles are shared by its sub-states; a categorical start is the level's AS counts plus one."""
    alphabet = np.array([1, 25, 50, 75, 100])
    model = _initial_model(LIVES, [np.array(s) for s in BY_TIME], 4, 2, 1, "categorical", 2, False, alphabet, 9, 2.0)
    assert type(model) is _TiedCategoricalHMM and model.n_components == 7 and model.n_features == 5
    assert (model.params, model.init_params, model.emissionprob_prior) == ("te", "", 1.0)
    assert model.level.tolist() == [0, 0, 1, 1, 2, 2, 3] and model.transition_group.tolist() == [0, 0, 1, 1, 2, 2]
    counts = np.array([[0, 0, 0, 1, 8], [0, 1, 0, 5, 1], [0, 5, 1, 0, 0]]) + 1.0  # AS 1 only in the failed level
    counts[:, 0] = 0.0
    emission = np.vstack([counts / counts.sum(axis=1, keepdims=True), [1.0, 0.0, 0.0, 0.0, 0.0]])
    assert model.emissionprob_ == pytest.approx(emission[[0, 0, 1, 1, 2, 2, 3]], rel=1e-12)
    stay = 1 - 1 / (np.array([9, 7, 6]) / 3 / 2) / 1.5
    assert np.diagonal(model.transmat_)[:-1] == pytest.approx(np.repeat(stay, 2), rel=1e-12)
    homogeneous = _initial_model(LIVES, [np.array(s) for s in BY_TIME], 4, 1, 1, "gaussian", 2, True, alphabet, 9, 2.0)
    assert type(homogeneous) is _TiedGaussianHMM and homogeneous.transition_group.tolist() == [0, 0, 0]


def test_the_discretized_gaussian_is_the_mass_of_its_density_around_each_as_value():
    """Checked against a quadrature of the density, to 1e-9 also in the tails (AS 80 for N(52, 2.5^2), AS 40 for
    N(95, 4^2): 3e-13 and 2e-10, where a difference of cdfs near 1 would keep only a few digits)."""
    alphabet = np.array([1, 20, 40, 60, 80, 100])
    edges = [10.5, 30.0, 50.0, 70.0, 90.0, np.inf]
    model = GaussianHMM(3, covariance_type="diag")
    model.n_features = 1
    model.means_, model.covars_ = np.array([[95.0], [52.0], [1.0]]), np.array([[16.0], [6.25], [0.25]])
    table = _emission_table(model, "gaussian", alphabet, LAST_FAILED_OF_3)
    for k, (mean, sd) in enumerate([(95.0, 4.0), (52.0, 2.5)]):
        mass = np.array([0.0] + [quad(norm(mean, sd).pdf, lo, min(hi, mean + 40 * sd), epsabs=0, epsrel=1e-13)[0]
                                 + GAUSSIAN_FLOOR for lo, hi in zip(edges, edges[1:])])  # AS 1: the failure's
        assert table[k] == pytest.approx(mass / mass.sum(), rel=1e-9, abs=0)
    assert table[2].tolist() == [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]


def test_the_categorical_emission_is_mixed_with_the_uniform_pmf():
    model = CategoricalHMM(3, n_features=4)
    model.emissionprob_ = np.array([[0.0, 0.0, 0.2, 0.8], [0.0, 1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]])
    mixed = (1 - CATEGORICAL_SMOOTHING) * model.emissionprob_ + CATEGORICAL_SMOOTHING / 4
    mixed[:2, 0] = 0.0
    expected = np.vstack([mixed[:2] / mixed[:2].sum(axis=1, keepdims=True), [1.0, 0.0, 0.0, 0.0]])
    table = _emission_table(model, "categorical", np.array([1, 30, 60, 100]), LAST_FAILED_OF_3)
    assert table == pytest.approx(expected, rel=1e-12)


def tied_gaussian(level, group, max_jump):
    """A tied gaussian HMM ready for one M-step: uniform start, a left-right transition matrix."""
    model = _TiedGaussianHMM(len(level), covariance_type="diag", params="tmc", init_params="",
                             transmat_prior=TRANSITION_PRIOR)
    model.max_jump, model.level, model.transition_group = max_jump, np.array(level), np.array(group)
    model.startprob_ = np.eye(len(level))[0]
    model.transmat_ = _left_right(np.full(max_jump + 1, 1 / (max_jump + 1)), len(level))
    model.means_, model.covars_ = np.ones((len(level), 1)), np.ones((len(level), 1))
    return model


STATS = {"nobs": 2, "start": np.array([2.0, 0, 0, 0, 0]), "post": np.array([1.0, 2.0, 3.0, 4.0, 5.0]),
         "obs": np.array([[90.0], [190.0], [150.0], [170.0], [5.0]]),
         "obs**2": np.array([[8200.0], [18000.0], [7600.0], [7300.0], [5.0]]),
         "trans": np.array([[1.0, 2.0, 0.5, 0.0, 0.0], [0.0, 3.0, 1.5, 0.25, 0.0], [0.0, 0.0, 4.0, 1.0, 2.0],
                            [0.0, 0.0, 0.0, 6.0, 3.0], [0.0, 0.0, 0.0, 0.0, 9.0]])}


def test_the_tied_m_step_pools_each_levels_counts():
    """Levels [0, 0, 1, 1, 2], a jump pmf per level over jumps 0 .. 2: level 0's from its rows' counts (both far enough
    from the end that no jump is clipped), level 1's from both of its rows, whose jumps past the end were counted on
    the failed state; the emissions from the pooled occupancy and sums, as an untied HMM of the levels gets them."""
    model = tied_gaussian([0, 0, 1, 1, 2], [0, 0, 1, 1], 2)
    model._do_mstep({k: np.array(v, copy=True) if k != "nobs" else v for k, v in STATS.items()})
    level0 = np.array([1.0 + 3.0, 2.0 + 1.5, 0.5 + 0.25]) + (TRANSITION_PRIOR - 1)
    level1 = np.array([4.0 + 6.0, 1.0 + 3.0, 2.0]) + (TRANSITION_PRIOR - 1)
    p0, p1 = level0 / level0.sum(), level1 / level1.sum()
    expected = np.array([[*p0, 0, 0], [0, *p0, 0], [0, 0, p1[0], p1[1], p1[2]], [0, 0, 0, p1[0], p1[1] + p1[2]],
                         [0, 0, 0, 0, 1]])
    assert model.transmat_ == pytest.approx(expected, rel=1e-12)
    untied = GaussianHMM(3, covariance_type="diag", params="mc", init_params="")
    untied.startprob_, untied.transmat_ = np.eye(3)[0], np.eye(3)
    untied.means_, untied.covars_ = np.ones((3, 1)), np.ones((3, 1))
    pooled = {"nobs": 2, "start": np.array([2.0, 0, 0]), "trans": np.eye(3), "post": np.array([3.0, 7.0, 5.0]),
              "obs": np.array([[280.0], [320.0], [5.0]]), "obs**2": np.array([[26200.0], [14900.0], [5.0]])}
    untied._do_mstep(pooled)
    assert model.means_[:, 0] == pytest.approx(untied.means_[[0, 0, 1, 1, 2], 0], rel=1e-12)
    assert model._covars_[:, 0] == pytest.approx(untied._covars_[[0, 0, 1, 1, 2], 0], rel=1e-12)
    assert model.means_[:, 0] == pytest.approx([280 / 3, 280 / 3, 320 / 7, 320 / 7, 1.0], rel=1e-12)


def test_the_homogeneous_m_step_takes_one_pmf_from_the_unclipped_rows():
    model = tied_gaussian([0, 1, 2, 3, 4], [0, 0, 0, 0], 2)
    model._do_mstep({k: np.array(v, copy=True) if k != "nobs" else v for k, v in STATS.items()})
    pmf = np.array([1.0 + 3.0, 2.0 + 1.5, 0.5 + 0.25]) + (TRANSITION_PRIOR - 1)  # rows 0 and 1 only
    assert model.transmat_ == pytest.approx(_left_right(pmf / pmf.sum(), 5), rel=1e-12)
    assert model.means_[:, 0] == pytest.approx([90, 95, 50, 42.5, 1.0], rel=1e-12)  # one level a state: no pooling


def test_a_tied_categorical_m_step_pools_the_symbol_counts():
    model = _TiedCategoricalHMM(3, n_features=3, params="e", init_params="", emissionprob_prior=1.0)
    model.max_jump, model.level, model.transition_group = 1, np.array([0, 0, 1]), np.array([0, 0])
    model.startprob_, model.transmat_ = np.eye(3)[0], _left_right(np.array([0.5, 0.5]), 3)
    model.emissionprob_ = np.full((3, 3), 1 / 3)
    obs = np.array([[0.0, 1.0, 3.0], [0.0, 2.0, 2.0], [4.0, 0.0, 0.0]])
    trans = np.array([[2.0, 1.0, 0.0], [0.0, 1.0, 3.0], [0.0, 0.0, 4.0]])
    model._do_mstep({"nobs": 1, "start": np.eye(3)[0], "trans": trans, "obs": obs})
    assert model.emissionprob_ == pytest.approx(np.array([[0, 3 / 8, 5 / 8], [0, 3 / 8, 5 / 8], [1, 0, 0]]), rel=1e-12)
    pmf = np.array([2.0, 1.0]) + (TRANSITION_PRIOR - 1)  # row 0 only: row 1's jump lands on the failed state
    assert model.transmat_ == pytest.approx(_left_right(pmf / pmf.sum(), 3), rel=1e-12)


def reference_fit(lives, segmentations, emission, alphabet, n_iter):
    """hmmlearn's own EM from each restart's initial guess (as _initial_model makes it from the segments), the
    best training likelihood kept: a model of hmmlearn's with the settings of fit_hmm spelled out here."""
    observed = np.concatenate(lives)
    observed = (observed.astype(float) if emission == "gaussian" else np.searchsorted(
        (alphabet[1:] + alphabet[:-1]) / 2, observed, side="right"))[:, None]
    lengths = [len(life) for life in lives]
    settings = dict(n_components=4, init_params="", n_iter=n_iter, tol=1.0, transmat_prior=TRANSITION_PRIOR,
                    implementation="scaling")
    best = None
    for restart, segments in enumerate(segmentations):
        start = _initial_model(lives, [np.array(s) for s in segments], 4, 1, 1, emission, 2, False, alphabet, n_iter,
                               1.0)
        if emission == "gaussian":
            model = GaussianHMM(covariance_type="diag", min_covar=MIN_VARIANCE, params="tmc", **settings)
            model.means_, model.covars_ = start.means_, start._covars_
        else:
            model = CategoricalHMM(n_features=len(alphabet), emissionprob_prior=1.0, params="te", **settings)
            model.emissionprob_ = start.emissionprob_
        model.startprob_, model.transmat_ = start.startprob_, start.transmat_
        model.fit(observed, lengths)
        score = model.score(observed, lengths)
        if best is None or score > best[1]:
            best = (model, score, restart)
    return best


def test_the_gaussian_fit_is_hmmlearns_em_from_the_best_start():
    hmm = fit_hmm(LIVES, states=4, restarts=2, n_iter=7, seed=3, mode="bearing")
    reference, score, restart = reference_fit(LIVES, [BY_LEVEL, BY_TIME], "gaussian", np.arange(1, 101), 7)
    assert isinstance(hmm, DegradationHmm)
    assert hmm.transmat == pytest.approx(reference.transmat_ / reference.transmat_.sum(axis=1, keepdims=True),
                                         rel=1e-9, abs=1e-15)
    assert hmm.startprob.tolist() == [1.0, 0.0, 0.0, 0.0] and hmm.failed.tolist() == [False, False, False, True]
    assert hmm.emission == pytest.approx(_emission_table(reference, "gaussian", np.arange(1, 101), LAST_FAILED_OF_4),
                                         rel=1e-9, abs=1e-300)
    assert hmm.alphabet.tolist() == list(range(1, 101)) and hmm.ds_of_state.tolist() == [0, 1, 2, 3]
    assert hmm.metadata == {
        "mode": "bearing", "emission_model": "gaussian", "levels": 4, "substates": 1, "regimes": 1, "states": 4,
        "max_jump": 2,
        "homogeneous": False, "lives": 3, "observations": 25, "training_log_likelihood": pytest.approx(score),
        "iterations": reference.monitor_.iter, "converged": reference.monitor_.converged, "restarts": 2,
        "best_restart": restart, "seed": 3, "hmmlearn": version("hmmlearn")}
    first = fit_hmm(LIVES, states=4, restarts=1, n_iter=7)
    assert first.metadata["best_restart"] == 0 and first.metadata["training_log_likelihood"] <= score


def test_the_categorical_fit_is_hmmlearns_em_on_the_alphabet_then_smoothed():
    alphabet = np.array([1, 25, 50, 75, 100])
    hmm = fit_hmm(LIVES, states=4, emission="categorical", alphabet=alphabet, restarts=2, n_iter=4)
    reference, score, restart = reference_fit(LIVES, [BY_LEVEL, BY_TIME], "categorical", alphabet, 4)
    assert hmm.emission == pytest.approx(_emission_table(reference, "categorical", alphabet, LAST_FAILED_OF_4),
                                         rel=1e-9)
    assert hmm.transmat == pytest.approx(reference.transmat_, rel=1e-9, abs=1e-15)
    assert hmm.alphabet.tolist() == alphabet.tolist() and hmm.metadata["best_restart"] == restart
    assert hmm.metadata["emission_model"] == "categorical" and hmm.metadata["training_log_likelihood"] == \
        pytest.approx(score)


def test_a_jittered_restart_that_wins_is_kept_and_its_seed_repeats_it():
    """Lives that stay near AS 90 and then fall: restart 2 (the level bands jittered from seed 5) beats both fixed
    starts by 1.5 in log-likelihood, and the seed gives the same bands, so the same model, every time."""
    rng = np.random.default_rng(2)
    lives = [np.append(np.clip(np.round(np.r_[np.full(n, 90.0), np.linspace(90, 5, 8)] + rng.normal(0, 4, n + 8)),
                               2, 100), 1).astype(int) for n in (20, 26, 23)]
    bands = np.random.default_rng(5)
    segmentations = [[_segmentation(life, 4, restart, bands) for life in lives] for restart in range(3)]
    reference, score, restart = reference_fit(lives, segmentations, "gaussian", np.arange(1, 101), 1)
    hmm = fit_hmm(lives, states=4, restarts=3, n_iter=1, seed=5)
    assert restart == hmm.metadata["best_restart"] == 2 and hmm.metadata["training_log_likelihood"] == \
        pytest.approx(score, rel=1e-12)
    assert hmm.transmat == pytest.approx(reference.transmat_, rel=1e-9, abs=1e-15)
    assert np.array_equal(fit_hmm(lives, states=4, restarts=3, n_iter=1, seed=5).transmat, hmm.transmat)


def test_of_equally_good_restarts_the_first_is_kept():
    life = np.array([100, 90, 80, 70, 60, 50, 40, 30, 20, 10, 1])  # both fixed starts cut it alike
    assert fit_hmm([life, life], states=4, restarts=2, n_iter=3).metadata["best_restart"] == 0


def test_the_defaults_are_the_model_selections_choice():
    """results/prognostics/model_selection.csv: by the mean held-out log-likelihood over its seeds, each candidate
    apart (Erlang sojourns too), 50 gaussian states with jumps of up to 2, a free chain and one substate (geometric
    sojourns) win for both growth laws among the chains of one stress regime. The stress regimes are not the
    default: the AS likelihood hardly tells them from one regime (the same structure with 2 regimes: 0.003 nats
    per observation or less on average, either sign, where seeds spread by 0.03 to 0.06), and they double the
    hidden states. Two restarts are the two fixed starts (by AS level, by time), 200 EM iterations at most with
    a tolerance of 1 in log-likelihood."""
    import inspect

    import pandas as pd

    selection = pd.read_csv(Path(__file__).resolve().parents[1] / "results" / "prognostics" / "model_selection.csv")
    keys = ["emission", "states", "max_jump", "homogeneous", "substates", "regimes"]
    means = selection.groupby(["mode", *keys]).held_out_log_likelihood.mean().reset_index()
    defaults = {name: p.default for name, p in inspect.signature(fit_hmm).parameters.items()}
    for mode, rows in means.groupby("mode"):
        single = rows[rows.regimes == 1]
        assert single.loc[single.held_out_log_likelihood.idxmax(), keys].tolist() == [defaults[k] for k in keys], mode
    assert (defaults["restarts"], defaults["n_iter"], defaults["tol"]) == (2, 200, 1.0)
    paired = selection[~selection.homogeneous & (selection.substates == 1)].pivot_table(
        index=["mode", "emission", "states", "max_jump", "seed"], columns="regimes",
        values="held_out_log_likelihood").dropna()
    gaps = (paired[2] - paired[1]).groupby(level=["mode", "max_jump"]).mean()
    assert len(gaps) == 4 and gaps.abs().max() < 0.0035, gaps


def test_the_regime_chain_by_hand():
    """Two levels, two regimes: the regime moves first (switch), then the level jumps by the new regime's pmf."""
    switch = np.array([[0.9, 0.1], [0.2, 0.8]])
    jumps = np.array([[[0.7, 0.3], [0.4, 0.6]]])  # [level 0, new regime, jump 0 / 1]
    assert _regime_chain(switch, jumps) == pytest.approx(np.array(
        [[0.63, 0.04, 0.27, 0.06], [0.14, 0.32, 0.06, 0.48], [0, 0, 1, 0], [0, 0, 0, 1]]), rel=1e-12)
    clipped = _regime_chain(switch, np.array([[[0.5, 0.25, 0.25], [0.2, 0.2, 0.6]]]))  # jump 2 lands on level 1
    assert clipped[0] == pytest.approx(np.array([0.45, 0.02, 0.45, 0.08]), rel=1e-12)


def regime_gaussian(max_jump):
    """A gaussian HMM of 2 transient levels and the failed one, 2 stress regimes each, ready for one M-step:
    states (level, regime) = 0: (0, 0), 1: (0, 1), 2: (1, 0), 3: (1, 1), 4 and 5 failed."""
    model = _TiedRegimesGaussianHMM(6, covariance_type="diag", params="tmc", init_params="",
                                    transmat_prior=TRANSITION_PRIOR)
    model.max_jump, model.regimes, model.level = max_jump, 2, np.repeat(np.arange(3), 2)
    model.startprob_, model.transmat_ = np.eye(6)[0], np.eye(6)
    model.means_, model.covars_ = np.ones((6, 1)), np.ones((6, 1))
    return model


def test_the_regime_m_step_pools_the_switch_over_levels_and_the_jumps_over_the_old_regime():
    """The states of `regime_gaussian`, max_jump 1."""
    model = regime_gaussian(max_jump=1)
    trans = np.array([[4.0, 1.0, 2.0, 1.0, 0, 0], [1.0, 3.0, 0.5, 2.0, 0, 0], [0, 0, 5.0, 1.0, 2.0, 0.5],
                      [0, 0, 1.0, 6.0, 1.0, 3.0], [0, 0, 0, 0, 9.0, 0], [0, 0, 0, 0, 0, 7.0]])
    obs = np.array([[10.0], [30.0], [20.0], [60.0], [50.0], [90.0]])
    model._do_mstep({"nobs": 1, "start": np.eye(6)[0], "trans": trans, "post": np.arange(1.0, 7.0),
                     "obs": obs, "obs**2": obs * 100})
    prior = TRANSITION_PRIOR - 1
    switch = np.array([[4 + 2 + 5 + 2, 1 + 1 + 1 + 0.5], [1 + 0.5 + 1 + 1, 3 + 2 + 6 + 3]]) + prior
    jumps = np.array([[[4 + 1, 2 + 0.5], [1 + 3, 1 + 2]], [[5 + 1, 2 + 1], [1 + 6, 0.5 + 3]]]) + prior
    switch, jumps = switch / switch.sum(axis=1, keepdims=True), jumps / jumps.sum(axis=-1, keepdims=True)
    expected = np.zeros((6, 6))
    for level, regime, new_regime, jump in np.ndindex(2, 2, 2, 2):
        expected[2 * level + regime, 2 * (level + jump) + new_regime] += switch[regime, new_regime] * \
            jumps[level, new_regime, jump]
    expected[4, 4] = expected[5, 5] = 1.0
    assert model.transmat_ == pytest.approx(expected, rel=1e-12)
    assert model.means_[:, 0] == pytest.approx(np.repeat([40 / 3, 80 / 7, 140 / 11], 2), rel=1e-12)  # by level


def test_the_initial_regimes_by_hand():
    """max_jump 1, so a level's stay is 1 - 1 / (its cycles per life): 13, 4 and 5 cycles over 3 lives. Three
    regimes leave a level 0.5, 1 and 1.5 times as often, at most with probability 0.95 (level 1's fastest would
    be 1.125), start evenly and stay put with probability 0.98, leaving to either other regime with 0.01."""
    model = _initial_model(LIVES, [np.array(s) for s in BY_LEVEL], 4, 1, 3, "gaussian", 1, False, np.arange(1, 101),
                           5, 1.0)
    leave = 1.0 - np.array([1 - 3 / 13, 1 - 3 / 4, 1 - 3 / 5])
    move = np.minimum(leave[:, None] * np.array([0.5, 1.0, 1.5])[None, :], 0.95)
    switch = np.full((3, 3), 0.01) + np.eye(3) * 0.97
    assert move[1, 2] == 0.95 and isinstance(model, _TiedRegimesGaussianHMM) and "s" in model.params
    assert model.transmat_ == pytest.approx(_regime_chain(switch, np.stack([1 - move, move], axis=-1)), rel=1e-12)
    assert model.startprob_ == pytest.approx(np.r_[np.full(3, 1 / 3), np.zeros(9)], rel=1e-12)
    wider = _initial_model(LIVES, [np.array(s) for s in BY_LEVEL], 4, 1, 2, "gaussian", 2, False, np.arange(1, 101),
                           5, 1.0)  # two regimes, jumps of 1 and 2 sharing the move: a mean jump of 1.5
    move = (1.0 - np.array([1 - 2 / 13, 1 - 2 / 4, 1 - 2 / 5]))[:, None] * np.array([0.5, 1.5])[None, :]
    jumps = np.stack([1 - move, move / 2, move / 2], axis=-1)
    assert wider.transmat_ == pytest.approx(_regime_chain(np.array([[0.98, 0.02], [0.02, 0.98]]), jumps), rel=1e-12)


def test_a_regime_jump_past_the_failed_level_counts_once():
    """Two transient levels, jumps of up to 2: from level 1 both jump 1 and jump 2 land on the failed level; its
    count is jump 1's, and jump 2 keeps the prior alone (the likelihood only sees the sum)."""
    model = regime_gaussian(max_jump=2)
    trans = np.zeros((6, 6))
    trans[2, 2], trans[2, 4], trans[3, 5] = 3.0, 1.0, 2.0
    model._do_mstep({"nobs": 1, "start": np.eye(6)[0], "trans": trans, "post": np.ones(6), "obs": np.ones((6, 1)),
                     "obs**2": np.ones((6, 1))})
    prior = TRANSITION_PRIOR - 1
    slow = np.array([3.0, 1.0, 0.0]) + prior  # level 1, new regime 0: jumps 0, 1, 2
    switch = np.array([[4.0, 0.0], [0.0, 2.0]]) + prior
    assert model.transmat_[2, 4] == pytest.approx(switch[0, 0] / switch[0].sum() * slow[1:].sum() / slow.sum(),
                                                  rel=1e-12)
    assert model.transmat_[2, 2] == pytest.approx(switch[0, 0] / switch[0].sum() * slow[0] / slow.sum(), rel=1e-12)


def test_learnt_regimes_keep_the_factored_chain_the_level_emissions_and_the_failure():
    hmm = fit_hmm(LIVES, states=3, max_jump=1, regimes=2, restarts=1, n_iter=5)
    assert hmm.states == 6 and hmm.ds_of_state.tolist() == [0, 0, 1, 1, 2, 2] and hmm.metadata["regimes"] == 2
    assert hmm.failed.tolist() == [False] * 4 + [True] * 2 and np.all(hmm.startprob[2:] == 0)
    assert abs(hmm.startprob[0] - 0.5) > 0.01  # EM learns the start regime's law
    assert np.array_equal(hmm.emission[0], hmm.emission[1]) and np.array_equal(hmm.emission[2], hmm.emission[3])
    assert hmm.emission[:4, 0].tolist() == [0.0] * 4 and hmm.emission[4:, 0].tolist() == [1.0, 1.0]
    t = hmm.transmat
    switch = [t[2 * level:2 * level + 2].reshape(2, 3, 2).sum(axis=1) for level in (0, 1)]  # [regime, new regime]
    assert switch[0] == pytest.approx(switch[1], rel=1e-9)  # one switch for all levels
    jumps = t[0:2, 0:4].reshape(2, 2, 2) / switch[0][:, None, :]  # [regime, jump, new regime]
    assert jumps[0] == pytest.approx(jumps[1], rel=1e-9)  # the jump depends on the new regime only
    assert t[4:, 4:].tolist() == [[1.0, 0.0], [0.0, 1.0]]


def test_learning_keeps_the_band_the_ties_and_the_failure():
    hmm = fit_hmm(LIVES, states=3, substates=2, max_jump=2, restarts=1, n_iter=5)
    offsets = np.arange(5)[None, :] - np.arange(5)[:, None]
    assert hmm.states == 5 and not np.any(hmm.transmat[(offsets < 0) | (offsets > 2)])
    assert hmm.ds_of_state.tolist() == [0, 0, 1, 1, 2] and hmm.metadata["levels"] == 3
    assert np.array_equal(hmm.emission[0], hmm.emission[1]) and np.array_equal(hmm.emission[2], hmm.emission[3])
    assert hmm.transmat[0, :3] == pytest.approx(hmm.transmat[1, 1:4], rel=1e-12)  # level 0's rows share their pmf
    assert hmm.emission[:-1, 0].tolist() == [0.0] * 4 and hmm.emission[-1, 0] == 1.0
    homogeneous = fit_hmm(LIVES, states=4, homogeneous=True, restarts=1, n_iter=5)
    assert homogeneous.transmat[0, :3] == pytest.approx(homogeneous.transmat[1, 1:4], rel=1e-12)
    assert homogeneous.metadata["homogeneous"] is True
    assert homogeneous.transmat[2, 2] == pytest.approx(homogeneous.transmat[0, 0], rel=1e-12)


def test_the_fit_logs_nothing_and_leaves_hmmlearns_logger_as_it_was(caplog):
    """6 states have more free parameters than 25 cycles: hmmlearn's warning about it is kept quiet."""
    with caplog.at_level(logging.INFO, logger="hmmlearn"):
        fit_hmm(LIVES, states=6, restarts=1, n_iter=3)
        assert logging.getLogger("hmmlearn").level == logging.INFO
    assert not [record for record in caplog.records if record.name.startswith("hmmlearn")]


def test_a_failure_only_failed_states_show_moves_the_belief_onto_them():
    hmm = DegradationHmm(startprob=[1.0, 0.0, 0.0, 0.0], transmat=np.eye(4), failed=[False, False, True, True],
                         emission=[[0.0, 0.5, 0.5], [0.0, 0.2, 0.8], [0.5, 0.0, 0.5], [1.0, 0.0, 0.0]],
                         alphabet=[1, 50, 100])
    assert hmm.failure_posterior(0).tolist() == pytest.approx([0.0, 0.0, 1 / 3, 2 / 3])
    assert hmm.failure_posterior(1) is None  # only healthy states show it
    assert hmm.failure_posterior(2) is None  # healthy and failed states show it
    unseen = DegradationHmm(startprob=[1.0, 0.0], transmat=np.eye(2), failed=[False, True],
                            emission=[[0.0, 1.0], [0.0, 1.0]], alphabet=[1, 100])
    assert unseen.failure_posterior(0) is None  # no state shows it


def test_a_cycle_the_model_was_sure_of_adds_nothing_to_the_log_likelihood():
    """Start healthy for sure and see AS 100, which only the healthy state shows: that cycle's likelihood is
    exactly 1; then 0.9 to stay and see 100 again, 0.1 to fail and see 1."""
    hmm = DegradationHmm(startprob=[1.0, 0.0], transmat=[[0.9, 0.1], [0.0, 1.0]], emission=[[0.0, 1.0], [1.0, 0.0]],
                         failed=[False, True], alphabet=[1, 100])
    assert hmm.log_likelihood(np.array([100])) == 0.0
    assert hmm.log_likelihood(np.array([100, 100, 1])) == pytest.approx(np.log(0.9 * 0.1), rel=1e-12)

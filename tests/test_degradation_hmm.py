"""The degradation HMM learnt by Baum-Welch from 10 synthetic lives, judged against the true chain, and its file."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hmmlearn.hmm import CategoricalHMM

from cosim.degradation.fault_growth import FaultGrowth
from cosim.degradation.noisy_adaptive_space import NoisyAdaptiveSpace
from cosim.degradation.synthetic_life import rho_ramp
from cosim.errors import CosimError
from cosim.prognostics.baum_welch import fit_hmm
from cosim.prognostics.degradation_hmm import DegradationHmm
from cosim.prognostics.exact_filter import ExactFilter
from cosim.prognostics.hmm_file import load_hmm, save_hmm
from cosim.prognostics.particle_filter import ParticleFilter
from cosim.studies.synthetic_prognostics import (held_out_log_likelihood, lives_of, main, model_selection, score_life,
                                              true_hmm)

MODE, SEED = "armature-wear", 1


@pytest.fixture(scope="module")
def lives():
    return lives_of(MODE, SEED)


@pytest.fixture(scope="module")
def learnt(lives):
    return fit_hmm([life.adaptive_space for life in lives["training"]], seed=SEED, mode=MODE)


def test_baum_welch_recovers_the_expected_cycles_to_failure_within_10_percent(learnt):
    growth = FaultGrowth.for_mode(MODE)
    truth = true_hmm(growth, NoisyAdaptiveSpace(), rho_ramp(growth)).expected_cycles_to_failure()
    assert learnt.metadata["lives"] == 10
    assert abs(learnt.expected_cycles_to_failure() - truth) / truth < 0.10, (learnt.expected_cycles_to_failure(), truth)


def test_the_learnt_hmm_is_left_right_and_fails_where_as_reaches_1(learnt):
    states, jump = learnt.states, learnt.metadata["max_jump"]
    offsets = np.arange(states)[None, :] - np.arange(states)[:, None]
    assert not np.any(learnt.transmat[(offsets < 0) | (offsets > jump)])
    assert learnt.startprob[0] == 1.0 and learnt.failed[-1] and learnt.failed.sum() == 1
    assert learnt.transmat[-1, -1] == 1.0
    assert learnt.emission[-1, 0] == 1.0 and np.all(learnt.emission[:-1, 0] == 0)  # AS = 1 only when failed
    means = learnt.emission @ learnt.alphabet
    assert means[0] > 95 and means[-2] < 15 and np.corrcoef(np.arange(states), means)[0, 1] < -0.9  # AS falls


def test_held_out_likelihood_prefers_the_gaussian_emission_to_a_free_table(lives, learnt):
    table = fit_hmm([life.adaptive_space for life in lives["training"]], emission="categorical", seed=SEED)
    gaussian, categorical = (held_out_log_likelihood(h, lives["validation"]) for h in (learnt, table))
    assert gaussian > categorical + 0.05, (gaussian, categorical)


def test_forward_algorithm_agrees_with_hmmlearn(learnt, lives):
    reference = CategoricalHMM(learnt.states, n_features=len(learnt.alphabet), init_params="", params="")
    reference.startprob_, reference.transmat_, reference.emissionprob_ = \
        learnt.startprob, learnt.transmat, learnt.emission
    sequence = lives["test"][0].adaptive_space
    symbols = learnt.symbols(sequence)[:, None]
    assert learnt.log_likelihood(sequence) == pytest.approx(reference.score(symbols), rel=1e-9)
    exact = ExactFilter(learnt)
    for cycle, value in enumerate(sequence[:120]):
        posterior = exact.update(value).state_posterior
        if cycle in (0, 37, 119):
            assert posterior == pytest.approx(reference.predict_proba(symbols[:cycle + 1])[-1], abs=1e-9)


#: the study's default structure with geometric sojourns, Erlang sojourns (2 substates) and 2 stress regimes:
#: what the RUL log score decides
STRUCTURES = (("gaussian", 50, 2, False, 1, 1), ("gaussian", 50, 2, False, 2, 1), ("gaussian", 50, 2, False, 1, 2))
CHOSEN = {MODE: 1, "load-friction": 2}  # the index of each law's choice in STRUCTURES


@pytest.fixture(scope="module")
def selection_by_mode():
    """The study's model selection among the three structures, per growth law: its rows and chosen HMM."""
    return {mode: model_selection(mode, SEED, STRUCTURES) for mode in (MODE, "load-friction")}


@pytest.mark.parametrize("mode", [MODE, "load-friction"])
def test_the_rul_log_score_chooses_erlang_sojourns_without_stress_memory_and_regimes_with_it(selection_by_mode, mode):
    """The AS log-likelihood prefers the geometric sojourns for both laws. The log score of the RUL predictions
    on the validation lives sees the calibration: under unbounded stress the geometric sojourns' intervals are
    too wide and Erlang sojourns narrow them; under the bounded stress's memory they are too narrow and stress
    regimes widen them (Erlang sojourns would narrow them further)."""
    rows, chosen = selection_by_mode[mode]
    assert [row["chosen"] for row in rows] == [k == CHOSEN[mode] for k in range(len(STRUCTURES))]
    assert (chosen.metadata["substates"], chosen.metadata["regimes"]) == STRUCTURES[CHOSEN[mode]][4:]
    geometric, erlang, regimes = rows
    assert erlang["validation_coverage"] < geometric["validation_coverage"]
    if mode == "load-friction":
        assert regimes["validation_coverage"] > geometric["validation_coverage"]
    assert geometric["held_out_log_likelihood"] > max(erlang["held_out_log_likelihood"],
                                                      regimes["held_out_log_likelihood"])  # it would choose geometric


@pytest.fixture(scope="module")
def learnt_by_mode(selection_by_mode):
    """The chosen HMM of each growth law, with its lives."""
    return {mode: (hmm, lives_of(mode, SEED)) for mode, (_, hmm) in selection_by_mode.items()}


@pytest.fixture(scope="module")
def scores_by_mode(learnt_by_mode):
    """The paper's particle filter on each of the 50 test lives, judged at every 5th cycle."""
    return {mode: [score_life(life, lambda: ParticleFilter(hmm, seed=SEED)) for life in lives["test"]]
            for mode, (hmm, lives) in learnt_by_mode.items()}


@pytest.mark.parametrize("mode", [MODE, "load-friction"])
def test_the_97_percent_intervals_cover_95_to_99_percent_of_50_held_out_lives(scores_by_mode, mode):
    """The issue's acceptance, over the (life, prediction time) pairs, for one seed and the choice among the
    three structures (98.8 % here for the bounded law; the study chooses among all its candidates, over 5 seeds:
    97.0 +- 1.7 % and 96.4 +- 2.0 %, results/prognostics)."""
    scores = scores_by_mode[mode]
    coverage = np.average([s.coverage for s in scores], weights=[s.predictions for s in scores])
    assert 0.95 <= coverage <= 0.99, coverage


@pytest.mark.parametrize("mode", [
    MODE,
    pytest.param("load-friction", marks=pytest.mark.xfail(strict=True, reason=(
        "not met: with the bounded stress's memory the remaining life at half-life is too uncertain for "
        "+-20 %: 26 % of the lives pass here, 34 +- 8 % over 5 seeds, and the true chain passes for 9 %")))])
def test_alpha_lambda_passes_for_most_of_50_held_out_lives(scores_by_mode, mode):
    """The issue's acceptance: alpha 0.2, beta 0.5, lambda 0.5."""
    assert np.mean([s.alpha_lambda for s in scores_by_mode[mode]]) > 0.5


def test_the_file_round_trips_and_refuses_what_it_is_not(learnt, tmp_path):
    path = save_hmm(tmp_path / "friction.json", learnt)
    loaded = load_hmm(path, mode=MODE)
    for name in ("startprob", "transmat", "emission", "failed", "alphabet", "ds_of_state"):
        assert np.array_equal(getattr(loaded, name), getattr(learnt, name))
    assert loaded.metadata["emission_model"] == "gaussian" and loaded.expected_cycles_to_failure() == \
        pytest.approx(learnt.expected_cycles_to_failure(), rel=1e-12)
    with pytest.raises(CosimError, match="learnt for failure mode 'armature-wear', not 'bearing'"):
        load_hmm(path, mode="bearing")
    content = json.loads(path.read_text())
    for change, message in [({"format": "pickle"}, "not a degradation HMM file"), ({"version": 7}, "version 7"),
                            ({"states": 3}, "says 3 states"), ({"transmat": content["transmat"][:-1]}, "shape"),
                            ({"emission": (2 * np.array(content["emission"])).tolist()}, "not a probability")]:
        path.write_text(json.dumps({**content, **change}))
        with pytest.raises(CosimError, match=message):
            load_hmm(path)
    path.write_text("{not json")
    with pytest.raises(CosimError, match="cannot read"):
        load_hmm(path)


def test_fit_refuses_what_it_cannot_learn(lives):
    sequences = [life.adaptive_space for life in lives["training"]]
    with pytest.raises(ValueError, match="no emission model 'poisson'.*gaussian, categorical"):
        fit_hmm(sequences, emission="poisson")
    with pytest.raises(ValueError, match="at least 1000 cycles"):
        fit_hmm(sequences, states=1000)
    with pytest.raises(ValueError, match="must end at its failure, AS = 1"):
        fit_hmm([s[:-1] for s in sequences])


def test_substates_tie_each_levels_emission_and_jumps_and_narrow_the_life(lives):
    """k sub-states per level: one emission and one jump pmf per level (pooled M-step), the level as the DS, and a
    sojourn of up to k geometric times, so the learnt life spreads less than with one state per level."""
    sequences = [life.adaptive_space for life in lives["training"]]
    single, tied = (fit_hmm(sequences, states=10, max_jump=k, substates=k, seed=SEED) for k in (1, 3))
    assert tied.states == 9 * 3 + 1 and tied.metadata["levels"] == 10 and tied.failed.sum() == 1
    assert np.array_equal(tied.ds_of_state, np.append(np.arange(27) // 3, 9))
    for level in range(9):
        rows = np.arange(3 * level, 3 * level + 3)
        assert np.all(tied.emission[rows] == tied.emission[rows[0]])
        if rows[-1] + 3 < tied.states - 1:  # rows whose jumps are not clipped at the failed state
            jumps = np.array([tied.transmat[r, r:r + 4] for r in rows])
            assert np.allclose(jumps, jumps[0], atol=1e-12)
    spread = {}
    for name, hmm in (("single", single), ("tied", tied)):
        pmf = hmm.rul_pmf_by_state[0]
        cycles = np.arange(len(pmf))
        spread[name] = np.sqrt(pmf @ (cycles - pmf @ cycles) ** 2) / (pmf @ cycles)
    assert spread["tied"] < 0.8 * spread["single"], spread
    assert abs(tied.expected_cycles_to_failure() / single.expected_cycles_to_failure() - 1) < 0.05


def test_the_left_right_matrix_by_hand():
    from cosim.prognostics.baum_welch import _left_right

    matrix = _left_right(np.array([0.5, 0.3, 0.2]), 4)  # jumps past the end land on the failed state
    assert matrix == pytest.approx(np.array([[0.5, 0.3, 0.2, 0.0], [0.0, 0.5, 0.3, 0.2], [0.0, 0.0, 0.5, 0.5],
                                             [0.0, 0.0, 0.0, 1.0]]))


def test_the_equal_time_segmentation_by_hand():
    from cosim.prognostics.baum_welch import _segmentation

    sequence = np.array([100, 90, 80, 70, 60, 50, 40, 30, 20, 10, 1])  # 10 cycles before the failure
    segments = _segmentation(sequence, 4, 1, np.random.default_rng(0))
    assert segments.tolist() == [0, 0, 0, 0, 1, 1, 1, 2, 2, 2, 3]
    by_level = _segmentation(sequence, 4, 0, np.random.default_rng(0))  # bands 100 .. 67, .. 34, .. 1
    assert by_level.tolist() == [0, 0, 0, 0, 1, 1, 1, 2, 2, 2, 3]


def test_only_the_failed_state_shows_the_failure_value():
    from cosim.prognostics.baum_welch import _failure_observed

    table = _failure_observed(np.array([[1.0, 1.0, 2.0], [3.0, 1.0, 0.0], [5.0, 5.0, 5.0]]), np.arange(3) == 2)
    assert table == pytest.approx(np.array([[0.0, 1 / 3, 2 / 3], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]))


@pytest.mark.parametrize("settings, message", [
    ({"states": 1}, "an HMM needs >= 2 states, max_jump >= 1, restarts >= 1, substates >= 1 and regimes >= 1"),
    ({"max_jump": 0}, "an HMM needs >= 2 states, max_jump >= 1, restarts >= 1, substates >= 1 and regimes >= 1"),
    ({"restarts": 0}, "an HMM needs >= 2 states, max_jump >= 1, restarts >= 1, substates >= 1 and regimes >= 1"),
    ({"substates": 0}, "an HMM needs >= 2 states, max_jump >= 1, restarts >= 1, substates >= 1 and regimes >= 1"),
    ({"regimes": 0}, "an HMM needs >= 2 states, max_jump >= 1, restarts >= 1, substates >= 1 and regimes >= 1"),
    ({"regimes": 2, "substates": 2}, "stress regimes combine with neither substates nor the homogeneous chain"),
    ({"regimes": 2, "homogeneous": True}, "stress regimes combine with neither substates nor the homogeneous chain"),
    ({"emission": "poisson"}, "no emission model 'poisson' (the models are gaussian, categorical)"),
    ({"states": 12}, "every life must last at least 12 cycles to visit the 12 states"),
])
def test_fit_settings_at_their_boundaries(settings, message):
    sequences = [np.array([100, 90, 80, 70, 60, 50, 40, 30, 20, 10, 1])] * 2
    with pytest.raises(ValueError) as refused:
        fit_hmm(sequences, **{"states": 3, **settings})
    assert str(refused.value) == message
    with pytest.raises(ValueError, match=r"^every life must end at its failure, AS = 1, and show it only there$"):
        fit_hmm([np.array([100, 1, 50, 1])] * 2, states=2)


def test_a_tiny_fit_is_left_right_and_says_how_it_was_learnt():
    rng = np.random.default_rng(2)
    sequences = [np.append(np.clip(np.round(np.linspace(100, 5, n) + rng.normal(0, 2, n)), 2, 100), 1)
                 for n in (30, 40, 35)]
    hmm = fit_hmm(sequences, states=4, restarts=1, n_iter=5, mode="bearing")
    assert np.allclose(np.tril(hmm.transmat, -1), 0.0) and hmm.failed.tolist() == [False, False, False, True]
    assert hmm.emission[:3, 0].tolist() == [0.0, 0.0, 0.0] and hmm.emission[3, 0] == 1.0
    assert {k: hmm.metadata[k] for k in ("mode", "emission_model", "states", "max_jump", "lives", "observations",
                                         "restarts", "best_restart", "seed")} == {
        "mode": "bearing", "emission_model": "gaussian", "states": 4, "max_jump": 2, "lives": 3,
        "observations": 108, "restarts": 1, "best_restart": 0, "seed": 0}


def test_a_tiny_hmm_file_round_trips_and_names_each_refusal(tmp_path):
    tiny = DegradationHmm(startprob=[1.0, 0.0], transmat=[[0.9, 0.1], [0.0, 1.0]], emission=[[0.0, 1.0], [1.0, 0.0]],
                          failed=[False, True], alphabet=[1, 100], metadata={"mode": "bearing", "lives": 3})
    path = save_hmm(tmp_path / "deep" / "tiny.json", tiny)
    content = json.loads(path.read_text())
    assert (content["format"], content["version"], content["mode"], content["states"]) == \
        ("cosim-degradation-hmm", 1, "bearing", 2)
    loaded = load_hmm(path, mode="bearing")
    assert loaded.transmat.tolist() == [[0.9, 0.1], [0.0, 1.0]] and loaded.metadata == {"mode": "bearing", "lives": 3}
    for change, message in [
        ({"format": "x"}, f"{path}: not a degradation HMM file (format 'cosim-degradation-hmm')"),
        ({"version": 2}, f"{path}: degradation HMM file version 2, this cosim reads 1"),
        ({"states": 3}, f"{path}: the file says 3 states, its arrays hold 2"),
        ({"failed": [False, False]}, f"{path}: the HMM has no failed state"),
        ({"mode": "shaft-crack"}, f"{path}: the HMM was learnt for failure mode 'shaft-crack', not 'bearing'"),
    ]:
        path.write_text(json.dumps({**content, **change}))
        with pytest.raises(CosimError) as refused:
            load_hmm(path, mode="bearing")
        assert str(refused.value) == message
    path.write_text(json.dumps({k: v for k, v in content.items() if k not in ("emission", "mode")}))
    with pytest.raises(CosimError, match=r": the degradation HMM lacks emission, mode$"):
        load_hmm(path)
    path.write_text("[]")
    with pytest.raises(CosimError, match="not a degradation HMM file"):
        load_hmm(path)


@pytest.mark.parametrize("option", ["--seeds", "--workers"])
def test_the_study_refuses_no_seeds_or_no_workers_in_one_line(capsys, option):
    """Zero seeds or workers is an input mistake, exit 2 before any life is drawn (it was a traceback)."""
    with pytest.raises(SystemExit) as stopped:
        main([option, "0"])
    assert stopped.value.code == 2 and "must be a whole number of at least 1, not '0'" in capsys.readouterr().err

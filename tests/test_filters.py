"""The exact filter and the particle filter on the true chain of a synthetic fault growth (100 states)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from cosim.degradation.fault_growth import FaultGrowth
from cosim.degradation.noisy_adaptive_space import NoisyAdaptiveSpace
from cosim.degradation.synthetic_life import rho_ramp
from cosim.prognostics.degradation_hmm import DegradationHmm
from cosim.prognostics.exact_filter import ExactFilter
from cosim.prognostics.particle_filter import ParticleFilter
from cosim.studies.synthetic_prognostics import lives_of, score_life, total_variation, true_hmm

MODE = "armature-wear"


@pytest.fixture(scope="module")
def oracle():
    growth = FaultGrowth.for_mode(MODE)
    return true_hmm(growth, NoisyAdaptiveSpace(), rho_ramp(growth))


@pytest.fixture(scope="module")
def lives():
    return lives_of(MODE, 2)


def test_the_prognosis_agrees_with_matrix_powers(oracle, lives):
    flt = ExactFilter(oracle)
    for value in lives["test"][0].adaptive_space[:200]:
        prognosis = flt.update(value)
    later = prognosis.state_posterior @ np.linalg.matrix_power(oracle.transmat, 60)
    assert prognosis.p_fail_within(60) == pytest.approx(later[oracle.failed].sum(), abs=1e-12)
    assert prognosis.state_forecast(60) == pytest.approx(later, abs=1e-12)
    assert prognosis.observation_forecast(60) == pytest.approx(later @ oracle.emission, abs=1e-12)
    assert prognosis.rul_pmf.sum() == pytest.approx(1.0, abs=1e-8)
    assert prognosis.rul_mean == pytest.approx(np.arange(len(prognosis.rul_pmf)) @ prognosis.rul_pmf, rel=1e-6)
    cdf = np.cumsum(prognosis.rul_pmf)
    assert cdf[prognosis.rul_lower] >= 0.015 > cdf[prognosis.rul_lower - 1]
    assert cdf[prognosis.rul_upper] >= 0.985 > cdf[prognosis.rul_upper - 1]
    assert prognosis.rul_lower < prognosis.rul_median < prognosis.rul_upper
    assert prognosis.cycle == 199 and prognosis.ds_posterior.shape == (100,)


def test_at_the_failure_the_rul_is_zero(oracle, lives):
    flt = ExactFilter(oracle)
    for value in lives["test"][0].adaptive_space:
        prognosis = flt.update(value)
    assert prognosis.ds_posterior[-1] == 1.0 and prognosis.rul_upper == 0 and prognosis.p_fail_within(0) == 1.0


def test_the_failure_observed_where_no_state_expected_it_ends_both_filters_there(oracle):
    for flt in (ExactFilter(oracle), ParticleFilter(oracle, seed=0)):
        flt.update(100)
        prognosis = flt.update(1)  # only the failed state shows AS = 1, and it is out of reach after one cycle
        assert prognosis.ds_posterior[-1] == pytest.approx(1.0) and prognosis.rul_upper == 0
        assert prognosis.p_fail_within(0) == pytest.approx(1.0)


def test_an_observation_no_state_can_show_stops_both_filters():
    # two states; AS = 50 is shown by none of them (the healthy one shows 100, the failed one 1)
    hmm = DegradationHmm(startprob=[1.0, 0.0], transmat=[[0.9, 0.1], [0.0, 1.0]],
                         emission=[[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]], failed=[False, True], alphabet=[1, 50, 100])
    assert hmm.failure_posterior(1) is None and hmm.failure_posterior(0) == pytest.approx([0.0, 1.0])
    for flt in (ExactFilter(hmm), ParticleFilter(hmm, seed=0)):
        flt.update(100)
        with pytest.raises(ValueError, match="AS = 50 at cycle 1 is impossible"):
            flt.update(50)


def test_particle_filter_agrees_with_the_exact_filter_at_1000_particles(oracle, lives):
    for index, life in enumerate(lives["test"][:3]):
        ds, rul = total_variation(oracle, life, 1000, seed=index)
        assert ds <= 0.05 and rul <= 0.05, (index, ds, rul)


def test_particle_filter_error_shrinks_as_one_over_root_n(oracle, lives):
    life = lives["test"][1]
    particles = np.array([100, 1000, 10000])
    distance = np.array([np.mean([total_variation(oracle, life, n, seed=s)[0] for s in (1, 2)]) for n in particles])
    slope = np.polyfit(np.log(particles), np.log(distance), 1)[0]
    assert -0.7 < slope < -0.3, (distance, slope)


def test_particle_filter_is_reproducible_from_its_seed(oracle, lives):
    values = lives["test"][0].adaptive_space[:50]
    runs = [ParticleFilter(oracle, 200, seed=s) for s in (7, 7, 8)]
    posteriors = [[flt.update(v).state_posterior for v in values][-1] for flt in runs]
    assert np.array_equal(posteriors[0], posteriors[1]) and not np.array_equal(posteriors[0], posteriors[2])


def test_the_true_chain_gives_calibrated_intervals(oracle, lives):
    """The machinery's check: with the exact model the 97 % intervals hold the true RUL about 97 % of the time."""
    scores = [score_life(life, lambda: ExactFilter(oracle)) for life in lives["test"]]
    coverage = np.average([s.coverage for s in scores], weights=[s.predictions for s in scores])
    assert 0.95 <= coverage <= 0.99, coverage
    assert np.mean([s.alpha_lambda for s in scores]) > 0.5


#: three states (two healthy, one failed) over three AS values: small enough to enumerate every path
TINY = DegradationHmm(startprob=[0.7, 0.3, 0.0], transmat=[[0.8, 0.15, 0.05], [0.0, 0.7, 0.3], [0.0, 0.0, 1.0]],
                      emission=[[0.0, 0.2, 0.8], [0.0, 0.7, 0.3], [1.0, 0.0, 0.0]], failed=[False, False, True],
                      alphabet=[1, 50, 100])


def path_sums(hmm: DegradationHmm, observed: list[int]) -> np.ndarray:
    """Pr(state at the last cycle = k, the observed symbols), summed over every path of hidden states."""
    total = np.zeros(hmm.states)
    for path in itertools.product(range(hmm.states), repeat=len(observed)):
        p = hmm.startprob[path[0]] * hmm.emission[path[0], observed[0]]
        for before, after, symbol in zip(path, path[1:], observed[1:]):
            p *= hmm.transmat[before, after] * hmm.emission[after, symbol]
        total[path[-1]] += p
    return total


def test_the_exact_filter_is_the_sum_over_every_path_of_a_tiny_hmm():
    sequence = [100, 100, 50, 100, 50, 50, 1]
    flt = ExactFilter(TINY)
    for cycle in range(len(sequence)):
        prognosis = flt.update(sequence[cycle])
        joint = path_sums(TINY, list(TINY.symbols(np.array(sequence[:cycle + 1]))))
        assert prognosis.cycle == cycle and prognosis.state_posterior == pytest.approx(joint / joint.sum(), abs=1e-12)
        assert TINY.log_likelihood(np.array(sequence[:cycle + 1])) == pytest.approx(np.log(joint.sum()), rel=1e-12)
    assert TINY.log_likelihood(np.array([100, 1, 100])) == -np.inf  # the failure absorbs: AS 100 after it is impossible


def test_the_rul_of_a_tiny_hmm_from_matrix_powers():
    """Pr(RUL <= k | state) is the mass P^k puts on the failed state; the mean, the median and the
    equal-tailed interval follow from that cdf, computed here without the first-passage recursion."""
    prognosis = ExactFilter(TINY, level=0.8).update(50)
    powers = [np.linalg.matrix_power(TINY.transmat, k)[:, 2] for k in range(400)]
    cdf = np.array([prognosis.state_posterior @ p for p in powers])
    pmf = np.diff(cdf, prepend=0.0)
    computed = prognosis.rul_pmf  # up to the cycle where every state has failed but for 1e-9
    worst = [p.min() for p in powers]
    assert worst[len(computed) - 1] >= 1 - 1e-9 > worst[len(computed) - 2] and computed == pytest.approx(
        pmf[:len(computed)], abs=1e-12)
    assert prognosis.rul_mean == pytest.approx((np.arange(400) * pmf).sum(), rel=1e-9)
    first = lambda q: int(np.argmax(cdf >= q))  # the first cycle at which the cdf reaches q
    assert (prognosis.rul_lower, prognosis.rul_median, prognosis.rul_upper) == (first(0.1), first(0.5), first(0.9))
    assert prognosis.p_fail_within(3) == pytest.approx(cdf[3], abs=1e-9)
    assert prognosis.ds_posterior == pytest.approx(prognosis.state_posterior)
    two_cycles = np.linalg.matrix_power(TINY.transmat, 2)
    assert prognosis.state_forecast(2) == pytest.approx(prognosis.state_posterior @ two_cycles)
    assert prognosis.observation_forecast(1) == pytest.approx(prognosis.state_posterior @ TINY.transmat @ TINY.emission)


def test_an_as_counts_as_the_nearest_alphabet_value_ties_upwards():
    assert TINY.symbols(np.array([1, 25, 25.5, 50, 74.9, 75, 100])).tolist() == [0, 0, 1, 1, 1, 2, 2]
    assert TINY.symbol(25.5) == 1 and isinstance(TINY.symbol(25.5), int)


@pytest.mark.parametrize("level", [0.0, 1.0])
def test_an_interval_level_at_its_boundary_is_refused(level):
    for make in (ExactFilter, ParticleFilter):
        with pytest.raises(ValueError, match=rf"^an interval's level must lie in \(0, 1\), not {level}$"):
            make(TINY, level=level)
    ExactFilter(TINY, level=1e-9), ExactFilter(TINY, level=1 - 1e-9)


def tiny(**changes) -> DegradationHmm:
    arrays = {"startprob": TINY.startprob, "transmat": TINY.transmat, "emission": TINY.emission,
              "failed": TINY.failed, "alphabet": TINY.alphabet}
    return DegradationHmm(**{**arrays, **changes})


@pytest.mark.parametrize("changes, message", [
    ({"transmat": np.eye(2)}, "the HMM's transmat has shape (2, 2), not (3, 3)"),
    ({"emission": np.ones((3, 2)) / 2}, "the HMM's emission has shape (3, 2), not (3, 3)"),
    ({"failed": [False, True]}, "the HMM's failed has shape (2,), not (3,)"),
    ({"ds_of_state": [0, 1]}, "the HMM's ds_of_state has shape (2,), not (3,)"),
    ({"startprob": [0.7, 0.3 + 2e-5, 0.0]}, "the HMM's startprob is not a probability (rows must be >= 0 and sum to 1)"),
    ({"startprob": [1.1, -0.1, 0.0]}, "the HMM's startprob is not a probability (rows must be >= 0 and sum to 1)"),
    ({"transmat": [[0.8, 0.2, 0.0], [0.0, 0.7, 0.31], [0.0, 0.0, 1.0]]},
     "the HMM's transmat is not a probability (rows must be >= 0 and sum to 1)"),
    ({"emission": [[0.0, 0.2, 0.8], [0.0, 0.7, 0.3], [1.0, 0.0, 0.1]]},
     "the HMM's emission is not a probability (rows must be >= 0 and sum to 1)"),
    ({"alphabet": [1, 50, 50]}, "the HMM's alphabet must be increasing"),
    ({"failed": [False, False, False]}, "the HMM has no failed state"),
    ({"transmat": [[0.8, 0.15, 0.05], [0.0, 0.7, 0.3], [0.0, 0.5, 0.5]]}, "the HMM's failed states must absorb"),
])
def test_an_hmm_that_is_not_one_is_refused_with_its_reason(changes, message):
    with pytest.raises(ValueError) as refused:
        tiny(**changes)
    assert str(refused.value) == message


def test_an_hmm_within_the_rounding_of_a_probability_is_accepted():
    hmm = tiny(startprob=[0.7, 0.3 + 5e-6, 0.0], ds_of_state=[0, 0, 1])  # np.allclose: 1e-5 relative
    assert hmm.states == 3 and hmm.ds_of_state.tolist() == [0, 0, 1]
    assert ExactFilter(hmm).update(50).ds_posterior.tolist() == pytest.approx([1.0, 0.0])


def test_the_expected_life_of_a_tiny_hmm_by_hand():
    """From state 1: t1 = 1 + 0.7 t1, so t1 = 1 / 0.3; from state 0: t0 = 1 + 0.8 t0 + 0.15 t1."""
    t1 = 1 / 0.3
    t0 = (1 + 0.15 * t1) / 0.2
    assert TINY.cycles_to_failure == pytest.approx([t0, t1, 0.0], rel=1e-12)
    assert TINY.expected_cycles_to_failure() == pytest.approx(0.7 * t0 + 0.3 * t1, rel=1e-12)


def test_a_chain_that_never_fails_is_refused():
    from cosim.prognostics.first_passage import expected_cycles_to_failure, first_passage_pmf

    stuck = np.array([[1.0, 0.0], [0.0, 1.0]])
    with pytest.raises(ValueError, match="^some state never reaches failure: the expected life is infinite$"):
        expected_cycles_to_failure(stuck, np.array([False, True]))
    with pytest.raises(ValueError, match="^the chain has not failed from every state within 50 cycles$"):
        first_passage_pmf(stuck, np.array([False, True]), max_cycles=50)
    slow = np.array([[0.99, 0.01], [0.0, 1.0]])
    assert first_passage_pmf(slow, np.array([False, True]), tol=1e-3).shape == (2, 689)  # 0.99^688 < 1e-3


@pytest.mark.parametrize("particles, below, valid", [(1, 0.0, True), (0, 0.5, False), (10, 1.0, True),
                                                     (10, -1e-9, False), (10, 1.0000001, False)])
def test_the_particle_filter_settings_at_their_boundaries(particles, below, valid):
    if valid:
        assert ParticleFilter(TINY, n_particles=particles, resample_below=below).update(100).cycle == 0
    else:
        with pytest.raises(ValueError, match=rf"^a particle filter needs >= 1 particle and resample_below in "
                                             rf"\[0, 1\], not {particles}, {below}$"):
            ParticleFilter(TINY, n_particles=particles, resample_below=below)


def test_the_first_passage_guards_at_their_boundaries():
    from cosim.prognostics.first_passage import expected_cycles_to_failure, first_passage_pmf

    slow = np.array([[0.99, 0.01], [0.0, 1.0]])
    assert first_passage_pmf(slow, [0, 1], tol=1e-3, max_cycles=688).shape == (2, 689)  # failed given as 0/1
    with pytest.raises(ValueError, match="within 687 cycles"):
        first_passage_pmf(slow, [0, 1], tol=1e-3, max_cycles=687)
    assert expected_cycles_to_failure(slow, [0, 1]) == pytest.approx([100.0, 0.0])
    growing = np.array([[1.2, -0.2], [0.0, 1.0]])  # not a chain: (I - Q) t = 1 solves to t = -5
    with pytest.raises(ValueError, match="^some state never reaches failure: the expected life is infinite$"):
        expected_cycles_to_failure(growing, np.array([False, True]))


def test_a_mode_switch_starts_that_modes_filter_on_every_as_seen_so_far(oracle):
    from cosim.prognostics.mode_switching import ModeSwitchingFilter

    other = true_hmm(FaultGrowth.for_mode("load-friction"), NoisyAdaptiveSpace(),
                     rho_ramp(FaultGrowth.for_mode("load-friction")))
    hmms, made = {"armature-wear": oracle, "load-friction": other}, []
    switching = ModeSwitchingFilter(lambda mode: made.append(mode) or ExactFilter(hmms[mode]))
    observed = [100, 95, 95, 90, 90, 85]
    modes = [None, "armature-wear", "armature-wear", "load-friction", "load-friction", "armature-wear"]
    assert switching.mode is None  # no mode before one is named: what the slave falls back on
    prognoses = [switching.update(value, mode) for value, mode in zip(observed, modes)]
    assert prognoses[0] is None and switching.history == observed and switching.mode == "armature-wear"
    assert made == ["armature-wear", "load-friction", "armature-wear"]  # a new filter at each change only
    for k in range(1, len(observed)):  # each as if that mode's filter had seen every AS from the first
        reference = ExactFilter(hmms[modes[k]])
        for value in observed[:k + 1]:
            expected = reference.update(value)
        assert prognoses[k].cycle == k and np.array_equal(prognoses[k].state_posterior, expected.state_posterior)

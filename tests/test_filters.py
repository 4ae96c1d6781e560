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

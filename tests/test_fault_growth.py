"""The fault-growth chain (Eq. 13-20), its exact matrix against the simulator, and the synthetic AS."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.stats import chi2

from cosim.degradation.fault_growth import FaultGrowth, GrowthState
from cosim.degradation.noisy_adaptive_space import NoisyAdaptiveSpace
from cosim.degradation.stress import EnvironmentalStress
from cosim.degradation.synthetic_life import rho_ramp, simulate_life, simulate_lives
from cosim.faults.fmea import MODES
from cosim.prognostics.first_passage import expected_cycles_to_failure


def expected_life(growth: FaultGrowth, rho) -> float:
    return float(growth.start_distribution() @ expected_cycles_to_failure(growth.transition_matrix(rho),
                                                                          growth.failed()))


def test_every_mode_has_defaults_with_the_papers_stress_exposure():
    exposed = {m.name: FaultGrowth.for_mode(m.name).walk_positions > 1 for m in MODES}
    assert exposed == {"armature-wear": False, "armature-short": False, "bearing": False, "shaft-crack": True,
                       "load-friction": True}
    assert FaultGrowth.for_mode("bearing", creep=0.01).creep == 0.01
    with pytest.raises(ValueError, match="no failure mode 'gear'.*load-friction"):
        FaultGrowth.for_mode("gear")


@pytest.mark.parametrize("mode", [m.name for m in MODES])
def test_a_life_under_the_adaptive_ramp_lasts_about_500_cycles(mode):
    growth = FaultGrowth.for_mode(mode)
    assert 450 < expected_life(growth, rho_ramp(growth)) < 550


def test_the_matrix_is_stochastic_monotone_and_absorbs_at_the_fail_limit():
    growth = FaultGrowth.for_mode("load-friction")
    matrix = growth.transition_matrix(rho_ramp(growth))
    assert np.allclose(matrix.sum(axis=1), 1.0) and matrix.min() >= 0
    ds = growth.ds_of_state()
    assert not np.any(matrix[ds[:, None] > ds[None, :]])  # never to a lower DS (Eq. 16)
    assert np.allclose(matrix[np.ix_(growth.failed(), growth.failed())].sum(axis=1), 1.0)
    assert growth.severity(0) == 0 and growth.severity(growth.fail_state) == 1.0


def test_simulated_lives_are_monotone_and_end_at_the_fail_state():
    growth, observation = FaultGrowth.for_mode("shaft-crack"), NoisyAdaptiveSpace()
    for life in simulate_lives(5, growth, observation, seed=3, rho=rho_ramp(growth)):
        assert np.all(np.diff(life.ds) >= 0) and life.ds[-1] == growth.fail_state
        assert np.all(life.ds[:-1] < growth.fail_state)
        assert life.adaptive_space[-1] == 1 and np.all(life.adaptive_space[:-1] >= 2)
        assert len(life.rho) == life.failure and life.rho[0] == 1.0


def test_a_life_depends_only_on_its_own_generator():
    growth, observation = FaultGrowth.for_mode("bearing"), NoisyAdaptiveSpace()
    two, three = (simulate_lives(n, growth, observation, seed=9, rho=1.5) for n in (2, 3))
    assert all(np.array_equal(a.ds, b.ds) for a, b in zip(two, three))


def chi_square_of_transitions(growth: FaultGrowth, rho, lives: int, seed: int) -> tuple[float, int]:
    """Counts of the simulator's joint (DS, walk) transitions against the exact matrix: statistic, dof.

    Per source state, cells whose expected count is below 5 are pooled into one."""
    walks = growth.walk_positions
    counts = np.zeros((growth.states * walks,) * 2)
    rho_of = np.broadcast_to(rho, (growth.states,))
    for life in range(lives):
        rng = np.random.default_rng([seed, life])
        state = growth.start(rng)
        while state.ds < growth.fail_state:
            after = growth.step(state, float(rho_of[state.ds]), rng)
            counts[state.ds * walks + state.walk, after.ds * walks + after.walk] += 1
            state = after
    matrix = growth.transition_matrix(rho)
    statistic, dof = 0.0, 0
    for row in np.flatnonzero(counts.sum(axis=1) >= 20):
        expected = counts[row].sum() * matrix[row]
        large = expected >= 5
        observed_cells = np.append(counts[row, large], counts[row, ~large].sum())
        expected_cells = np.append(expected[large], expected[~large].sum())
        keep = expected_cells > 0
        statistic += (((observed_cells - expected_cells) ** 2)[keep] / expected_cells[keep]).sum()
        dof += keep.sum() - 1
    assert counts[:, ~(matrix > 0).any(axis=0)].sum() == 0  # nothing lands where the matrix says never
    return statistic, dof


#: a small chain in which every branch (activation, each jump, creep, the walk's moves) is frequent, so the
#: counts have the power to see a wrong probability; the code paths are those of the defaults
BUSY = FaultGrowth(EnvironmentalStress(levels=5, bounded_weight=0.6, walk_move=0.4), beta_true=0.9,
                   beta_spread=0.2, max_jump=3, creep=0.3, states=15)


@pytest.mark.parametrize("growth, rho", [
    (BUSY, np.linspace(1.0, 1.6, 15)),
    (replace(BUSY, stress=EnvironmentalStress(levels=5)),
     1.2),
], ids=["bounded-and-unbounded", "unbounded"])
def test_empirical_transition_frequencies_match_the_exact_matrix(growth, rho):
    statistic, dof = chi_square_of_transitions(growth, rho, lives=400, seed=11)
    assert dof > 30
    assert chi2.sf(statistic, dof) > 0.01, (statistic, dof)


def test_mean_life_grows_as_rho_falls():
    growth = FaultGrowth.for_mode("armature-short")
    lives = [expected_life(growth, rho) for rho in (2.0, 1.75, 1.5, 1.25, 1.0)]
    assert np.all(np.diff(lives) > 0), lives
    observation = NoisyAdaptiveSpace()
    for rho, exact in zip((2.0, 1.5), lives[::2]):
        simulated = [life.failure for life in simulate_lives(200, growth, observation, seed=5, rho=rho)]
        assert abs(np.mean(simulated) - exact) < 3 * np.std(simulated) / np.sqrt(len(simulated))


def test_rho_below_one_is_refused():
    growth = FaultGrowth.for_mode("bearing")
    with pytest.raises(ValueError, match="rho must be >= 1"):
        growth.step(GrowthState(0, 0), 0.9, np.random.default_rng(0))
    with pytest.raises(ValueError, match="rho must be >= 1"):
        growth.transition_matrix(np.linspace(0.5, 2, growth.states))


def test_bounded_stress_walk_is_symmetric_and_stays_in_range():
    stress = EnvironmentalStress(levels=6, bounded_weight=0.5, walk_move=0.4)
    matrix = stress.walk_matrix()
    assert np.allclose(matrix, matrix.T) and np.allclose(matrix.sum(axis=1), 1.0)
    rng, walk, seen = np.random.default_rng(1), 0, set()
    for _ in range(2000):
        walk = stress.step_walk(walk, rng)
        seen.add(walk)
    assert seen == set(range(6))
    assert np.all((stress.omegas(5) > 0) & (stress.omegas(5) <= 1.0))
    with pytest.raises(ValueError, match="bounded_weight"):
        EnvironmentalStress(bounded_weight=1.5)


def test_the_noisy_adaptive_space_draws_from_its_table_and_grows_noisier():
    observation, fail_state = NoisyAdaptiveSpace(), 99
    table = observation.table(fail_state)
    assert np.allclose(table.sum(axis=1), 1.0)
    assert table[fail_state, 0] == 1.0 and np.all(table[:fail_state, 0] == 0)  # AS = 1 is the failure
    assert table[0].argmax() == 99  # healthy: AS = 100
    rng = np.random.default_rng(4)
    for ds in (0, 50, 90):
        draws = np.array([observation.sample(ds, fail_state, rng) for _ in range(4000)])
        observed = np.bincount(draws - 1, minlength=100)
        expected = 4000 * table[ds]
        cells = expected >= 5
        statistic = ((observed[cells] - expected[cells]) ** 2 / expected[cells]).sum()
        assert chi2.sf(statistic, cells.sum() - 1) > 0.01
    spread = [np.sqrt(table[ds] @ (np.arange(1, 101) - table[ds] @ np.arange(1, 101)) ** 2) for ds in (10, 50, 80)]
    assert spread[0] < spread[1] < spread[2]


def test_a_life_that_never_fails_is_stopped():
    growth = FaultGrowth.for_mode("bearing", creep=0.0, beta_true=50.0)
    with pytest.raises(ValueError, match="no failure within 100 cycles"):
        simulate_life(growth, NoisyAdaptiveSpace(), np.random.default_rng(0), 1.0, max_cycles=100)


def phi(x: float) -> float:
    """The standard normal distribution function, from the error function (not scipy's norm)."""
    return 0.5 * (1.0 + math.erf(x / math.sqrt(2.0)))


def matrix_by_hand(growth: FaultGrowth, rho: list[float]) -> np.ndarray:
    """Eq. 13-20 element by element: the walk moves (Eq. 14), the cycle's load v = rho omega (Eq. 13) with omega
    the weighted mean of the new walk's level and a uniform level (Eq. 15), activated growth jumps 1 .. max_jump
    states (Eq. 19), otherwise it creeps one state with probability C (Eq. 20); the fail state absorbs."""
    stress, fail, walks = growth.stress, growth.states - 1, growth.walk_positions
    levels = [(i + 1) / stress.levels for i in range(stress.levels)]
    w = stress.bounded_weight
    size = growth.states * walks
    matrix = np.zeros((size, size))
    for ds in range(growth.states):
        for walk in range(walks):
            for new_walk in range(walks):
                if walks == 1:
                    move = 1.0
                else:
                    up, down = min(walk + 1, walks - 1), max(walk - 1, 0)
                    move = stress.walk_move * ((new_walk == up) + (new_walk == down)) + \
                        (1 - 2 * stress.walk_move) * (new_walk == walk)
                bounded = levels[new_walk] if walks > 1 else 0.0
                omegas = [(1 - w) * level + w * bounded for level in levels]
                active = sum(phi((rho[ds] * o - growth.beta_true) / growth.beta_spread) for o in omegas) / len(omegas)
                to = {}
                if ds == fail:
                    to[fail] = 1.0
                else:
                    for jump in range(1, growth.max_jump + 1):
                        to[min(ds + jump, fail)] = to.get(min(ds + jump, fail), 0.0) + active / growth.max_jump
                    to[ds + 1] = to.get(ds + 1, 0.0) + (1 - active) * growth.creep
                    to[ds] = to.get(ds, 0.0) + (1 - active) * (1 - growth.creep)
                for new_ds, p in to.items():
                    matrix[ds * walks + walk, new_ds * walks + new_walk] += move * p
    return matrix


@pytest.mark.parametrize("growth", [
    FaultGrowth(EnvironmentalStress(levels=3, bounded_weight=0.4, walk_move=0.2), beta_true=0.9, beta_spread=0.2,
                max_jump=3, creep=0.05, states=6),
    FaultGrowth(EnvironmentalStress(levels=4), beta_true=1.2, beta_spread=0.3, max_jump=2, creep=0.1, states=5),
], ids=["bounded", "unbounded"])
def test_the_matrix_is_eq_13_to_20_computed_by_hand(growth):
    rho = [1.0 + 0.15 * ds for ds in range(growth.states)]  # a rho per DS, as the adaptive ramp gives
    assert growth.transition_matrix(rho) == pytest.approx(matrix_by_hand(growth, rho), abs=1e-12)
    assert growth.transition_matrix(1.3) == pytest.approx(matrix_by_hand(growth, [1.3] * growth.states), abs=1e-12)


def test_the_activation_probability_by_hand():
    growth = FaultGrowth(EnvironmentalStress(levels=2, bounded_weight=0.5), beta_true=0.8, beta_spread=0.25)
    # walk at level 2 (1.0): omegas 0.5 * 0.5 + 0.5 = 0.75 and 0.5 * 1 + 0.5 = 1.0
    expected = (phi((1.2 * 0.75 - 0.8) / 0.25) + phi((1.2 * 1.0 - 0.8) / 0.25)) / 2
    assert growth.activation_probability(1.2, walk=1) == pytest.approx(expected, rel=1e-12)


def test_the_joint_states_start_healthy_with_the_walk_stationary():
    growth = FaultGrowth(EnvironmentalStress(levels=3, bounded_weight=0.2), states=4)
    assert growth.start_distribution().tolist() == [1 / 3, 1 / 3, 1 / 3] + [0.0] * 9
    assert growth.ds_of_state().tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3]
    assert growth.failed().tolist() == [False] * 9 + [True] * 3
    assert growth.fail_state == 3 and growth.severity(np.array([0, 1, 3])).tolist() == [0.0, 1 / 3, 1.0]


def test_the_stress_levels_and_walk_by_hand():
    stress = EnvironmentalStress(levels=3, bounded_weight=0.25, walk_move=0.5)
    assert stress.values.tolist() == pytest.approx([1 / 3, 2 / 3, 1.0])
    assert stress.walk_matrix().tolist() == [[0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]]
    assert stress.omegas(0) == pytest.approx([0.75 / 3 + 0.25 / 3, 1.5 / 3 + 0.25 / 3, 0.75 + 0.25 / 3])
    unbounded = EnvironmentalStress(levels=2)
    assert unbounded.walk_positions == 1 and unbounded.walk_matrix().tolist() == [[1.0]]
    assert unbounded.omegas(0).tolist() == [0.5, 1.0]


@pytest.mark.parametrize("values, message", [
    ({"levels": 1}, "the stress needs at least 2 levels, not 1"),
    ({"bounded_weight": -1e-9}, "bounded_weight must lie in [0, 1], not -1e-09"),
    ({"bounded_weight": 1.0000001}, "bounded_weight must lie in [0, 1], not 1.0000001"),
    ({"walk_move": 0.0}, "walk_move must lie in (0, 0.5], not 0.0"),
    ({"walk_move": 0.5000001}, "walk_move must lie in (0, 0.5], not 0.5000001"),
])
def test_every_stress_parameter_at_its_boundary(values, message):
    with pytest.raises(ValueError) as refused:
        EnvironmentalStress(**values)
    assert str(refused.value) == message
    EnvironmentalStress(levels=2, bounded_weight=1.0, walk_move=0.5)
    EnvironmentalStress(bounded_weight=0.0, walk_move=1e-9)


@pytest.mark.parametrize("values, message", [
    ({"states": 1}, "a fault growth needs >= 2 states and max_jump >= 1, not 1, 2"),
    ({"max_jump": 0}, "a fault growth needs >= 2 states and max_jump >= 1, not 100, 0"),
    ({"creep": -1e-9}, "creep must lie in [0, 1) and beta_spread be > 0, not -1e-09, 0.15"),
    ({"creep": 1.0}, "creep must lie in [0, 1) and beta_spread be > 0, not 1.0, 0.15"),
    ({"beta_spread": 0.0}, "creep must lie in [0, 1) and beta_spread be > 0, not 0.005, 0.0"),
])
def test_every_growth_parameter_at_its_boundary(values, message):
    with pytest.raises(ValueError) as refused:
        FaultGrowth(**values)
    assert str(refused.value) == message
    FaultGrowth(states=2, max_jump=1, creep=0.0, beta_spread=1e-9)
    FaultGrowth(creep=0.999)


def test_rho_at_one_is_accepted_and_the_message_names_it():
    growth = FaultGrowth.for_mode("bearing")
    growth.step(GrowthState(0, 0), 1.0, np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"^the control factor rho must be >= 1, not 0.999$"):
        growth.transition_matrix(0.999)


def test_the_defaults_per_exposure():
    bounded, unbounded = FaultGrowth.for_mode("shaft-crack"), FaultGrowth.for_mode("armature-wear")
    assert bounded.stress.bounded_weight == 0.3 and bounded.beta_true == 1.035
    assert unbounded.stress.bounded_weight == 0.0 and unbounded.beta_true == 1.13
    assert (bounded.beta_spread, bounded.max_jump, bounded.creep, bounded.states) == (0.15, 2, 0.005, 100)


def test_the_noisy_adaptive_space_table_by_hand():
    """AS = clip(round(N(mean, sd)), 2, 100): the mass of N between a - 1/2 and a + 1/2, the tails onto 2 and
    100, with mean = 100 - 98 s^exponent and sd = noise_healthy + (noise_failed - noise_healthy) s."""
    observation, fail_state = NoisyAdaptiveSpace(exponent=2.0, noise_healthy=2.0, noise_failed=10.0), 4
    table = observation.table(fail_state)
    assert table.shape == (5, 100) and table[4].tolist() == [1.0] + [0.0] * 99
    for ds in range(fail_state):
        s = ds / fail_state
        mean, sd = 100 - 98 * s ** 2, 2.0 + 8.0 * s
        cdf = [phi((a + 0.5 - mean) / sd) for a in range(1, 101)]
        expected = [0.0, cdf[1]] + [cdf[a - 1] - cdf[a - 2] for a in range(3, 100)] + [1 - cdf[98]]
        assert table[ds] == pytest.approx(expected, abs=1e-12)
    assert [float(v) for v in observation.mean_and_sd(2, fail_state)] == [100 - 98 * 0.25, 6.0]


def test_the_noisy_adaptive_space_samples_one_only_at_failure():
    observation, rng = NoisyAdaptiveSpace(noise_healthy=50.0, noise_failed=50.0), np.random.default_rng(5)
    draws = [observation.sample(ds, 10, rng) for ds in range(10) for _ in range(50)]
    assert min(draws) == 2 and max(draws) == 100  # clipped to 2 .. 100 below the fail state
    assert observation.sample(10, 10, rng) == 1 and observation.sample(11, 10, rng) == 1


@pytest.mark.parametrize("values", [{"exponent": 0.0}, {"noise_healthy": 0.0}, {"noise_failed": 0.0}])
def test_the_noisy_adaptive_space_parameters_at_their_boundary(values):
    with pytest.raises(ValueError, match="^exponent and both noise levels must be > 0$"):
        NoisyAdaptiveSpace(**values)
    NoisyAdaptiveSpace(**{key: 1e-9 for key in values})


def test_the_rho_ramp_by_hand():
    growth = FaultGrowth(states=5)
    assert rho_ramp(growth).tolist() == pytest.approx([1.0, 1.1875, 1.375, 1.5625, 1.75])
    assert rho_ramp(growth, rho_failed=3.0).tolist() == pytest.approx([1.0, 1.5, 2.0, 2.5, 3.0])


def test_a_life_takes_rho_as_a_number_an_array_or_a_function():
    growth, observation = FaultGrowth.for_mode("bearing"), NoisyAdaptiveSpace()
    default = simulate_life(growth, observation, np.random.default_rng(3))
    assert np.array_equal(default.ds, simulate_life(growth, observation, np.random.default_rng(3), 1.0).ds)
    assert set(default.rho) == {1.0} and default.ds[-1] == growth.fail_state and default.ds[-2] < growth.fail_state
    ramp = rho_ramp(growth)
    as_array = simulate_life(growth, observation, np.random.default_rng(4), ramp)
    as_function = simulate_life(growth, observation, np.random.default_rng(4), lambda ds: ramp[ds])
    assert np.array_equal(as_array.ds, as_function.ds) and as_array.rho.tolist() == ramp[as_array.ds[:-1]].tolist()
    assert np.array_equal(simulate_lives(1, growth, observation, seed=5)[0].rho,
                          simulate_lives(1, growth, observation, seed=5, rho=1.0)[0].rho)
    with pytest.raises(ValueError, match="^no failure within 3 cycles$"):
        simulate_life(growth, observation, np.random.default_rng(3), max_cycles=3)


def test_the_activation_probability_starts_the_walk_at_its_lowest_level():
    growth = FaultGrowth(EnvironmentalStress(levels=2, bounded_weight=0.5), beta_true=0.8, beta_spread=0.25)
    assert growth.activation_probability(1.2) == growth.activation_probability(1.2, walk=0) != \
        growth.activation_probability(1.2, walk=1)

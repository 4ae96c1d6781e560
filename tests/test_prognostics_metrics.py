"""Saxena's metrics on hand-made predictions, and alpha-lambda and the prognostic horizon against NASA's progpy."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.prognostics.metrics import (RulDistribution, alpha_lambda, convergence, coverage,
                                       cumulative_relative_accuracy, log_score, phm08_score,
                                       prognostic_horizon, relative_accuracy, rul_error)

EOL = 100.0


def point(value: float) -> RulDistribution:
    return RulDistribution.from_samples([value])


def test_errors_and_relative_accuracy():
    times = np.array([0.0, 50.0, 90.0])
    predictions = [point(120), point(50), point(5)]  # true RULs 100, 50, 10
    assert rul_error(times, predictions, EOL) == pytest.approx([-20, 0, 5])
    assert relative_accuracy(times, predictions, EOL) == pytest.approx([0.8, 1.0, 0.5])
    assert cumulative_relative_accuracy(times, predictions, EOL) == pytest.approx((0.8 + 1.0 + 0.5) / 3)
    with pytest.raises(ValueError, match="before the end of life"):
        relative_accuracy(np.array([100.0]), [point(1)], EOL)


def test_a_pmf_and_its_samples_are_the_same_distribution():
    pmf = np.array([0.0, 0.25, 0.5, 0.25])
    samples = RulDistribution.from_samples([1, 2, 2, 3])
    assert RulDistribution.from_pmf(pmf).mean == samples.mean == 2.0
    assert RulDistribution.from_pmf(pmf).mass_within(1.5, 3) == samples.mass_within(1.5, 3) == 0.75


def test_alpha_lambda_judges_the_prediction_at_t_lambda_with_its_bounds_included():
    times = np.array([0.0, 40.0, 60.0])  # t_lambda = 50: the prediction at 60 (true RUL 40, bounds 32 .. 48)
    assert alpha_lambda(times, [point(0), point(0), RulDistribution.from_samples([32, 48, 60, 70])], EOL)
    assert not alpha_lambda(times, [point(0), point(0), RulDistribution.from_samples([31, 48, 60, 70])], EOL)
    assert alpha_lambda(times, [point(0), point(0), point(40)], EOL, alpha=0.01, beta=1.0)
    with pytest.raises(ValueError, match="no prediction at or after"):
        alpha_lambda(times[:2], [point(0)] * 2, EOL)


def test_prognostic_horizon_first_and_sustained():
    times = np.array([0.0, 20.0, 40.0, 60.0, 80.0])
    truth = EOL - times
    inside, outside = (lambda r: point(r)), (lambda r: point(2 * r))
    profile = [outside(truth[0]), inside(truth[1]), outside(truth[2]), inside(truth[3]), inside(truth[4])]
    assert prognostic_horizon(times, profile, EOL, sustained=False) == 80.0
    assert prognostic_horizon(times, profile, EOL) == 40.0
    assert prognostic_horizon(times, [outside(r) for r in truth], EOL) is None
    assert prognostic_horizon(times, [outside(r) for r in truth], EOL, sustained=False) is None


def test_convergence_is_the_distance_to_the_centroid():
    times = np.array([10.0, 20.0, 30.0])
    assert convergence(times, np.array([4.0, 4.0, 4.0])) == pytest.approx(np.hypot(10.0, 2.0))  # the square's centre
    # a metric that falls converges sooner: its centroid lies nearer t_P
    assert convergence(times, np.array([8.0, 1.0, 0.0])) < convergence(times, np.array([1.0, 8.0, 0.0]))


def test_phm08_score_punishes_late_predictions_more():
    assert phm08_score([90, 113, 110], [100, 100, 100]) == pytest.approx(
        np.expm1(10 / 13) + np.expm1(13 / 10) + np.expm1(1.0))
    assert phm08_score([110], [100]) > phm08_score([90], [100])


def test_coverage_counts_the_bounds_as_inside():
    assert coverage([1, 5, 0], [3, 9, 2], [3, 4, 0]) == pytest.approx(2 / 3)


def test_log_score_is_the_mean_log_probability_of_the_true_rul():
    times = np.array([0.0, 50.0])  # true RULs 100 and 50
    sharp, wide = RulDistribution.from_samples([100, 50]), RulDistribution.from_samples([50, 100, 150, 200])
    assert log_score(times, [sharp, wide], EOL) == pytest.approx((np.log(0.5) + np.log(0.25)) / 2)
    assert log_score(times, [sharp, sharp], EOL) > log_score(times, [wide, wide], EOL)
    assert log_score(times, [sharp, point(49)], EOL) == -np.inf  # the truth held impossible


def needs_progpy() -> None:
    pytest.importorskip("progpy", reason="progpy (a test dependency, pip install -e '.[test]') is not installed")


def progpy_profile(times, samples):
    from progpy.predictors import ToEPredictionProfile
    from progpy.uncertain_data import UnweightedSamples

    profile = ToEPredictionProfile()
    for t, rul in zip(times, samples):
        profile.add_prediction(t, UnweightedSamples([{"EOL": t + r} for r in rul]))
    return profile


def progpy_criterion(alpha, beta):
    return lambda tte, truth: {k: tte.percentage_in_bounds([truth[k] * (1 - alpha), truth[k] * (1 + alpha)])[k] >= beta
                               for k in truth}


def random_profiles(count):
    rng = np.random.default_rng(3)
    for _ in range(count):
        times = np.sort(rng.choice(np.arange(0.0, 95.0), 12, replace=False))
        bias, spread = rng.normal(0, 0.15), rng.uniform(0.05, 0.4)
        yield times, [(EOL - t) * (1 + bias + spread * rng.standard_normal(300)) for t in times]


def test_alpha_lambda_and_the_first_horizon_agree_with_progpy():
    needs_progpy()
    from progpy.metrics import alpha_lambda as progpy_alpha_lambda
    from progpy.metrics import prognostic_horizon as progpy_horizon

    agreed_pass, agreed_horizon = set(), set()
    for times, samples in random_profiles(40):
        ours = [RulDistribution.from_samples(s) for s in samples]
        profile = progpy_profile(times, samples)
        t_lambda = times[0] + 0.5 * (EOL - times[0])  # progpy takes t_lambda itself, not lambda
        assert alpha_lambda(times, ours, EOL) == progpy_alpha_lambda(profile, {"EOL": EOL}, t_lambda, 0.2, 0.5)["EOL"]
        theirs = progpy_horizon(profile, progpy_criterion(0.2, 0.5), {"EOL": EOL})["EOL"]
        assert prognostic_horizon(times, ours, EOL, sustained=False) == theirs
        agreed_pass.add(bool(alpha_lambda(times, ours, EOL)))
        agreed_horizon.add(theirs is None)
    assert agreed_pass == {True, False} and agreed_horizon == {True, False}  # both outcomes were compared


def test_where_the_definitions_differ_from_progpy():
    """progpy counts the mass strictly inside the alpha bounds (Saxena's bounds are closed), and its horizon is
    the first time the criterion is met, not the first after which it always is."""
    needs_progpy()
    from progpy.metrics import alpha_lambda as progpy_alpha_lambda
    from progpy.metrics import prognostic_horizon as progpy_horizon

    times = np.array([0.0, 50.0])  # at t = 50 the true RUL is 50, the bounds 40 .. 60
    samples = [np.array([100.0]), np.array([40.0, 60.0, 80.0, 90.0])]  # half of the mass on the bounds
    ours = [RulDistribution.from_samples(s) for s in samples]
    assert alpha_lambda(times, ours, EOL)
    assert not progpy_alpha_lambda(progpy_profile(times, samples), {"EOL": EOL}, 50.0, 0.2, 0.5)["EOL"]

    times = np.array([0.0, 20.0, 40.0])
    samples = [np.full(10, EOL), np.full(10, 2 * (EOL - 20)), np.full(10, EOL - 40)]  # in, out, in again
    ours = [RulDistribution.from_samples(s) for s in samples]
    assert progpy_horizon(progpy_profile(times, samples), progpy_criterion(0.2, 0.5), {"EOL": EOL})["EOL"] == 100
    assert prognostic_horizon(times, ours, EOL, sustained=False) == 100
    assert prognostic_horizon(times, ours, EOL) == 60


def test_convergence_of_a_step_by_hand():
    """Rectangles 10 x 2 and 20 x 1 from t_P = 5: centroid x = (10 * 20 + 25 * 20) / 40 = 17.5, y = (1 * 20 +
    0.5 * 20) / 40 = 0.75, so the distance is hypot(12.5, 0.75)."""
    assert convergence(np.array([5.0, 15.0, 35.0]), np.array([2.0, 1.0, 7.0])) == pytest.approx(np.hypot(12.5, 0.75))


def test_a_pmf_is_normalized_and_its_bounds_are_closed():
    rul = RulDistribution.from_pmf(np.array([1.0, 1.0, 2.0]))
    assert rul.values.tolist() == [0, 1, 2] and rul.probabilities.tolist() == [0.25, 0.25, 0.5]
    assert rul.mass_within(1, 2) == 0.75 and rul.mass_within(0.5, 1.5) == 0.25 and rul.mass_within(3, 9) == 0.0


def test_alpha_lambda_takes_lambda_and_names_t_lambda():
    times = np.array([0.0, 20.0, 80.0])  # lambda 0.2: t_lambda = 20, the prediction at 20 (true RUL 80)
    predictions = [point(0), point(80), point(0)]
    assert alpha_lambda(times, predictions, EOL, lam=0.2) and not alpha_lambda(times, predictions, EOL, lam=0.21)
    assert alpha_lambda(times, [point(0), point(64), point(0)], EOL, lam=0.2)  # 80 (1 - 0.2), included
    assert not alpha_lambda(times, [point(0), point(63.9), point(0)], EOL, lam=0.2)
    with pytest.raises(ValueError, match=r"^no prediction at or after t_lambda = 90.0$"):
        alpha_lambda(times, predictions, EOL, lam=0.9)


def test_the_horizon_when_every_prediction_meets_the_criterion():
    times = np.array([10.0, 50.0])
    assert prognostic_horizon(times, [point(90), point(50)], EOL) == 90.0
    assert prognostic_horizon(times, [point(90), point(50)], EOL, sustained=False) == 90.0
    assert prognostic_horizon(times, [point(90), point(100)], EOL) is None  # the last one fails


def test_relative_accuracy_at_the_end_of_life_is_refused():
    with pytest.raises(ValueError, match="^relative accuracy needs prediction times before the end of life$"):
        relative_accuracy(np.array([10.0, 100.0]), [point(90), point(0)], EOL)
    assert relative_accuracy(np.array([99.0]), [point(1)], EOL) == pytest.approx([1.0])


def test_phm08_at_zero_and_coverage_on_its_bounds():
    assert phm08_score([100, 100 - 13, 100 + 10], [100, 100, 100]) == pytest.approx(2 * np.expm1(1.0))
    assert coverage([1, 1], [3, 3], [1, 3]) == 1.0 and coverage([1, 1], [3, 3], [0.999, 3.001]) == 0.0

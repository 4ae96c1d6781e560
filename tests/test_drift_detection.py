"""The drift detector (Page's CUSUM over windows of N R^2 of the a-priori errors on the regressors) and the
covariance resetting it triggers: a small change the error power does not show is found, a steady plant
leaves it quiet."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2, kstest

from cosim.identification.drift_detection import DriftDetector
from cosim.identification.recursive import RLS
from tests.test_identification import B, N, ORDER, input_gain_step

PARAMETERS = 4


def windows(detector: DriftDetector, errors: np.ndarray, psis: np.ndarray) -> list[tuple[float, float, bool]]:
    """(statistic, S, flag) at the end of every window."""
    ends = []
    for k, (error, psi) in enumerate(zip(errors, psis)):
        flag = detector(error, psi)
        if (k + 1) % detector.window == 0:
            ends.append((detector.statistic, detector.sum, flag))
    return ends


def test_the_statistic_is_n_times_the_uncentred_r_squared_of_the_errors_regressed_on_the_regressors():
    rng = np.random.default_rng(1)
    psis = rng.standard_normal((50, PARAMETERS)) + 3.0  # not centred: the uncentred R^2 is the one
    errors = psis @ np.array([0.3, -0.2, 0.1, 0.0]) + rng.standard_normal(50)
    detector = DriftDetector(PARAMETERS, threshold=1e9, window=50)
    windows(detector, errors, psis)
    fitted = psis @ np.linalg.lstsq(psis, errors, rcond=None)[0]
    assert detector.statistic == pytest.approx(50 * (fitted @ fitted) / (errors @ errors), rel=1e-9)
    quiet = DriftDetector(PARAMETERS, threshold=1e9, window=50)
    windows(quiet, 1e-3 * errors, psis)  # an error power below 1: the statistic is free of the noise level
    assert quiet.statistic == pytest.approx(detector.statistic, rel=1e-9)


def test_each_window_is_regressed_on_its_own_samples_only():
    rng = np.random.default_rng(4)
    psis = rng.standard_normal((100, PARAMETERS)) + 3.0
    errors = np.concatenate([5.0 * psis[:50, 0], psis[50:] @ [0.0, 0.2, 0.0, 0.1] + rng.standard_normal(50)])
    detector = DriftDetector(PARAMETERS, threshold=1e9, window=50)
    windows(detector, errors, psis)
    second, tail = errors[50:], psis[50:]
    fitted = tail @ np.linalg.lstsq(tail, second, rcond=None)[0]
    assert detector.statistic == pytest.approx(50 * (fitted @ fitted) / (second @ second), rel=1e-9)


def test_a_window_without_error_power_gives_a_statistic_of_zero():
    """An estimate that fits the samples exactly (errors all zero): N R^2 is 0/0, taken as 0 (no drift seen);
    before its first window a detector reports 0 too."""
    detector = DriftDetector(PARAMETERS, threshold=1.0, window=10)
    assert (detector.statistic, detector.sum) == (0.0, 0.0)
    psis = np.random.default_rng(5).standard_normal((30, PARAMETERS))
    assert windows(detector, np.zeros(30), psis) == [(0.0, 0.0, False)] * 3


def test_a_sum_equal_to_the_threshold_does_not_flag():
    """The CUSUM flags when S exceeds the threshold; S exactly at it (taken from a first detector on the same
    samples) is no change yet."""
    rng = np.random.default_rng(6)
    psis = rng.standard_normal((300, PARAMETERS))
    errors = rng.standard_normal(300) + psis @ [0.8, 0.0, 0.0, 0.0]
    reached = windows(DriftDetector(PARAMETERS, threshold=1e9, window=100), errors, psis)[-1][1]
    assert reached > 0
    assert not any(flag for _, _, flag in windows(DriftDetector(PARAMETERS, reached, window=100), errors, psis))
    assert windows(DriftDetector(PARAMETERS, 0.999999 * reached, window=100), errors, psis)[-1][2]


def test_the_estimator_passes_its_drift_window_and_the_defaults_are_the_slaves():
    from cosim.slaves.identification import ArxIdentification

    declared = next(p.default for p in ArxIdentification.PARAMETERS if p.name == "drift_window")
    assert DriftDetector(PARAMETERS, 1.0).window == RLS(ORDER, reset_on_drift=1.0).drift.window == declared == 100
    assert RLS(ORDER, reset_on_drift=1.0, drift_window=50).drift.window == 50
    assert RLS(ORDER).drift is None


def test_errors_uncorrelated_with_the_regressors_give_a_chi_square_statistic_of_n_degrees():
    rng = np.random.default_rng(2)
    size, window = 400, 100
    psis = rng.standard_normal((size * window, PARAMETERS)) * [1.0, 5.0, 0.2, 30.0]
    errors = 7.0 * rng.standard_normal(size * window)  # any noise level
    statistics = [s for s, _, _ in windows(DriftDetector(PARAMETERS, threshold=1e9, window=window), errors, psis)]
    assert kstest(statistics, chi2(PARAMETERS).cdf).pvalue > 0.05
    assert np.mean(statistics) == pytest.approx(PARAMETERS, rel=0.1)


def test_the_cusum_sums_what_exceeds_twice_n_from_the_second_window_and_flags_above_the_threshold():
    rng = np.random.default_rng(3)
    psis = rng.standard_normal((3000, PARAMETERS))
    errors = rng.standard_normal(3000) + np.where(np.arange(3000) >= 1500, psis @ [0.6, 0.0, 0.0, 0.0], 0.0)
    detector = DriftDetector(PARAMETERS, threshold=12.0, window=100)
    assert detector.reference == 2 * PARAMETERS
    expected, converging, flags = 0.0, True, 0
    for statistic, total, flag in windows(detector, errors, psis):
        if converging:
            converging, reached, should = False, 0.0, False
        else:
            reached = max(0.0, expected + statistic - 2 * PARAMETERS)
            should = reached > 12.0
        assert flag == should
        expected, converging = (0.0, True) if should else (reached, False)
        assert total == pytest.approx(expected)
        flags += flag
    assert flags >= 5  # the change is found, and found again after each restart while it lasts


@pytest.mark.parametrize("threshold, window", [(0.0, 100), (-1.0, 100), (1.0, PARAMETERS)])
def test_drift_detection_options_are_checked(threshold, window):
    with pytest.raises(ValueError, match=r"^drift detection needs a positive threshold and a window of more than 4 "):
        DriftDetector(PARAMETERS, threshold, window)
    assert DriftDetector(PARAMETERS, 1e-9, PARAMETERS + 1).window == PARAMETERS + 1


def test_covariance_resetting_on_drift_follows_a_change_the_error_power_does_not_show():
    """B grows by 8 % at mid-run: the error power rises less than twofold, below the threefold rise that
    `reset_on_change` waits for, and with forgetting 0.999 the estimate is still a blend 1000 samples later
    (more than 30 % of the change left); the drift test resets the gain at the end of the first window after
    the change and the estimate has converged (less than 20 % left). On the steady plant it never flags."""
    u, y = input_gain_step(1.08, 0.1, seed=6)
    change = np.linalg.norm(0.08 * B)
    power = RLS(ORDER, lambda1=0.999, reset_on_change=3.0)
    drift = RLS(ORDER, lambda1=0.999, reset_on_change=3.0, reset_on_drift=20.0, drift_window=100)
    resets_at = []
    for k in range(N // 2 + 1000):
        power.update(u[k], y[k])
        before = drift.resets
        drift.update(u[k], y[k])
        if drift.resets > before:
            resets_at.append(k)
    assert power.resets == 0 and np.linalg.norm(power.theta[4:] - 1.08 * B) > 0.3 * change
    assert len(resets_at) == 1 and N // 2 <= resets_at[0] < N // 2 + 100 + ORDER.lags
    assert np.linalg.norm(drift.theta[4:] - 1.08 * B) < 0.2 * change
    steady = RLS(ORDER, lambda1=0.999, reset_on_change=3.0, reset_on_drift=20.0, drift_window=100)
    for k in range(N // 2):
        steady.update(u[k], y[k])
    assert steady.resets == 0

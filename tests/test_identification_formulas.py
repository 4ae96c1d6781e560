"""The identification's formulas against independent computations on small data (issue 17): the recursive
estimators against batch least squares, the order scan against Eq. 4/5 and the F-test, the validation
statistics on residuals with known answers, and every validated parameter at its boundary."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.stats
from scipy.signal import lfilter

from cosim.identification.arx import ArxModel, ArxOrder, regressors
from cosim.identification.change_detection import ChangeDetector
from cosim.identification.model_pool import run_pool
from cosim.identification.order_selection import least_squares, output_error, scan_orders
from cosim.identification.recursive import ESTIMATORS, IVAM, OEAC, OEFC, RLS
from cosim.identification.validation import (QUANTILE_97, Validation, uncorrelation, validate, whiteness,
                                             zero_crossings)

ORDER = ArxOrder(2, 2, 1)
PLANT_A, PLANT_B = np.array([-1.2, 0.5]), np.array([0.5, 0.2])


def plant_data(n: int = 300, noise: float = 0.1, seed: int = 0):
    """y = q^-1 B/A u + noise, u white: a small stable plant of ORDER."""
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(n)
    return u, lfilter(np.r_[0.0, 0.0, PLANT_B], np.r_[1.0, PLANT_A], u) + noise * rng.standard_normal(n)


def psi_of(u, y, t):
    """psi(t-1) of ORDER written out: [-y(t-1), -y(t-2), u(t-2), u(t-3)]."""
    return np.array([-y[t - 1], -y[t - 2], u[t - 2], u[t - 3]])


@pytest.mark.parametrize("lambda1, lambda0", [(1.0, 1.0), (0.95, 1.0), (0.9, 0.99)])
def test_rls_is_batch_least_squares_its_gain_the_inverse_of_the_weighted_information(lambda1, lambda0):
    """F(t)^-1 = lambda1(t) F(t-1)^-1 + psi psi^T (Eq. 7): the exponentially weighted information matrix,
    with lambda1(t) following lambda0; theta steps by (F(t-1)^-1 + psi psi^T)^-1 psi eps0 (Landau's PAA, the
    a-priori gain), which is batch least squares regularized by F(0)^-1 when nothing is forgotten."""
    u, y = plant_data()
    f0 = 100.0
    estimator = RLS(ORDER, lambda1=lambda1, lambda0=lambda0, f0=f0)
    information, weighted, theta, forgetting = np.eye(4) / f0, np.zeros(4), np.zeros(4), lambda1
    for t in range(len(y)):
        got = estimator.update(u[t], y[t]).copy()
        if t < ORDER.lags:
            assert np.array_equal(got, np.zeros(4))
            continue
        psi = psi_of(u, y, t)
        theta = theta + np.linalg.solve(information + np.outer(psi, psi), psi) * (y[t] - theta @ psi)
        information = forgetting * information + np.outer(psi, psi)
        weighted = forgetting * weighted + psi * y[t]
        forgetting = lambda0 * forgetting + 1.0 - lambda0
        assert got == pytest.approx(theta, abs=1e-9)
    assert np.linalg.inv(estimator.F) == pytest.approx(information, rel=1e-9)
    assert estimator.lambda1 == pytest.approx(forgetting, rel=1e-12) and estimator.samples == len(y)
    if lambda1 == 1.0:
        assert theta == pytest.approx(np.linalg.solve(information, weighted), abs=1e-10)
        batch, *_ = np.linalg.lstsq(np.array([psi_of(u, y, t) for t in range(3, len(y))]), y[3:], rcond=None)
        assert theta == pytest.approx(batch, abs=1e-3)  # the regularization 1/f0 is all that is left
    assert np.linalg.norm(estimator.theta - np.r_[PLANT_A, PLANT_B]) < 0.1
    assert estimator.model.a == pytest.approx(estimator.theta[:2]) and estimator.model.d == 1


def test_the_start_up_is_rls_and_each_method_then_takes_its_own_step():
    u, y = plant_data(n=80)
    startup = 30
    reference = RLS(ORDER, f0=50.0)
    methods = {name: ESTIMATORS[name](ORDER, f0=50.0, startup=startup) for name in ("IVAM", "OEFC", "OEAC")}
    for t in range(startup):
        expected = reference.update(u[t], y[t])
        for estimator in methods.values():
            assert np.array_equal(estimator.update(u[t], y[t]), expected)
    theta = expected.copy()
    for estimator in methods.values():  # their own gain restarts at f0 I
        assert estimator._started and estimator.samples == startup
        assert np.array_equal(estimator.F, 50.0 * np.eye(len(estimator.F)))
    assert len(methods["OEAC"].F) == 6
    # one step of each, written out from its observation vector (the histories hold measured outputs)
    t, f = startup, 50.0 * np.eye(4)
    psi = psi_of(u, y, t)
    phi = np.array([-y[t - 1], -y[t - 2], u[t - 2], u[t - 3]])
    eps0 = y[t] - theta @ psi
    iv = methods["IVAM"].update(u[t], y[t])
    assert iv == pytest.approx(theta + f @ phi * eps0 / (1 + psi @ f @ phi), rel=1e-10)
    oefc = methods["OEFC"].update(u[t], y[t])  # the errors of the start-up are zero: nu0 = eps0
    assert oefc == pytest.approx(theta + f @ phi * eps0 / (1 + phi @ f @ phi), rel=1e-10)
    assert methods["OEFC"].compensator == pytest.approx(theta[:2])
    oeac = methods["OEAC"].update(u[t], y[t])
    extended_f = np.zeros((6, 6))
    extended_f[:4, :4], extended_f[4:, 4:] = f, f[:2, :2]
    phi_e = np.r_[phi, 0.0, 0.0]
    step = extended_f @ phi_e * (y[t] - np.r_[theta, theta[:2]] @ phi_e) / (1 + phi_e @ extended_f @ phi_e)
    assert oeac == pytest.approx(theta + step[:4], rel=1e-10)
    assert methods["OEAC"].compensator == pytest.approx(theta[:2] + step[4:])
    assert methods["OEAC"]._yhat[0] == pytest.approx(oeac @ phi)
    assert methods["OEAC"]._errors[0] == pytest.approx(y[t] - oeac @ phi)
    assert methods["IVAM"]._y_iv[0] == pytest.approx(iv @ phi)
    # the second step: the a posteriori predictions and output errors of the first now enter
    s = t + 1
    for name, first, gain, c in (("OEFC", oefc, f, theta[:2]), ("OEAC", oeac, extended_f, theta[:2] + step[4:])):
        yhat, errors = np.array([first @ phi, y[t - 1]]), np.array([y[t] - first @ phi, 0.0])
        phi2 = np.array([-yhat[0], -yhat[1], u[s - 2], u[s - 3]])
        if name == "OEFC":
            gain = gain - np.outer(gain @ phi, phi @ gain) / (1 + phi @ gain @ phi)
            expected = first + gain @ phi2 * (y[s] - first @ phi2 + c @ errors) / (1 + phi2 @ gain @ phi2)
        else:
            gain = gain - np.outer(gain @ phi_e, phi_e @ gain) / (1 + phi_e @ gain @ phi_e)
            phi_e2 = np.r_[phi2, -errors]
            expected = (np.r_[first, c] + gain @ phi_e2 * (y[s] - np.r_[first, c] @ phi_e2) /
                        (1 + phi_e2 @ gain @ phi_e2))[:4]
        assert methods[name].update(u[s], y[s]) == pytest.approx(expected, rel=1e-9), name


def test_the_default_start_up_is_twelve_times_the_larger_lag():
    assert IVAM(ORDER).startup == 12 * max(2 + 1, 2 + 1)
    assert OEFC(ArxOrder(4, 1, 0)).startup == 12 * 5 and OEAC(ArxOrder(1, 3, 2)).startup == 12 * 5


def test_the_output_error_methods_converge_to_the_plant():
    u, y = plant_data(n=3000, noise=0.05, seed=2)
    for name in ("IVAM", "OEFC", "OEAC"):
        estimator = ESTIMATORS[name](ORDER)
        for t in range(len(y)):
            estimator.update(u[t], y[t])
        assert np.linalg.norm(estimator.theta - np.r_[PLANT_A, PLANT_B]) < 0.05, name


def test_an_idle_input_holds_the_estimate_and_its_gain():
    u, y = plant_data(n=60)
    u[30:45] = 0.0  # the regressor's inputs u(t-2), u(t-3) are zero for t = 33 .. 46
    estimator = RLS(ORDER, lambda1=0.9, hold_when_idle=True)
    held = []
    for t in range(len(y)):
        before = estimator.F.copy()
        estimator.update(u[t], y[t])
        held.append(np.array_equal(before, estimator.F))
    assert [t for t in range(3, 60) if held[t]] == list(range(33, 47))
    assert RLS(ORDER, hold_when_idle=False)._idle() is False


def test_an_outlier_is_judged_by_its_normalized_a_priori_error_then_held_then_always_taken():
    estimator = RLS(ORDER, f0=3.0, outlier=5.0, outlier_hold=3)
    quiet, along = np.zeros(4), np.array([1.0, 0.0, 0.0, 0.0])  # spreads sqrt(1 + 0) and sqrt(1 + 3)
    assert not estimator._outlying(5.0, quiet) and estimator._outlying(5.001, quiet)
    answers = [estimator._outlying(100.0, quiet) for _ in range(6)]
    assert answers == [True, True, False, False, False, True]  # held 3 (with the first), taken 3, judged
    fresh = RLS(ORDER, f0=3.0, outlier=5.0, outlier_hold=3)
    assert not fresh._outlying(10.0, along) and fresh._outlying(10.001, along)
    never = RLS(ORDER, outlier=None, outlier_hold=1)
    assert not any(never._outlying(1e9, quiet) for _ in range(5))


def test_a_held_outlier_leaves_theta_and_f_and_the_forgetting_alone():
    u, y = plant_data(n=60, noise=0.0)
    estimator = RLS(ORDER, lambda1=0.9, lambda0=0.9, outlier=4.0, outlier_hold=2)
    for t in range(40):
        estimator.update(u[t], y[t])
    theta, f, forgetting = estimator.theta.copy(), estimator.F.copy(), estimator.lambda1
    estimator.update(u[40], y[40] + 1e3)
    assert np.array_equal(estimator.theta, theta) and np.array_equal(estimator.F, f)
    assert estimator.lambda1 == forgetting and estimator.samples == 41


def test_a_change_resets_the_gain_to_its_start():
    u, y = plant_data(n=400, noise=0.01)
    y[300:] += 3 * lfilter(np.r_[0.0, 0.0, PLANT_B], np.r_[1.0, PLANT_A], u)[300:]
    estimator = RLS(ORDER, lambda1=0.99, f0=7.0, reset_on_change=4.0)
    estimator.change = ChangeDetector(4.0, short=5, long=50)
    for t in range(len(y)):
        estimator.update(u[t], y[t])
        if estimator.resets:
            break
    assert estimator.resets == 1 and 300 <= t < 320
    psi = psi_of(u, y, t)
    reset_then_adapted = (7.0 * np.eye(4) - np.outer(7.0 * psi, 7.0 * psi) / (0.99 + 7.0 * psi @ psi)) / 0.99
    assert estimator.F == pytest.approx(reset_then_adapted, rel=1e-6)
    always = RLS(ORDER)
    always.change = lambda error: True  # a detector that flags every sample: every sample resets
    for t in range(10):
        always.update(u[t], y[t])
    assert always.resets == 10 - ORDER.lags


@pytest.mark.parametrize("options, message", [
    ({"lambda1": 0.0}, "forgetting factors"), ({"lambda1": 1.0 + 1e-12}, "forgetting factors"),
    ({"lambda0": 0.0}, "forgetting factors"), ({"lambda0": 1.0 + 1e-12}, "forgetting factors"),
    ({"outlier": 0.0}, "outlier threshold"), ({"outlier_hold": 0}, "outlier_hold at least 1"),
])
def test_estimator_options_are_checked_at_their_boundaries(options, message):
    with pytest.raises(ValueError, match=message) as error:
        RLS(ORDER, **options)
    assert str(error.value) in ("forgetting factors lambda1 and lambda0 must lie in (0, 1]",
                                "the outlier threshold must be positive and outlier_hold at least 1 sample")


def test_estimator_options_just_inside_their_boundaries_are_taken():
    default = RLS(ORDER)
    assert (default.hold_when_idle, default.outlier, default.outlier_hold, default.change) == (False, None, 40, None)
    detecting = RLS(ORDER, reset_on_change=3.0)
    assert isinstance(detecting.change, ChangeDetector) and detecting.change.ratio == 3.0
    estimator = RLS(ORDER, lambda1=1.0, lambda0=1e-9, outlier=1e-9, outlier_hold=1)
    assert (estimator.lambda1, estimator.lambda0, estimator.outlier, estimator.outlier_hold) == (1.0, 1e-9, 1e-9, 1)
    assert RLS(ORDER, lambda1=1e-9, lambda0=1.0).lambda1 == 1e-9
    assert estimator.F == pytest.approx(1000.0 * np.eye(4)) and estimator.dt == 1 / 200 and estimator.resets == 0


@pytest.mark.parametrize("ratio, short, long, fine", [
    (1.0, 20, 500, False), (1.0 + 1e-9, 20, 500, True), (2.0, 0, 500, False), (2.0, 1, 500, True),
    (2.0, 500, 500, False), (2.0, 499, 500, True)])
def test_change_detection_options_at_their_boundaries(ratio, short, long, fine):
    if fine:
        detector = ChangeDetector(ratio, short, long)
        assert (detector.ratio, detector.short, detector.long) == (ratio, short, long)
    else:
        with pytest.raises(ValueError, match=r"^change detection needs a ratio above 1 and 1 <= short < long samples$"):
            ChangeDetector(ratio, short, long)


def test_change_detection_flags_a_rise_strictly_above_the_ratio():
    """Three zero errors, then 1: the short mean is 1/2, the long one 1/4, exactly twice."""
    at, above = ChangeDetector(2.0, short=2, long=4), ChangeDetector(2.0 - 1e-9, short=2, long=4)
    assert [at(e) for e in (0.0, 0.0, 0.0, 1.0)] == [False] * 4
    assert [above(e) for e in (0.0, 0.0, 0.0, 1.0)] == [False, False, False, True]
    default = ChangeDetector(2.0)
    assert (default.short, default.long, default._quiet) == (20, 500, 500)


def test_change_detection_means_and_its_quiet_time():
    detector = ChangeDetector(1.5, short=2, long=4)
    flags = [detector(e) for e in (1.0, 1.0, 1.0)]
    assert flags == [False] * 3 and detector._quiet == 1
    # fast: 0.5, 0.75, 0.875; slow: 0.25, 0.4375, 0.578125 (exponential means of 1)
    assert detector._fast == pytest.approx(0.875) and detector._slow == pytest.approx(0.578125)
    assert detector(10.0)  # fast 50.4375 > 1.5 * slow 25.43 once the long mean has warmed up (4 samples)
    assert detector._slow == detector._fast == pytest.approx(50.4375) and detector._quiet == 4
    assert [detector(1e4) for _ in range(3)] == [False] * 3  # fast > 1.5 slow again, but within `long`
    assert detector._fast > 1.5 * detector._slow and detector._quiet == 1


def test_the_arx_order_checks_and_counts():
    with pytest.raises(ValueError, match=r"need na >= 0, nb >= 1, d >= 0 \(got -1, 1, 0\)"):
        ArxOrder(-1, 1)
    with pytest.raises(ValueError, match=r"\(got 0, 0, 0\)"):
        ArxOrder(0, 0)
    with pytest.raises(ValueError, match=r"\(got 0, 1, -1\)"):
        ArxOrder(0, 1, -1)
    assert ArxOrder(0, 1).lags == 1 and ArxOrder(3, 1, 1).lags == 3 and ArxOrder(1, 2, 2).lags == 4
    assert ArxOrder(3, 2, 5).n_parameters == 5


def test_regressors_and_predictions_are_eq_3_written_out():
    u, y = plant_data(n=20)
    phi, target = regressors(u, y, ORDER)
    assert np.array_equal(phi, np.array([psi_of(u, y, t) for t in range(3, 20)])) and np.array_equal(target, y[3:])
    model = ArxModel(PLANT_A, PLANT_B, d=1)
    prediction = model.predict(u, y)
    assert np.array_equal(prediction[:3], y[:3])
    assert prediction[3:] == pytest.approx(phi @ np.r_[PLANT_A, PLANT_B])
    counts = np.round(10 * y).astype(int)  # integer outputs (ADC counts): the predictions stay real numbers
    assert model.predict(u, counts)[3:] == pytest.approx(regressors(u, counts, ORDER)[0] @ np.r_[PLANT_A, PLANT_B])
    simulated = model.simulate(u, 2.0)
    by_hand = np.zeros(20)
    for t in range(20):
        by_hand[t] = sum(-a * by_hand[t - i] for i, a in enumerate(PLANT_A, 1) if t - i >= 0) + \
            sum(b * u[t - 1 - j] for j, b in enumerate(PLANT_B, 1) if t - 1 - j >= 0)
    assert simulated == pytest.approx(2.0 + by_hand)


def test_the_model_views_of_theta():
    model = ArxModel.from_theta(np.array([-1.5, 0.5, 0.3, 0.1, 99.0]), ArxOrder(2, 2, 3), dt=0.01)
    assert list(model.a) == [-1.5, 0.5] and list(model.b) == [0.3, 0.1] and model.d == 3 and model.dt == 0.01
    assert model.order == ArxOrder(2, 2, 3) and list(model.theta) == [-1.5, 0.5, 0.3, 0.1]
    assert model.integrator_gain() == pytest.approx(0.4 / (1.5 - 2 * 0.5))  # -(sum i a_i) = 0.5
    assert np.isnan(ArxModel(np.array([-1.0, 0.5]) * 0 + np.array([2.0, -1.0]), np.array([1.0])).integrator_gain())
    assert str(ArxModel(np.array([-0.5, 0.25]), np.array([2.0, 1e-7]), d=2)) == \
        "A = 1 -0.5 z^-1 +0.25 z^-2;  B = +2 z^-1 +1e-07 z^-2;  d = 2"
    assert list(ArxModel(np.array([]), np.array([0.0, 2.0, 1.0])).zeros()) == [-0.5]
    assert sorted(ArxModel(np.array([]), np.array([2.0, 1.0, 0.0])).zeros().real) == [-0.5, 0.0]
    lagging = ArxModel(np.array([-0.5, 0.06]), np.array([2.0]), dt=0.1).transfer_function()  # na > nb + d
    assert lagging.num[0][0] == pytest.approx([2.0, 0.0]) and lagging.den[0][0] == pytest.approx([1.0, -0.5, 0.06])
    assert len(ArxModel(np.array([]), np.array([3.0])).zeros()) == 0
    assert len(ArxModel(np.array([]), np.array([3.0])).poles()) == 0
    assert ArxModel(np.array([]), np.array([3.0])).with_integrator().b == pytest.approx([3.0])
    tf = ArxModel(np.array([-0.5]), np.array([2.0]), d=1, dt=0.1).transfer_function()
    assert tf.dt == 0.1 and tf.num[0][0] == pytest.approx([2.0]) and tf.den[0][0] == pytest.approx([1.0, -0.5, 0.0])
    zero = ArxModel(np.array([-0.5]), np.array([0.0])).transfer_function()
    assert zero.num[0][0] == pytest.approx([0.0])


def test_least_squares_residuals_and_the_output_error_fit_of_a_noise_free_plant():
    u, y = plant_data(n=400, noise=0.0)
    model, residuals = least_squares(u, y, ORDER)
    assert model.theta == pytest.approx(np.r_[PLANT_A, PLANT_B], abs=1e-10) and len(residuals) == 397
    fitted, errors = output_error(u, y + 3.0, ORDER)  # an offset is taken up by the level
    assert fitted.theta == pytest.approx(np.r_[PLANT_A, PLANT_B], abs=1e-6)
    assert len(errors) == 400 - 3 and np.max(np.abs(errors)) < 1e-6
    _, later = output_error(u, y, ORDER, skip=50)
    assert len(later) == 350


def test_the_order_scan_is_eq_4_and_5_and_the_f_test_on_the_same_samples():
    u, y = plant_data(n=600, noise=0.05, seed=3)
    scan = scan_orders(u, y, orders=[3, 1, 2], d=1, alpha=0.05, transient=10)
    n = 600 - 10
    assert list(scan.table["order"]) == [1, 2, 3] and scan.alpha == 0.05
    for row in scan.table.itertuples():
        order = row.order
        phi = np.column_stack([-y[10 - i: 600 - i] for i in range(1, order + 1)] +
                              [u[10 - 1 - j: 600 - 1 - j] for j in range(1, order + 1)])
        theta, *_ = np.linalg.lstsq(phi, y[10:], rcond=None)
        variance = np.mean((y[10:] - phi @ theta) ** 2)
        p = 2 * order
        assert row.parameters == p and row.variance == pytest.approx(variance, rel=1e-9)
        assert row.AIC == pytest.approx(np.log(variance) + 2 * p / n, rel=1e-9)
        assert row.FPE == pytest.approx(variance * (1 + p / n), rel=1e-9)
        assert row.BIC == pytest.approx(n * np.log(variance) + p * np.log(n), rel=1e-9)
    v, p = scan.table["output_error_variance"].to_numpy(), scan.table["parameters"].to_numpy()
    for i in range(2):
        f = (v[i] - v[i + 1]) / (p[i + 1] - p[i]) / (v[i + 1] / (n - p[i + 1]))
        assert scan.table["F"].iloc[i] == pytest.approx(f, rel=1e-9)
        assert scan.table["p_value"].iloc[i] == pytest.approx(scipy.stats.f.sf(f, 2, n - p[i + 1]), rel=1e-9)
    assert np.isnan(scan.table["F"].iloc[2]) and np.isnan(scan.table["p_value"].iloc[2])
    assert scan.table["output_error_variance"].iloc[1] == pytest.approx(0.05 ** 2, rel=0.2)  # the noise floor
    assert scan.chosen == 2  # order 2 is the plant's: 1 -> 2 significant, 2 -> 3 not
    assert scan.table["p_value"].iloc[0] < 0.05 < scan.table["p_value"].iloc[1]
    row = scan.table.iloc[1]
    best_fpe = int(scan.table["order"].iloc[int(np.argmin(scan.table["FPE"]))])
    assert scan.explain() == (
        f"the output-error variance stops falling at order 2 ({row['output_error_variance']:.5g}; going to 3: "
        f"F = {row['F']:.3g}, p = {row['p_value']:.3g} > 0.05); the equation-error FPE is lowest at order "
        f"{best_fpe}, the top of the scan or near it")


def test_the_scan_judges_every_order_after_the_transient_and_the_lags_of_its_top_order():
    u, y = plant_data(n=400, noise=0.05, seed=7)
    y = y + 3.0 * 0.8 ** np.arange(400)  # the plant was not at rest: the model from rest cannot follow that
    judged = scan_orders(u, y, orders=[2], d=1, transient=30).table.iloc[0]
    assert judged["output_error_variance"] < 1.5 * 0.05 ** 2
    default = scan_orders(u, y, orders=[1], d=1).table.iloc[0]  # transient 50
    phi = np.column_stack([-y[49:399], u[48:398]])
    theta, *_ = np.linalg.lstsq(phi, y[50:], rcond=None)
    assert default["variance"] == pytest.approx(np.mean((y[50:] - phi @ theta) ** 2), rel=1e-9)
    deep = scan_orders(u, y, orders=[1, 2], d=4, transient=2).table  # its top needs 2 + 4 lags
    assert deep["AIC"].iloc[0] == pytest.approx(np.log(deep["variance"].iloc[0]) + 2 * 2 / (400 - 6), rel=1e-12)


def test_an_order_scan_that_keeps_falling_chooses_its_top_and_says_so():
    u, y = plant_data(n=400, noise=0.01, seed=4)
    scan = scan_orders(u, y, orders=[1], d=1, transient=5)
    assert scan.chosen == 1 and "the scan's top, the data ask for more" in scan.explain()
    for orders, alpha in (([0, 1], 0.01), ([], 0.01), ([1], 0.0), ([1], 1.0)):
        with pytest.raises(ValueError, match=r"^the scan needs orders from 1 on and a significance level between 0 "
                                             r"and 1$"):
            scan_orders(u, y, orders=orders, alpha=alpha)


def test_whiteness_and_uncorrelation_on_residuals_with_known_answers():
    eps = np.array([1.0, -1.0, 2.0, 0.0, -2.0])  # mean 0
    energy = 10.0
    lag1, lag2 = (-1 - 2 + 0 + 0) / energy, (2 + 0 - 4) / energy
    assert whiteness(eps, 1) == pytest.approx(abs(lag1)) and whiteness(eps, 2) == pytest.approx(abs(lag1))
    assert whiteness(eps + 7.0, 2) == pytest.approx(whiteness(eps, 2))  # about the mean
    assert whiteness(np.array([1.0, 0.0, 0.0, -1.0, 0.0]), 3) == pytest.approx(0.5)  # lag 3 only
    assert whiteness(np.array([1.0, 0.0, 0.0, -1.0, 0.0]), 2) == pytest.approx(0.0)
    assert whiteness(np.full(5, 3.0), 2) == 0.0
    yhat = np.array([0.0, 1.0, 0.0, -1.0, 0.0])
    scale = np.sqrt(np.mean(yhat ** 2) * np.mean(eps ** 2))
    expected = [abs(np.dot(eps[i:], yhat[:5 - i]) / 5) / scale for i in (1, 2)]
    assert uncorrelation(eps, yhat, 1) == pytest.approx(expected[0])
    assert uncorrelation(eps, yhat, 2) == pytest.approx(max(expected))
    assert uncorrelation(eps, np.zeros(5), 2) == 0.0 and uncorrelation(np.zeros(5), yhat, 2) == 0.0
    same = np.array([1.0, -1.0, 1.0, 1.0, -1.0, -1.0])  # correlated at lag 0 only, which the test leaves out
    assert uncorrelation(same, same, 1) == pytest.approx(abs(np.dot(same[1:], same[:-1]) / 6) / 1.0)


def test_zero_crossings_count_sign_changes_about_the_mean_ignoring_zeros():
    assert zero_crossings(np.array([1.0, -1.0, 1.0, -1.0])) == pytest.approx((3 - 2) / 2)
    assert zero_crossings(np.array([1.0, 1.0, -1.0, -1.0])) == pytest.approx((1 - 2) / 2)
    assert zero_crossings(np.array([2.0, 0.0, -2.0, 0.0, 2.0, 0.0, -2.0, 0.0])) == pytest.approx((3 - 2) / 2)
    assert zero_crossings(np.full(4, 5.0)) == 0.0


def test_a_validation_passes_at_its_bound_and_ranks_by_failures_then_score():
    bound = QUANTILE_97 / np.sqrt(100)
    at = Validation(bound, -bound, bound, 100)
    assert at.passed and at.ncc_passed and at.zc_passed and at.failures == 0 and at.score == pytest.approx(1.0)
    over = Validation(bound * 1.01, bound * 1.02, bound, 100)
    assert not over.ncc_passed and not over.zc_passed and over.failures == 2
    assert over.score == pytest.approx(1.02) and Validation(0.0, -2 * bound, bound, 100).score == pytest.approx(2)
    assert Validation(0.0, -2 * bound, bound, 100).failures == 1 and at.test == "uncorrelation"


def test_validate_picks_the_method_s_test_and_its_residuals():
    u, y = plant_data(n=500, noise=0.05, seed=5)
    model = ArxModel(PLANT_A, PLANT_B, d=1)
    white = validate(model, u, y, "RLS")
    residuals = y[3:] - model.predict(u, y)[3:]
    assert white.test == "whiteness" and white.samples == 497 and white.bound == pytest.approx(2.17 / np.sqrt(497))
    assert white.ncc == pytest.approx(whiteness(residuals, 3)) and white.zc == pytest.approx(zero_crossings(residuals))
    assert white.variance == pytest.approx(np.var(residuals))
    other = validate(model, u, y, "OEFC")
    predictions = model.simulate(u, y[0])[3:]
    assert other.test == "uncorrelation" and other.ncc == pytest.approx(uncorrelation(y[3:] - predictions,
                                                                                     predictions, 3))
    assert other.variance == pytest.approx(np.var(y[3:] - predictions)) and other.samples == 497
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the overflow of an unstable model's simulation stays inside
        unstable = validate(ArxModel(np.array([-2.5, 1.0]), PLANT_B, d=1), u * 1e300, y, "IVAM")
    assert (unstable.ncc, unstable.zc, unstable.variance, unstable.samples) == (np.inf, np.inf, np.inf, 497)
    assert unstable.test == "uncorrelation" and validate(model, u, y).test == "whiteness"  # RLS by default
    assert not unstable.passed and unstable.bound == pytest.approx(2.17 / np.sqrt(497))


def test_the_pool_ranks_by_failures_then_score_then_variance_then_listing():
    u, y = plant_data(n=400, noise=0.05, seed=6)
    pool = run_pool(u, y, ORDER, methods=("RLS", "OE", "RLS"), validation_samples=300)
    assert [c.method for c in pool][:2] in (["RLS", "RLS"], ["OE", "RLS"], ["RLS", "OE"])
    for candidate in pool:
        assert candidate.validation.samples == 300 - 3 and candidate.variance == candidate.validation.variance
        assert candidate.rank_key == (candidate.validation.failures, round(candidate.validation.score, 12),
                                      candidate.variance)
    keys = [c.rank_key for c in pool]
    assert keys == sorted(keys)
    twins = [c for c in pool if c.method == "RLS"]
    assert np.array_equal(twins[0].model.theta, twins[1].model.theta)
    assert {c.method: c.validation.test for c in pool} == {"RLS": "whiteness", "OE": "uncorrelation"}
    everything = run_pool(u, y, ORDER, methods=("OE", "IVAM"), validation_samples=10 ** 6, dt=0.01, lambda1=0.9)
    assert [c.validation.samples for c in everything] == [397, 397] and [c.model.dt for c in everything] == [0.01] * 2
    assert [c.validation.test for c in everything] == ["uncorrelation"] * 2
    forgetful = run_pool(u, y, ORDER, methods=("RLS",), lambda1=0.9)[0]
    assert forgetful.validation.samples == 397 and not np.allclose(forgetful.model.theta, twins[0].model.theta)

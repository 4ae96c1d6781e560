"""Adaptation of the FLC's output range (Eq. 12) on the plant's exact discrete model, the lagged integrator it
predicts with, the performance figures, and the AS."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.control.adaptation import GAMMAS, Adaptation, OutputRange, adaptive_space, closed_loop, lagged_integrator
from cosim.control.fuzzy import FuzzyDesign
from cosim.control.motor_driver import beyond_dead_zone
from cosim.control.performance import Performance, Requirement, performance_of, responses
from cosim.control.plant_arx import plant_arx
from cosim.control.rest_hold import RestHold
from cosim.identification.arx import ArxModel

ADAPTATION = Adaptation()  # the default requirement: rise 3 s, settling 5 s, overshoot 1 %, error 2 counts; target 90 %


def test_the_exact_model_integrates_as_the_identified_ones_do():
    model = plant_arx()
    assert abs(model.poles()).max() == pytest.approx(1.0, abs=1e-9)
    # 2.5 rad/s per V, 12/99 V per code, 2.6 counts per rad, 5 ms: 0.0039 counts per sample per code
    speed_per_volt = 1.0 / (0.8 * (0.1 + 0.4))
    assert model.integrator_gain() == pytest.approx(speed_per_volt * 12 / 99 * (255 / 5) * (0.0231725 * 2.2)
                                                    * 0.005, rel=2e-3)


def test_performance_figures_of_a_first_order_response():
    tau, time = 0.5, np.arange(0, 5, 0.005)
    figures = performance_of(time, 100 * (1 - np.exp(-time / tau)), 100.0)
    assert figures.rise_time == pytest.approx(np.log(9) * tau, abs=0.01)
    assert figures.settling_time == pytest.approx(np.log(50) * tau, abs=0.01)
    assert figures.overshoot == 0.0 and figures.steady_state_error < 0.1
    never = performance_of(time, 50 * (1 - np.exp(-time / tau)), 100.0)
    assert never.rise_time == np.inf and Requirement().violations(never)


def test_a_small_step_has_arrived_within_the_tolerance():
    """A recovery of 13 counts that stops 1.5 counts short has arrived (tolerance 2); 2.5 short has not."""
    time = np.arange(0, 5, 0.005)
    short = performance_of(time, 11.5 * (1 - np.exp(-time / 0.5)), 13.0, tolerance=2.0)
    assert np.isfinite(short.rise_time) and np.isfinite(short.settling_time)
    assert short.rise_time == pytest.approx(0.5 * np.log((11.5 - 1.3) / (11.5 - 11.0)), abs=0.01)
    too_short = performance_of(time, 10.5 * (1 - np.exp(-time / 0.5)), 13.0, tolerance=2.0)
    assert too_short.rise_time == np.inf


def test_responses_cut_steps_and_recoveries():
    time = np.arange(0, 20, 0.005)
    setpoint = np.where(time < 2, 100.0, 150.0)
    grid = np.where(time < 10, 220.0, 198.0)
    target = np.where(time < 2, 100.0, 150 - 50 * np.exp(-(time - 2) / 0.5))
    dip = np.where(time < 10, 0.0, -15 * np.exp(-(time - 10) / 0.4))
    found = responses(time, target + dip, setpoint, Requirement(), 9.5, [grid])
    assert [(r.kind, round(r.start, 2)) for r in found] == [("step", 2.0), ("recovery", 10.0)]
    step, recovery = found
    assert step.size == pytest.approx(50.0) and recovery.size == pytest.approx(15.0, abs=0.1)
    assert step.performance.rise_time == pytest.approx(0.5 * np.log(9), abs=0.01) and not step.violations


def test_more_gamma_acts_faster():
    rise = [p.rise_time for p in ADAPTATION.predict(plant_arx(Bl=1.2))[0]]
    assert rise[-1] < 0.7 * rise[0] and all(np.diff(rise) < 0.02)  # within a few samples


def test_a_falling_step_is_judged_too():
    rising, falling, *recoveries = (per_step[0] for per_step in ADAPTATION.predict(plant_arx()))
    assert ADAPTATION.steps == (100.0, -100.0, 26.0, -13.0) and len(recoveries) == 2  # and the precise zone's ends
    assert np.isfinite(falling.rise_time) and falling.rise_time < rising.rise_time  # the ramp from x2 = 13 is steeper


@pytest.mark.parametrize("bl, lowest, highest", [(0.4, 0, 0), (0.8, 30, 60), (1.0, 75, 100)])
def test_gamma_grows_and_as_falls_as_the_load_friction_rises(bl, lowest, highest):
    gamma, predicted = ADAPTATION.choose(plant_arx(Bl=bl))
    assert lowest <= gamma <= highest
    assert len(predicted) == 4 and not any(ADAPTATION.target.violations(p) for p in predicted)  # with the margin
    assert adaptive_space(gamma) == round(100 - 0.99 * gamma)


def test_the_target_is_the_requirement_with_a_margin():
    assert ADAPTATION.target.rise_time == pytest.approx(0.9 * ADAPTATION.requirement.rise_time)
    strict = Adaptation(margin=1.0)
    assert strict.choose(plant_arx(Bl=0.8))[0] < ADAPTATION.choose(plant_arx(Bl=0.8))[0]
    with pytest.raises(ValueError):
        Adaptation(margin=0.0)


def test_when_no_gamma_suffices_the_maximum_response_is_taken():
    gamma, predicted = ADAPTATION.choose(plant_arx(Bl=1.4))
    assert gamma == 100 and adaptive_space(gamma) == 1
    assert any(ADAPTATION.target.violations(p) for p in predicted)


@pytest.mark.parametrize("bl", [0.4, 1.2])
def test_the_lagged_integrator_predicts_as_the_exact_model(bl):
    """The adaptation predicts on the identified gain with the healthy plant's lag: the figures it sees are
    those of Table 1's exact model within 5 % (a sample or two) for the steps of 100 counts, within 8 % for the
    recoveries of 26 and 13 counts, whose slow approach the lag's shape affects more."""
    exact = plant_arx(Bl=bl)
    reduced = lagged_integrator(exact.integrator_gain() / exact.dt, 0.17, exact.dt)
    for step, per_step_exact, per_step_reduced in zip(ADAPTATION.steps, ADAPTATION.predict(exact),
                                                      ADAPTATION.predict(reduced)):
        settled, tolerance = 0, 0.05 if abs(step) == 100 else 0.08
        for a, b in zip(per_step_exact, per_step_reduced):
            if a.overshoot or b.overshoot:  # a healthy plant at high gamma: where no adaptation goes
                continue
            assert b.rise_time == pytest.approx(a.rise_time, rel=tolerance, abs=0.02)
            if np.isfinite(a.settling_time) and np.isfinite(b.settling_time):
                assert b.settling_time == pytest.approx(a.settling_time, rel=tolerance + 0.03, abs=0.02)
                settled += 1
        assert settled >= 4  # the others overshoot (a healthy plant at high gamma), or stop about 2 counts short
    assert ADAPTATION.choose(reduced)[0] == pytest.approx(ADAPTATION.choose(exact)[0], abs=5)


def test_output_range_and_adaptive_space_ends():
    output_range = OutputRange()
    assert [float(v) for v in output_range.at(0)] == [84, 188]
    assert [float(v) for v in output_range.at(100)] == [51, 254]
    assert (100 - 51) / (100 - 84) == pytest.approx((254 - 155) / (188 - 155), rel=0.03)  # both sides triple
    assert adaptive_space(0) == 100 and adaptive_space(100) == 1 and len(GAMMAS) == 21
    with pytest.raises(ValueError):
        OutputRange(y1=84, y1_max=90)
    with pytest.raises(ValueError):
        OutputRange(y2=150)


def test_requirement_checks():
    requirement = Requirement()
    met = Performance(1.0, 2.0, 0.5, 1.0)
    assert requirement.violations(met) == {} and requirement.shortfall(met) == 0.0
    slow = Performance(2 * requirement.rise_time, 2.0, 0.5, 1.0)
    assert requirement.shortfall(slow) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        Requirement(rise_time=0.0)


def test_the_adaptive_space_formula_on_every_whole_gamma_and_beyond_the_range():
    for gamma in range(0, 101):
        assert adaptive_space(gamma) == round(100 - 0.99 * gamma)
    assert adaptive_space(50.5) == 50 and isinstance(adaptive_space(50.5), int)
    assert adaptive_space(101.0) == 1 and adaptive_space(-1.0) == 100  # clipped to 1 .. 100


def test_the_output_range_moves_linearly_with_gamma():
    output_range = OutputRange(y1=90.0, y2=170.0, y1_max=30.0, y2_max=250.0)
    y1, y2 = output_range.at(np.array([0.0, 37.0, 100.0]))
    assert y1 == pytest.approx([90.0, 90.0 - 0.37 * 60.0, 30.0]) and y2 == pytest.approx([170.0, 170.0 + 0.37 * 80.0, 250.0])


@pytest.mark.parametrize("values, valid", [
    ({"y1_max": 1.0}, True), ({"y1_max": 0.999}, False), ({"y1_max": 84.0}, True), ({"y1_max": 84.001}, False),
    ({"y1": 99.999}, True), ({"y1": 100.0}, False), ({"y2": 155.001}, True), ({"y2": 155.0}, False),
    ({"y2_max": 188.0}, True), ({"y2_max": 187.999}, False), ({"y2_max": 254.0}, True), ({"y2_max": 254.001}, False),
])
def test_every_bound_of_the_output_range(values, valid):
    if valid:
        OutputRange(**values)
    else:
        with pytest.raises(ValueError, match=r"^the maximum response must lie beyond the nominal range: "
                                             r"1 <= y1_max <= y1 and y2 <= y2_max <= 254$"):
            OutputRange(**values)


@pytest.mark.parametrize("margin, valid", [(1.0, True), (1e-9, True), (0.0, False), (1.0001, False)])
def test_the_margin_at_its_boundaries(margin, valid):
    if valid:
        assert Adaptation(margin=margin).margin == margin
    else:
        with pytest.raises(ValueError, match=rf"^the adaptation's margin must lie in \(0, 1\], not {margin}$"):
            Adaptation(margin=margin)


def test_the_target_scales_every_limit():
    adaptation = Adaptation(requirement=Requirement(2.0, 4.0, 6.0, 8.0), margin=0.5)
    assert adaptation.target == Requirement(1.0, 2.0, 3.0, 4.0)


def test_the_lagged_integrator_is_the_zero_order_hold_of_its_transfer_function():
    """gain / (s (lag s + 1)) with a zero-order hold, worked out by hand: with p = exp(-dt / lag),
    H(z) = gain ((dt - lag (1 - p)) z + lag (1 - p) - p dt) / ((z - 1) (z - p))."""
    gain, lag, dt = 0.8, 0.17, 0.005
    p = np.exp(-dt / lag)
    model = lagged_integrator(gain, lag, dt)
    assert model.a == pytest.approx([-(1 + p), p], rel=1e-9)
    assert model.b == pytest.approx([gain * (dt - lag * (1 - p)), gain * (lag * (1 - p) - p * dt)], rel=1e-6)
    assert model.d == 0 and model.dt == dt


def reference_loop(model, table, step, horizon, design=FuzzyDesign()):
    """One closed-loop step response written sample by sample: the ADC rounds, the table gives the code, the
    rest hold may hold it, the DAC rounds, the model takes the code beyond the dead zone."""
    low, high = design.dead_zone
    na, nb, d = len(model.a), len(model.b), model.d
    hold, ys, us = RestHold(), [], []
    for t in range(int(round(horizon / model.dt))):
        y = sum(model.b[k] * us[t - 1 - d - k] for k in range(nb) if t - 1 - d - k >= 0) \
            - sum(model.a[k] * ys[t - 1 - k] for k in range(na) if t - 1 - k >= 0)
        ys.append(y)
        error = int(min(max(round(y - step), -255), 255))
        code = table[error + 255]
        held = hold(error, int(low <= code <= high))
        us.append(beyond_dead_zone(float(round(code)), design.dead_zone) * (1 - held))
    return np.array(ys)


def test_the_batched_closed_loop_is_the_loop_sample_by_sample():
    """Rows of three gammas and the four steps on a degraded plant, over the whole horizon: the batch's
    early stop (once every row rests and the model moves less than 1e-6 counts a sample) repeats the last
    sample where the loop still computes a drift of a few 1e-6 counts."""
    model = plant_arx(Bl=0.8)
    rows = [0, 10, 20]  # gamma 0, 50, 100
    tables = np.array([ADAPTATION.tables[g] for g in rows for _ in ADAPTATION.steps])
    steps = np.array([s for _ in rows for s in ADAPTATION.steps])
    batch = closed_loop(model, tables, steps, 4.0)
    assert batch.shape == (len(tables), 800)
    for row, table, step in zip(batch, tables, steps):
        assert row == pytest.approx(reference_loop(model, table, step, 4.0), abs=1e-4)


def test_the_chosen_gamma_is_the_least_of_least_shortfall():
    model = plant_arx(Bl=0.9)
    predictions = ADAPTATION.predict(model)
    assert len(predictions) == 4 and all(len(per_step) == len(GAMMAS) for per_step in predictions)
    time = np.arange(int(round(ADAPTATION.horizon / model.dt))) * model.dt
    expected = performance_of(time, reference_loop(model, ADAPTATION.tables[10], -100.0, ADAPTATION.horizon),
                              -100.0)
    assert predictions[1][10].as_dict() == pytest.approx(expected.as_dict(), abs=1e-6)  # the early stop's drift
    costs = [sum(ADAPTATION.target.shortfall(predictions[s][g]) for s in range(4)) for g in range(len(GAMMAS))]
    least = min(costs)
    gamma, chosen = ADAPTATION.choose(model)
    assert gamma == GAMMAS[costs.index(least)] and chosen == [predictions[s][costs.index(least)] for s in range(4)]


@pytest.mark.parametrize("field", ["rise_time", "settling_time", "overshoot", "steady_state_error"])
@pytest.mark.parametrize("value", [0.0, -1.0, np.inf, np.nan])
def test_every_limit_of_the_requirement_must_be_a_positive_number(field, value):
    with pytest.raises(ValueError, match="^every limit of the performance requirement must be a positive number$"):
        Requirement(**{field: value})
    Requirement(**{field: 1e-9})


def test_the_shortfall_and_violations_by_hand():
    requirement = Requirement()  # 3 s, 5 s, 1 %, 2 counts
    at_the_limits = Performance(3.0, 5.0, 1.0, 2.0)
    assert requirement.violations(at_the_limits) == {} and requirement.shortfall(at_the_limits) == 0.0
    over = Performance(4.5, 7.5, 0.5, 1.0)
    assert requirement.shortfall(over) == pytest.approx(0.5 + 0.5)
    assert requirement.violations(over) == {"rise_time": (4.5, 3.0), "settling_time": (7.5, 5.0)}
    never = Performance(np.inf, np.nan, 0.0, 3.0)
    assert requirement.shortfall(never) == pytest.approx(2e3 + 0.5)  # unmeasurable figures count 1000 each
    assert set(requirement.violations(never)) == {"rise_time", "settling_time", "steady_state_error"}


def test_the_steady_state_error_is_the_mean_of_the_last_tenth_and_falling_steps_count():
    time = np.arange(0, 10, 0.01)  # 1000 samples: the last 100 are the tail
    response = np.where(time < 1, 100 * time, 100.0)
    response[900:] = 97.0
    response[899] = 0.0  # just before the tail: not counted
    assert performance_of(time, response, 100.0).steady_state_error == pytest.approx(3.0)
    assert performance_of(time, -response, -100.0).steady_state_error == pytest.approx(3.0)
    assert performance_of(time, -response, -100.0).rise_time == pytest.approx(0.8, abs=0.011)


def test_the_rise_ends_at_the_tolerance_for_small_steps():
    """For a step of 10 counts with a tolerance of 2 the rise ends at 80 % (not 90 %), and a response that
    never gets within 2 counts has not arrived; for 40 counts the usual 90 % applies."""
    time = np.arange(0, 5, 0.001)
    ramp = np.minimum(time / 2, 1.0)  # 0 .. 1 in 2 s
    assert performance_of(time, 10 * ramp, 10.0).rise_time == pytest.approx(2 * (0.8 - 0.1), abs=0.002)
    assert performance_of(time, 40 * ramp, 40.0).rise_time == pytest.approx(2 * (0.9 - 0.1), abs=0.002)
    assert performance_of(time, 7.9 * ramp, 10.0).rise_time == np.inf
    assert performance_of(time, 8.1 * ramp, 10.0).rise_time < np.inf


def test_responses_ignore_small_changes_and_stop_at_the_window():
    time = np.arange(0, 30, 0.01)
    setpoint = np.select([time < 5, time < 15], [100.0, 104.9], 110.0)  # a 4.9 step (ignored), a 5.1 step
    target = np.where(time < 15, 100.0, 110 - 10 * np.exp(-(time - 15) / 0.3))
    found = responses(time, target, setpoint, Requirement(), 4.0)
    assert [(r.start, r.size) for r in found] == [(pytest.approx(15.0), pytest.approx(10.0))]
    assert found[0].performance.steady_state_error == pytest.approx(0.0, abs=1e-3)
    assert responses(time, target, setpoint, Requirement(), 4.0, minimum_size=10.5) == []


def test_a_response_starts_from_the_sample_before_the_change_and_ends_before_the_window():
    """The step at 15 s starts from y just before it (y two samples before differs); the window of 4 s ends
    before the sample at 19 s, where y jumps by 20 counts (the last tenth's mean would move by 0.5)."""
    time = np.round(np.arange(0, 30, 0.01), 2)
    setpoint = np.where(time < 15, 100.0, 105.0)  # a step of exactly the minimum size
    y = np.where(time < 15, 100.0, 105.0)
    y[time == 14.98] = 99.0
    y[time >= 19.0] = 125.0
    (step,) = responses(time, y, setpoint, Requirement(), 4.0)
    assert (step.start, step.size, step.kind) == (15.0, 5.0, "step")
    assert step.performance.steady_state_error == 0.0 and step.violations == {}


def test_a_recovery_starts_at_the_largest_deviation_within_a_second():
    time = np.round(np.arange(0, 20, 0.01), 2)
    grid = np.where(time < 10, 220.0, 198.0)
    y = np.full(len(time), 100.0)
    after = time >= 10.5
    y[after] = 100 - 15 * np.exp(-(time[after] - 10.5) / 0.3)
    y[time == 11.6] = 70.0  # a larger deviation, but more than a second after the change
    (recovery,) = responses(time, y, np.full(len(time), 100.0), Requirement(), 5.0, [grid])
    assert (recovery.start, recovery.size, recovery.kind) == (10.5, pytest.approx(15.0), "recovery")
    assert responses(time, y, np.full(len(time), 100.0), Requirement(), 5.0, [grid], peak_within=2.0)[0].start == 11.6


def test_the_batched_closed_loop_with_any_table_a_dead_time_and_large_steps():
    """Random code tables (codes exactly at the dead zone's edges among them) on a model with a dead time,
    with steps beyond the ADC's range of errors (clipped to -255 .. 255): the batch is the loop."""
    rng = np.random.default_rng(11)
    tables = rng.uniform(1, 254, (3, 511))
    tables[:, 250:261] = rng.choice([100.0, 155.0, 127.0, 90.0, 170.0], (3, 11))
    model = lagged_integrator(0.8, 0.17, 0.005)
    delayed = ArxModel(model.a, model.b, 1, model.dt)
    for plant in (model, delayed):
        rows = np.repeat(tables, 3, axis=0)
        steps = np.tile([300.0, -300.0, 26.0], 3)
        batch = closed_loop(plant, rows, steps, 1.0)
        for row, table, step in zip(batch, rows, steps):
            assert row == pytest.approx(reference_loop(plant, table, step, 1.0), abs=1e-9)


def test_the_early_stop_waits_for_a_sluggish_plant():
    """A long lag keeps the plant coasting after the controller rests: the batch stops only once it moves less
    than 1e-6 counts a sample, so the samples it repeats stay within 1e-5 of the loop's."""
    model = lagged_integrator(0.8, 2.0, 0.005)
    tables = np.array([ADAPTATION.tables[0]] * 2)
    steps = np.array([26.0, -13.0])
    for row, step in zip(closed_loop(model, tables, steps, 20.0), steps):
        assert row == pytest.approx(reference_loop(model, tables[0], step, 20.0), abs=1e-5)


def test_the_lagged_integrator_keeps_its_sample_time():
    assert lagged_integrator(0.8, 0.17, 0.01).dt == 0.01


def test_the_prediction_uses_the_adaptations_design_and_tolerance():
    design = FuzzyDesign(dead_zone=(90.0, 165.0))
    adaptation = Adaptation(design=design, requirement=Requirement(steady_state_error=5.0), steps=(100.0,))
    model = plant_arx(Bl=0.8)
    response = closed_loop(model, adaptation.tables[:1], np.array([100.0]), adaptation.horizon, design)[0]
    time = np.arange(len(response)) * model.dt
    predicted = adaptation.predict(model)[0][0].as_dict()  # within the early stop's drift (the batch has 21 rows)
    assert predicted == pytest.approx(performance_of(time, response, 100.0, tolerance=5.0).as_dict(), abs=1e-6)

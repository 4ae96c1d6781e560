"""The Mamdani FLC against scikit-fuzzy as an independent reference, the shape of its control law, and its
rest hold."""

from __future__ import annotations

import numpy as np
import pytest
import skfuzzy as fuzz

from cosim.control.fuzzy import CODES, STOP, FuzzyController, FuzzyDesign, code_table, infer, input_memberships, \
    output_sets
from cosim.control.rest_hold import RestHold

DESIGN = FuzzyDesign()
NOMINAL = (84.0, 188.0)


def reference_code(error: float, y1: float, y2: float) -> float:
    """The same controller written with scikit-fuzzy's membership functions and defuzzification."""
    centres, widths, slopes = DESIGN.bells()
    strengths = [fuzz.gbellmf(np.array([error]), a, b, c)[0] for c, a, b in zip(centres, widths, slopes)]
    low, high = DESIGN.dead_zone

    def ramp(zero, one):  # 0 at zero, 1 at one, 0 beyond one
        return fuzz.trimf(CODES, sorted([zero, one, one]) if zero < one else [one, one, zero])

    sets = [ramp(2 * y2 - 254, 254), ramp(2 * high - y2, y2), ((CODES >= low) & (CODES <= high)).astype(float),
            ramp(2 * low - y1, y1), ramp(2 * y1 - 1, 1)]
    aggregate = np.max([np.fmin(s, w) for s, w in zip(sets, strengths)], axis=0)
    return fuzz.defuzz(CODES, aggregate, "mom")


def test_agrees_with_scikit_fuzzy_on_random_inputs():
    rng = np.random.default_rng(7)
    errors = rng.uniform(-150, 150, 300)
    y1, y2 = rng.uniform(1.5, 99.5, 300), rng.uniform(155.5, 253.5, 300)
    ours = infer(errors, output_sets(y1, y2, DESIGN), DESIGN)
    theirs = [reference_code(e, a, b) for e, a, b in zip(errors, y1, y2)]
    assert np.allclose(ours, theirs, atol=1e-9)


def test_control_law_stops_at_the_setpoint_and_turns_the_right_way():
    flc = FuzzyController(*NOMINAL)
    assert flc(0.0) == flc(1.0) == flc(-1.0) == STOP  # the rotor stops
    assert 1 <= flc(8.0) < 100 and 155 < flc(-8.0) <= 254  # output too high: codes below the dead zone
    assert flc(250.0) == pytest.approx(1.0) and flc(-250.0) == pytest.approx(254.0)  # full action at the ends
    assert flc(100.0) <= flc(30.0) < flc(12.0) < flc(4.0)  # a large error turns faster than a small one


def test_the_precise_zone_is_graded():
    """Inside x1 .. x2 the action grows with |e| from next to the dead zone to y1 (y2): MOM moves with the
    firing strength instead of jumping to a fixed slow code."""
    flc = FuzzyController(*NOMINAL)
    rising = [round(flc(float(e))) for e in range(-25, -1)]  # e = -25 .. -2: codes above the dead zone
    assert len(set(rising)) >= 5
    assert all(a >= b for a, b in zip(rising, rising[1:]))  # monotone: less action nearer the setpoint
    assert 155 < rising[-1] <= 160 and rising[0] == pytest.approx(NOMINAL[1], abs=1)  # from ~y2 down to the edge
    falling = [round(flc(float(e))) for e in range(2, 13)]
    assert len(set(falling)) >= 5 and all(a >= b for a, b in zip(falling, falling[1:]))


def test_moving_y1_and_y2_out_acts_harder_on_small_errors():
    healthy, adapted = FuzzyController(*NOMINAL), FuzzyController(51, 254)
    for error in (3.0, 8.0, 20.0):
        assert adapted(error) < healthy(error) and adapted(-error) > healthy(-error)
    assert adapted(250.0) == healthy(250.0)  # the fastest codes stay where they are


def test_the_code_table_is_the_inference_on_whole_counts():
    table = code_table(np.array([84.0, 60.0]), np.array([188.0, 230.0]), DESIGN)
    errors = np.arange(-255, 256)
    for row, (y1, y2) in zip(table, ((84.0, 188.0), (60.0, 230.0))):
        sets = output_sets(np.full(len(errors), y1), np.full(len(errors), y2), DESIGN)
        assert np.array_equal(row, infer(errors, sets, DESIGN))
    flc = FuzzyController(*NOMINAL)
    assert flc(7) == flc.table[7 + 255] and flc(7.5) == float(infer(np.array([7.5]), flc.sets, DESIGN)[0])


def test_memberships_are_bells_of_the_precise_zone():
    strengths = input_memberships(np.array([DESIGN.x1, DESIGN.x1 / 2, 0.0, DESIGN.x2 / 2, DESIGN.x2]), DESIGN)
    nl, ns, z, ps, pl = strengths.T
    assert ns[0] == 1.0 and ps[4] == 1.0 and z[2] == 1.0  # the small sets peak at the zone's ends
    assert ns[1] == pytest.approx(0.5) and ps[3] == pytest.approx(0.5)
    assert nl[0] == pytest.approx(0.5) and pl[4] == pytest.approx(0.5)  # the large ones take over there
    assert nl[2] < 0.01 and pl[2] < 0.01  # and are negligible around zero


def test_an_output_range_outside_the_codes_is_refused():
    with pytest.raises(ValueError, match="1 <= y1 < 100"):
        FuzzyController(0, 195)
    with pytest.raises(ValueError):
        FuzzyController(60, 150)
    with pytest.raises(ValueError):
        FuzzyController(100, 156)


def test_the_rest_hold_ignores_noise_and_wakes_on_a_real_error():
    hold = RestHold(threshold=3, samples=10)
    noise = [2, -2, 3, 3, 1, -3, 3, 3, 3, 3, 3, 3, 3, 3, 1, -1]  # never 10 samples of |e| >= 3 in a row
    assert all(hold(e, False) == 1 for e in noise)
    held = [hold(-5, False) for _ in range(12)]  # a grid step: 10 samples, then it moves
    assert held == [1] * 9 + [0] * 3
    for _ in range(9):
        assert hold(0, True) == 0  # the controller asks to stop: not yet at rest
    hold(0, True)
    assert hold(4, False) == 1  # at rest again: a single large error is held


def test_the_rest_hold_steps_a_batch_as_one_controller_each():
    rng = np.random.default_rng(3)
    errors, stops = rng.integers(-6, 7, (200, 4)), rng.integers(0, 2, (200, 4))
    batch, singles = RestHold(size=4), [RestHold() for _ in range(4)]
    for e, s in zip(errors, stops):
        assert list(batch(e, s)) == [single(int(x), int(y)) for single, x, y in zip(singles, e, s)]


@pytest.mark.parametrize("y1, y2", [(1.0, 254.0), (99.0, 156.0), (84.0, 188.0)])
def test_agrees_with_scikit_fuzzy_at_the_edges_of_the_zones_and_of_the_range(y1, y2):
    """Chosen errors (the precise zone's ends and middles, the Z set's half points, the ADC's ends) for the
    widest, the narrowest and the nominal output range; y1 = 1 and y2 = 254 make the fast sets spikes."""
    errors = np.array([-255, -40, -26, -13, -5, -1, 0, 0.5, 1, 2, 6.5, 13, 20, 255])
    ours = infer(errors, output_sets(np.full(len(errors), y1), np.full(len(errors), y2), DESIGN), DESIGN)
    assert np.allclose(ours, [reference_code(e, y1, y2) for e in errors], atol=1e-9)


def test_memberships_against_scikit_fuzzys_bells():
    errors = np.array([-300.0, -26.0, -19.5, -13.0, -1.0, 0.0, 0.5, 6.5, 13.0, 40.0])
    centres = [-26 - 255, -26, 0, 13, 13 + 255]
    widths = [255, 13, 1, 6.5, 255]
    slopes = [60, 2, 2, 2, 60]
    expected = np.stack([fuzz.gbellmf(errors, a, b, c) for c, a, b in zip(centres, widths, slopes)], axis=1)
    assert np.allclose(input_memberships(errors, DESIGN), expected, rtol=1e-12, atol=0)


def test_the_fast_sets_are_spikes_at_the_ends_of_the_range():
    """With y1 = 1 (y2 = 254) the ramp of "clockwise fast" has no width: 1 at code 1 (254) and 0 elsewhere."""
    sets = output_sets(1.0, 254.0, DESIGN)[0]
    assert np.array_equal(sets[4], (CODES == 1).astype(float))
    assert np.array_equal(sets[0], (CODES == 254).astype(float))
    assert np.array_equal(sets[2], ((CODES >= 100) & (CODES <= 155)).astype(float))


def test_the_code_table_has_a_row_per_controller_and_a_column_per_error():
    table = code_table(np.array([84.0, 60.0, 51.0]), np.array([188.0, 230.0, 254.0]), DESIGN)
    assert table.shape == (3, 511)
    assert table[0, 255] == STOP and table[0, 0] == pytest.approx(254.0) and table[0, 510] == pytest.approx(1.0)


def test_errors_beyond_the_table_are_inferred():
    flc = FuzzyController(*NOMINAL)
    for error in (-256.0, 256.0, -255.0, 255.0, 254.5, -0.5):
        assert flc(error) == float(infer(np.array([error]), flc.sets, DESIGN)[0])
    assert flc(-256.0) == pytest.approx(254.0) and flc(256.0) == pytest.approx(1.0)


@pytest.mark.parametrize("y1, y2, valid", [
    (1.0, 188.0, True), (0.999, 188.0, False), (99.999, 188.0, True), (100.0, 188.0, False),
    (84.0, 155.0, False), (84.0, 155.001, True), (84.0, 254.0, True), (84.0, 254.001, False),
])
def test_the_output_range_at_its_boundaries(y1, y2, valid):
    if valid:
        FuzzyController(y1, y2)
    else:
        with pytest.raises(ValueError, match=r"^the output range needs 1 <= y1 < 100 and 155 < y2 <= 254$"):
            FuzzyController(y1, y2)


@pytest.mark.parametrize("changes", [{"x1": 0.0}, {"x2": 0.0}, {"zero_width": 0.0}, {"slope": 0.0},
                                     {"large_slope": 0.0}, {"far": 0.0}])
def test_every_design_parameter_at_its_boundary(changes):
    with pytest.raises(ValueError, match=r"^the design needs x1 < 0 < x2 and positive zero_width, slope, "
                                         r"large_slope and far$"):
        FuzzyDesign(**changes)
    just_inside = {key: (-1e-9 if key == "x1" else 1e-9) for key in changes}
    FuzzyDesign(**just_inside)


def test_the_bells_are_the_designs_geometry():
    design = FuzzyDesign(x1=-20.0, x2=10.0, zero_width=1.5, slope=3.0, large_slope=40.0, far=100.0)
    centres, widths, slopes = design.bells()
    assert centres.tolist() == [-120.0, -20.0, 0.0, 10.0, 110.0]
    assert widths.tolist() == [100.0, 10.0, 1.5, 5.0, 100.0]
    assert slopes.tolist() == [40.0, 3.0, 3.0, 3.0, 40.0]


@pytest.mark.parametrize("threshold, samples, valid", [(1e-9, 1, True), (0.0, 10, False), (3.0, 0, False),
                                                       (3.0, 0.9, False)])
def test_the_rest_hold_settings_at_their_boundaries(threshold, samples, valid):
    if valid:
        hold = RestHold(threshold=threshold, samples=samples)
        assert hold(1e-9, False) == 0  # a single sample at the threshold wakes a hold of one sample
    else:
        with pytest.raises(ValueError, match="^the rest hold needs a positive threshold and at least one sample$"):
            RestHold(threshold=threshold, samples=samples)


def test_the_rest_hold_counts_the_threshold_itself_as_large():
    hold = RestHold(threshold=3, samples=2)
    assert [hold(e, False) for e in (3, -3, 0)] == [1, 0, 0]  # two samples of |e| = 3 wake it; then it moves
    assert [hold(0, True) for _ in range(3)] == [0, 0, 1]  # two stops in a row: at rest from the third sample
    assert [hold(e, False) for e in (2.999, 2.999, 2.999)] == [1, 1, 1]


def test_the_spike_of_a_fast_set_warns_nothing():
    """y1 = 1 and y2 = 254 make a ramp of no width, where 0 / 0 and x / 0 are computed and discarded."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sets = output_sets(1.0, 254.0, DESIGN)
    assert np.isfinite(sets).all()

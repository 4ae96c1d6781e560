"""The Mamdani FLC against scikit-fuzzy as an independent reference, and the shape of its control law."""

from __future__ import annotations

import numpy as np
import pytest
import skfuzzy as fuzz

from cosim.control.fuzzy import CODES, FuzzyController, FuzzyDesign, infer, input_memberships, output_sets

DESIGN = FuzzyDesign()


def reference_code(error: float, y1: float, y2: float) -> float:
    """The same controller written with scikit-fuzzy's membership functions and defuzzification."""
    centres, widths = DESIGN.bells()
    strengths = [fuzz.gbellmf(np.array([error]), a, DESIGN.slope, c)[0] for c, a in zip(centres, widths)]
    low, high = DESIGN.dead_zone
    slow_cw, slow_ccw = DESIGN.slow_codes(y1, y2)
    sets = [fuzz.trimf(CODES, [slow_ccw, 254, 254]), fuzz.trimf(CODES, [y2, slow_ccw, slow_ccw]),
            ((CODES >= low) & (CODES <= high)).astype(float), fuzz.trimf(CODES, [slow_cw, slow_cw, y1]),
            fuzz.trimf(CODES, [1, 1, slow_cw])]
    aggregate = np.max([np.fmin(s, w) for s, w in zip(sets, strengths)], axis=0)
    return fuzz.defuzz(CODES, aggregate, "mom")


def test_agrees_with_scikit_fuzzy_on_random_inputs():
    rng = np.random.default_rng(7)
    errors = rng.uniform(-150, 150, 300)
    y1, y2 = rng.uniform(1.5, 99.9, 300), rng.uniform(155.1, 253.5, 300)
    ours = infer(errors, output_sets(y1, y2, DESIGN), DESIGN)
    theirs = [reference_code(e, a, b) for e, a, b in zip(errors, y1, y2)]
    assert np.allclose(ours, theirs, atol=1e-9)


def test_control_law_stops_at_the_setpoint_and_turns_the_right_way():
    flc = FuzzyController(99, 156)
    assert flc(0.0) == 127.5 and flc(1.0) == flc(-1.0) == 127.5  # the rotor stops
    assert 1 <= flc(8.0) < 99 and 156 < flc(-8.0) <= 254  # output too high: codes below the dead zone
    assert flc(250.0) == pytest.approx(1.0) and flc(-250.0) == pytest.approx(254.0)  # full action at the ends
    assert flc(100.0) < flc(30.0) < flc(8.0)  # a large error turns faster than a small one


def test_moving_y1_and_y2_out_acts_harder_on_small_errors():
    healthy, adapted = FuzzyController(99, 156), FuzzyController(40, 215)
    for error in (3.0, 8.0, 30.0, 80.0):
        assert adapted(error) < healthy(error) and adapted(-error) > healthy(-error)
    assert adapted(250.0) == healthy(250.0)  # the fastest codes stay where they are


def test_memberships_are_bells_half_at_the_precise_zone_ends():
    strengths = input_memberships(np.array([DESIGN.x1, 0.0, DESIGN.x2]), DESIGN)
    nl, ns, z, ps, pl = strengths.T
    assert nl[0] == pytest.approx(0.5) and ns[0] == pytest.approx(0.5) and z[1] == 1.0
    assert ps[2] == pytest.approx(0.5) and pl[2] == pytest.approx(0.5)


def test_an_output_range_outside_the_codes_is_refused():
    with pytest.raises(ValueError, match="1 <= y1 < 100"):
        FuzzyController(0, 195)
    with pytest.raises(ValueError):
        FuzzyController(60, 150)
    with pytest.raises(ValueError):
        FuzzyController(100, 156)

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
    sets = [fuzz.trimf(CODES, [slow_ccw, y2, y2]), fuzz.trimf(CODES, [high, slow_ccw, slow_ccw]),
            ((CODES >= low) & (CODES <= high)).astype(float), fuzz.trimf(CODES, [slow_cw, slow_cw, low]),
            fuzz.trimf(CODES, [y1, y1, slow_cw])]
    aggregate = np.max([np.fmin(s, w) for s, w in zip(sets, strengths)], axis=0)
    return fuzz.defuzz(CODES, aggregate, "mom")


def test_agrees_with_scikit_fuzzy_on_random_inputs():
    rng = np.random.default_rng(7)
    errors = rng.uniform(-150, 150, 300)
    y1, y2 = rng.uniform(1, 95, 300), rng.uniform(160, 254, 300)
    ours = infer(errors, output_sets(y1, y2, DESIGN), DESIGN)
    theirs = [reference_code(e, a, b) for e, a, b in zip(errors, y1, y2)]
    assert np.allclose(ours, theirs, atol=1e-9)


def test_control_law_stops_at_the_setpoint_and_turns_the_right_way():
    flc = FuzzyController(60, 195)
    assert flc(0.0) == 127.5 and flc(1.0) == flc(-1.0) == 127.5  # the rotor stops
    assert 60 <= flc(8.0) < 100 and 155 < flc(-8.0) <= 195  # output too high: codes below the dead zone
    assert flc(250.0) == pytest.approx(60.0) and flc(-250.0) == pytest.approx(195.0)  # full action at y1, y2
    assert flc(100.0) < flc(8.0)  # a large error turns faster than a small one


def test_a_wider_output_range_acts_harder():
    narrow, wide = FuzzyController(60, 195), FuzzyController(1, 254)
    for error in (30.0, 80.0, 200.0):
        assert wide(error) < narrow(error) and wide(-error) > narrow(-error)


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

"""Adaptation of the FLC's output range (Eq. 12) on the plant's exact discrete model, and the AS."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.control.adaptation import (GAMMAS, Performance, Requirement, adaptive_space, choose_gamma,
                                      output_range, performance_of, predict)
from cosim.control.plant_arx import plant_arx

#: a requirement the healthy plant meets with the nominal range (99, 156), next to the dead zone; the
#: figures are for predicted steps of +-100 counts
REQUIREMENT = Requirement(rise_time=4.5, settling_time=6.0, overshoot=1.0, steady_state_error=2.0)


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
    assert never.rise_time == np.inf and REQUIREMENT.violations(never)


def test_more_gamma_acts_faster():
    rise = [p.rise_time for p in predict(plant_arx(), GAMMAS, 99, 156, 100.0, 8.0)]
    assert rise[-1] < rise[0] / 2 and all(np.diff(rise) < 0.01)  # within a sample or two


def test_a_falling_step_is_judged_too():
    rising, falling = predict(plant_arx(), np.array([0.0]), 99, 156, 100.0, 8.0) + \
        predict(plant_arx(), np.array([0.0]), 99, 156, -100.0, 8.0)
    assert np.isfinite(falling.rise_time) and falling.rise_time < rising.rise_time  # x2 = 13 < |x1| = 26


@pytest.mark.parametrize("bl, lowest, highest", [(0.4, 0, 0), (0.8, 5, 15), (1.2, 15, 30), (1.6, 35, 60)])
def test_gamma_grows_and_as_falls_as_the_load_friction_rises(bl, lowest, highest):
    gamma, predicted = choose_gamma(plant_arx(Bl=bl), REQUIREMENT, 99, 156)
    assert lowest <= gamma <= highest
    assert len(predicted) == 2 and not any(REQUIREMENT.violations(p) for p in predicted)
    assert adaptive_space(gamma) == round(100 - 0.99 * gamma)


def test_when_no_gamma_suffices_the_full_range_is_taken():
    gamma, predicted = choose_gamma(plant_arx(Bl=3.0), REQUIREMENT, 99, 156)
    assert gamma == 100 and adaptive_space(gamma) == 1
    assert "rise_time" in REQUIREMENT.violations(predicted[0])


def test_output_range_and_adaptive_space_ends():
    assert [float(v) for v in output_range(0, 99, 156)] == [99, 156]
    assert [float(v) for v in output_range(100, 99, 156)] == [1, 254]
    assert adaptive_space(0) == 100 and adaptive_space(100) == 1


def test_requirement_checks():
    met = Performance(1.0, 2.0, 0.5, 1.0)
    assert REQUIREMENT.violations(met) == {} and REQUIREMENT.shortfall(met) == 0.0
    slow = Performance(2 * REQUIREMENT.rise_time, 2.0, 0.5, 1.0)
    assert REQUIREMENT.shortfall(slow) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        Requirement(rise_time=0.0)

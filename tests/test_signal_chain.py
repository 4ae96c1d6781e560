"""DAC with motor driver, ADC, PRBS signals, scheduled changes and the online identification slave."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from cosim.errors import CosimError
from cosim.scenario import load_scenario
from cosim.simulation import run_scenario
from cosim.control.motor_driver import beyond_dead_zone, driver_voltage
from cosim.slaves.identification import ArxIdentification
from cosim.slaves.signal_chain import Adc
from cosim.slaves.signal_source import Signal
from conftest import ROOT


def test_motor_driver_has_the_dead_zone_and_full_scale_of_the_paper():
    volts = [driver_voltage(c, 12.0, (100, 155)) for c in range(256)]
    assert all(v == 0.0 for v in volts[100:156])  # 100..155 cannot actuate the motor
    assert volts[254] == 12.0 and volts[1] == -12.0 and volts[255] == 12.0 and volts[0] == -12.0
    assert all(np.diff(volts) >= 0)
    assert driver_voltage(195.4, 12.0, (100, 155)) == driver_voltage(195, 12.0, (100, 155))  # codes are integers
    assert beyond_dead_zone([60, 100, 127, 155, 195], (100, 155)).tolist() == [-40, 0, 0, 0, 40]


def test_motor_driver_at_the_edges_of_its_dead_zone_and_range():
    """One code and an array alike: -1 just below the dead zone, +1 just above; the voltage is v_max over the
    99 codes of either side (1 .. 99 and 156 .. 254), rounded to a whole code first, clipped beyond."""
    codes = [0, 1, 99, 99.5, 100, 155, 155.5, 156, 254, 255]
    assert [beyond_dead_zone(float(c), (100, 155)) for c in codes] == [-100, -99, -1, -0.5, 0, 0, 0.5, 1, 99, 100]
    assert beyond_dead_zone(np.array(codes), (100, 155)).tolist() == [-100, -99, -1, -0.5, 0, 0, 0.5, 1, 99, 100]
    assert beyond_dead_zone(99, (100, 155)) == -1 and beyond_dead_zone(156, (100, 155)) == 1
    volts = [driver_voltage(c, 9.9, (100, 155)) for c in (-3, 0, 1, 98.6, 99.4, 155.5, 156, 253.5, 254, 300)]
    assert volts == pytest.approx([-9.9, -9.9, -9.9, -0.1, -0.1, 0.1, 0.1, 9.9, 9.9, 9.9], rel=1e-12)
    assert driver_voltage(1022, 10.0, (400, 600), bits=10) == pytest.approx(10.0) and \
        driver_voltage(601, 10.0, (400, 600), bits=10) == pytest.approx(10.0 / 422)  # 601 .. 1022


def test_adc_quantizes_and_clips_with_reproducible_noise():
    def sample(voltage, **options):
        adc = Adc("adc", **options)
        adc.setup(0.0, 1.0, {"voltage": voltage})
        adc.start()
        return [adc.do_step(0.005 * k, 0.005) or adc.get(["code"])[0] for k in range(50)]

    assert sample(2.5) == [round(2.5 * 51)] * 50 and sample(-1.0) == [0.0] * 50 and sample(7.0) == [255.0] * 50
    noisy = sample(2.5, noise_std=0.02, seed=4)
    assert noisy == sample(2.5, noise_std=0.02, seed=4) and len(set(noisy)) > 1
    assert all(c == int(c) for c in noisy)


def test_prbs_is_balanced_periodic_and_waits_for_its_start():
    signal = Signal("code", {"prbs": {"nbits": 5, "bit_time": 0.2, "low": 60, "high": 195, "start": 1.0}})
    assert signal(0.5) == 127.5
    period = 2 * 31 * 0.2
    values = [signal(1.0 + 0.2 * k + 0.1) for k in range(62)]
    assert values.count(60.0) == values.count(195.0) == 31
    assert [signal(1.1 + period + 0.2 * k) for k in range(62)] == values
    with pytest.raises(CosimError, match="prbs needs"):
        Signal("code", {"prbs": {"nbits": 5, "bit_time": 0.2}})


def test_a_manchester_prbs_keeps_an_integrator_within_one_bit():
    spec = {"nbits": 5, "bit_time": 0.2, "low": -1, "high": 1}
    times = np.arange(0, 2 * 62 * 0.2, 0.2) + 0.1  # one value per bit over a whole period
    plain = np.cumsum([Signal("u", {"prbs": spec})(t) for t in times])
    coded = np.cumsum([Signal("u", {"prbs": {**spec, "manchester": True}})(t) for t in times])
    assert np.abs(coded).max() == 1 and np.abs(plain).max() > 3  # the plain one wanders for bits on end
    assert coded[-1] == 0 and plain[-1] == 0  # both are balanced over their period


def test_changes_are_validated(tmp_path):
    text = (ROOT / "scenarios" / "identification.toml").read_text().replace("../fmus", str(ROOT / "fmus"))
    for bad, message in (('set = "plant.Bl"', "changes[0].set: slave 'plant'"),
                         ("time = 60.0", "changes[0].time: -1.0 is before the start time")):
        path = tmp_path / "bad.toml"
        replacement = {'set = "plant.Bl"': 'set = "plant.Bll"', "time = 60.0": "time = -1.0"}[bad]
        path.write_text(text.replace(bad, replacement, 1))
        with pytest.raises(CosimError, match=message.replace("[", r"\[").replace("]", r"\]")):
            load_scenario(path)


def test_a_change_after_the_stop_time_is_a_warning():
    scenario = load_scenario("identification", stop_time=25.0)
    assert any("changes[0] at t = 60 comes after the stop time 25" in w for w in scenario.warnings)


def test_identification_slave_runs_online_and_the_same_seed_gives_the_same_csv(tmp_path):
    first = run_scenario("identification", tmp_path / "a", stop_time=25.0, progress=False).frame
    second = run_scenario("identification", tmp_path / "b", stop_time=25.0, progress=False).frame
    pd.testing.assert_frame_equal(first, second)
    last = first.iloc[-1]
    assert last["identification.pole1_abs"] == pytest.approx(1.0, abs=0.01)  # the brush integrates the speed
    assert last["identification.bound"] == pytest.approx(2.17 / np.sqrt(200 - 3))  # window less 3 lags, at 10 Hz
    assert np.isfinite(first.filter(like="identification.").to_numpy()).all()
    other_seed = run_scenario("identification", tmp_path / "c", stop_time=25.0, sets=["adc.seed=2"],
                              progress=False).frame
    assert not other_seed["adc.code"].equals(first["adc.code"])


def _identified_gain(grid: np.ndarray, **options) -> float:
    """The integrator gain an identification slave finds on a brush-like integrator whose feedback is the
    grid voltage times the brush's share of it (y = v_grid / 220 * (100 + 0.05 * the summed input))."""
    identification = ArxIdentification("identification", na=1, nb=1, dead_zone=[100, 155], **options)
    identification.setup(0.0, 1.0, {})
    identification.start()
    codes = np.random.default_rng(3).choice([1.0, 254.0], len(grid))
    brush = 100 + 0.05 * np.concatenate([[0.0], np.cumsum(beyond_dead_zone(codes, (100, 155)))[:-1]])
    inputs = ["u", "y"] + (["v_grid"] if "grid_reference" in options else [])
    for k, (code, share, volts) in enumerate(zip(codes, brush, grid)):
        identification.set(inputs, [code, volts / 220 * share, volts][: len(inputs)])
        identification.do_step(0.005 * k, 0.005)
    return identification.get(["gain"])[0]


def test_identification_scaled_by_the_grid_sees_the_same_plant_at_any_grid_voltage():
    nominal, low = np.full(2000, 220.0), np.full(2000, 198.0)
    stepped = np.where(np.arange(2000) < 1000, 220.0, 198.0)
    assert _identified_gain(nominal) == pytest.approx(0.05, rel=1e-3)
    assert _identified_gain(low) == pytest.approx(0.9 * _identified_gain(nominal), rel=1e-3)  # a weak motor?
    for grid in (low, stepped):
        assert _identified_gain(grid, grid_reference=220.0) == pytest.approx(_identified_gain(nominal), rel=1e-3)

"""The FMEA data (Tables 2 and 5) and the fault-injection slave driving the plant FMU's parameters."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import PLANT_FMU
from cosim.errors import CosimError
from cosim.faults.fmea import CLASSES, FAIL_BAND_END, FAULT_PARAMETERS, HEALTHY, MODES, classify, mode_named, \
    mode_number, mode_numbered, mode_of_class
from cosim.scenario import load_scenario
from cosim.simulation import run
from cosim.slaves.fault_injection import FaultInjection


def test_the_eleven_classes_of_table_5():
    assert CLASSES == (1, 21, 22, 31, 32, 41, 42, 51, 52, 61, 62)
    assert mode_of_class(1) is None and mode_of_class(52).name == "shaft-crack"
    with pytest.raises(ValueError, match="no class 23"):
        mode_of_class(23)


@pytest.mark.parametrize("values, expected", [
    ({}, 1), ({"Ra": 1.99}, 21), ({"Ra": 2.0}, 22), ({"Ra": 0.31}, 31), ({"Ra": 0.3}, 32),
    ({"Bm": 0.5}, 41), ({"Bm": 0.85}, 42), ({"Bs": 0.1, "ks": 0.5}, 51), ({"Bs": 2e-3, "ks": 1e-2}, 52),
    ({"Bl": 1.19}, 61), ({"Bl": 1.5}, 62),
])
def test_table_5_bands(values, expected):
    assert classify(values) == expected


def test_a_plant_that_fits_no_single_class_is_refused():
    with pytest.raises(ValueError, match="no single class"):
        classify({"Ra": 1.5, "Bl": 0.8})
    with pytest.raises(ValueError, match="no single class"):
        classify({"Bs": 0.1})  # a shaft fault moves both Bs and ks (Table 5)


@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.name)
def test_severity_runs_from_healthy_to_the_fail_limit_and_agrees_with_table_5(mode):
    assert mode.parameters(0.0) == {p: HEALTHY[p] for p in mode.fail_limits}
    assert mode.parameters(1.0) == pytest.approx(mode.fail_limits, rel=1e-12)
    for severity in (0.01, 0.5, 0.99, 1.0, 1.2, FAIL_BAND_END):
        assert classify(mode.parameters(severity)) == mode.class_of(severity)
    assert mode_named(mode.name) is mode


def test_class_and_level_place_the_fault_inside_its_band():
    assert FaultInjection("f", class_id=21, level=0.5).severity(0.0) == pytest.approx(0.5)
    assert FaultInjection("f", class_id=22, level=0.0).severity(0.0) == pytest.approx(1.0)
    assert FaultInjection("f", class_id=22, level=1.0).severity(0.0) == pytest.approx(FAIL_BAND_END)
    assert 0 < FaultInjection("f", class_id=61, level=0.0).severity(0.0) < 1e-3  # the fault band is open
    assert FaultInjection("f", class_id=1).mode is None


@pytest.mark.parametrize("parameters, fragment", [
    ({"class_id": 23, "level": 0.5}, "no class 23"),
    ({"class_id": 21}, "needs a level in [0, 1]"),
    ({"class_id": 21, "level": 1.5}, "parameter 'level': must be >= 0, <= 1, not 1.5"),
    ({"class_id": 21, "level": 0.5, "mode": "bearing"}, "not both"),
    ({"mode": "bearings", "severity": 0.5}, "parameter 'mode': 'bearings' is not one of"),
])
def test_bad_fault_parameters(parameters, fragment):
    with pytest.raises(CosimError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
        FaultInjection("f", **parameters)


SCENARIO = f"""
[simulation]
stop = 6.0
step = 0.005

[slaves.plant]
fmu = "{PLANT_FMU}"

[slaves.source]
type = "signal-source"
parameters.signals = {{ va = 6.0, v_grid = 220.0, Td = 0.0 }}

[slaves.fault]
type = "fault-injection"
parameters = {{ mode = "load-friction", severity = {{ table = [[0, 0], [2, 0], [2.01, 1], [6, 1]] }} }}

[[connections]]
from = "source.va"
to = "plant.va"
[[connections]]
from = "source.v_grid"
to = "plant.v_grid"
[[connections]]
from = "source.Td"
to = "plant.Td"
[[connections]]
from = "fault.Bl"
to = "plant.Bl"

[record]
variables = ["plant.w_l", "fault.Bl", "fault.class", "fault.severity"]
"""


def test_the_injector_drives_the_plant_fmus_tunable_parameter_during_the_run(tmp_path):
    path = tmp_path / "inject.toml"
    path.write_text(SCENARIO)
    frame = run(load_scenario(path), tmp_path, progress=False).frame.set_index("time")
    speed = frame["plant.w_l"]
    # steady speed of the motor and load: Km va / Ra over the total friction Bm + Bl (Ke is negligible)
    assert speed.loc[1.95] == pytest.approx(1.0 * 6.0 / 0.8 / (0.1 + 0.4), rel=0.01)
    assert speed.loc[6.0] == pytest.approx(1.0 * 6.0 / 0.8 / (0.1 + 1.2), rel=0.01)
    assert frame.loc[1.5, "fault.class"] == 1 and frame.loc[3.0, "fault.class"] == 62
    assert np.all(np.diff(frame["fault.severity"].to_numpy()) >= 0)


def test_the_modes_limits_and_classes_are_table_5s():
    assert [(m.name, m.fail_limits, m.fault_class, m.fail_class) for m in MODES] == [
        ("armature-wear", {"Ra": 2.0}, 21, 22), ("armature-short", {"Ra": 0.3}, 31, 32),
        ("bearing", {"Bm": 0.85}, 41, 42), ("shaft-crack", {"Bs": 2.5e-3, "ks": 1.25e-2}, 51, 52),
        ("load-friction", {"Bl": 1.2}, 61, 62)]
    assert HEALTHY == {"Ra": 0.8, "La": 0.01, "Km": 1.0, "Ke": 1e-4, "Jm": 0.01, "Bm": 0.1, "Bs": 0.2, "ks": 1.0,
                       "Jl": 0.02, "Bl": 0.4}
    assert FAULT_PARAMETERS == ("Ra", "Bm", "Bs", "ks", "Bl") and FAIL_BAND_END == 1.5


@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.name)
def test_the_severity_path_is_geometric_to_the_end_of_the_fail_band(mode):
    for severity in (0.25, 0.5, 1.5):
        expected = {p: HEALTHY[p] * (limit / HEALTHY[p]) ** severity for p, limit in mode.fail_limits.items()}
        assert mode.parameters(severity) == pytest.approx(expected, rel=1e-12)
    ra = mode_named("armature-wear").parameters(0.5)["Ra"]
    assert ra == pytest.approx(np.sqrt(0.8 * 2.0)) and mode_named("armature-wear").parameters(1.5)["Ra"] == \
        pytest.approx(2.0 * np.sqrt(2.0 / 0.8))


@pytest.mark.parametrize("severity", [-1e-12, float("nan")])
def test_a_severity_below_zero_is_refused(severity):
    with pytest.raises(ValueError, match=rf"^a severity must be >= 0, not {severity}$"):
        MODES[0].parameters(severity)


def test_the_classes_of_a_severity_at_the_ends_of_the_bands():
    mode = mode_named("bearing")
    assert [mode.class_of(s) for s in (0.0, 1e-12, 0.999999, 1.0, 1.5)] == [1, 41, 41, 42, 42]
    assert mode.severity_band(41) == (0.0, 1.0) and mode.severity_band(42) == (1.0, FAIL_BAND_END)
    with pytest.raises(ValueError, match=r"^class 51 is not a class of failure mode 'bearing'$"):
        mode.severity_band(51)


@pytest.mark.parametrize("name, parameter", [("armature-wear", "Ra"), ("armature-short", "Ra"), ("bearing", "Bm"),
                                             ("load-friction", "Bl")])
def test_the_fail_limit_is_met_within_a_relative_1e_12(name, parameter):
    """Table 5's fail band starts at the limit; a value 0.5e-12 short of it (relative: rounding) is failed,
    2e-12 short is not, on either side of the healthy value."""
    mode = mode_named(name)
    limit, healthy = mode.fail_limits[parameter], HEALTHY[parameter]
    towards_healthy = np.sign(healthy - limit)
    assert classify({parameter: limit * (1 + towards_healthy * 0.5e-12)}) == mode.fail_class
    assert classify({parameter: limit * (1 + towards_healthy * 2e-12)}) == mode.fault_class
    assert classify({parameter: healthy * (1 - towards_healthy * 1e-9)}) == mode.fault_class


def test_the_shaft_fails_only_when_both_of_its_parameters_are_at_their_limits():
    assert classify({"Bs": 2.5e-3, "ks": 1.25e-2}) == 52
    assert classify({"Bs": 2.5e-3, "ks": 1.3e-2}) == 51 and classify({"Bs": 2.6e-3, "ks": 1.25e-2}) == 51
    with pytest.raises(ValueError, match="no single class"):
        classify({"Bs": 0.1, "ks": 1.0})  # ks exactly healthy: Bs alone moved


def test_the_untouched_parameters_must_be_healthy_within_a_relative_1e_12():
    """Bl a hair below healthy moves it away from its mode's band: healthy if within 1e-12, else refused."""
    assert classify({"Ra": 1.5, "Bl": 0.4 * (1 - 1e-13)}) == 21
    with pytest.raises(ValueError, match=r"^the parameters \{.*\} match no single class of Table 5$"):
        classify({"Ra": 1.5, "Bl": 0.4 * (1 - 1e-11)})
    with pytest.raises(ValueError, match="no single class"):
        classify({"Bm": 0.1 * (1 - 1e-11)})  # alone, moved the wrong way: no mode's band


def test_unknown_modes_and_classes_are_named_with_the_valid_ones():
    with pytest.raises(ValueError, match=r"^no failure mode 'bearings' \(the modes are armature-wear, "
                                         r"armature-short, bearing, shaft-crack, load-friction\)$"):
        mode_named("bearings")
    with pytest.raises(ValueError, match=r"^no class 23 in Table 5 \(the classes are 1, 21, 22, 31, 32, 41, 42, "
                                         r"51, 52, 61, 62\)$"):
        mode_of_class(23)
    assert [mode_of_class(c).name for c in CLASSES[1:]] == [m.name for m in MODES for _ in (0, 1)]


def test_a_modes_number_is_its_place_in_table_2_from_one():
    assert [mode_number(m.name) for m in MODES] == [1, 2, 3, 4, 5]
    assert mode_number("armature-wear") == 1 and mode_number("load-friction") == 5
    assert all(mode_numbered(mode_number(m.name)) is m for m in MODES)
    for number in (0, len(MODES) + 1):
        with pytest.raises(ValueError, match=f"^no failure mode numbered {number} .*numbered 1 to 5"):
            mode_numbered(number)

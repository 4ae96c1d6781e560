"""Connection-file validation: every mistake is named with the file, the key and what is wrong."""

from __future__ import annotations

import pytest

from cosim.errors import CosimError, ScenarioError
from cosim.scenario import load_scenario
from conftest import PLANT_FMU, ROOT

GOOD = f"""
[simulation]
stop = 1.0
step = 0.01

[slaves.plant]
fmu = "{PLANT_FMU}"

[slaves.source]
type = "signal-source"
parameters.signals = {{ va = 1.0, v_grid = 220.0 }}

[[connections]]
from = "source.va"
to = "plant.va"

[[connections]]
from = "source.v_grid"
to = "plant.v_grid"
"""


def write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def error_of(tmp_path, text, **overrides) -> str:
    with pytest.raises(CosimError) as caught:
        load_scenario(write(tmp_path, text), **overrides)
    return str(caught.value)


def test_good_scenario_loads_and_warns_about_the_unconnected_input(tmp_path):
    scenario = load_scenario(write(tmp_path, GOOD))
    assert [str(c) for c in scenario.connections] == ["source.va -> plant.va", "source.v_grid -> plant.v_grid"]
    assert scenario.warnings == [f"{tmp_path / 's.toml'}: input 'plant.Td' is not connected; it keeps its start value"]
    assert "plant.v_fb" in scenario.record_columns and scenario.record_interval_steps == 1


def test_malformed_toml_names_the_file_and_line(tmp_path):
    message = error_of(tmp_path, "[simulation\nstop = 1\n")
    assert "s.toml" in message and "not valid TOML" in message and "line 1" in message


def test_unknown_key_suggests_the_nearest(tmp_path):
    message = error_of(tmp_path, GOOD.replace("step = 0.01", "stpe = 0.01"))
    assert "simulation.stpe: unknown key (did you mean 'step'?)" in message


def test_unknown_variable_suggests_the_nearest(tmp_path):
    message = error_of(tmp_path, GOOD.replace('to = "plant.va"', 'to = "plant.vaa"'))
    assert "connections[0].to: slave 'plant'" in message and "has no variable 'vaa' (did you mean 'va'?)" in message


def test_unknown_slave_suggests_the_nearest(tmp_path):
    message = error_of(tmp_path, GOOD.replace('from = "source.va"', 'from = "sourc.va"'))
    assert "connections[0].from: unknown slave 'sourc' (did you mean 'source'?)" in message


def test_connection_must_go_from_an_output_to_an_input_or_a_tunable_parameter(tmp_path):
    message = error_of(tmp_path, GOOD.replace('to = "plant.va"', 'to = "plant.v_fb"'))
    assert "connections[0].to: 'plant.v_fb' is output, not an input or a tunable parameter" in message
    message = error_of(tmp_path, GOOD.replace('from = "source.va"', 'from = "plant.va"'))
    assert "connections[0].from: 'plant.va' is input, not an output" in message


def test_an_input_driven_twice_is_refused(tmp_path):
    message = error_of(tmp_path, GOOD.replace('to = "plant.v_grid"', 'to = "plant.va"'))
    assert "connections[1].to: 'plant.va' is already driven by connections[0]" in message


def test_type_mismatch_is_refused(tmp_path, fmi2_cs_fmu):
    text = GOOD + f'[slaves.gain]\nfmu = "{fmi2_cs_fmu}"\n[[connections]]\nfrom = "gain.count"\nto = "plant.Td"\n'
    message = error_of(tmp_path, text)
    assert "type mismatch: 'gain.count' is Integer, 'plant.Td' is Real" in message


def test_missing_fmu_and_not_an_fmu(tmp_path):
    message = error_of(tmp_path, GOOD.replace(str(PLANT_FMU), "nowhere/Plant.fmu"))
    assert "slaves.plant.fmu: FMU file not found" in message
    write(tmp_path, "not a zip", "bad.fmu")
    message = error_of(tmp_path, GOOD.replace(str(PLANT_FMU), "bad.fmu"))
    assert "slaves.plant.fmu:" in message and "is not an FMU" in message


def test_start_value_of_an_unknown_variable_or_an_output(tmp_path):
    message = error_of(tmp_path, GOOD + '\n[slaves.plant.start]\nBll = 1.0\n')
    assert "slaves.plant.start.Bll: slave 'plant'" in message and "(did you mean 'Bl'?)" in message


def test_unknown_python_slave_type_and_parameter(tmp_path):
    message = error_of(tmp_path, GOOD.replace('type = "signal-source"', 'type = "signal-sorce"'))
    assert "unknown Python slave type 'signal-sorce' (did you mean 'signal-source'?)" in message
    message = error_of(tmp_path, GOOD.replace("parameters.signals", "parameters.signal"))
    assert "slaves.source.parameters.signal: slave type 'signal-source' has no such parameter (did you mean 'signals'?)" in message


def test_record_interval_must_be_a_multiple_of_the_step(tmp_path):
    message = error_of(tmp_path, GOOD + '\n[record]\ninterval = 0.015\n')
    assert "record.interval: 0.015 is not a positive multiple of the step 0.01" in message


def test_overrides_are_checked_too(tmp_path, fmi2_cs_fmu):
    path = write(tmp_path, GOOD)
    with pytest.raises(CosimError, match="--set plant.Bl: expected SLAVE.NAME=VALUE"):
        load_scenario(path, sets=["plant.Bl"])
    with pytest.raises(ScenarioError, match=r"slaves.plant.start.Bx \(given with --set or by a campaign\): .*has no variable .Bx."):
        load_scenario(path, sets=["plant.Bx=1"])
    with pytest.raises(ScenarioError, match=r"slaves.plant.fmu \(given with --fmu\): .*Gain.fmu cannot take"):
        load_scenario(path, fmus=[f"plant={fmi2_cs_fmu}"])


def test_a_swapped_fmu_is_refused_with_every_connection_and_start_value_it_cannot_take(tmp_path, fmi2_cs_fmu):
    """The gain FMU has an input u, an output y and a parameter k, none of the plant's names."""
    path = write(tmp_path, GOOD + '\n[slaves.plant.start]\nBl = 0.8\n')
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path, fmus=[f"plant={fmi2_cs_fmu}"])
    message = str(caught.value)
    assert "cannot take 3 of the scenario's connections and start values" in message
    for problem in ("connections[0].to: no variable 'va'", "connections[1].to: no variable 'v_grid'",
                    "slaves.plant.start.Bl: no variable 'Bl'"):
        assert problem in message
    assert load_scenario(path, sets=["plant.Bl=0.8"]).start_values["plant"] == {"Bl": 0.8}


def test_a_column_has_its_declared_unit_or_that_of_the_variable_it_feeds():
    scenario = load_scenario("open-loop", 1.0, [])
    assert scenario.unit_of("plant.w_m") == "rad/s"  # the FMU's declaration
    assert scenario.unit_of("source.va") == "V"  # a generic source: the plant input it drives
    assert scenario.unit_of("plant.nothing") == ""


def test_a_connection_takes_a_factor_and_an_offset_and_step_can_be_overridden(tmp_path):
    text = GOOD.replace('to = "plant.va"', 'to = "plant.va"\nfactor = 2.0\noffset = -0.5')
    scenario = load_scenario(write(tmp_path, text), step=0.02)
    assert [str(c) for c in scenario.connections][0] == "source.va -> plant.va (x 2 + -0.5)"
    assert scenario.step == 0.02 and scenario.overrides["step"] == 0.02
    assert "connections[0].factor: must be a finite number, not 'two'" in \
        error_of(tmp_path, GOOD.replace('to = "plant.va"', 'to = "plant.va"\nfactor = "two"'))
    assert "--step: must be positive, not -1" in error_of(tmp_path, GOOD, step=-1.0)


def test_set_reaches_one_entry_of_a_table_parameter():
    """`--set source.signals.v_grid=198` changes the grid and keeps the source's other signals."""
    scenario = load_scenario(ROOT / "scenarios" / "fault-data.toml", sets=["source.signals.v_grid=198.0"])
    signals = scenario.slaves["source"].parameters.signals
    assert signals["v_grid"] == 198.0 and set(signals) == {"code", "v_grid", "Td"}
    with pytest.raises(CosimError, match="adc"):
        load_scenario(ROOT / "scenarios" / "fault-data.toml", sets=["adc.noise_std.x=1.0"])  # not a table

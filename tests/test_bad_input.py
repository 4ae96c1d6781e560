"""Inputs that once escaped as tracebacks: each must now be one line on stderr and a non-zero exit code."""

from __future__ import annotations

import pytest

from conftest import ROOT
from test_cli import assert_one_line_error, cosim

OPEN_LOOP = (ROOT / "scenarios" / "open-loop.toml").read_text().replace("../fmus", str(ROOT / "fmus"))
MULTISTEP = (ROOT / "scenarios" / "multistep.toml").read_text().replace("../fmus", str(ROOT / "fmus"))
IDENTIFICATION = (ROOT / "scenarios" / "identification.toml").read_text().replace("../fmus", str(ROOT / "fmus"))


@pytest.mark.parametrize("text, fragment", [
    (OPEN_LOOP.replace("step = 0.005", "step = nan"), "simulation.step: must be a finite number"),
    (OPEN_LOOP.replace("stop = 10.0", "stop = inf"), "simulation.stop: must be a finite number"),
    (OPEN_LOOP.replace("stop = 10.0", "stop = 10.0025"), "not a whole number of steps"),
    (OPEN_LOOP.replace("tolerance = 1e-6", "tolerance = -1.0"), "slaves.plant.tolerance: must lie in [1e-15, 1)"),
    (OPEN_LOOP.replace("interval = 0.005", "interval = inf"), "record.interval: must be a finite number"),
    (IDENTIFICATION.replace("v_ref = 5.0", "v_ref = 0"), "slaves.adc.parameters.v_ref: must be > 0, not 0"),
    (IDENTIFICATION.replace("nbits = 5", "nbits = 0"), "prbs needs 2 <= nbits"),
    (IDENTIFICATION.replace("v_max = 12.0", 'v_max = "abc"'), "slaves.dac.parameters.v_max: must be a number, not 'abc'"),
    (IDENTIFICATION.replace("validate_every = 10", "validate_every = 0"), "slaves.identification.parameters.validate_every: must be >= 1, not 0"),
    (IDENTIFICATION.replace("decimation = 20", "decimation = 0"), "slaves.identification.parameters.decimation: must be >= 1"),
    (IDENTIFICATION.replace("window = 200", "window = 200, reset_on_drift = 20.0, drift_window = 6"),
     "slaves.identification.parameters.drift_window: must exceed the 6 parameters of the model, not 6"),
    (IDENTIFICATION.replace('set = "plant.Bl"', 'set = "plant.va"'), "is driven by a connection"),
    (MULTISTEP.replace("lambda1 = 0.999", "lambda1 = 1.5"), "slaves.identification.parameters.lambda1: must be > 0, <= 1, not 1.5"),
    (MULTISTEP.replace("adapt_every = 2.0", "adapt_every = 2.0\nprediction_steps = []"), "slaves.flc.parameters.prediction_steps: must be an array of numbers"),
    (MULTISTEP.replace("model_dt = 0.1", "model_dt = -0.1"), "slaves.flc.parameters.model_dt: must be > 0, not -0.1"),
    (MULTISTEP.replace("judge_after = 10.0", "judge_after = 10.0, window = 0"), "slaves.monitor.parameters.window: must be > 0, not 0"),
    (OPEN_LOOP.replace('type = "signal-source"', ""), "slaves.source: needs exactly one of 'fmu' (an FMU file) or 'type'"),
    (IDENTIFICATION.replace("window = 200", "wxqzv = 200"), "slaves.identification.parameters.wxqzv: slave type "
     "'arx-identification' has no such parameter; its parameters: method, na, nb"),
])
def test_bad_scenario_values(tmp_path, text, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    result = cosim("run", path, "--out", tmp_path, "--no-progress")
    assert_one_line_error(result, fragment)
    assert len(result.stderr.strip()) <= 300  # the fuzz suite's bound (a list of every slave type broke it)


def test_overrides_on_a_slave_that_is_not_a_table(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(OPEN_LOOP.replace("[slaves.source]", "[slaves]\nsrc = 3\n\n[slaves.source]"))
    assert_one_line_error(cosim("run", path, "--set", "src.x=1"), "slaves.src: must be a table")


def test_unwritable_output_and_unreadable_comparison(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert_one_line_error(cosim("run", "open-loop", "--out", blocker / "sub", "--no-progress"),
                          "cannot write results into")
    reference = ROOT / "results" / "open-loop" / "open-loop.csv"
    assert_one_line_error(cosim("compare", reference, tmp_path), "cannot read")
    text = tmp_path / "text.csv"
    text.write_text("time,a\nx,1\ny,2\n")
    assert_one_line_error(cosim("compare", text, reference), "column 'time' is not numeric")


def test_identify_refuses_a_change_at_the_start(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(IDENTIFICATION.replace("time = 60.0", "time = 0.0"))
    assert_one_line_error(cosim("identify", path, "--out", tmp_path, "--no-progress"), "fewer than 100 samples at 10 Hz")

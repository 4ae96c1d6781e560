"""The `cosim` command end to end, as a user runs it: results, exit codes, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import pandas as pd
import pytest

from cosim.compare import compare_files
from conftest import PLANT_FMU, ROOT

REFERENCE = ROOT / "results" / "open-loop"  # the committed result is the reference the tests compare against


def cosim(*args, cwd=ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def assert_one_line_error(result: subprocess.CompletedProcess, *fragments: str) -> None:
    assert result.returncode != 0
    assert "Traceback" not in result.stderr
    lines = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(lines) == 1, result.stderr
    for fragment in fragments:
        assert fragment in lines[0]


def test_run_open_loop_writes_csv_and_side_file_matching_the_reference(tmp_path):
    result = cosim("run", "open-loop", "--out", tmp_path, "--no-progress")
    assert result.returncode == 0, result.stderr
    csv, side = tmp_path / "open-loop.csv", tmp_path / "open-loop.json"
    frame = pd.read_csv(csv)
    assert list(frame.columns[:3]) == ["time", "plant.v_fb", "plant.v_hv"] and len(frame) == 2001
    metadata = json.loads(side.read_text())
    assert metadata["status"] == "ok" and len(metadata["scenario_sha256"]) == 64
    assert {"fmpy", "numpy", "casadi"} <= set(metadata["versions"])
    comparison = compare_files(csv, REFERENCE / "open-loop.csv", rtol=1e-6, atol=1e-9)
    assert comparison.passed, comparison.worst


def test_set_changes_the_result_and_stop_time_shortens_it(tmp_path):
    result = cosim("run", "open-loop", "--out", tmp_path, "--set", "plant.Bl=1.2", "--stop-time", "3",
                   "--no-progress")
    assert result.returncode == 0, result.stderr
    frame = pd.read_csv(tmp_path / "open-loop.csv")
    assert frame["time"].iloc[-1] == pytest.approx(3.0)
    reference = pd.read_csv(REFERENCE / "open-loop.csv").iloc[: len(frame)]
    assert frame["plant.w_l"].max() < 0.5 * reference["plant.w_l"].max()  # more load friction, slower load
    outside = cosim("compare", tmp_path / "open-loop.csv", REFERENCE / "open-loop.csv")
    assert outside.returncode == 1 and "OUTSIDE" in outside.stdout and "worst signal: plant." in outside.stdout


def test_fmu_swap_works_when_the_interface_fits_and_fails_clearly_when_not(tmp_path, fmi2_cs_fmu, fmi2_me_plant):
    """The FMI 2.0 export of the plant fits the scenario and gives the reference results."""
    fits = cosim("run", "open-loop", "--out", tmp_path, "--fmu", f"plant={fmi2_me_plant}", "--no-progress")
    assert fits.returncode == 0, fits.stderr
    assert compare_files(tmp_path / "open-loop.csv", REFERENCE / "open-loop.csv", 1e-9, 1e-12).passed
    misfit = cosim("run", "open-loop", "--out", tmp_path, "--fmu", f"plant={fmi2_cs_fmu}")
    assert_one_line_error(misfit, "open-loop.toml", "slaves.plant.fmu (given with --fmu)", "cannot take 5",
                          "connections[0].to: no variable 'va'", "connections[2].to: no variable 'Td'",
                          "slaves.plant.start.feedback.y: no variable 'feedback.y'")


def test_malformed_toml_unknown_variable_and_missing_fmu_are_one_line_errors(tmp_path):
    text = (ROOT / "scenarios" / "open-loop.toml").read_text().replace("../fmus", str(ROOT / "fmus"))
    broken = tmp_path / "broken.toml"
    broken.write_text(text.replace("[simulation]", "[simulation"))
    assert_one_line_error(cosim("run", broken), "broken.toml", "not valid TOML")
    unknown = tmp_path / "unknown.toml"
    unknown.write_text(text.replace('to = "plant.Td"', 'to = "plant.Tdd"'))
    assert_one_line_error(cosim("run", unknown), "unknown.toml", "connections[2].to", "did you mean 'Td'?")
    missing = tmp_path / "missing.toml"
    missing.write_text(text.replace("AnodePlant.fmu", "Nowhere.fmu"))
    assert_one_line_error(cosim("run", missing), "missing.toml", "slaves.plant.fmu", "FMU file not found")
    assert_one_line_error(cosim("run", "open-lop"), "no scenario 'open-lop'", "did you mean 'open-loop'?")


def test_a_failure_mid_run_stops_with_a_message_and_keeps_the_rows_so_far(tmp_path):
    """A NaN signal is refused before the run (exit 2); a plant that fails mid-run (its rotor inertia set to
    0 at 7 s: a NaN derivative) ends it with exit 4, the rows before kept (the recorder's own NaN check is
    tested in test_observers)."""
    text = (ROOT / "scenarios" / "open-loop.toml").read_text().replace("../fmus", str(ROOT / "fmus"))
    path = tmp_path / "nan.toml"
    path.write_text(text.replace("[7.0, 3.0]", "[7.0, nan]"))
    refused = cosim("run", path, "--out", tmp_path, "--no-progress")
    assert refused.returncode == 2
    assert_one_line_error(refused, "slaves.source.parameters.signals: signal 'va': steps[5][1] (a value) must be "
                                   "a finite number, not nan")
    path.write_text(text + "\n[[changes]]\ntime = 7.0\nset = \"plant.Jm\"\nvalue = 0.0\n")
    result = cosim("run", path, "--out", tmp_path, "--no-progress")
    assert result.returncode == 4
    assert_one_line_error(result, "FMU 'plant'", "NaN")
    frame = pd.read_csv(tmp_path / "nan.csv")
    assert frame["time"].iloc[-1] == pytest.approx(7.0) and not frame.isna().any().any()
    side = json.loads((tmp_path / "nan.json").read_text())
    assert side["status"] == "failed" and "NaN" in side["error"] and side["rows"] == len(frame)


def test_info_lists_inputs_outputs_and_fault_parameters():
    result = cosim("info", PLANT_FMU)
    assert result.returncode == 0, result.stderr
    assert "FMI version  3.0" in result.stdout and "Model Exchange" in result.stdout
    rows = {line.split()[0]: line.split()[1] for line in result.stdout.splitlines()[9:] if line.strip()
            and not line.strip().startswith("(")}
    for name in ("va", "v_grid", "Td"):
        assert rows[name] == "input"
    for name in ("v_fb", "v_hv", "w_m", "w_l", "brush_angle"):
        assert rows[name] == "output"
    for name in ("Ra", "La", "Bm", "Bs", "ks", "Bl", "Jm", "Jl", "Km", "Ke"):
        assert rows[name] == "parameter"
    assert_one_line_error(cosim("info", ROOT / "pyproject.toml"), "not an FMU")


def test_build_fmu_command(tmp_path):
    result = cosim("build-fmu", ROOT / "modelica" / "AnodeRegulator.mo", "AnodeRegulator.AnodePlant",
                   "-o", tmp_path / "P.fmu")
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "P.fmu").exists() and "validated" in result.stdout
    bad = cosim("build-fmu", ROOT / "modelica" / "AnodeRegulator.mo", "AnodeRegulator.Nothing", "-o",
                tmp_path / "N.fmu")
    assert_one_line_error(bad, "AnodeRegulator.Nothing")


def test_build_fmu_co_simulation_command(tmp_path):
    result = cosim("build-fmu", ROOT / "modelica" / "AnodeRegulator.mo", "AnodeRegulator.AnodePlant",
                   "--interface", "co-simulation", "-o", tmp_path / "P.fmu")
    assert result.returncode == 0, result.stderr
    assert "FMI 3.0 Co-Simulation, validated" in result.stdout
    model = tmp_path / "M.mo"
    model.write_text("model M\n  Real x(start = 1);\nequation\n  der(x) = -x * x;\nend M;\n")
    refused = cosim("build-fmu", model, "M", "--interface", "co-simulation", "-o", tmp_path / "M.fmu")
    assert refused.returncode == 2
    assert_one_line_error(refused, "der(x) is not affine in the states", "export it as Model Exchange")


def test_help_explains_every_command():
    result = cosim("--help")
    for command in ("run", "info", "compare", "build-fmu"):
        assert command in result.stdout
    assert "--fmu SLAVE=PATH" in cosim("run", "--help").stdout


def test_list_shows_every_scenario_and_campaign_with_its_description():
    result = cosim("list", cwd=ROOT / "tests")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    names = {line.split()[0] for line in lines if line.startswith("  ")}
    assert names == {p.stem for p in (ROOT / "scenarios").glob("*.toml")} | \
        {p.stem for p in (ROOT / "scenarios" / "campaigns").glob("*.toml")}
    multistep = next(line for line in lines if line.split()[0] == "multistep")
    assert "(paper Fig. 9)" in multistep and len(multistep) <= 126  # not cut at an abbreviation, one line


def test_a_run_writes_no_progress_frames_into_a_log(tmp_path):
    result = cosim("run", "open-loop", "--stop-time", "150", "--out", tmp_path)  # long enough for a bar
    assert result.returncode == 0, result.stderr
    assert "\r" not in result.stderr and "step/s" not in result.stderr  # stderr is a pipe, not a terminal


def test_a_reader_that_closes_stdout_early_ends_the_command_quietly():
    """`cosim list | head -2` ended with "error: unexpected BrokenPipeError" (exit 3): the reader closes the
    pipe before the command writes, and the command exits 0 without a word."""
    process = subprocess.Popen([sys.executable, "-m", "cosim", "list"], cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    process.stdout.close()
    stderr = process.stderr.read()
    assert (process.wait(timeout=300), stderr) == (0, "")


def test_a_broken_pipe_that_is_not_stdout_is_still_an_unexpected_error(monkeypatch, capsys):
    from cosim import cli

    def broken(args):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(cli, "_list", broken)
    assert cli.main(["list"]) == 3
    assert capsys.readouterr().err.startswith("error: unexpected BrokenPipeError: [Errno 32] Broken pipe")

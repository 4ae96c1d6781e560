"""Issue 14's defects, one test each: typed parameters, record.file, schedules of coprime multiples, broken
FMU binaries and crash isolation, input mistakes that once exited 3 or hung, messages, accepted nonsense,
point files, and the Python API's argument checks. (Signals: test_signals.py; the fuzz suite: test_fuzz.py.)"""

from __future__ import annotations

import json
import os
import re
import stat
import zipfile

import numpy as np
import pandas as pd
import pytest

from conftest import ROOT
from test_cli import assert_one_line_error, cosim

OPEN_LOOP = (ROOT / "scenarios" / "open-loop.toml").read_text().replace("../fmus", str(ROOT / "fmus"))
MULTISTEP = (ROOT / "scenarios" / "multistep.toml").read_text().replace("../fmus", str(ROOT / "fmus"))
IDENTIFICATION = (ROOT / "scenarios" / "identification.toml").read_text().replace("../fmus", str(ROOT / "fmus"))


def scenario(tmp_path, text: str, name: str = "s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


# -- 1: typed slave parameters -------------------------------------------------------------------------------
@pytest.mark.parametrize("value, fragment", [
    ("flase", "slaves.flc.parameters.adaptive (given with --set or by a campaign): must be true or false, not 'flase'"),
    ("maybe", "must be true or false, not 'maybe'"),
])
def test_a_boolean_parameter_takes_only_true_or_false(tmp_path, value, fragment):
    result = cosim("run", "multistep", "--set", f"flc.adaptive={value}", "--stop-time", "0.1", "--out", tmp_path)
    assert result.returncode == 2
    assert_one_line_error(result, fragment)


def test_a_misspelt_parameter_gets_the_nearest_name(tmp_path):
    result = cosim("run", "multistep", "--set", "flc.adaptiv=false", "--stop-time", "0.1", "--out", tmp_path)
    assert result.returncode == 2
    assert_one_line_error(result, "has no parameter or variable 'adaptiv' (did you mean 'adaptive'?)")


def test_every_slave_declares_its_parameters_and_info_shows_them():
    from cosim.slaves.python_slave import registered_types, slave_class

    for type_name in registered_types():
        cls = slave_class(type_name)
        assert cls.PARAMETERS, type_name
        assert all(p.description for p in cls.PARAMETERS), type_name
        shown = cosim("info", type_name)
        assert shown.returncode == 0
        for p in cls.PARAMETERS:
            assert f"  {p.name} " in shown.stdout
    assert "noise_std  real     0.0               >= 0                      V" in cosim("info", "adc").stdout
    assert ", ".join(registered_types()) in cosim("run", "--help").stdout


# -- 2: Ctrl-C inside CVode's right-hand side ------------------------------------------------------------------
def test_an_interrupt_inside_cvodes_callback_stops_the_run(tmp_path, monkeypatch):
    """A KeyboardInterrupt raised in the right-hand side CVode calls back (where a Ctrl-C lands most of the
    time in a Model Exchange run) stops the run as an interrupt: ctypes used to print and swallow it, and the
    run went on (or became a false "right-hand side routine failed")."""
    import itertools

    from cosim.scenario import load_scenario
    from cosim.simulation import run

    loaded = load_scenario("open-loop", stop_time=2.0)
    plant_type = type(loaded.slaves["plant"])
    start = plant_type.start

    def start_then_interrupt(self) -> None:
        start(self)
        set_time, calls = self.solver.set_time, itertools.count()

        def interrupting(t):
            if next(calls) == 50:  # a few steps into the integration, from inside CVode's callback
                raise KeyboardInterrupt
            set_time(t)

        self.solver.set_time = interrupting

    monkeypatch.setattr(plant_type, "start", start_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        run(loaded, tmp_path, progress=False)


# -- 5: record.file ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("file", ["x.json", "../../x.csv", "/tmp/x.csv", "/dev/null", "a\\u0000.csv", ".csv"])
def test_record_file_stays_a_csv_inside_the_output_folder(tmp_path, file):
    path = scenario(tmp_path, OPEN_LOOP.replace("interval = 0.005", f'interval = 0.005\nfile = "{file}"'))
    result = cosim("run", path, "--out", tmp_path / "out", "--stop-time", "0.1", "--no-progress")
    assert result.returncode == 2
    assert_one_line_error(result, "record.file: must")
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())


# -- 7: step_multiple ---------------------------------------------------------------------------------------------
def test_coprime_and_huge_step_multiples_need_no_schedule_of_their_period(tmp_path):
    text = OPEN_LOOP.replace("tolerance = 1e-6", "tolerance = 1e-6\nstep_multiple = 99991") \
        .replace('type = "signal-source"', 'type = "signal-source"\nstep_multiple = 99989')
    result = cosim("run", scenario(tmp_path, text), "--stop-time", "0.5", "--out", tmp_path, "--no-progress")
    assert result.returncode == 0, result.stderr
    huge = OPEN_LOOP.replace("tolerance = 1e-6", f"tolerance = 1e-6\nstep_multiple = {2 ** 63}")
    result = cosim("run", scenario(tmp_path, huge), "--stop-time", "0.5", "--out", tmp_path, "--no-progress")
    assert result.returncode == 0, result.stderr
    frame = pd.read_csv(tmp_path / "s.csv")
    assert len(frame) == 101  # the plant held its start values, stepping once at the end


# -- 8: broken FMU binaries, crash isolation ------------------------------------------------------------------------
def _rebuilt(tmp_path, change) -> str:
    """The committed plant with its binary changed by `change(bytes) -> bytes or None` (None: removed)."""
    source = ROOT / "fmus" / "AnodePlant.fmu"
    target = tmp_path / "Broken.fmu"
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(target, "w") as new:
        for item in old.infolist():
            data = old.read(item)
            if item.filename.endswith(".so"):
                data = change(data)
                if data is None:
                    continue
            new.writestr(item, data)
    return str(target)


@pytest.mark.parametrize("change, fragment", [
    (lambda data: None, "has no binary for this platform"),
    (lambda data: b"not a library at all" * 100, "is not a shared library (no ELF header)"),
    (lambda data: data[:18] + (183).to_bytes(2, "little") + data[20:], "built for another processor"),
    (lambda data: data[: len(data) // 2], "is truncated"),
    (lambda data: (ROOT / "cosim" / "__init__.py").read_bytes() and
     open(next(p for p in ("/lib/x86_64-linux-gnu/libz.so.1", "/usr/lib/x86_64-linux-gnu/libz.so.1")
                   if os.path.exists(p)), "rb").read(), "does not export the FMI 3.0 ModelExchange functions"),
])
def test_a_broken_binary_is_refused_when_the_scenario_is_loaded(tmp_path, change, fragment):
    fmu = _rebuilt(tmp_path, change)
    result = cosim("run", "open-loop", "--fmu", f"plant={fmu}", "--out", tmp_path, "--no-progress")
    assert result.returncode == 2
    assert_one_line_error(result, "slaves.plant.fmu (given with --fmu)", fragment)
    assert not (tmp_path / "open-loop.csv").exists()  # refused before anything ran


def test_an_unsafe_zip_entry_is_refused(tmp_path):
    fmu = tmp_path / "Unsafe.fmu"
    with zipfile.ZipFile(ROOT / "fmus" / "AnodePlant.fmu") as old, zipfile.ZipFile(fmu, "w") as new:
        for item in old.infolist():
            new.writestr(item, old.read(item))
        new.writestr("/etc/evil", b"")
    result = cosim("run", "open-loop", "--fmu", f"plant={fmu}", "--out", tmp_path, "--no-progress")
    assert_one_line_error(result, "is not a safe FMU: its entry '/etc/evil'")


def _crash_scenario(tmp_path, fmu, isolate: bool):
    return scenario(tmp_path, f"""
[simulation]
stop = 3.0
step = 0.01

[slaves.source]
type = "signal-source"
parameters.signals = {{ u = {{ table = [[0, 0], [3, 3]] }} }}

[slaves.crashing]
fmu = "{fmu}"
isolate = {str(isolate).lower()}

[slaves.crashing.start]
terminate_at = 2.0

[[connections]]
from = "source.u"
to = "crashing.u"

[record]
variables = ["crashing.y", "crashing.x"]
""", "crash.toml")


def test_an_isolated_fmu_that_segfaults_is_an_error_and_its_rows_stay(tmp_path, crashing_fmu):
    result = cosim("run", _crash_scenario(tmp_path, crashing_fmu, True), "--out", tmp_path, "--no-progress", "-v")
    assert result.returncode == 4, result.stderr
    assert_one_line_error(result, "FMU 'crashing' (conformance2.fmu) crashed during step at t = 1.99",
                          "killed by SIGSEGV")
    frame = pd.read_csv(tmp_path / "crash.csv")
    assert frame["time"].iloc[-1] == pytest.approx(1.99) and len(frame) == 200
    assert np.allclose(frame["crashing.y"], frame["time"])  # y = u = t
    side = json.loads((tmp_path / "crash.json").read_text())
    assert side["status"] == "failed" and "SIGSEGV" in side["error"] and side["rows"] == 200
    assert "[ERROR] crashing now" in side["log"]  # the FMU's stderr went into the log, shown with -v
    assert "log: [ERROR] crashing now" in result.stderr
    assert result.stderr.count("[ERROR]") == 1


def test_an_fmu_that_segfaults_in_process_keeps_the_rows_flushed_before(tmp_path, crashing_fmu):
    result = cosim("run", _crash_scenario(tmp_path, crashing_fmu, False), "--out", tmp_path, "--no-progress")
    assert result.returncode == -11  # the FMU took the process: isolate = true is the remedy
    assert pd.read_csv(tmp_path / "crash.csv").columns[0] == "time"
    assert json.loads((tmp_path / "crash.json").read_text())["status"] == "running"


def test_an_isolated_fmu_gives_the_results_of_the_fmu_in_process(tmp_path):
    isolated = OPEN_LOOP.replace("tolerance = 1e-6", "tolerance = 1e-6\nisolate = true")
    assert cosim("run", scenario(tmp_path, isolated, "a.toml"), "--stop-time", "3", "--out", tmp_path,
                 "--no-progress").returncode == 0
    assert cosim("run", scenario(tmp_path, OPEN_LOOP, "b.toml"), "--stop-time", "3", "--out", tmp_path,
                 "--no-progress").returncode == 0
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


# -- 9, 10: input mistakes that exited 3, or hung ------------------------------------------------------------------
@pytest.mark.parametrize("text, fragment", [
    (OPEN_LOOP.replace("stop = 10.0", "stop = 1e308"), "simulation.stop: the run 0 .. 1e+308 s holds more than 2^53"),
    (OPEN_LOOP.replace("start = 0.0", "start = -1e308"), "holds more than 2^53 steps"),
    (OPEN_LOOP.replace("step = 0.005 ", "step = 5e-324 "), "holds more than 2^53 steps"),
    (OPEN_LOOP.replace('fmu = "', 'fmu = "\\u0000'), "slaves.plant.fmu: must not contain a NUL character"),
    (OPEN_LOOP.replace("AnodePlant.fmu", "A" * 5000 + ".fmu"), "slaves.plant.fmu: cannot read FMU"),
    (OPEN_LOOP.replace("../fmus/AnodePlant.fmu", "/dev/null").replace(str(ROOT / "fmus" / "AnodePlant.fmu"),
                                                                       "/dev/null"), "not a regular file"),
    (OPEN_LOOP.replace(str(ROOT / "fmus" / "AnodePlant.fmu"), str(ROOT / "fmus")), "it is a directory"),
    (IDENTIFICATION.replace("na = 3,", "na = 1000000,"), "slaves.identification.parameters.na: must be >= 0, <= 64"),
    ("a = " + "[" * 1000 + "]" * 1000, "nested too deeply"),
])
def test_input_mistakes_are_exit_2_and_one_line(tmp_path, text, fragment):
    result = cosim("run", scenario(tmp_path, text), "--out", tmp_path, "--no-progress")
    assert result.returncode == 2, result.stderr
    assert_one_line_error(result, fragment)
    assert len(result.stderr.splitlines()[-1]) <= 300


def test_noise_of_inf_a_non_utf8_file_and_a_fifo_are_input_mistakes(tmp_path):
    result = cosim("run", "identification", "--set", "adc.noise_std=inf", "--out", tmp_path, "--no-progress")
    assert result.returncode == 2
    assert_one_line_error(result, "slaves.adc.parameters.noise_std (given with --set or by a campaign): must be a "
                                  "finite number, not inf")
    binary = tmp_path / "latin1.toml"
    binary.write_bytes(OPEN_LOOP.encode() + "# caf\xe9\n".encode("latin-1"))
    assert_one_line_error(cosim("run", binary), "is not UTF-8 text (byte 0xe9 at offset")
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    assert_one_line_error(cosim("run", fifo), "not a regular file (a device, FIFO or socket)")
    assert_one_line_error(cosim("run", "/dev/zero"), "not a regular file")


def test_a_very_long_run_is_announced(tmp_path):
    from cosim.scenario import load_scenario

    text = OPEN_LOOP.replace("step = 0.005 ", "step = 1e-7 ").replace("interval = 0.005", "interval = 1e-7")
    assert not any("communication steps" in w for w in load_scenario(scenario(tmp_path, text)).warnings)  # 1e8
    warnings = load_scenario(scenario(tmp_path, text), stop_time=100.0).warnings
    assert any("--stop-time: the run is 1e+09 communication steps of 1e-07 s" in w for w in warnings)


# -- 11: messages -------------------------------------------------------------------------------------------------
def test_a_huge_value_is_not_echoed_whole_and_the_solver_does_not_print(tmp_path):
    text = OPEN_LOOP.replace("tolerance = 1e-6", 'tolerance = "' + "x" * 1_000_000 + '"')
    result = cosim("run", scenario(tmp_path, text), "--out", tmp_path, "--no-progress")
    assert_one_line_error(result, "slaves.plant.tolerance: must be a finite number, not 'xxxx")
    assert len(result.stderr) < 300
    dead_zone = MULTISTEP.replace("dead_zone = [100, 155] }\n\n[slaves.identification]",
                                  'dead_zone = ["a", 155] }\n\n[slaves.identification]')
    result = cosim("run", scenario(tmp_path, dead_zone), "--out", tmp_path, "--no-progress")
    assert_one_line_error(result, "slaves.dac.parameters.dead_zone[0]: must be a number, not 'a'")
    failing = OPEN_LOOP + '\n[[changes]]\ntime = 1.0\nset = "plant.Jm"\nvalue = 1e-300\n'
    result = cosim("run", scenario(tmp_path, failing), "--out", tmp_path, "--no-progress")
    assert result.returncode == 4
    assert result.stdout == "" and len(result.stderr.strip().splitlines()) == 1  # CVode's lines are in the log


# -- 12: accepted although wrong -------------------------------------------------------------------------------------
@pytest.mark.parametrize("text, args, fragment", [
    (OPEN_LOOP.replace("stop = 10.0", "stop = nan"), ["--stop-time", "1"], "simulation.stop: must be a finite"),
    (OPEN_LOOP.replace("stop = 10.0", 'stop = "0.2"'), ["--stop-time", "1"], "simulation.stop: must be a finite"),
    (OPEN_LOOP.replace("stop = 10.0", "stop = true"), ["--stop-time", "1"], "simulation.stop: must be a finite"),
    (OPEN_LOOP, ["--stop-time", "nan"], "--stop-time: must be a finite number"),
    (OPEN_LOOP.replace("tolerance = 1e-6", "tolerance = 5e-324"), [], "slaves.plant.tolerance: must lie in"),
    (OPEN_LOOP.replace('variables = ["plant.*", "source.va", "source.v_grid"]', "variables = []"), [],
     "record.variables: is empty"),
    (IDENTIFICATION.replace("lambda1 = 0.99,", "lambda1 = 0.99, f0 = inf,"), [],
     "slaves.identification.parameters.f0: must be a finite number, not inf"),
    (IDENTIFICATION.replace("lambda1 = 0.99,", "lambda1 = 0.99, dt = 0,"), [],
     "slaves.identification.parameters.dt: must be > 0, not 0"),
])
def test_nonsense_that_was_accepted_is_refused(tmp_path, text, args, fragment):
    result = cosim("run", scenario(tmp_path, text), *args, "--out", tmp_path, "--no-progress")
    assert result.returncode == 2, result.stderr
    assert_one_line_error(result, fragment)


def test_diagnosis_after_nan_is_refused():
    from cosim.errors import CosimError
    from cosim.slaves.diagnosis import FaultDiagnosis

    with pytest.raises(CosimError, match="parameter 'after': must be a finite number, not nan"):
        FaultDiagnosis("d", model="x.joblib", after=float("nan"))


def test_a_negative_plant_inertia_given_with_set_is_exit_2_naming_it_and_its_minimum(tmp_path):
    """The plant's Modelica model declares min and max; the FMU carries them and the loader enforces them."""
    result = cosim("run", "open-loop", "--set", "plant.Jm=-1", "--out", tmp_path, "--no-progress")
    assert result.returncode == 2, result.stderr
    assert_one_line_error(result, "slaves.plant.start.Jm (given with --set or by a campaign): -1.0 is below the "
                                  "minimum 0 that the FMU declares for plant.Jm")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("case, sets, fragment", [
    ("set", ["plant.Bl=-5"], "slaves.plant.start.Bl (given with --set or by a campaign): -5.0 is below the minimum "
                             "0.4 that the FMU declares for plant.Bl"),
    ("start", [], "slaves.plant.start.Ra: 4.0 is above the maximum 3.2 that the FMU declares for plant.Ra"),
    ("change", [], "changes[0].value: -0.02 is below the minimum 0 that the FMU declares for plant.Jl"),
], ids=["set", "start", "change"])
def test_a_plant_parameter_outside_its_declared_bounds_is_refused_naming_key_value_and_bound(tmp_path, case, sets,
                                                                                               fragment):
    from cosim.errors import ScenarioError
    from cosim.scenario import load_scenario

    text = {"set": OPEN_LOOP, "start": OPEN_LOOP.replace('"feedback.y" = 1.01959', '"feedback.y" = 1.01959\nRa = 4.0'),
            "change": OPEN_LOOP + '\n[[changes]]\ntime = 1.0\nset = "plant.Jl"\nvalue = -0.02\n'}[case]
    with pytest.raises(ScenarioError, match=re.escape(fragment)):
        load_scenario(scenario(tmp_path, text), sets=sets)


def test_a_campaign_value_outside_the_declared_bounds_is_refused_before_any_point_runs(tmp_path):
    """Every point's values are checked, not only the first point's that the loader sees."""
    from cosim.campaign.runner import prepare_jobs
    from cosim.campaign.spec import load_campaign
    from cosim.errors import ScenarioError

    campaigns = ROOT / "tests" / "campaigns"
    text = (campaigns / "small.toml").read_text().replace('"noisy-plant.toml"', f'"{campaigns / "noisy-plant.toml"}"')
    campaign = load_campaign(scenario(tmp_path, text.replace("[0.4, 1.2]", "[0.4, 1.2, 2.5]"), "campaign.toml"))
    with pytest.raises(ScenarioError, match=re.escape("campaign.toml: grid.plant.Bl: point 4: 2.5 is above the "
                                                      "maximum 2.1 that the FMU declares for plant.Bl")):
        prepare_jobs(campaign)


# -- 13: point files --------------------------------------------------------------------------------------------------
def test_point_files_are_readable_and_a_stored_point_without_its_columns_runs_again(tmp_path):
    from cosim.campaign import run_campaign

    small = ROOT / "tests" / "campaigns" / "small.toml"
    first = run_campaign(small, tmp_path, workers=1, progress=False)
    point = tmp_path / "points" / f"{first.table['id'][0]}.csv"
    assert stat.S_IMODE(point.stat().st_mode) == 0o666 & ~_umask()
    point.write_text("time,status,error\n0.5,ok,\n1.0,ok,\n")  # says ok, holds no result column
    again = run_campaign(small, tmp_path, workers=1, progress=False)
    assert (again.reused, again.ran) == (3, 1)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_a_violation_during_the_warm_up_is_not_printed_as_violated(tmp_path, monkeypatch, capsys):
    """`cosim performance` on a degraded plant said "violated" for the warm-up step, then "requirement met"."""
    from types import SimpleNamespace

    import cosim.studies.performance
    from cosim.cli import main
    from cosim.control.performance import Response
    from cosim.studies.performance import PerformanceStudy

    steps = [Response(1.0, 150.0, 50.0, None, {"rise_time": (3.2, 2.0)}, judged=False),
             Response(20.0, 100.0, -50.0, None, {})]
    study = PerformanceStudy(SimpleNamespace(name="multistep"), None, steps, 100.0)
    monkeypatch.setattr(cosim.studies.performance, "evaluate", lambda *args, **kwargs: study)
    assert main(["performance", "multistep", "--out", str(tmp_path), "--no-progress"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("not judged (during the controller's warm-up): step at t = 1 s") and \
        not any(line.startswith("violated") for line in lines)
    assert "1 judged steps, requirement met (1 during the warm-up not judged)" in lines[-1]


# -- 14: the Python API ------------------------------------------------------------------------------------------------
def test_the_python_api_checks_its_arguments(tmp_path):
    from cosim.campaign import run_campaign
    from cosim.errors import CosimError
    from cosim.master import Master
    from cosim.simulation import run, run_scenario

    with pytest.raises(CosimError, match=r"run_scenario\(\): sets must be a list of strings, not str"):
        run_scenario("open-loop", tmp_path, sets="plant.Bl=0.8")
    with pytest.raises(CosimError, match=r"run\(\) takes a loaded Scenario .*or use run_scenario\('open-loop'\)"):
        run("open-loop")
    with pytest.raises(CosimError, match=r"Master.run\(\): stop_time must be int or float, not str"):
        Master({}, [], 0.1).run(0.0, "1")
    with pytest.raises(CosimError, match=r"Master.run\(\): stop_time must be finite"):
        Master({}, [], 0.1).run(0.0, float("inf"))
    with pytest.raises(CosimError, match=r"run_campaign\(\): workers must be int or None, not str"):
        run_campaign(ROOT / "tests" / "campaigns" / "small.toml", tmp_path, workers="2")

"""Python slaves exported as Co-Simulation FMUs (cosim export-slave, FMI 3.0 and 2.0).

The FMU's class runs the very slave the scenario would (cosim.export.slave_facade), stepped by the master with
the same times and inputs, so a scenario with the FMUs in place of the Python slaves must give the same CSV
byte for byte: the values cross the FMI boundary as doubles, unchanged. Both versions load in this process,
two FMUs each and more than once, which is how cosim runs them (no `isolate`): pythonfmu's second
instantiation in a process is what fails without the exporter's workaround (cosim.export.slave_fmu).
"""

from __future__ import annotations

import tomllib
import zipfile

import pytest
import tomli_w
from fmpy.validation import validate_fmu

from cosim.cli import main
from cosim.errors import CosimError
from cosim.export.slave_facade import fmu_name, fmu_parameters
from cosim.export.slave_fmu import export_slave
from cosim.scenario import load_scenario
from cosim.simulation import run
from cosim.slaves.base import Causality, Terminated
from cosim.slaves.fmu_slave import open_fmu
from cosim.slaves.python_slave import slave_class
from conftest import ROOT

MULTISTEP = ROOT / "scenarios" / "multistep.toml"
#: the load friction at Table 5's fail limit, so that the FLC's first adaptation (at warmup = 10 s) moves gamma
#: from 0 to 100; 10.5 s covers the setpoint step at 2 s and the identification's updates every 0.1 s
SETS = ["fault.mode='load-friction'", "fault.severity=1.0"]
STOP = 10.5
EXPORTED = ("flc", "identification")


@pytest.fixture(scope="module")
def multistep() -> dict:
    data = tomllib.loads(MULTISTEP.read_text(encoding="utf-8"))
    data["slaves"]["plant"]["fmu"] = str(ROOT / "fmus" / "AnodePlantCS.fmu")
    return data


@pytest.fixture(scope="module", params=(3, 2), ids=("fmi3", "fmi2"))
def exported(request, multistep, tmp_path_factory) -> tuple[int, dict]:
    """The multistep scenario's FLC and identification exported with the scenario's parameters."""
    folder = tmp_path_factory.mktemp(f"fmi{request.param}")
    return request.param, {name: export_slave(multistep["slaves"][name]["type"],
                                              multistep["slaves"][name]["parameters"],
                                              folder / f"{name}.fmu", request.param) for name in EXPORTED}


def _run_csv(data: dict, folder) -> bytes:
    folder.mkdir()
    path = folder / "multistep.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    return run(load_scenario(path, STOP, SETS), folder, progress=False).csv_path.read_bytes()


@pytest.fixture(scope="module")
def python_csv(multistep, tmp_path_factory) -> bytes:
    return _run_csv(multistep, tmp_path_factory.mktemp("python") / "run")


def test_the_exported_flc_and_identification_reproduce_the_multistep_csv(exported, multistep, python_csv,
                                                                          tmp_path):
    _, fmus = exported
    data = {**multistep, "slaves": {**multistep["slaves"], **{name: {"fmu": str(fmus[name])} for name in fmus}}}
    assert _run_csv(data, tmp_path / "fmus") == python_csv
    rows = [line.split(",") for line in python_csv.decode().splitlines()]
    column = rows[0].index("flc.gamma")
    assert {row[column] for row in rows[1:]} == {"0.0", "100.0"}  # the adaptation happened within the run


def test_the_exported_fmu_carries_the_declared_units_and_descriptions(exported, multistep):
    _, fmus = exported
    for name, path in fmus.items():
        assert validate_fmu(str(path)) == []
        spec = multistep["slaves"][name]
        declared = slave_class(spec["type"])(name, **spec["parameters"])
        fmu = open_fmu(path, name)
        parameters = {fmu_name(p, declared.variables): p.declaration
                      for p in fmu_parameters(declared.PARAMETERS, vars(declared.parameters))}
        assert set(fmu.variables) == set(declared.names(Causality.INPUT)) | \
            set(declared.names(Causality.OUTPUT)) | set(parameters)
        for variable, info in fmu.variables.items():
            expected = declared.variables.get(variable) or parameters[variable]
            unit = expected.unit if info.fmi_type in ("Float64", "Real") else ""  # FMI gives only floats units
            assert (info.unit, info.description) == (unit, expected.description), variable
        for output in declared.names(Causality.OUTPUT):
            assert fmu.feedthrough(output) == declared.feedthrough(output), output
    flc = open_fmu(fmus["flc"], "flc")
    assert (flc.variables["adapt_every"].unit, flc.variables["prediction_steps[2]"].start) == ("s", -100.0)
    assert flc.variables["requirement.rise_time"].start == 3.0


def test_a_parameter_set_on_the_fmu_rebuilds_the_slave_unless_it_changes_its_variables(exported):
    version, fmus = exported
    flc = open_fmu(fmus["flc"], "flc")
    flc.setup(0.0, 1.0, {"parameters.y1": 90.0})  # the parameter y1 (the output y1 keeps its name)
    flc.start()
    assert flc.get(["y1"]) == [90.0]
    flc.terminate()
    flc = open_fmu(fmus["flc"], "flc")
    flc.setup(0.0, 1.0, {"na": 2})
    flc.start()
    # at the first step: the facade lets no exception out of an FMI call. pythonfmu's FMI 2.0 step can only
    # be discarded, which a master reads as the FMU ending the run (the message is in the FMU's log)
    refused = pytest.raises(CosimError, match="change the variables of slave type 'fuzzy-controller'") \
        if version == 3 else pytest.raises(Terminated)
    with refused:
        flc.do_step(0.0, 0.005)
    flc.terminate()


def test_an_fmu_of_another_cosim_version_fails_its_instantiation(exported, tmp_path):
    version, fmus = exported
    other = tmp_path / "other.fmu"
    with zipfile.ZipFile(fmus["flc"]) as source, zipfile.ZipFile(other, "w") as target:
        for item in source.infolist():
            data = source.read(item)
            target.writestr(item, data.replace(b'"cosim": "', b'"cosim": "0.0.0-') if
                            item.filename == "resources/slave.json" else data)
    flc = open_fmu(other, "flc")
    with pytest.raises(CosimError, match="exported by cosim 0.0.0-" if version == 3 else "instantiate failed"):
        flc.setup(0.0, 1.0, {})
    flc.terminate()


@pytest.mark.parametrize("arguments, message", [
    (["nosuch"], "unknown Python slave type 'nosuch'"),
    (["fuzzy-controller", "--set", "na=x"], "--set na: must be an integer, not 'x'"),
    (["fuzzy-controller", "--set", "nna=3"], "--set nna: slave type 'fuzzy-controller' has no such parameter "
                                             "(did you mean 'na'?)"),
    (["adc", "-o", "{tmp}"], ": cannot write it (Is a directory)"),
])
def test_a_bad_type_value_or_output_is_one_line_and_exit_2(arguments, message, tmp_path, capsys):
    arguments = [a.format(tmp=tmp_path) for a in arguments]  # -o the test's folder: a directory
    assert main(["export-slave", *arguments] + ([] if "-o" in arguments else ["-o", str(tmp_path / "x.fmu")])) == 2
    error = capsys.readouterr().err
    assert error.startswith("error: ") and message in error and error.count("\n") == 1
    assert not (tmp_path / "x.fmu").exists()

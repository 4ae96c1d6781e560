"""The exporter: Modelica -> pymoca -> CasADi -> C -> fmpy.build -> validated FMI 3.0 ME FMU."""

from __future__ import annotations

import re
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from cosim.errors import ExportError
from cosim.export import CO_SIMULATION, MODEL_EXCHANGE
from cosim.export.fmu_builder import build_fmu, model_description_2, model_description_3
from cosim.export.modelica import load_model
from cosim.faults.fmea import FAIL_BAND_END, FAULT_PARAMETERS, HEALTHY, MODES
from conftest import PLANT_FMU, ROOT

MODELICA = ROOT / "modelica" / "AnodeRegulator.mo"
PLANT_CS_FMU = ROOT / "fmus" / "AnodePlantCS.fmu"


@pytest.fixture(scope="module")
def rebuilt(tmp_path_factory):
    return build_fmu(MODELICA, "AnodeRegulator.AnodePlant", tmp_path_factory.mktemp("fmu") / "AnodePlant.fmu")


def test_rebuilt_fmu_is_a_valid_fmi3_model_exchange_fmu(rebuilt):
    assert validate_fmu(str(rebuilt)) == []
    names = zipfile.ZipFile(rebuilt).namelist()
    assert "binaries/x86_64-linux/AnodePlant.so" in names
    assert any(n.startswith("sources/") and n.endswith(".c") for n in names)
    description = read_model_description(str(rebuilt))
    assert description.fmiVersion == "3.0" and description.modelExchange is not None
    assert description.numberOfContinuousStates == 6


def test_committed_fmu_is_what_the_exporter_builds_from_modelica(rebuilt):
    """Same interface and same results: fmus/AnodePlant.fmu is not stale."""
    committed = zipfile.ZipFile(PLANT_FMU).read("modelDescription.xml")
    assert zipfile.ZipFile(rebuilt).read("modelDescription.xml") == committed
    signals = np.array([(0.0, 0.0, 220.0, 0.0), (0.3, 9.0, 220.0, 0.0), (1.0, -4.0, 200.0, 0.3),
                        (2.0, -4.0, 200.0, 0.3)],
                       dtype=[("time", float), ("va", float), ("v_grid", float), ("Td", float)])
    runs = [simulate_fmu(str(f), stop_time=2.0, input=signals, output_interval=0.01, relative_tolerance=1e-8,
                         start_values={"transformer.phi": 10.0}) for f in (PLANT_FMU, rebuilt)]
    for name in runs[0].dtype.names:
        assert np.allclose(runs[0][name], runs[1][name], rtol=1e-12, atol=1e-12), name
    assert np.ptp(runs[0]["brush_angle"]) > 1.0


def test_fmi2_export_is_valid_and_gives_the_fmi3_results(fmi2_me_plant):
    assert validate_fmu(str(fmi2_me_plant)) == []
    description = read_model_description(str(fmi2_me_plant))
    assert description.fmiVersion == "2.0" and description.modelExchange is not None
    assert [u.variable.name for u in description.outputs] == ["v_fb", "v_hv", "w_m", "w_l", "brush_angle"]
    v_hv = next(u for u in description.outputs if u.variable.name == "v_hv")
    assert "v_grid" in [v.name for v in v_hv.dependencies]
    signals = np.array([(0.0, 5.0, 220.0, 0.0), (1.0, 5.0, 210.0, 0.2)],
                       dtype=[("time", float), ("va", float), ("v_grid", float), ("Td", float)])
    runs = [simulate_fmu(str(f), stop_time=1.0, input=signals, output_interval=0.01, relative_tolerance=1e-8)
            for f in (PLANT_FMU, fmi2_me_plant)]
    for name in runs[0].dtype.names:
        assert np.allclose(runs[0][name], runs[1][name], rtol=1e-12, atol=1e-12), name


def test_tunable_parameters_are_those_of_table1_with_healthy_values():
    model = load_model(MODELICA, "AnodeRegulator.AnodePlant")
    parameters = {p.name: p.start for p in model.parameters}
    assert {k: parameters[k] for k in ("Ra", "La", "Km", "Ke", "Jm", "Bm", "ks", "Bs", "Jl", "Bl")} == \
        dict(Ra=0.8, La=0.01, Km=1.0, Ke=1e-4, Jm=0.01, Bm=0.1, ks=1.0, Bs=0.2, Jl=0.02, Bl=0.4)
    assert [v.name for v in model.inputs] == ["va", "v_grid", "Td"]
    assert [v.name for v in model.outputs] == ["v_fb", "v_hv", "w_m", "w_l", "brush_angle"]


def test_output_dependencies_are_structural():
    model = load_model(MODELICA, "AnodeRegulator.AnodePlant")
    outputs, _ = model.output_dependencies()
    n_states = len(model.states)
    v_grid = n_states + 1
    by_name = dict(zip([v.name for v in model.outputs], outputs))
    assert v_grid in by_name["v_hv"]  # the high voltage follows the grid instantly
    assert all(d < n_states for d in by_name["v_fb"])  # the filtered feedback does not


def _write(tmp_path, text: str):
    path = tmp_path / "M.mo"
    path.write_text(text)
    return path


def test_unsupported_construct_is_named_with_its_line(tmp_path):
    path = _write(tmp_path, "model M\n  Real x;\ninitial equation\n  x = 1;\nequation\n  der(x) = -x;\nend M;\n")
    with pytest.raises(ExportError, match=r"M.mo:3: unsupported Modelica construct: initial equation"):
        load_model(path, "M")


def test_keyword_inside_a_comment_or_string_is_not_a_construct(tmp_path):
    path = _write(tmp_path, 'model M "an algorithm of old"\n  // algorithm of old\n  Real x(start = 1);\n'
                            "equation\n  der(x) = -x;\nend M;\n")
    assert [s.name for s in load_model(path, "M").states] == ["x"]


def test_syntax_error_gives_the_line(tmp_path):
    path = _write(tmp_path, "model M\n  Real x;\nequation\n  der(x) = -x +;\nend M;\n")
    with pytest.raises(ExportError, match="syntax error.*line 4"):
        load_model(path, "M")


def test_missing_model_file_is_a_clear_error(tmp_path):
    with pytest.raises(ExportError, match="cannot read Modelica file"):
        load_model(tmp_path / "none.mo", "M")


BOUNDED = """
model M
  parameter Real k(min = 0.5, max = 2) = 1 "Rate";
  parameter Real c(unit = "V", min = 0) = 3;
  input Real u(min = -1, max = 1);
  Real x(start = 1, min = 0);
  output Real y;
equation
  der(x) = -k * x + u;
  y = c * x;
end M;
"""


@pytest.mark.parametrize("fmi_version, interface", [(2, MODEL_EXCHANGE), (3, MODEL_EXCHANGE), (2, CO_SIMULATION),
                                                    (3, CO_SIMULATION)])
def test_declared_min_and_max_reach_the_model_description(tmp_path, fmi_version, interface):
    """The modelDescription (read back by fmpy, which checks it against the FMI schema) carries each min and
    max the Modelica source declares, and none where it declares none."""
    writer = model_description_2 if fmi_version == 2 else model_description_3
    description = writer(load_model(_write(tmp_path, BOUNDED), "M"), ["M.c"], interface)
    (tmp_path / "modelDescription.xml").write_text(description)
    variables = {v.name: v for v in read_model_description(str(tmp_path / "modelDescription.xml")).modelVariables}
    bounds = {name: (variables[name].min, variables[name].max) for name in ("k", "c", "u", "x", "y")}
    assert bounds == {"k": ("0.5", "2.0"), "c": ("0.0", None), "u": ("-1.0", "1.0"), "x": ("0.0", None),
                      "y": (None, None)}
    assert variables["c"].unit == "V" and variables["k"].start == "1.0"


@pytest.mark.parametrize("declaration, message", [
    ("parameter Real k(min = 0.5, max = 2) = 3", "'k': its value 3 lies outside its min 0.5 .. max 2"),
    ("parameter Real k(min = 2, max = 0.5) = 1", "'k': its min 2 is above its max 0.5"),
])
def test_a_value_outside_its_own_bounds_is_refused(tmp_path, declaration, message):
    path = _write(tmp_path, BOUNDED.replace('parameter Real k(min = 0.5, max = 2) = 1', declaration))
    with pytest.raises(ExportError, match=re.escape(message)):
        load_model(path, "M")


@pytest.mark.parametrize("fmu", [PLANT_FMU, PLANT_CS_FMU])
def test_the_plant_declares_its_physical_bounds_and_the_fmea_range_of_its_fault_parameters(fmu):
    """Inertias, inductance, gains and time constants >= 0; a fault parameter's bounds enclose every value
    of Table 5's path from healthy to the end of the fail band, rounded outward to two significant digits
    (by less than 10 %)."""
    variables = {v.name: v for v in read_model_description(str(fmu)).modelVariables if v.causality == "parameter"}
    for name in ("La", "Ke", "Km", "Jm", "Jl", "phi_max", "k_gen", "k_fb", "T_f"):
        assert (variables[name].min, variables[name].max) == ("0.0", None), name
    for name in FAULT_PARAMETERS:
        path = [HEALTHY[name]] + [m.parameters(s)[name] for m in MODES if name in m.fail_limits
                                  for s in np.linspace(0, FAIL_BAND_END, 31)]
        low, high = float(variables[name].min), float(variables[name].max)
        assert 0.9 * min(path) < low <= min(path) and max(path) <= high < 1.1 * max(path), name

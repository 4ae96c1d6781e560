"""SSP 1.0 (cosim.ssp): a hand-written archive run with a linear transformation and unit conversions checked
by hand, the FMU-only part of the open-loop scenario written as SSP and read back giving the same CSV,
validation errors naming the element, and fmpy's own SSP reader reading what cosim writes."""

from __future__ import annotations

import shutil
import tomllib
import zipfile
from pathlib import Path

import pytest
from fmpy.ssp.ssd import read_ssd

from cosim.cli import main
from cosim.observers import read_result
from cosim.scenario import load_scenario
from cosim.ssp.writer import export_ssp

ROOT = Path(__file__).resolve().parent.parent

UNITS = """<ssd:Units>
    <ssc:Unit name="V"><ssc:BaseUnit kg="1" m="2" s="-3" A="-1"/></ssc:Unit>
    <ssc:Unit name="kV"><ssc:BaseUnit kg="1" m="2" s="-3" A="-1" factor="1000"/></ssc:Unit>
    <ssc:Unit name="degC"><ssc:BaseUnit K="1" offset="273.15"/></ssc:Unit>
    <ssc:Unit name="K"><ssc:BaseUnit K="1"/></ssc:Unit>
    <ssc:Unit name="s"><ssc:BaseUnit s="1"/></ssc:Unit>
  </ssd:Units>"""

def _consumer(name: str, source: str, unit: str) -> str:
    """A gain component whose input is in `unit`."""
    return f"""      <ssd:Component name="{name}" source="{source}">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real unit="{unit}"/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>"""


# a: y = k u with k = 5 from resources/a.ssv and u = 3 inline, so y = 15 V; x = the integral of u, 3 t degC.
# b.u in kV takes a.y converted (0.015 kV) then transformed: 10 * 0.015 + 1 = 1.15, so b.y = 2 * 1.15 = 2.3.
# c.u in K takes a.x converted: 3 t + 273.15, so c.y = 2 (3 t + 273.15). c's FMU lies beside the archive.
SSD = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="units">
  <ssd:System name="units">
    <ssd:Elements>
      <ssd:Component name="a" source="resources/gain.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real unit="V"/></ssd:Connector>
          <ssd:Connector name="x" kind="output"><ssc:Real unit="degC"/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="resources/a.ssv"/>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="inputs">
                <ssv:Parameters><ssv:Parameter name="u"><ssv:Real value="3"/></ssv:Parameter></ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
{_consumer("b", "resources/gain.fmu", "kV")}
{_consumer("c", "gain.fmu", "K")}
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="u">
        <ssc:LinearTransformation factor="10" offset="1"/>
      </ssd:Connection>
      <ssd:Connection startElement="a" startConnector="x" endElement="c" endConnector="u"/>
    </ssd:Connections>
  </ssd:System>
  {UNITS}
  <ssd:DefaultExperiment startTime="0" stopTime="1"/>
</ssd:SystemStructureDescription>
"""

SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="a">
  <ssv:Parameters><ssv:Parameter name="k"><ssv:Real value="5"/></ssv:Parameter></ssv:Parameters>
</ssv:ParameterSet>
"""


def _archive(folder: Path, fmu: Path, ssd: str = SSD, ssv: str = SSV) -> Path:
    path = folder / "units.ssp"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("SystemStructure.ssd", ssd)
        archive.writestr("resources/a.ssv", ssv)
        archive.write(fmu, "resources/gain.fmu")
    shutil.copy(fmu, folder / "gain.fmu")
    return path


def test_a_linear_transformation_and_unit_conversions_give_the_hand_checked_values(fmi2_cs_fmu, tmp_path, capsys):
    path = _archive(tmp_path, fmi2_cs_fmu)
    assert main(["run", str(path), "--step", "0.1", "--out", str(tmp_path / "out"), "--no-progress"]) == 0
    frame = read_result(tmp_path / "out" / "units.csv")
    assert list(frame.columns) == ["time", "a.y", "a.x", "b.y", "c.y"]  # the declared output connectors
    last = frame.iloc[-1]
    assert last["time"] == pytest.approx(1.0)
    assert last["a.y"] == pytest.approx(15.0)  # k = 5 (.ssv) times u = 3 (inline)
    assert last["a.x"] == pytest.approx(3.0)  # 3 V s over 1 s, read as degC
    assert last["b.y"] == pytest.approx(2.3)  # 2 (10 * 15 V / 1000 + 1)
    assert last["c.y"] == pytest.approx(552.3)  # 2 (3 degC + 273.15)
    assert frame["c.y"].iloc[1] == pytest.approx(2 * (0.3 + 273.15))  # a.x handed over fresh, t = 0.1


def test_cosim_info_lists_components_connections_and_parameters(fmi2_cs_fmu, tmp_path, capsys):
    path = _archive(tmp_path, fmi2_cs_fmu)
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "0 .. 1 s, no step (give --step)" in out
    assert "c  gain.fmu  any  1 inputs, 1 outputs" in out
    assert "a.y -> b.u  (x 0.01 + 1)" in out  # 10 * (V -> kV: x 0.001) + 1
    assert "a.x -> c.u  (x 1 + 273.15)" in out
    assert "a.k = 5.0" in out and "a.u = 3.0" in out


MISTAKES = [  # (what is replaced, by what, the element's path, the problem)
    ('endElement="b"', 'endElement="bb"', "/ssd:System/ssd:Connections/ssd:Connection[1]",
     "endElement 'bb' is not a component (did you mean 'b'?)"),
    ('startConnector="x"', 'startConnector="xx"', "/ssd:System/ssd:Connections/ssd:Connection[2]",
     "startConnector 'xx' is not a connector of 'a' (did you mean 'x'?)"),
    ('startElement="a" startConnector="x" endElement="c" endConnector="u"',
     'startElement="c" startConnector="u" endElement="b" endConnector="y"',
     "/ssd:System/ssd:Connections/ssd:Connection[2]",
     "startConnector 'c.u' is input; a connection starts at an output or a parameter"),
    ('<ssc:Real unit="K"/>', '<ssc:Real unit="s"/>', "/ssd:System/ssd:Connections/ssd:Connection[2]",
     "units 'degC' (K) and 's' (s) have different base-unit exponents: no conversion between them"),
    ('<ssc:Real unit="K"/>', '<ssc:Real unit="Kelvin"/>',
     "/ssd:System/ssd:Elements/ssd:Component[3]/ssd:Connectors/ssd:Connector[1]",
     "unit 'Kelvin' is not defined in ssd:Units"),
    ('<ssd:Connector name="u" kind="input"><ssc:Real unit="kV"/>', '<ssd:Connector name="u"><ssc:Real unit="kV"/>',
     "/ssd:System/ssd:Elements/ssd:Component[2]/ssd:Connectors/ssd:Connector[1]",
     "does not conform to SSP 1.0: Element 'ssd:Connector': The attribute 'kind' is required but missing"),
    ('kind="output"><ssc:Real unit="V"/>', 'kind="outpt"><ssc:Real unit="V"/>',
     "/ssd:System/ssd:Elements/ssd:Component[1]/ssd:Connectors/ssd:Connector[2]",
     "Element 'ssd:Connector', attribute 'kind': [facet 'enumeration'] The value 'outpt' is not an element of the "
     "set {'input', 'output', 'parameter', 'calculatedParameter', 'inout'}\n"),
    ('source="gain.fmu"', 'source="missing.fmu"', "/ssd:System/ssd:Elements/ssd:Component[3]",
     "source 'missing.fmu' is neither in the archive nor a file at"),
    ('unit="kV"/></ssd:Connector>\n          <ssd:Connector name="y"',
     'unit="kV"/></ssd:Connector>\n          <ssd:Connector name="yy"',
     "/ssd:System/ssd:Elements/ssd:Component[2]/ssd:Connectors/ssd:Connector[2]",
     "has no variable 'yy' (did you mean 'y'?)"),
    ('<ssd:Connector name="u" kind="input"><ssc:Real/>', '<ssd:Connector name="u" kind="output"><ssc:Real/>',
     "/ssd:System/ssd:Elements/ssd:Component[1]/ssd:Connectors/ssd:Connector[1]",
     "connector 'u' is declared output but the FMU's variable is input"),
    ('<ssv:Parameter name="u">', '<ssv:Parameter name="y">',
     "/ssd:System/ssd:Elements/ssd:Component[1]/ssd:ParameterBindings/ssd:ParameterBinding[2]/ssd:ParameterValues/"
     "ssv:ParameterSet/ssv:Parameters/ssv:Parameter", "an output cannot be given a start value"),
]


@pytest.mark.parametrize("old, new, place, problem", MISTAKES, ids=[m[3][:30] for m in MISTAKES])
def test_a_mistake_in_the_ssd_is_one_line_naming_the_element(fmi2_cs_fmu, tmp_path, capsys, old, new, place,
                                                              problem):
    assert SSD.count(old) == 1
    path = _archive(tmp_path, fmi2_cs_fmu, SSD.replace(old, new))
    assert main(["run", str(path), "--step", "0.1", "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: SystemStructure.ssd: {place}: ") and problem in err, err
    assert len(err.splitlines()) == 1


def test_a_mistake_in_a_parameter_file_names_its_element(fmi2_cs_fmu, tmp_path, capsys):
    path = _archive(tmp_path, fmi2_cs_fmu, ssv=SSV.replace('name="k"', 'name="kk"'))
    assert main(["run", str(path), "--step", "0.1", "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    assert capsys.readouterr().err.startswith(
        f"error: {path}: resources/a.ssv: /ssv:Parameters/ssv:Parameter: slave 'a' (FMU resources/gain.fmu) has no "
        f"variable 'kk' (did you mean 'k'?)")


def test_no_step_is_one_line_saying_what_to_give(fmi2_cs_fmu, tmp_path, capsys):
    path = _archive(tmp_path, fmi2_cs_fmu)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    assert "SystemStructure.ssd: /ssd:DefaultExperiment: no communication step" in capsys.readouterr().err


def _fmu_only_open_loop(folder: Path, gain: Path) -> Path:
    """The open-loop scenario without its Python signal source: the plant's grid voltage held at 220 V by a
    start value, its armature voltage driven by a gain FMU through a factor and an offset (2 * 3 V + 0)."""
    data = tomllib.loads((ROOT / "scenarios" / "open-loop.toml").read_text())
    start = data["slaves"]["plant"]["start"]
    text = f"""
[simulation]
start = 0.0
stop = 1.0
step = {data["simulation"]["step"]}

[slaves.plant]
fmu = "{ROOT / data["slaves"]["plant"]["fmu"].removeprefix("../")}"
tolerance = {data["slaves"]["plant"]["tolerance"]}

[slaves.plant.start]
"transformer.phi" = {start["transformer.phi"]}
"feedback.y" = {start["feedback.y"]}
v_grid = 220.0

[slaves.gain]
fmu = "{gain}"

[slaves.gain.start]
u = 3.0
k = 1.0

[[connections]]
from = "gain.y"
to = "plant.va"
factor = 2.0
offset = 0.5

[record]
variables = ["plant.*", "gain.y"]
"""
    path = folder / "open-loop-fmus.toml"
    path.write_text(text)
    return path


def test_the_open_loop_fmus_written_as_ssp_and_read_back_give_the_same_csv(fmi2_cs_fmu, tmp_path, capsys):
    toml = _fmu_only_open_loop(tmp_path, fmi2_cs_fmu)
    ssp = tmp_path / "ssp" / "open-loop-fmus.ssp"
    assert main(["export-ssp", str(toml), "-o", str(ssp)]) == 0
    for source, out in ((toml, "a"), (ssp, "b")):
        assert main(["run", str(source), "--out", str(tmp_path / out), "--no-progress"]) == 0
    csv = (tmp_path / "a" / "open-loop-fmus.csv").read_text()
    assert (tmp_path / "b" / "open-loop-fmus.csv").read_text() == csv
    frame = read_result(tmp_path / "b" / "open-loop-fmus.csv")
    assert frame["plant.w_m"].abs().max() > 1.0  # the plant moved: 6.5 V reached it through the factor
    assert frame["gain.y"].iloc[-1] == pytest.approx(3.0)


def test_multistep_with_its_python_slaves_exported_as_fmus_gives_the_same_csv_through_ssp(tmp_path, capsys):
    """Issue 16's round trip: all seven Python slaves (reference, ADC, DAC, FLC, identification, fault,
    monitor) become FMI 3.0 FMUs inside the archive; 3 s cover the first setpoint step at 2 s."""
    ssp = tmp_path / "multistep.ssp"
    assert main(["export-ssp", "multistep", "-o", str(ssp), "--python-slaves-as-fmus"]) == 0
    with zipfile.ZipFile(ssp) as archive:
        assert sum(name.endswith(".fmu") for name in archive.namelist()) == 8
    for source, out in (("multistep", "toml"), (str(ssp), "ssp")):
        assert main(["run", source, "--stop-time", "3", "--out", str(tmp_path / out), "--no-progress"]) == 0
    csv = (tmp_path / "toml" / "multistep.csv").read_text()
    assert (tmp_path / "ssp" / "multistep.csv").read_text() == csv
    assert read_result(tmp_path / "ssp" / "multistep.csv")["flc.code"].max() == 254  # the step was answered


def test_a_scenario_with_python_slaves_or_changes_is_not_exported(tmp_path, capsys):
    assert main(["export-ssp", "open-loop", "-o", str(tmp_path / "x.ssp")]) == 2
    err = capsys.readouterr().err
    assert "these slaves are Python slaves: source" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "x.ssp").exists()


def test_fmpy_reads_what_cosim_writes(fmi2_cs_fmu, tmp_path):
    scenario = load_scenario(_fmu_only_open_loop(tmp_path, fmi2_cs_fmu))
    path = export_ssp(scenario, tmp_path / "open-loop-fmus.ssp")
    ssd = read_ssd(str(path), validate=True)  # against the SSP 1.0 schemas, .ssv files included
    components = {c.name: c for c in ssd.system.elements}
    assert {n: c.source for n, c in components.items()} == {"plant": "resources/AnodePlant.fmu",
                                                            "gain": "resources/Gain.fmu"}
    parameters = {p.name: float(p.value) for p in components["plant"].parameterBindings[0].parameterValues[0]
                  .parameters}
    assert parameters == scenario.start_values["plant"]
    assert [(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections] == \
        [("gain", "y", "plant", "va")]
    assert {c.name for c in components["plant"].connectors} >= {"va", "v_grid", "Td", "w_m", "v_hv"}
    with zipfile.ZipFile(path) as archive:
        assert '<ssc:LinearTransformation factor="2.0" offset="0.5"/>' in archive.read("SystemStructure.ssd").decode()


def test_fmpy_and_cosim_read_the_hand_written_archive_alike(fmi2_cs_fmu, tmp_path):
    path = _archive(tmp_path, fmi2_cs_fmu)
    ssd = read_ssd(str(path), validate=True)
    scenario = load_scenario(path, step=0.1)
    assert [c.name for c in ssd.system.elements] == list(scenario.slaves)
    assert [(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections] == \
        [(c.source, c.output, c.target, c.input) for c in scenario.connections]
    assert [(u.name, u.factor, u.offset) for u in ssd.units] == [("V", 1, 0), ("kV", 1000, 0), ("degC", 1, 273.15),
                                                                ("K", 1, 0), ("s", 1, 0)]
    assert [(c.factor, c.offset) for c in scenario.connections] == [(pytest.approx(0.01), 1.0), (1.0, 273.15)]

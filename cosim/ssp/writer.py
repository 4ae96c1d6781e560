"""A scenario written as an .ssp archive that another SSP 1.0 tool can load: each FMU slave a component whose
FMU is embedded under resources/, its start values a parameter set (resources/NAME.ssv), its inputs, outputs
and parameters connectors (with the FMU's units where the FMU defines their base units), the connections
with their factor and offset as ssc:LinearTransformation, the start and stop as ssd:DefaultExperiment.

Any slave that is an FMU is written as a component, whatever made the FMU; a Python slave has no FMU of its
own: with `python_slaves_as_fmus` each is exported first (cosim.export.slave_fmu, FMI 3.0, its parameters as
given), otherwise a scenario holding one is refused (naming it), as are [[changes]], which SSP 1.0 cannot
express. cosim's
own settings (step, algorithm, what to record, a slave's tolerance, step multiple and isolation) go into
annotations of type org.cosim, which cosim.ssp.reader reads back and other tools skip. Where two connected
variables have different units, cosim copies the value as it is (a TOML connection converts nothing): the
connection is then written with suppressUnitConversion="true", so that an SSP tool does the same.
"""

from __future__ import annotations

import dataclasses
import tempfile
import zipfile
from pathlib import Path

from lxml import etree

from cosim.errors import CosimError, shown_path
from cosim.scenario import Scenario
from cosim.slaves.base import Causality, VariableType
from cosim.slaves.fmu_slave import open_fmu, read_fmu
from cosim.slaves.python_slave import PythonSlave
from cosim.slaves.isolated_fmu import IsolatedFmu
from cosim.ssp.system_structure import ANNOTATION, NS, SSD
from cosim.ssp.units import BASE_UNITS

_KINDS = {Causality.INPUT: "input", Causality.OUTPUT: "output", Causality.PARAMETER: "parameter"}


def _element(parent: etree._Element, tag: str, **attributes: str) -> etree._Element:
    prefix, _, name = tag.partition(":")
    return etree.SubElement(parent, f"{{{NS[prefix]}}}{name}", {k: str(v) for k, v in attributes.items()})


def _value_text(kind: VariableType, value: object) -> str:
    if kind is VariableType.BOOLEAN:
        return "true" if value else "false"
    if kind is VariableType.INTEGER:
        return str(int(value))
    if kind is VariableType.BINARY:
        return value.hex()
    return repr(float(value)) if kind is VariableType.REAL else str(value)


def _defined_units(scenario: Scenario) -> dict[str, object]:
    """The units the FMUs define with base units (fmpy's Unit objects), by name: only those can be
    written as ssc:Unit, which needs its exponents."""
    units = {}
    for slave in scenario.slaves.values():
        for unit in read_fmu(slave.path).unitDefinitions:
            if unit.baseUnit is not None:
                units.setdefault(unit.name, unit.baseUnit)
    return units


def _check_exportable(scenario: Scenario) -> None:
    python = [name for name, slave in scenario.slaves.items() if getattr(slave, "path", None) is None]
    if python:
        raise CosimError(f"{shown_path(scenario.path, 100)}: SSP components are FMUs; these slaves are Python "
                         f"slaves: {', '.join(python)} (export them too with --python-slaves-as-fmus, remove "
                         f"them, or give them as FMU files)")
    if scenario.changes:
        raise CosimError(f"{shown_path(scenario.path, 100)}: [[changes]] ({len(scenario.changes)} of them) have no "
                         f"counterpart in SSP 1.0; remove them to export the scenario")


def _component(elements: etree._Element, scenario: Scenario, name: str, source: str,
               units: dict[str, object]) -> None:
    slave = scenario.slaves[name]
    component = _element(elements, "ssd:Component", name=name, source=source, implementation=slave.kind)
    connectors = _element(component, "ssd:Connectors")
    for info in slave.variables.values():
        if info.causality in _KINDS:
            connector = _element(connectors, "ssd:Connector", name=info.name, kind=_KINDS[info.causality])
            typed = _element(connector, f"ssc:{info.type.value}")
            if info.type is VariableType.REAL and info.unit in units:
                typed.set("unit", info.unit)
    if scenario.start_values[name]:
        bindings = _element(component, "ssd:ParameterBindings")
        _element(bindings, "ssd:ParameterBinding", source=f"resources/{name}.ssv")
    settings = {"tolerance": repr(slave.tolerance) if slave.tolerance is not None else None,
                "step_multiple": str(scenario.step_multiples[name]) if scenario.step_multiples[name] != 1 else None,
                "isolate": "true" if isinstance(slave, IsolatedFmu) else None}
    if any(settings.values()):
        annotation = _element(_element(component, "ssd:Annotations"), "ssc:Annotation", type=ANNOTATION)
        _element(annotation, "cosim:Slave", **{k: v for k, v in settings.items() if v is not None})


def _parameter_set(scenario: Scenario, name: str) -> bytes:
    root = etree.Element(f"{{{NS['ssv']}}}ParameterSet", version="1.0", name=name,
                         nsmap={k: NS[k] for k in ("ssv", "ssc")})
    parameters = _element(root, "ssv:Parameters")
    variables = scenario.slaves[name].variables
    for variable, value in scenario.start_values[name].items():
        kind = variables[variable].type
        _element(_element(parameters, "ssv:Parameter", name=variable), f"ssv:{kind.value}",
                 value=_value_text(kind, value))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _system_structure(scenario: Scenario, sources: dict[str, str], units: dict[str, object]) -> bytes:
    root = etree.Element(f"{{{NS['ssd']}}}SystemStructureDescription", version="1.0", name=scenario.name,
                         generationTool="cosim export-ssp", nsmap={k: NS[k] for k in ("ssd", "ssc", "cosim")})
    system = _element(root, "ssd:System", name=scenario.name)
    if scenario.description:
        system.set("description", " ".join(scenario.description.split()))
    elements = _element(system, "ssd:Elements")
    for name in scenario.slaves:
        _component(elements, scenario, name, sources[name], units)
    if scenario.connections:
        connections = _element(system, "ssd:Connections")
        for c in scenario.connections:
            ends = scenario.slaves[c.source].variables[c.output], scenario.slaves[c.target].variables[c.input]
            connection = _element(connections, "ssd:Connection", startElement=c.source, startConnector=c.output,
                                  endElement=c.target, endConnector=c.input)
            if ends[0].unit in units and ends[1].unit in units and ends[0].unit != ends[1].unit:
                connection.set("suppressUnitConversion", "true")
            if not c.identity:
                _element(connection, "ssc:LinearTransformation", factor=repr(c.factor), offset=repr(c.offset))
    used = {info.unit for slave in scenario.slaves.values() for info in slave.variables.values()}
    if used & set(units):
        defined = _element(root, "ssd:Units")
        for name in sorted(used & set(units)):
            base = units[name]
            exponents = {b: getattr(base, b) for b in BASE_UNITS if getattr(base, b)}
            _element(_element(defined, "ssc:Unit", name=name), "ssc:BaseUnit", **exponents,
                     factor=repr(float(base.factor)), offset=repr(float(base.offset)))
    default = _element(root, "ssd:DefaultExperiment", startTime=repr(scenario.start), stopTime=repr(scenario.stop))
    annotation = _element(_element(default, "ssd:Annotations"), "ssc:Annotation", type=ANNOTATION)
    experiment = _element(annotation, "cosim:Experiment", step=repr(scenario.step), algorithm=scenario.algorithm,
                          interval=repr(scenario.record_interval_steps * scenario.step), file=scenario.record_file)
    for column in scenario.record_columns:
        _element(experiment, "cosim:Record", variable=column)
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def export_ssp(scenario: Scenario, output: str | Path, python_slaves_as_fmus: bool = False) -> Path:
    """Write the scenario's FMUs, start values, connections and run as the SSP archive `output`; with
    `python_slaves_as_fmus`, its Python slaves are exported as FMUs and written as components too."""
    if not python_slaves_as_fmus:
        return _write_archive(scenario, Path(output))
    with tempfile.TemporaryDirectory(prefix="cosim-export-ssp-") as folder:
        return _write_archive(_python_slaves_exported(scenario, Path(folder)), Path(output))


def _python_slaves_exported(scenario: Scenario, folder: Path) -> Scenario:
    """The scenario with each Python slave replaced by its exported FMU (written into `folder`)."""
    from cosim.export.slave_fmu import export_slave

    slaves = {name: open_fmu(export_slave(slave.type_name, slave.given_parameters, folder / f"{name}.fmu"), name)
              if isinstance(slave, PythonSlave) else slave for name, slave in scenario.slaves.items()}
    return dataclasses.replace(scenario, slaves=slaves)


def _write_archive(scenario: Scenario, output: Path) -> Path:
    _check_exportable(scenario)
    fmus, sources = {}, {}  # an FMU used by several slaves is embedded once
    for name, slave in scenario.slaves.items():
        path = Path(slave.path).resolve()
        if path not in fmus:
            taken = set(fmus.values())
            fmus[path] = next(f"resources/{stem}.fmu" for stem in (path.stem, f"{path.stem}_{name}")
                              if f"resources/{stem}.fmu" not in taken)
        sources[name] = fmus[path]
    units = _defined_units(scenario)
    try:
        output.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(output, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr(SSD, _system_structure(scenario, sources, units))
            for path, member in fmus.items():
                archive.write(path, member)
            for name in scenario.slaves:
                if scenario.start_values[name]:
                    archive.writestr(f"resources/{name}.ssv", _parameter_set(scenario, name))
    except OSError as error:
        raise CosimError(f"cannot write {shown_path(output)}: {error.strerror or error}") from None
    return output

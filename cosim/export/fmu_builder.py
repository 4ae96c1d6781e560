"""ExplicitModel -> FMI 3.0 (or 2.0) Model Exchange or Co-Simulation FMU: modelDescription, C sources, binary, zip.

We write the FMI wrapper ourselves around a CasADi-generated C function instead of using CasADi 3.8's
experimental `DaeBuilder.export_fmu`: its modelDescription fails fmpy's validation (illegal names such as
`__assign__der(x)__`, states missing from InitialUnknown) and its fmi3GetEventIndicators returns fatal for
models without event indicators. The model core (templates/model_core.h) is shared by the FMI 3.0 and
FMI 2.0 wrappers (templates/fmi3.c, templates/fmi2.c); a Co-Simulation FMU adds the exact zero-order-hold
solver (templates/zero_order_hold.h, see zero_order_hold.py). An FMU offers one interface: the committed
Model Exchange plant stays what it was, and a master never has to choose.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import fmpy
import jinja2
from fmpy.build import build_platform_binary
from fmpy.util import create_zip_archive
from fmpy.validation import validate_fmu

import cosim
from cosim.errors import ExportError, did_you_mean
from cosim.export import CO_SIMULATION, INTERFACES, MODEL_EXCHANGE
from cosim.export.modelica import ExplicitModel, Variable, load_model
from cosim.export.zero_order_hold import SOLVER_STEP, state_matrix

TEMPLATES = Path(__file__).parent / "templates"


class ValueReferences:
    """The FMU's value reference layout: time | states | derivatives | inputs | outputs | parameters, for
    Co-Simulation the solver's step parameter, then the discrete variables, the event indicators, the
    event relations and the when-conditions (the last two are the FMU's event memory, not described)."""

    def __init__(self, model: ExplicitModel, interface: str = MODEL_EXCHANGE):
        self.time = 0
        self.states = 1
        self.derivatives = self.states + len(model.states)
        self.inputs = self.derivatives + len(model.states)
        self.outputs = self.inputs + len(model.inputs)
        self.parameters = self.outputs + len(model.outputs)
        self.count = self.parameters + len(model.parameters)
        if interface == CO_SIMULATION:
            self.solver_step = self.count
            self.count += 1
        n_indicators = len(model.events.indicators) if model.events else 0
        self.discrete = self.count
        self.indicators = self.discrete + len(model.discrete)
        self.relations = self.indicators + n_indicators
        self.conditions = self.relations + n_indicators
        self.count = self.conditions + (model.events.n_conditions if model.events else 0)


def _identifier(model: ExplicitModel) -> str:
    return model.name.rpartition(".")[2]


def _fingerprint(model: ExplicitModel, interface: str) -> str:
    """A deterministic instantiation token: the same model and interface give the same token."""
    text = "|".join([model.name, str(model.function), *(f"{v.name}={v.start}" for v in
                     model.states + model.inputs + model.parameters), *(v.name for v in model.outputs)])
    if interface != MODEL_EXCHANGE:
        text += f"|{interface}"
    return "{" + str(uuid.UUID(hashlib.sha256(text.encode()).hexdigest()[:32])) + "}"


@dataclass
class _Row:
    """One FMU variable, independent of the FMI version that writes it."""

    variable: Variable
    vr: int
    causality: str
    variability: str
    initial: str | None = None
    derivative_of: int | None = None  # value reference of the state


def _rows(model: ExplicitModel, interface: str, indicators: bool = False) -> list[_Row]:
    """The described variables; `indicators`: with the event indicators as variables (FMI 3.0)."""
    vrs = ValueReferences(model, interface)
    rows = []
    for i, state in enumerate(model.states):
        rows.append(_Row(state, vrs.states + i, "output" if state.output else "local", "continuous", "exact"))
    for i, state in enumerate(model.states):
        derivative = Variable(f"der({state.name})", f"Derivative of {state.name}")
        rows.append(_Row(derivative, vrs.derivatives + i, "local", "continuous", "calculated", vrs.states + i))
    rows += [_Row(v, vrs.inputs + i, "input", "continuous") for i, v in enumerate(model.inputs)]
    rows += [_Row(v, vrs.outputs + i, "output", "continuous", "calculated") for i, v in enumerate(model.outputs)]
    rows += [_Row(v, vrs.parameters + i, "parameter", "tunable") for i, v in enumerate(model.parameters)]
    if interface == CO_SIMULATION:
        rows.append(_Row(SOLVER_STEP, vrs.solver_step, "parameter", "fixed"))
    rows += [_Row(v, vrs.discrete + i, "output" if v.output else "local", "discrete", "exact")
             for i, v in enumerate(model.discrete) if v.exposed]
    if indicators and model.events:
        rows += [_Row(v, vrs.indicators + i, "local", "continuous", "calculated")
                 for i, v in enumerate(model.events.indicators)]
    return rows


def _dependencies(model: ExplicitModel) -> list[tuple[str, int, list[int]]]:
    """(kind, value reference, value references of states and inputs it depends on) for each unknown; a
    discrete output depends on none (it changes at events only)."""
    vrs = ValueReferences(model)
    known = [vrs.states + i for i in range(len(model.states))] + [vrs.inputs + i for i in range(len(model.inputs))]
    outputs, derivatives = model.output_dependencies()
    state_outputs = [("output", vrs.states + i, [vrs.states + i]) for i, v in enumerate(model.states) if v.output]
    discrete_outputs = [("output", vrs.discrete + i, []) for i, v in enumerate(model.discrete) if v.exposed and v.output]
    return (sorted(state_outputs + [("output", vrs.outputs + i, [known[d] for d in deps])
                                    for i, deps in enumerate(outputs)] + discrete_outputs, key=lambda u: u[1]) +
            [("derivative", vrs.derivatives + i, [known[d] for d in deps]) for i, deps in enumerate(derivatives)])


def _initially_known(vrs: ValueReferences, vr: int) -> bool:
    """An output that is a state or a discrete variable has its start value: it is no initial unknown."""
    return vrs.states <= vr < vrs.derivatives or vrs.discrete <= vr < vrs.indicators


def _header(model: ExplicitModel, fmi_version: str, token_attribute: str, interface: str) -> ET.Element:
    root = ET.Element("fmiModelDescription", fmiVersion=fmi_version, modelName=model.name,
                      description=model.description, generationTool=f"cosim {cosim.__version__}",
                      variableNamingConvention="structured")
    root.set(token_attribute, _fingerprint(model, interface))
    return root


def _interface_element(root: ET.Element, model: ExplicitModel, interface: str, state: str) -> ET.Element:
    """<ModelExchange> or <CoSimulation>; `state` spells the FMU state attributes' last word (FMI 3.0:
    State, 2.0: state)."""
    attributes = {"modelIdentifier": _identifier(model), f"canGetAndSetFMU{state}": "true",
                  f"canSerializeFMU{state}": "true"}
    if interface == CO_SIMULATION:
        return ET.SubElement(root, "CoSimulation", attributes, canHandleVariableCommunicationStepSize="true")
    return ET.SubElement(root, "ModelExchange", attributes)


def _units(parent: ET.Element, model: ExplicitModel, interface: str) -> None:
    solver = [SOLVER_STEP] if interface == CO_SIMULATION else []  # its unit must be defined too
    units = sorted({v.unit for v in model.states + model.inputs + model.outputs + model.parameters + solver
                    if v.unit})
    if units:
        definitions = ET.SubElement(parent, "UnitDefinitions")
        for unit in units:
            ET.SubElement(definitions, "Unit", name=unit)
    ET.SubElement(parent, "DefaultExperiment", startTime="0", stopTime="10", stepSize="0.005")


def _attributes(row: _Row) -> dict[str, str]:
    attributes = {"name": row.variable.name, "valueReference": str(row.vr), "causality": row.causality,
                  "variability": row.variability}
    if row.initial:
        attributes["initial"] = row.initial
    if row.variable.description:
        attributes["description"] = row.variable.description
    return attributes


def _real_attributes(element: ET.Element, variable: Variable) -> None:
    """The attributes of a real's type that FMI 2.0 (on <Real>) and 3.0 (on <Float64>) share: unit, min, max."""
    if variable.unit:
        element.set("unit", variable.unit)
    for attribute, bound in (("min", variable.minimum), ("max", variable.maximum)):
        if bound is not None:
            element.set(attribute, repr(bound))


def _xml(root: ET.Element) -> str:
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def model_description_3(model: ExplicitModel, sources: list[str], interface: str = MODEL_EXCHANGE) -> str:
    """The FMI 3.0 modelDescription.xml (the sources are listed in buildDescription.xml instead)."""
    root = _header(model, "3.0", "instantiationToken", interface)
    _interface_element(root, model, interface, "State")
    _units(root, model, interface)
    variables = ET.SubElement(root, "ModelVariables")
    ET.SubElement(variables, "Float64", name="time", valueReference="0", causality="independent",
                  variability="continuous", description="Simulation time")
    for row in _rows(model, interface, indicators=True):
        element = ET.SubElement(variables, "Float64", _attributes(row))
        _real_attributes(element, row.variable)
        if row.derivative_of is not None:
            element.set("derivative", str(row.derivative_of))
        elif row.initial != "calculated":
            element.set("start", repr(row.variable.start))
    structure = ET.SubElement(root, "ModelStructure")
    tags = {"output": "Output", "derivative": "ContinuousStateDerivative"}
    unknowns = _dependencies(model)
    for kind, vr, deps in unknowns:
        ET.SubElement(structure, tags[kind], valueReference=str(vr), dependencies=" ".join(map(str, deps)),
                      dependenciesKind=" ".join("dependent" for _ in deps))
    vrs = ValueReferences(model, interface)
    for _, vr, _ in unknowns:
        if not _initially_known(vrs, vr):
            ET.SubElement(structure, "InitialUnknown", valueReference=str(vr))
    for i in range(len(model.events.indicators) if model.events else 0):
        ET.SubElement(structure, "EventIndicator", valueReference=str(vrs.indicators + i))
    return _xml(root)


def model_description_2(model: ExplicitModel, sources: list[str], interface: str = MODEL_EXCHANGE) -> str:
    """The FMI 2.0 modelDescription.xml: ScalarVariables, dependencies by 1-based index."""
    root = _header(model, "2.0", "guid", interface)
    root.set("numberOfEventIndicators", str(len(model.events.indicators) if model.events else 0))
    element = _interface_element(root, model, interface, "state")
    if interface == MODEL_EXCHANGE:
        element.set("completedIntegratorStepNotNeeded", "true")
    files = ET.SubElement(element, "SourceFiles")
    for source in sources:
        ET.SubElement(files, "File", name=source)
    _units(root, model, interface)
    variables = ET.SubElement(root, "ModelVariables")
    rows = _rows(model, interface)
    index = {row.vr: i + 1 for i, row in enumerate(rows)}
    for row in rows:
        scalar = ET.SubElement(variables, "ScalarVariable", _attributes(row))
        real = ET.SubElement(scalar, "Real")
        _real_attributes(real, row.variable)
        if row.derivative_of is not None:
            real.set("derivative", str(index[row.derivative_of]))
        elif row.initial != "calculated":
            real.set("start", repr(row.variable.start))
    structure = ET.SubElement(root, "ModelStructure")
    groups = {kind: ET.SubElement(structure, tag) for kind, tag in (("output", "Outputs"),
                                                                   ("derivative", "Derivatives"))}
    unknowns = _dependencies(model)
    for kind, vr, deps in unknowns:
        ET.SubElement(groups[kind], "Unknown", index=str(index[vr]),
                      dependencies=" ".join(str(index[d]) for d in deps),
                      dependenciesKind=" ".join("dependent" for _ in deps))
    initial = ET.SubElement(structure, "InitialUnknowns")
    vrs = ValueReferences(model, interface)
    for vr in sorted((vr for _, vr, _ in unknowns if not _initially_known(vrs, vr)), key=index.get):
        ET.SubElement(initial, "Unknown", index=str(index[vr]))
    return _xml(root)


def _build_description(identifier: str, sources: list[str]) -> str:
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = ET.SubElement(root, "BuildConfiguration", modelIdentifier=identifier)
    file_set = ET.SubElement(configuration, "SourceFileSet", language="C99")
    for source in sources:
        ET.SubElement(file_set, "SourceFile", name=source)
    return _xml(root)


def write_sources(model: ExplicitModel, sources: Path, fmi_version: int, interface: str = MODEL_EXCHANGE) -> list[str]:
    """Write the CasADi-generated equations (and, for Co-Simulation, the state matrix), the model core, the
    solver and the FMI wrapper; return the C files."""
    identifier = _identifier(model)
    function_name = f"{identifier}_equations"
    function = ca.Function(function_name, model.function.sx_in(), model.function.call(model.function.sx_in()),
                           model.function.name_in(), model.function.name_out())
    generator = ca.CodeGenerator(f"{function_name}.c", {"with_header": True})
    generator.add(function)
    co_simulation = interface == CO_SIMULATION
    if co_simulation:
        generator.add(state_matrix(model, f"{identifier}_state_matrix"))
    update_name = f"{identifier}_event_update"
    if model.events:
        update = model.events.update
        generator.add(ca.Function(update_name, update.sx_in(), update.call(update.sx_in()), update.name_in(),
                                  update.name_out()))
    generator.generate(str(sources) + "/")
    vrs = ValueReferences(model, interface)
    starts = [0.0] * vrs.count
    for first, variables in ((vrs.states, model.states), (vrs.inputs, model.inputs),
                             (vrs.parameters, model.parameters)):
        for i, variable in enumerate(variables):
            starts[first + i] = variable.start
    if co_simulation:
        starts[vrs.solver_step] = SOLVER_STEP.start
    for i, variable in enumerate(model.discrete):
        starts[vrs.discrete + i] = variable.start
    environment = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), keep_trailing_newline=True)
    context = dict(version=cosim.__version__, model_name=model.name, function=function_name,
                   state_matrix=f"{identifier}_state_matrix", co_simulation=co_simulation,
                   token=_fingerprint(model, interface), n_states=len(model.states), n_variables=vrs.count,
                   vr_states=vrs.states, vr_derivatives=vrs.derivatives, vr_inputs=vrs.inputs,
                   vr_outputs=vrs.outputs, vr_parameters=vrs.parameters,
                   vr_solver_step=vrs.solver_step if co_simulation else None,
                   extended=model.extended, has_events=model.events is not None, update=update_name,
                   n_discrete=len(model.discrete), n_indicators=vrs.relations - vrs.indicators,
                   n_conditions=vrs.count - vrs.conditions, vr_discrete=vrs.discrete,
                   vr_indicators=vrs.indicators, vr_relations=vrs.relations, vr_conditions=vrs.conditions,
                   start_values=", ".join(repr(float(v)) for v in starts))
    headers = ["model_core.h"] + (["zero_order_hold.h"] if co_simulation else [])
    for header in headers:
        (sources / header).write_text(environment.get_template(header).render(context))
    wrapper = f"{identifier}_fmi{fmi_version}.c"
    (sources / wrapper).write_text(environment.get_template(f"fmi{fmi_version}.c").render(context))
    return [wrapper, f"{function_name}.c"]


@contextmanager
def _output_captured():
    """Send what the cmake build prints (file descriptors 1 and 2) to a file, shown only on failure."""
    log = tempfile.TemporaryFile(mode="w+")
    saved = os.dup(1), os.dup(2)
    sys.stdout.flush()
    sys.stderr.flush()
    os.dup2(log.fileno(), 1)
    os.dup2(log.fileno(), 2)
    try:
        yield log
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])


def export_fmu(model: ExplicitModel, output: str | Path, fmi_version: int = 3,
               interface: str = MODEL_EXCHANGE) -> Path:
    """Write, compile (fmpy.build: cmake + gcc) and validate the Model Exchange or Co-Simulation FMU of `model`."""
    if fmi_version not in (2, 3):
        raise ExportError(f"FMI version {fmi_version} is not supported (2 or 3)")
    if interface not in INTERFACES:
        raise ExportError(f"interface '{interface}' is not supported ({' or '.join(INTERFACES)})"
                          f"{did_you_mean(interface, INTERFACES)}")
    output = Path(output).resolve()
    identifier = _identifier(model)
    with tempfile.TemporaryDirectory(prefix="cosim-fmu-") as temporary:
        unzipdir = Path(temporary) / "fmu"
        sources = unzipdir / "sources"
        sources.mkdir(parents=True)
        files = write_sources(model, sources, fmi_version, interface)
        describe = model_description_3 if fmi_version == 3 else model_description_2
        (unzipdir / "modelDescription.xml").write_text(describe(model, files, interface))
        if fmi_version == 3:
            (sources / "buildDescription.xml").write_text(_build_description(identifier, files))
        documentation = unzipdir / "documentation"
        documentation.mkdir()
        for source in model.source_files:
            shutil.copy(source, documentation / source.name)
        build_dir = Path(temporary) / "build"
        build_dir.mkdir()
        with _output_captured() as log:
            try:
                build_platform_binary(unzipdir.resolve(), build_dir)
                failure = None
            except subprocess.CalledProcessError as error:
                log.seek(0)
                failure = f"compiling the FMU failed ({error.cmd[0]} exit {error.returncode}): {log.read()[-3000:]}"
        if failure:
            raise ExportError(failure)
        platform = fmpy.platform_tuple if fmi_version == 3 else fmpy.platform
        binary = unzipdir / "binaries" / platform / f"{identifier}{fmpy.sharedLibraryExtension}"
        if not binary.exists():
            raise ExportError(f"the build produced no binary at {binary}")
        output.parent.mkdir(parents=True, exist_ok=True)
        create_zip_archive(str(output), str(unzipdir))
    problems = validate_fmu(str(output))
    if problems:
        raise ExportError(f"the exported FMU {output} fails fmpy's validation: " + "; ".join(problems))
    return output


def build_fmu(modelica_file: str | Path, model_name: str, output: str | Path, fmi_version: int = 3,
              interface: str = MODEL_EXCHANGE) -> Path:
    """The exporter's one entry: Modelica file and model name in, validated FMU out."""
    return export_fmu(load_model(modelica_file, model_name), output, fmi_version, interface)

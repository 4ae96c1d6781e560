"""ExplicitModel -> FMI 3.0 Model Exchange FMU: modelDescription, C sources, binary, zip.

We write the FMI wrapper ourselves around a CasADi-generated C function instead of using CasADi 3.8's
experimental `DaeBuilder.export_fmu`: its modelDescription fails fmpy's validation (illegal names such as
`__assign__der(x)__`, states missing from InitialUnknown) and its fmi3GetEventIndicators returns fatal for
models without event indicators. The wrapper is one template (templates/fmi3_model_exchange.c).
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import tempfile
import uuid
import xml.etree.ElementTree as ET
from pathlib import Path

import casadi as ca
import fmpy
import jinja2
from fmpy.build import build_platform_binary
from fmpy.util import create_zip_archive
from fmpy.validation import validate_fmu

import cosim
from cosim.errors import ExportError
from cosim.export.modelica import ExplicitModel, Variable, load_model

TEMPLATES = Path(__file__).parent / "templates"


class ValueReferences:
    """The FMU's value reference layout: time | states | derivatives | inputs | outputs | parameters."""

    def __init__(self, model: ExplicitModel):
        self.time = 0
        self.states = 1
        self.derivatives = self.states + len(model.states)
        self.inputs = self.derivatives + len(model.states)
        self.outputs = self.inputs + len(model.inputs)
        self.parameters = self.outputs + len(model.outputs)
        self.count = self.parameters + len(model.parameters)


def _identifier(model: ExplicitModel) -> str:
    return model.name.rpartition(".")[2]


def _fingerprint(model: ExplicitModel) -> str:
    """A deterministic instantiation token: the same model gives the same token."""
    text = "|".join([model.name, str(model.function), *(f"{v.name}={v.start}" for v in
                     model.states + model.inputs + model.parameters), *(v.name for v in model.outputs)])
    return "{" + str(uuid.UUID(hashlib.sha256(text.encode()).hexdigest()[:32])) + "}"


def _float64(parent: ET.Element, variable: Variable, vr: int, **attributes: str) -> ET.Element:
    element = ET.SubElement(parent, "Float64", name=variable.name, valueReference=str(vr))
    for key, value in attributes.items():
        element.set(key, value)
    if variable.description:
        element.set("description", variable.description)
    if variable.unit:
        element.set("unit", variable.unit)
    return element


def model_description(model: ExplicitModel) -> str:
    """The FMI 3.0 modelDescription.xml of the model."""
    vrs = ValueReferences(model)
    identifier = _identifier(model)
    root = ET.Element("fmiModelDescription", fmiVersion="3.0", modelName=model.name,
                      description=model.description, generationTool=f"cosim {cosim.__version__}",
                      instantiationToken=_fingerprint(model), variableNamingConvention="structured")
    ET.SubElement(root, "ModelExchange", modelIdentifier=identifier, canGetAndSetFMUState="true",
                  canSerializeFMUState="true")
    units = sorted({v.unit for v in model.states + model.inputs + model.outputs + model.parameters if v.unit})
    if units:
        definitions = ET.SubElement(root, "UnitDefinitions")
        for unit in units:
            ET.SubElement(definitions, "Unit", name=unit)
    ET.SubElement(root, "DefaultExperiment", startTime="0", stopTime="10", stepSize="0.005")
    variables = ET.SubElement(root, "ModelVariables")
    _float64(variables, Variable("time", "Simulation time", "s"), vrs.time,
             causality="independent", variability="continuous")
    for i, state in enumerate(model.states):
        _float64(variables, state, vrs.states + i, causality="local", variability="continuous",
                 initial="exact", start=repr(state.start))
    for i, state in enumerate(model.states):
        derivative = Variable(f"der({state.name})", f"Derivative of {state.name}",
                              f"{state.unit}/s" if state.unit else "")
        if derivative.unit and derivative.unit not in units:
            derivative.unit = ""
        _float64(variables, derivative, vrs.derivatives + i, causality="local", variability="continuous",
                 initial="calculated", derivative=str(vrs.states + i))
    for i, variable in enumerate(model.inputs):
        _float64(variables, variable, vrs.inputs + i, causality="input", variability="continuous",
                 start=repr(variable.start))
    for i, variable in enumerate(model.outputs):
        _float64(variables, variable, vrs.outputs + i, causality="output", variability="continuous",
                 initial="calculated")
    for i, variable in enumerate(model.parameters):
        _float64(variables, variable, vrs.parameters + i, causality="parameter", variability="tunable",
                 start=repr(variable.start))

    output_deps, derivative_deps = model.output_dependencies()
    known_vrs = [vrs.states + i for i in range(len(model.states))] + \
                [vrs.inputs + i for i in range(len(model.inputs))]
    structure = ET.SubElement(root, "ModelStructure")
    for kind, first, dependencies in (("Output", vrs.outputs, output_deps),
                                      ("ContinuousStateDerivative", vrs.derivatives, derivative_deps)):
        for i, deps in enumerate(dependencies):
            ET.SubElement(structure, kind, valueReference=str(first + i),
                          dependencies=" ".join(str(known_vrs[d]) for d in deps),
                          dependenciesKind=" ".join("dependent" for _ in deps))
    for i in range(len(model.outputs)):
        ET.SubElement(structure, "InitialUnknown", valueReference=str(vrs.outputs + i))
    for i in range(len(model.states)):
        ET.SubElement(structure, "InitialUnknown", valueReference=str(vrs.derivatives + i))
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _build_description(identifier: str, sources: list[str]) -> str:
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = ET.SubElement(root, "BuildConfiguration", modelIdentifier=identifier)
    file_set = ET.SubElement(configuration, "SourceFileSet", language="C99")
    for source in sources:
        ET.SubElement(file_set, "SourceFile", name=source)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def write_sources(model: ExplicitModel, sources: Path) -> list[str]:
    """Write the CasADi-generated equations and the FMI wrapper into `sources`; return the file names."""
    identifier = _identifier(model)
    function_name = f"{identifier}_equations"
    function = ca.Function(function_name, model.function.sx_in(), model.function.call(model.function.sx_in()),
                           model.function.name_in(), model.function.name_out())
    generator = ca.CodeGenerator(f"{function_name}.c", {"with_header": True})
    generator.add(function)
    generator.generate(str(sources) + "/")
    vrs = ValueReferences(model)
    starts = [0.0] * vrs.count
    for first, variables in ((vrs.states, model.states), (vrs.inputs, model.inputs),
                             (vrs.parameters, model.parameters)):
        for i, variable in enumerate(variables):
            starts[first + i] = variable.start
    environment = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), keep_trailing_newline=True)
    wrapper = environment.get_template("fmi3_model_exchange.c").render(
        version=cosim.__version__, model_name=model.name, function=function_name, token=_fingerprint(model),
        n_states=len(model.states), n_variables=vrs.count, vr_states=vrs.states, vr_derivatives=vrs.derivatives,
        vr_inputs=vrs.inputs, vr_outputs=vrs.outputs, vr_parameters=vrs.parameters,
        start_values=", ".join(repr(float(v)) for v in starts))
    wrapper_name = f"{identifier}_fmi3.c"
    (sources / wrapper_name).write_text(wrapper)
    return [wrapper_name, f"{function_name}.c"]


def export_fmu(model: ExplicitModel, output: str | Path) -> Path:
    """Write, compile (fmpy.build: cmake + gcc) and validate the FMU of `model` at `output`."""
    output = Path(output).resolve()
    identifier = _identifier(model)
    with tempfile.TemporaryDirectory(prefix="cosim-fmu-") as temporary:
        unzipdir = Path(temporary) / "fmu"
        sources = unzipdir / "sources"
        sources.mkdir(parents=True)
        (unzipdir / "modelDescription.xml").write_text(model_description(model))
        files = write_sources(model, sources)
        (sources / "buildDescription.xml").write_text(_build_description(identifier, files))
        for source in model.source_files:
            documentation = unzipdir / "documentation"
            documentation.mkdir(exist_ok=True)
            shutil.copy(source, documentation / source.name)
        build_dir = Path(temporary) / "build"
        build_dir.mkdir()
        try:
            _quietly(build_platform_binary, unzipdir.resolve(), build_dir)
        except subprocess.CalledProcessError as error:
            raise ExportError(f"compiling the FMU failed ({error.cmd[0]} exit {error.returncode}); "
                              f"rerun with the C compiler's output: {error.output or ''}") from None
        binary = unzipdir / "binaries" / fmpy.platform_tuple / f"{identifier}{fmpy.sharedLibraryExtension}"
        if not binary.exists():
            raise ExportError(f"the build produced no binary at {binary}")
        output.parent.mkdir(parents=True, exist_ok=True)
        create_zip_archive(str(output), str(unzipdir))
    problems = validate_fmu(str(output))
    if problems:
        raise ExportError(f"the exported FMU {output} fails fmpy's validation: " + "; ".join(problems))
    return output


def _quietly(function, *args) -> None:
    """Run the cmake build with its output captured, shown only when it fails."""
    import contextlib
    import io
    import os
    import sys

    log = tempfile.TemporaryFile(mode="w+")
    stdout, stderr = os.dup(1), os.dup(2)
    sys.stdout.flush()
    sys.stderr.flush()
    os.dup2(log.fileno(), 1)
    os.dup2(log.fileno(), 2)
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            function(*args)
    except subprocess.CalledProcessError as error:
        os.dup2(stdout, 1)
        os.dup2(stderr, 2)
        log.seek(0)
        error.output = log.read()[-4000:]
        raise
    finally:
        os.dup2(stdout, 1)
        os.dup2(stderr, 2)
        os.close(stdout)
        os.close(stderr)
        log.close()


def build_fmu(modelica_file: str | Path, model_name: str, output: str | Path) -> Path:
    """The exporter's one entry: Modelica file and model name in, validated FMU out."""
    return export_fmu(load_model(modelica_file, model_name), output)

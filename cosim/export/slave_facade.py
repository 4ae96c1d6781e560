"""The Python class inside an FMU exported from a cosim Python slave (`cosim export-slave`): every FMI call
is delegated to the slave itself, so no slave logic exists twice.

pythonfmu (FMI 2.0) and pythonfmu3 (FMI 3.0) FMUs embed no interpreter: their binary imports this module in
the Python that loads the FMU, which must have cosim installed, the version that exported it (checked when the
FMU is instantiated). The FMU's resources/slave.json holds the slave type and the parameter values given at
export. The FMU variables are read from the slave's declarations whenever the class is instantiated (also when
the builder writes modelDescription.xml): its parameters (`Parameter`) become FMU parameters, its inputs and
outputs (`declare`) FMU inputs and outputs, with their units, descriptions and the outputs' direct
dependencies.

How a parameter maps (`fmu_parameters`): real, integer, boolean and string (or path) are one variable each; an
array of reals one Float64 per element (`dead_zone[1]`, `dead_zone[2]`, of the length exported); a table with
named keys one Float64 per key given (`requirement.rise_time`); a signal given as a number a Float64. What has
no FMU type stays as exported: an optional parameter given no value, a table of signals (a signal source's
`signals`), a signal given as a table. Parameters are fixed (set before initialization): the slave is built
again at initialization from the values then set; a value that changes the slave's variables (the orders of an
identification) is refused, since the FMU's variables were fixed at export.

The module is the same for every exported FMU of an FMI version: an FMU's identity is in its resources, so
several such FMUs loaded in one process share the module without clashing (pythonfmu imports the module by
name, once per process: PythonFMU issue #228).
"""

from __future__ import annotations

import importlib
import json
from dataclasses import dataclass
from pathlib import Path

from cosim import __version__
from cosim.errors import CosimError
from cosim.slaves.base import Causality, Terminated
from cosim.slaves.parameters import Parameter
from cosim.slaves.python_slave import PythonSlave, slave_class

CONFIGURATION = "slave.json"  # in the FMU's resources: {"cosim", "type", "parameters"}


@dataclass(frozen=True)
class FmuParameter:
    """One FMU parameter: `kind` real, integer, boolean or string; `element` the index into an array of reals
    or the key of a table the value is part of (None: the whole value)."""

    name: str
    declaration: Parameter
    kind: str
    element: int | str | None = None

    def value(self, values: dict) -> object:
        value = values[self.declaration.name]
        return value if self.element is None else value[self.element]

    def assign(self, values: dict, value: object) -> None:
        name = self.declaration.name
        if self.element is None:
            values[name] = value
        elif isinstance(self.element, int):
            values[name] = tuple(value if i == self.element else v for i, v in enumerate(values[name]))
        else:
            values[name] = {**values[name], self.element: value}


def fmu_parameters(declared: tuple[Parameter, ...], values: dict) -> list[FmuParameter]:
    """The FMU parameters of a slave whose checked parameter values are `values` (see the module docstring)."""
    found = []
    for p in declared:
        value = values[p.name]
        if value is None:
            continue
        if p.kind in ("real", "integer", "boolean") or (p.kind == "signal" and not isinstance(value, dict)):
            found.append(FmuParameter(p.name, p, "real" if p.kind == "signal" else p.kind))
        elif p.kind in ("string", "path"):
            found.append(FmuParameter(p.name, p, "string"))
        elif p.kind == "reals":
            found += [FmuParameter(f"{p.name}[{i + 1}]", p, "real", i) for i in range(len(value))]
        elif p.kind == "table" and p.keys:
            found += [FmuParameter(f"{p.name}.{key}", p, "real", key) for key in value]
    return found


def fmu_name(parameter: FmuParameter, variables: dict) -> str:
    """A parameter's FMU name: its own, or `parameters.NAME` when a variable has the name (the FLC's y1 is a
    parameter and an output): an FMU's variable names are unique."""
    return f"parameters.{parameter.name}" if parameter.name in variables else parameter.name


def read_configuration(resources: str | Path) -> dict:
    configuration = json.loads((Path(resources) / CONFIGURATION).read_text(encoding="utf-8"))
    if configuration["cosim"] != __version__:
        raise CosimError(f"this FMU was exported by cosim {configuration['cosim']}, the Python that runs it has "
                         f"cosim {__version__}: export it again with this cosim")
    return configuration


class SlaveFacade:
    """The FMI side of a cosim Python slave; mixed into pythonfmu's Fmi2Slave or pythonfmu3's Fmi3Slave by
    the script `cosim export-slave` puts into the FMU, which sets `fmi_version`."""

    fmi_version = 3

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        configuration = read_configuration(self.resources)
        self.type_name = configuration["type"]
        self.slave = self._build(configuration["parameters"])
        self.modelName = self.type_name.replace("-", "_")
        self.description = f"cosim Python slave '{self.type_name}' ({type(self.slave).__name__})"
        self.values = dict(vars(self.slave.parameters))
        self.changed, self.failure = False, None  # failure: the first error of a call, reported by the next step
        self.start_time, self.stop_time = 0.0, None
        self.parameters = {fmu_name(p, self.slave.variables): p
                           for p in fmu_parameters(self.slave.PARAMETERS, self.values)}
        self.time = 0.0
        self._register()

    # -- the variables ------------------------------------------------------------------------------------
    def _build(self, parameters: dict) -> PythonSlave:
        return slave_class(self.type_name)(self.instance_name, **parameters)

    def _library(self):
        return importlib.import_module("pythonfmu3" if self.fmi_version == 3 else "pythonfmu")

    def _register(self) -> None:
        fmi = self._library()
        prefix = f"Fmi{self.fmi_version}"
        causality, variability = getattr(fmi, f"{prefix}Causality"), getattr(fmi, f"{prefix}Variability")
        types = {"real": fmi.Float64 if self.fmi_version == 3 else fmi.Real,
                 "integer": fmi.Int32 if self.fmi_version == 3 else fmi.Integer,
                 "boolean": fmi.Boolean, "string": fmi.String}
        if self.fmi_version == 3:  # FMI 3.0 requires the independent variable (pythonfmu's FMI 2.0 has none)
            self._add(types["real"], "time", causality.independent, variability.continuous, "s", "simulation time",
                      getter=lambda: self.time, setter=None)
        for name, p in self.parameters.items():
            self._add(types[p.kind], name, causality.parameter, variability.fixed, p.declaration.unit,
                      p.declaration.description, getter=lambda p=p: p.value(self.values),
                      setter=lambda value, p=p: self._set_parameter(p, value))
        for name, info in self.slave.variables.items():
            if info.causality not in (Causality.INPUT, Causality.OUTPUT):
                continue
            index = self.slave.index([name])[0]
            self._add(types["real"], name, getattr(causality, info.causality.value), variability.continuous,
                      info.unit, info.description, getter=lambda i=index: float(self.slave.values[i]),
                      setter=lambda value, i=index: self.slave.values.__setitem__(i, value))

    def _add(self, kind, name: str, causality, variability, unit: str, description: str, getter, setter) -> None:
        """Register an FMU variable; only floats carry a unit in FMI (an integer's is left out)."""
        fmi3_unit = unit if self.fmi_version == 3 and kind is self._library().Float64 else ""
        extra = {"unit": fmi3_unit} if fmi3_unit else {}
        self.register_variable(kind(name, causality=causality, variability=variability,
                                    description=description or None, getter=getter, setter=setter, **extra),
                               nested=False)
        if fmi3_unit:
            self.register_units([self._library().Unit(fmi3_unit)])

    def _set_parameter(self, parameter: FmuParameter, value: object) -> None:
        parameter.assign(self.values, value)
        self.changed = True

    def to_xml(self, model_options: dict | None = None):
        """pythonfmu's model description with what it cannot say: the outputs' direct dependencies and, for
        FMI 2.0, the units."""
        root = super().to_xml(model_options or {})
        variables = list(self.vars.values())
        number = {v.name: (v.value_reference if self.fmi_version == 3 else position + 1)
                  for position, v in enumerate(variables)}
        tag = "Output" if self.fmi_version == 3 else "Unknown"
        key = "valueReference" if self.fmi_version == 3 else "index"
        by_number = {str(number[name]): name for name in self.slave.names(Causality.OUTPUT)}
        for element in root.find("ModelStructure").iter(tag):
            name = by_number.get(element.get(key))
            if name is not None and self.slave.variable(name).depends_on is not None:
                element.set("dependencies", " ".join(str(number[u]) for u in self.slave.feedthrough(name)))
        if self.fmi_version == 2:
            self._fmi2_units(root, variables)
            self._fmi2_initial_unknowns(root, number)
        return root

    def _fmi2_initial_unknowns(self, root, number: dict) -> None:
        """FMI 2.0 lists the outputs computed at initialization (pythonfmu does not)."""
        from xml.etree.ElementTree import SubElement

        unknowns = SubElement(root.find("ModelStructure"), "InitialUnknowns")
        for name in self.slave.names(Causality.OUTPUT):
            SubElement(unknowns, "Unknown", index=str(number[name]))

    def _fmi2_units(self, root, variables) -> None:
        from xml.etree.ElementTree import Element, SubElement

        units = {}
        for v, element in zip(variables, root.find("ModelVariables")):
            real = element.find("Real")
            unit = self._unit(v.name)
            if unit and real is not None:
                real.set("unit", unit)
                units[unit] = None
        if units:
            definitions = Element("UnitDefinitions")
            for unit in units:
                SubElement(definitions, "Unit", name=unit)
            root.insert(list(root).index(root.find("CoSimulation")) + 1, definitions)

    def _unit(self, name: str) -> str:
        if name == "time":
            return "s"
        parameter = self.parameters.get(name)
        return parameter.declaration.unit if parameter else self.slave.variable(name).unit

    # -- the life cycle -----------------------------------------------------------------------------------
    # No exception may leave an FMI call: pythonfmu's loaders free the Python instance when one does and again
    # when the instance is freed (handle_py_exception, then the destructor), which corrupts the interpreter
    # that loaded the FMU (cosim's, a test run's). A failure is logged and kept instead, and the next step
    # (the first call whose status pythonfmu passes on) reports it as an error: a failed initialization fails
    # the first step, with the message. pythonfmu's FMI 2.0 step can only be discarded (False), which masters
    # read as the FMU ending the run (fmi2Terminated): there the error is in the FMU's log only.
    def setup_experiment(self, start_time: float, stop_time: float | None = None, tolerance: float | None = None):
        self.start_time, self.stop_time = start_time, stop_time

    def enter_initialization_mode(self):
        self._attempt(self._enter_initialization)

    def _enter_initialization(self) -> None:
        if self.changed:
            self._rebuild()
        self.slave.setup(self.start_time, float("inf") if self.stop_time is None else self.stop_time, {})
        self.time = self.start_time

    def _rebuild(self) -> None:
        """The slave made again from the parameters set, with the inputs' values set so far."""
        slave = self._build({name: value for name, value in self.values.items() if value is not None})
        if [(n, v.causality) for n, v in slave.variables.items()] != \
                [(n, v.causality) for n, v in self.slave.variables.items()]:
            raise CosimError(f"the parameters set change the variables of slave type '{self.type_name}'; export "
                             f"the FMU again with these values (cosim export-slave {self.type_name} --set ...)")
        inputs = self.slave.index(self.slave.names(Causality.INPUT))
        slave.values[inputs] = self.slave.values[inputs]
        self.slave, self.changed = slave, False

    def exit_initialization_mode(self):
        self._attempt(self.slave.start)

    def do_step(self, current_time: float, step_size: float):
        if self.failure is None:
            try:
                self.slave.do_step(current_time, step_size)
                self.time = current_time + step_size
            except Terminated:
                if self.fmi_version == 2:
                    return False  # pythonfmu has no fmi2Terminated status: the step is discarded
                return self._library().Fmi3StepResult(terminateSimulation=True)
            except Exception as error:
                self._failed(error)
        if self.failure is not None:
            return self._library().Fmi3StepResult(status=self._status().error) if self.fmi_version == 3 else False
        return True

    def terminate(self):
        self._attempt(self.slave.terminate)

    def _status(self):
        return getattr(importlib.import_module(f"{self._library().__name__}.enums"), f"Fmi{self.fmi_version}Status")

    def _attempt(self, call) -> None:
        if self.failure is None:
            try:
                call()
            except Exception as error:
                self._failed(error)

    def _failed(self, error: Exception) -> None:
        self.failure = str(error) if isinstance(error, CosimError) else f"{type(error).__name__}: {error}"
        self.log(f"slave '{self.instance_name}': {self.failure}", self._status().error)

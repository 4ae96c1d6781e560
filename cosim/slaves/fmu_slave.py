"""FMU adapters: FMI 2.0 / 3.0 Co-Simulation and Model Exchange behind the one slave protocol, via fmpy.

Readers and writers call the FMU's C functions through fmpy's ctypes bindings (`fmu.dll`) with value
references and buffers prepared once, so a communication step costs a few foreign calls. Model Exchange
FMUs are integrated by the master between communication points with fmpy's CVode wrapper; a changed input
or parameter is a discontinuity, so CVode restarts there.
"""

from __future__ import annotations

import ctypes
import shutil
import zipfile
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
from fmpy import extract, read_model_description
from fmpy import calloc, free
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.fmi3 import FMU3Model, FMU3Slave
from fmpy.sundials import CVodeSolver

from cosim.errors import CosimError, SimulationError
from cosim.slaves.base import Causality, Reader, Slave, VariableInfo, VariableType, Writer

_STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]
#: per FMI major version and FMI type: the connection type, the C getter and setter, the C value type
_ACCESS = {
    2: {"Real": (VariableType.REAL, "fmi2GetReal", "fmi2SetReal", ctypes.c_double),
        "Integer": (VariableType.INTEGER, "fmi2GetInteger", "fmi2SetInteger", ctypes.c_int),
        "Enumeration": (VariableType.INTEGER, "fmi2GetInteger", "fmi2SetInteger", ctypes.c_int),
        "Boolean": (VariableType.BOOLEAN, "fmi2GetBoolean", "fmi2SetBoolean", ctypes.c_int)},
    3: {"Float64": (VariableType.REAL, "fmi3GetFloat64", "fmi3SetFloat64", ctypes.c_double),
        "Int32": (VariableType.INTEGER, "fmi3GetInt32", "fmi3SetInt32", ctypes.c_int32),
        "Enumeration": (VariableType.INTEGER, "fmi3GetInt64", "fmi3SetInt64", ctypes.c_int64),
        "Boolean": (VariableType.BOOLEAN, "fmi3GetBoolean", "fmi3SetBoolean", ctypes.c_bool)},
}


def read_fmu(path: str | Path):
    """fmpy's model description of the FMU at `path`, or a CosimError saying why it is not an FMU."""
    path = Path(path)
    if not path.is_file():
        raise CosimError(f"FMU file not found: {path}")
    if not zipfile.is_zipfile(path):
        raise CosimError(f"{path} is not an FMU (not a zip archive)")
    try:
        return read_model_description(str(path), validate=False)
    except Exception as error:  # fmpy raises plain Exceptions for a missing or broken modelDescription.xml
        raise CosimError(f"{path} is not a valid FMU: {error}") from None


def fmu_kind(description, interface: str | None = None) -> str:
    """'CoSimulation' or 'ModelExchange': the requested interface, or CS when the FMU offers it."""
    offered = [k for k, v in (("CoSimulation", description.coSimulation),
                              ("ModelExchange", description.modelExchange)) if v is not None]
    if interface is None:
        if not offered:
            raise CosimError("the FMU offers neither Co-Simulation nor Model Exchange")
        return offered[0]
    if interface not in offered:
        raise CosimError(f"the FMU does not offer {interface} (it offers {', '.join(offered) or 'nothing'})")
    return interface


def declared_variables(description) -> dict[str, VariableInfo]:
    """The FMU's scalar variables of connectable types, with each output's direct input dependencies."""
    access = _ACCESS[int(description.fmiVersion[0])]
    dependencies = {}
    for unknown in description.outputs:
        if unknown.dependencies is not None:
            dependencies[unknown.variable.name] = tuple(
                v.name for v in unknown.dependencies if v.causality == "input")
    variables = {}
    for v in description.modelVariables:
        if v.type not in access or v.causality == "independent":
            continue
        causality = Causality(v.causality) if v.causality in ("input", "output", "parameter") else Causality.LOCAL
        start = None
        if v.start is not None:
            start = float(v.start in ("true", True)) if v.type == "Boolean" else float(v.start)
        variables[v.name] = VariableInfo(v.name, causality, access[v.type][0], v.unit or "", start,
                                         v.description or "", dependencies.get(v.name),
                                         causality is Causality.PARAMETER and v.variability == "tunable")
    return variables


class _Batch(NamedTuple):
    """A prepared FMI get or set call: the C function, its name, its arguments, and where the values go."""

    function: Callable
    label: str
    args: tuple
    positions: np.ndarray
    view: np.ndarray  # numpy view of the C buffer in args


class FmuSlave(Slave):
    """An FMU as a slave. Use `open_fmu`, which picks the adapter for the FMU's version and kind."""

    kind = ""

    def __init__(self, name: str, path: str | Path, description, tolerance: float | None = None):
        super().__init__(name)
        self.path = Path(path)
        self.description = description
        self.major = int(description.fmiVersion[0])
        self.tolerance = tolerance
        self.variables = declared_variables(description)
        self._vr = {v.name: v.valueReference for v in description.modelVariables}
        self._fmi_type = {v.name: v.type for v in description.modelVariables}
        self._write_caches: list[list] = []  # what ME writers last wrote, forgotten on restore
        self._messages: deque[str] = deque(maxlen=5)
        self._unzipdir: str | None = None
        self.fmu = None
        self.instance = None
        self.started = False

    # -- errors ------------------------------------------------------------------------------------------
    def _log(self, message: bytes | str) -> None:
        """Keep the FMU's last log messages to explain a failing call."""
        self._messages.append(message.decode(errors="replace") if isinstance(message, bytes) else str(message))

    def _fail(self, function: str, status: int) -> None:
        label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
        detail = f": {' | '.join(self._messages)}" if self._messages else ""
        raise SimulationError(f"FMU '{self.name}' ({self.path.name}): {function} returned {label}{detail}")

    def _call(self, function: str, *args, **kwargs):
        """Call an fmpy high-level method, turning fmpy's exceptions into a SimulationError."""
        try:
            return getattr(self.fmu, function)(*args, **kwargs)
        except SimulationError:
            raise
        except Exception as error:
            detail = f": {' | '.join(self._messages)}" if self._messages else ""
            raise SimulationError(f"FMU '{self.name}' ({self.path.name}): {function} failed ({error}){detail}") \
                from None

    # -- batched access ---------------------------------------------------------------------------------
    def _batches(self, names: Sequence[str], setter: bool) -> list[_Batch]:
        """One C call per variable type among `names`, with its value references and buffer prepared."""
        batches = []
        for fmi_type, (_, get_name, set_name, ctype) in _ACCESS[self.major].items():
            positions = [i for i, n in enumerate(names) if self.variable(n) and self._fmi_type[n] == fmi_type]
            if not positions:
                continue
            label = set_name if setter else get_name
            n = len(positions)
            vrs = (ctypes.c_uint32 * n)(*[self._vr[names[i]] for i in positions])
            buffer = (ctype * n)()
            args = (self.instance, vrs, n, buffer) + ((n,) if self.major == 3 else ())  # FMI 3 adds nValues
            batches.append(_Batch(getattr(self.fmu.dll, label), label, args, np.array(positions),
                                  np.ctypeslib.as_array(buffer)))
        return batches

    def reader(self, names: Sequence[str]) -> Reader:
        batches, fail = self._batches(names, setter=False), self._fail
        if len(batches) == 1 and batches[0].view.dtype == np.float64:
            function, label, args, _, view = batches[0]

            def read_real() -> np.ndarray:
                status = function(*args)
                if status > 1:
                    fail(label, status)
                return view

            return read_real
        out = np.empty(len(names))

        def read() -> np.ndarray:
            for function, label, args, positions, view in batches:
                status = function(*args)
                if status > 1:
                    fail(label, status)
                out[positions] = view
            return out

        return read

    def writer(self, names: Sequence[str]) -> Writer:
        batches, fail = self._batches(names, setter=True), self._fail

        def write(values: np.ndarray) -> None:
            for function, label, args, positions, view in batches:
                view[:] = values[positions]
                status = function(*args)
                if status > 1:
                    fail(label, status)

        return write

    # -- life cycle ------------------------------------------------------------------------------------
    def _instantiate(self) -> None:
        self._unzipdir = extract(str(self.path))
        interface = self.description.coSimulation if self.kind == "CoSimulation" else self.description.modelExchange
        classes = {2: (FMU2Slave, FMU2Model), 3: (FMU3Slave, FMU3Model)}[self.major]
        cls = classes[0] if self.kind == "CoSimulation" else classes[1]
        self.fmu = cls(guid=self.description.guid, unzipDirectory=self._unzipdir, instanceName=self.name,
                       modelIdentifier=interface.modelIdentifier)
        if self.major == 2:
            self._callbacks = fmi2CallbackFunctions()
            self._callbacks.logger = fmi2CallbackLoggerTYPE(lambda *args: self._log(args[4]))
            self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self._call("instantiate", False, self._callbacks)
        else:
            self._call("instantiate", False, False, logMessage=lambda env, status, category, message:
                       self._log(message))
        self.instance = self.fmu.component

    def setup(self, start_time: float, stop_time: float, start_values: dict[str, float]) -> None:
        self.start_time = start_time
        self._instantiate()
        if start_values:
            self.writer(list(start_values))(np.array(list(start_values.values()), dtype=float))
        if self.major == 2:
            self._call("setupExperiment", self.tolerance, start_time, stop_time)
            self._call("enterInitializationMode")
        else:
            self._call("enterInitializationMode", self.tolerance, start_time, stop_time)

    def start(self) -> None:
        """Leave initialization mode: the slave is ready to step."""
        self._call("exitInitializationMode")
        self.started = True

    def terminate(self) -> None:
        if self.fmu is not None:
            try:
                if self.started:
                    self.fmu.terminate()
                self.fmu.freeInstance()
            except Exception:  # a failed FMU may refuse to terminate; we still free what we can
                pass
            self.fmu = None
        if self._unzipdir:
            shutil.rmtree(self._unzipdir, ignore_errors=True)
            self._unzipdir = None

    def save_state(self) -> object:
        return self._call("getFMUState")

    def restore_state(self, state: object) -> None:
        self._call("setFMUState", state)


class CoSimulationFmu(FmuSlave):
    """FMI 2.0 or 3.0 Co-Simulation: the FMU steps itself."""

    kind = "CoSimulation"

    def start(self) -> None:
        super().start()
        dll = self.fmu.dll
        if self.major == 2:
            function = dll.fmi2DoStep
            self._step = lambda t, h: function(self.instance, t, h, 1)
        else:
            function = dll.fmi3DoStep
            flags = [ctypes.c_bool() for _ in range(3)]
            last = ctypes.c_double()
            refs = [ctypes.byref(f) for f in flags] + [ctypes.byref(last)]
            self._step = lambda t, h: function(self.instance, t, h, True, *refs)
            self._terminate_flag = flags[1]

    def do_step(self, time: float, step: float) -> None:
        status = self._step(time, step)
        if status > 1:
            self._fail("doStep", status)
        if self.major == 3 and self._terminate_flag.value:
            raise SimulationError(f"FMU '{self.name}' requested termination at t = {time + step:g}")


def _stop_on_error(callback):
    """A CVode callback that records an exception and returns -1 (CVode stops) instead of letting ctypes
    print it and carry on."""

    def guarded(solver, *args):
        try:
            return callback(solver, *args)
        except Exception as error:
            solver.callback_error = error
            return -1

    return guarded


class _Solver(CVodeSolver):
    """fmpy's CVode wrapper, but an FMU error inside the right-hand side or root function stops CVode."""

    callback_error: Exception | None = None
    f = _stop_on_error(CVodeSolver.f)
    g = _stop_on_error(CVodeSolver.g)


class _NoInput:
    """fmpy's CVode wrapper calls input.apply(t) in its root function; our inputs are set by the master."""

    @staticmethod
    def apply(time: float, **_) -> None:
        pass


class ModelExchangeFmu(FmuSlave):
    """FMI 2.0 or 3.0 Model Exchange, integrated with CVode (fmpy.sundials) between communication points."""

    kind = "ModelExchange"

    def setup(self, start_time: float, stop_time: float, start_values: dict[str, float]) -> None:
        self.stop_time = stop_time
        super().setup(start_time, stop_time, start_values)

    def start(self) -> None:
        super().start()
        self._update_discrete_states()
        self._call("enterContinuousTimeMode")
        fmu, is_fmi3 = self.fmu, self.major == 3
        try:
            self.solver = self._solver(fmu, is_fmi3)
        except Exception as error:  # fmpy raises a plain Exception when a CVode call fails
            raise SimulationError(f"FMU '{self.name}': CVode could not be set up: {error}") from None
        self.time = self.start_time
        self._discontinuity = False
        self._needs_completed_step = bool(self.description.modelExchange.needsCompletedIntegratorStep)

    def _solver(self, fmu, is_fmi3: bool) -> CVodeSolver:
        return _Solver(
            nx=self.description.numberOfContinuousStates, nz=self.description.numberOfEventIndicators,
            get_x=fmu.getContinuousStates, set_x=fmu.setContinuousStates,
            get_dx=fmu.getContinuousStateDerivatives if is_fmi3 else fmu.getDerivatives,
            get_z=fmu.getEventIndicators, get_nominals=fmu.getNominalsOfContinuousStates,
            set_time=fmu.setTime, input=_NoInput, startTime=self.start_time,
            maxStep=(self.stop_time - self.start_time) / 50.0,
            relativeTolerance=self.tolerance or 1e-5)

    def _update_discrete_states(self) -> None:
        """Event iteration; remembers the next time event."""
        while True:
            if self.major == 2:
                need_update, terminate, _, _, defined, next_time = self._call("newDiscreteStates")
            else:
                need_update, terminate, _, _, defined, next_time = self._call("updateDiscreteStates")
            if terminate:
                raise SimulationError(f"FMU '{self.name}' requested termination during an event")
            if not need_update:
                break
        self.next_event_time = next_time if defined else float("inf")

    def _handle_event(self, time: float) -> None:
        self._call("enterEventMode")
        self._update_discrete_states()
        self._call("enterContinuousTimeMode")
        self.solver.reset(time)

    def writer(self, names: Sequence[str]) -> Writer:
        """Inputs and tunable parameters: a change is a discontinuity (an event for parameters)."""
        write = super().writer(names)
        last: list[float] = []
        self._write_caches.append(last)
        tunable = any(self.variable(n).causality is not Causality.INPUT for n in names)

        def write_if_changed(values: np.ndarray) -> None:
            new = values.tolist()  # comparing short lists is faster than numpy's array_equal
            if new == last:
                return
            last[:] = new
            if tunable and self.started:
                self._call("enterEventMode")
                write(values)
                self._update_discrete_states()
                self._call("enterContinuousTimeMode")
            else:
                write(values)
            self._discontinuity = True

        return write_if_changed

    def do_step(self, time: float, step: float) -> None:
        end = time + step
        if self._discontinuity:
            self.solver.reset(self.time)
            self._discontinuity = False
        try:
            while self.time < end - 1e-12 * max(1.0, abs(end)):
                target = min(end, self.next_event_time)
                state_event, _, self.time = self.solver.step(self.time, target)
                self.fmu.setTime(self.time)
                step_event = False
                if self._needs_completed_step:
                    step_event, terminate = self.fmu.completedIntegratorStep()
                    if terminate:
                        raise SimulationError(f"FMU '{self.name}' requested termination at t = {self.time:g}")
                time_event = self.time >= self.next_event_time - 1e-12
                if state_event or time_event or step_event:
                    self._handle_event(self.time)
        except SimulationError:
            raise
        except Exception as error:  # CVode failures and fmpy's FMICallException
            error = self.solver.callback_error or error
            detail = f": {' | '.join(self._messages)}" if self._messages else ""
            raise SimulationError(f"FMU '{self.name}' failed between t = {time:g} and {end:g}: {error}{detail}") \
                from None

    def save_state(self) -> object:
        """The FMU state and time. CVode restarts here, as it will after a restore, so that the run
        continues the same whether or not it is rolled back."""
        self._discontinuity = True
        return super().save_state(), self.time

    def restore_state(self, state: object) -> None:
        fmu_state, self.time = state
        super().restore_state(fmu_state)
        for cache in self._write_caches:  # the FMU holds the saved inputs again
            cache.clear()
        self._discontinuity = True


def open_fmu(path: str | Path, name: str, interface: str | None = None,
             tolerance: float | None = None) -> FmuSlave:
    """The slave for the FMU at `path`: CS unless `interface` = 'ModelExchange' or the FMU is ME only."""
    description = read_fmu(path)
    if description.fmiVersion[0] not in "23":
        raise CosimError(f"{path}: FMI {description.fmiVersion} is not supported (FMI 2.0 and 3.0 are)")
    try:
        kind = fmu_kind(description, interface)
    except CosimError as error:
        raise CosimError(f"{path}: {error}") from None
    cls = CoSimulationFmu if kind == "CoSimulation" else ModelExchangeFmu
    return cls(name, path, description, tolerance)

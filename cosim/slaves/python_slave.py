"""Base class and registry for slaves written in Python.

A Python slave declares its parameters in `PARAMETERS` (cosim.slaves.parameters: one typed declaration
each), its variables in __init__, and implements `do_step(time, step)`; its values live in one float array,
so readers and writers are index operations. Scenario files name Python slaves by the type name they are
registered under (`@register("signal-source")`) and pass their parameters as keyword arguments to the
constructor, which checks them against the declarations (also when a slave is made from Python).
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from cosim.errors import CosimError, did_you_mean
from cosim.slaves.base import Causality, Reader, Slave, VariableInfo, VariableType, Writer
from cosim.slaves.parameters import Parameter, ParameterError, checked_parameters

_REGISTRY: dict[str, type[PythonSlave]] = {}


def register(type_name: str) -> Callable[[type[PythonSlave]], type[PythonSlave]]:
    """Class decorator: make a PythonSlave available to scenario files under `type_name`."""

    def decorate(cls: type[PythonSlave]) -> type[PythonSlave]:
        _REGISTRY[type_name] = cls
        cls.type_name = type_name
        return cls

    return decorate


def registered_types() -> list[str]:
    _load_builtin_slaves()
    return sorted(_REGISTRY)


def slave_class(type_name: str) -> type[PythonSlave]:
    _load_builtin_slaves()
    try:
        return _REGISTRY[type_name]
    except KeyError:
        raise CosimError(f"unknown Python slave type '{type_name}'{did_you_mean(type_name, _REGISTRY)}; "
                         f"known: {', '.join(sorted(_REGISTRY))}") from None


def create_python_slave(type_name: str, name: str, parameters: dict) -> PythonSlave:
    """Instantiate a registered Python slave; a wrong parameter is a ParameterError naming it."""
    return slave_class(type_name)(name, **parameters)


def _load_builtin_slaves() -> None:
    """Import the modules whose slaves register themselves."""
    import cosim.slaves.control_load  # noqa: F401
    import cosim.slaves.degradation  # noqa: F401
    import cosim.slaves.diagnosis  # noqa: F401
    import cosim.slaves.end_of_life  # noqa: F401
    import cosim.slaves.fault_injection  # noqa: F401
    import cosim.slaves.fuzzy_controller  # noqa: F401
    import cosim.slaves.identification  # noqa: F401
    import cosim.slaves.performance_monitor  # noqa: F401
    import cosim.slaves.prognostics  # noqa: F401
    import cosim.slaves.signal_chain  # noqa: F401
    import cosim.slaves.signal_source  # noqa: F401


class PythonSlave(Slave):
    """A slave whose equations are Python. Subclasses call `declare` in __init__ and implement `do_step`,
    writing the outputs at `time + step` into `self.values`."""

    type_name = ""
    #: the typed declarations of the parameters the constructor takes (cosim.slaves.parameters)
    PARAMETERS: tuple[Parameter, ...] = ()

    def __init__(self, name: str, **parameters):
        super().__init__(name)
        self.parameters = checked_parameters(self.PARAMETERS, parameters, f"slave type '{self.type_name}'")
        self.given_parameters = dict(parameters)  # as the scenario gave them: what an exported FMU is built from
        self._index: dict[str, int] = {}
        self.values = np.zeros(0)

    @classmethod
    def parameter(cls, name: str) -> Parameter | None:
        return next((p for p in cls.PARAMETERS if p.name == name), None)

    @classmethod
    def paths_resolved(cls, parameters: dict, folder: Path) -> dict:
        """`parameters` with each relative file parameter taken relative to `folder` (a scenario's file
        parameters are relative to the scenario, as its FMU paths are; an exported FMU's to where it was made)."""
        def resolved(name: str, value):
            declared = cls.parameter(name)
            if declared is None or declared.kind != "path" or not isinstance(value, str) or not value or "\0" in value:
                return value  # the declaration's check reports what is wrong
            return str(folder / value) if not Path(value).is_absolute() else value

        return {name: resolved(name, value) for name, value in parameters.items()}

    def fail(self, parameter: str, problem: str) -> ParameterError:
        """The error for a parameter whose value the slave refuses for a reason its declaration cannot say."""
        return ParameterError(parameter, problem)

    def declare(self, name: str, causality: Causality, start: float = 0.0, unit: str = "",
                description: str = "", type: VariableType = VariableType.REAL,
                depends_on: Sequence[str] | None = ()) -> int:
        """Declare a variable; returns its index into `self.values`. Outputs default to no feedthrough."""
        if name in self.variables:
            raise CosimError(f"slave '{self.name}' declares '{name}' twice")
        if causality is not Causality.OUTPUT:
            depends_on = None
        self.variables[name] = VariableInfo(name, causality, type, unit, start, description,
                                            None if depends_on is None else tuple(depends_on))
        self._index[name] = len(self.values)
        self.values = np.append(self.values, float(start))
        return self._index[name]

    def index(self, names: Sequence[str]) -> np.ndarray:
        for name in names:
            self.variable(name)
        return np.array([self._index[n] for n in names], dtype=np.intp)

    def setup(self, start_time: float, stop_time: float, start_values: dict[str, float]) -> None:
        self.start_time = start_time
        for name, value in start_values.items():
            self.values[self._index[self.variable(name).name]] = value

    def start(self) -> None:
        self.initialize(self.start_time)

    def initialize(self, time: float) -> None:
        """Compute the outputs at the start time (override when they depend on parameters or inputs)."""

    def reader(self, names: Sequence[str]) -> Reader:
        index = self.index(names)
        values = self.values
        if len(index) and np.array_equal(index, np.arange(index[0], index[0] + len(index))):
            view = values[index[0]:index[0] + len(index)]  # contiguous: a view, the same array every call

            def read_view() -> np.ndarray:
                return view

            read_view.buffer = view
            read_view.live = True  # the view is the values themselves: no call needed to refresh it
            return read_view
        return lambda: values[index]

    def writer(self, names: Sequence[str]) -> Writer:
        index = self.index(names)
        values = self.values

        def write(new: np.ndarray) -> None:
            values[index] = new

        return write

    def transfer(self, names: Sequence[str], reader: Reader) -> Callable[[], None]:
        """A connection's copy; from another slave's stable buffer into contiguous inputs it is one slice
        assignment (one value: one item), the cheapest a Python loop of millions of steps can make it. A
        Python slave's buffer is its values (`live`); an FMU's is refreshed by calling its reader."""
        buffer = getattr(reader, "buffer", None)
        index = self.index(names)
        values = self.values
        if buffer is None or len(index) != len(buffer) or buffer.dtype != values.dtype or \
                not np.array_equal(index, np.arange(index[0], index[0] + len(index))):
            return super().transfer(names, reader)
        first, end = int(index[0]), int(index[0]) + len(index)
        live = getattr(reader, "live", False)
        if len(index) == 1 and live:
            def copy_one() -> None:
                values[first] = buffer[0]

            return copy_one
        if len(index) == 1:
            def read_one() -> None:
                reader()
                values[first] = buffer[0]

            return read_one

        def copy_slice() -> None:
            if not live:
                reader()
            values[first:end] = buffer

        return copy_slice

    def save_state(self) -> object:
        return copy.deepcopy(self.__dict__)

    def restore_state(self, state: object) -> None:
        values = self.values
        self.__dict__.update(copy.deepcopy(state))
        values[:] = self.values  # readers and writers hold the original array
        self.values = values

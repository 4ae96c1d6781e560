"""Connection files: a TOML file per scenario declares slaves, connections, the run and what to record.

Everything is validated before anything runs; each message names the file, the key and the problem, and
suggests the nearest valid name. See scenarios/open-loop.toml for the format:

    [simulation]  start, stop, step (communication step, s), algorithm ("gauss-seidel" | "jacobi")
    [slaves.NAME] fmu = "path.fmu" (relative to this file) or type = "registered-python-slave",
                  interface, tolerance, step_multiple, [slaves.NAME.parameters], [slaves.NAME.start]
    [[connections]] from = "slave.output", to = "slave.input", factor, offset (optional: to = factor from + offset)
    [[changes]]   time = 30.0, set = "slave.variable", value = 0.8 (a parameter or input stepped mid-run)
    [record]      variables = ["slave.variable" | "slave.*"], interval (s), file (CSV name)
"""

from __future__ import annotations

import fnmatch
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

import cosim
from cosim.errors import CosimError, did_you_mean, shown, shown_path
from cosim.manipulators import Change
from cosim.ordering import AlgebraicLoopError, Connection, check_no_algebraic_loop
from cosim.slaves.base import TEXT_TYPES, Causality, Slave, VariableInfo, VariableType
from cosim.slaves.fmu_slave import open_fmu
from cosim.slaves.parameters import ParameterError
from cosim.slaves.python_slave import PythonSlave, registered_types, slave_class
from cosim.toml_reader import TomlReader, finite

TOP_KEYS = ("description", "simulation", "slaves", "connections", "changes", "record")
SIMULATION_KEYS = ("start", "stop", "step", "algorithm", "seed")
SLAVE_KEYS = ("fmu", "type", "interface", "tolerance", "step_multiple", "isolate", "parameters", "start")
CONNECTION_KEYS = ("from", "to", "factor", "offset")
REQUIRED_CONNECTION_KEYS = ("from", "to")
RECORD_KEYS = ("variables", "interval", "file")
CHANGE_KEYS = ("time", "set", "value")
INTERFACES = ("CoSimulation", "ModelExchange")
MAX_STEPS = 2 ** 53  # beyond it k h no longer tells one communication point from the next
LONG_RUN_STEPS = 10 ** 8  # a run of more steps than this takes hours: say so before it starts
MIN_TOLERANCE = 1e-15  # CVode cannot reach a relative tolerance below the double's rounding


@dataclass
class Scenario:
    """A validated scenario, ready to run: slaves built (not yet instantiated) and connections checked."""

    path: Path
    text: str
    name: str
    description: str
    start: float
    stop: float
    step: float
    algorithm: str
    slaves: dict[str, Slave]
    start_values: dict[str, dict[str, object]]
    step_multiples: dict[str, int]
    connections: list[Connection]
    record_columns: list[str]
    record_interval_steps: int
    record_file: str
    changes: list[Change] = field(default_factory=list)
    seeds: dict[str, int] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    overrides: dict = field(default_factory=dict)

    def unit_of(self, column: str) -> str:
        """A 'slave.variable' column's unit: its declaration's, or else that of an input it feeds or of the output
        feeding it (a generic source has none of its own); '' when none says."""
        slave, variable = column.split(".", 1)
        try:
            unit = self.slaves[slave].variable(variable).unit
        except CosimError:
            return ""
        if unit:
            return unit
        linked = [(c.target, c.input) for c in self.connections if (c.source, c.output) == (slave, variable)] + \
                 [(c.source, c.output) for c in self.connections if (c.target, c.input) == (slave, variable)]
        return next((u for other, name in linked if (u := self.slaves[other].variable(name).unit)), "")

    def source_of(self, slave: str, input_: str) -> str | None:
        """The 'source.output' column connected to `slave.input_`, or None."""
        return next((f"{c.source}.{c.output}" for c in self.connections
                     if c.target == slave and c.input == input_), None)

    def feeds(self, slave: str, inputs: list[str]) -> list[str]:
        """The 'source.output' columns connected to `inputs` of `slave`, or a CosimError naming one that is not."""
        sources = [self.source_of(slave, i) for i in inputs]
        missing = [i for i, source in zip(inputs, sources) if source is None]
        if missing:
            raise CosimError(f"{self.path}: input {', '.join(missing)} of '{slave}' must be connected")
        return sources

    def record_also(self, columns: list[str]) -> None:
        """Record these 'slave.variable' columns too (a study needs them whatever [record] says)."""
        self.record_columns += [c for c in columns if c not in self.record_columns]


def resolve_scenario_path(name: str | Path) -> Path:
    """A path as given, or a bare name looked up as scenarios/NAME.toml here and in the project."""
    path = Path(name)
    if "\0" in str(name):
        raise CosimError(f"scenario {shown(str(name))}: a path must not contain a NUL character")
    try:
        exists = path.exists()
    except OSError:  # a name too long for the file system
        exists = False
    if path.suffix == ".toml" or exists or "/" in str(name) or len(str(name)) > 200:
        return path
    for root in (Path.cwd(), Path(cosim.__file__).resolve().parent.parent):
        candidate = root / "scenarios" / f"{name}.toml"
        if candidate.exists():
            return candidate
    known = sorted(p.stem for root in (Path.cwd(), Path(cosim.__file__).resolve().parent.parent)
                   for p in (root / "scenarios").glob("*.toml"))
    raise CosimError(f"no scenario '{name}' (looked for scenarios/{name}.toml){did_you_mean(str(name), known)}")


def parse_value(text: str):
    """A --set value as TOML would read it (number, boolean, string, array, inline table)."""
    try:
        return tomllib.loads(f"value = {text}")["value"]
    except tomllib.TOMLDecodeError:
        return text


def _variable_ref(reader: TomlReader, key: str, text, slaves: dict[str, Slave]) -> tuple[str, str]:
    """'slave.variable' split and checked: the slave and the variable must exist."""
    if not isinstance(text, str) or "." not in text:
        raise reader.error(key, f"must be 'slave.variable', not {shown(text)}")
    slave_name, variable = text.split(".", 1)
    if slave_name not in slaves:
        raise reader.error(key, f"unknown slave '{shown(slave_name, 40, quote=False)}'"
                                f"{did_you_mean(slave_name, slaves)}")
    slave = slaves[slave_name]
    if variable not in slave.variables:
        raise reader.error(key, f"slave '{slave_name}'{_origin(reader, slave)} has no variable "
                                f"'{shown(variable, 40, quote=False)}'{did_you_mean(variable, slave.variables)}")
    return slave_name, variable


def _origin(reader: TomlReader, slave: Slave) -> str:
    path = getattr(slave, "path", None)
    swapped = ", given with --fmu" if slave.name in reader.swapped else ""
    return f" (FMU {shown_path(path, 50)}{swapped})" if path else ""


def _apply_overrides(reader: TomlReader, slaves_table: dict, sets: list[str], fmus: list[str]) -> None:
    for item in fmus:
        name, sep, path = item.partition("=")
        if not sep or not path:
            raise CosimError(f"--fmu {shown(item, quote=False)}: expected SLAVE=PATH")
        if name not in slaves_table:
            raise CosimError(f"--fmu {shown(item, quote=False)}: unknown slave '{shown(name, 40, quote=False)}'"
                           f"{did_you_mean(name, slaves_table)}")
        if not isinstance(slaves_table[name], dict):
            raise reader.error(f"slaves.{name}", "must be a table")
        if "fmu" not in slaves_table[name]:
            raise CosimError(f"--fmu {shown(item, quote=False)}: slave '{name}' is a Python slave, not an FMU")
        slaves_table[name]["fmu"] = str(Path.cwd() / path) if "\0" not in path else path
        reader.swapped.add(name)
    for item in sets:
        target, sep, text = item.partition("=")
        if not sep or "." not in target:
            raise CosimError(f"--set {shown(item, quote=False)}: expected SLAVE.NAME=VALUE")
        name, variable = target.split(".", 1)
        if name not in slaves_table:
            raise CosimError(f"--set {shown(item, quote=False)}: unknown slave '{shown(name, 40, quote=False)}'"
                           f"{did_you_mean(name, slaves_table)}")
        spec = slaves_table[name]
        if not isinstance(spec, dict):
            raise reader.error(f"slaves.{name}", "must be a table")
        value = parse_value(text)
        kind = spec.get("type")
        head, _, key = variable.partition(".")  # NAME.KEY sets one entry of a table parameter
        declared = slave_class(kind).parameter(head) if isinstance(kind, str) and kind in registered_types() else None
        if declared is not None and (not key or declared.kind == "table"):
            parameters = spec.setdefault("parameters", {})
            if not isinstance(parameters, dict):
                raise reader.error(f"slaves.{name}.parameters", "must be a table")
            if key:
                parameters = parameters.setdefault(head, {})
                if not isinstance(parameters, dict):
                    raise reader.error(f"slaves.{name}.parameters.{head}", "must be a table")
            parameters[key or variable] = value
            reader.overridden.add(f"slaves.{name}.parameters.{variable}")
            continue
        start = spec.setdefault("start", {})
        if not isinstance(start, dict):
            raise reader.error(f"slaves.{name}.start", "must be a table of variable = value")
        start[variable] = value
        reader.overridden.add(f"slaves.{name}.start.{variable}")


def _build_slave(reader: TomlReader, name: str, spec: dict) -> tuple[Slave, int]:
    key = f"slaves.{name}"
    spec = reader.table(key, SLAVE_KEYS, spec)
    if "." in name:
        raise reader.error(key, "a slave name must not contain '.'")
    if ("fmu" in spec) == ("type" in spec):
        raise reader.error(key, "needs exactly one of 'fmu' (an FMU file) or 'type' (a Python slave type, "
                                f"{len(registered_types())} of them: cosim run --help lists them)")
    multiple = reader.number(spec, key, "step_multiple", 1, integer=True)
    if multiple < 1:
        raise reader.error(f"{key}.step_multiple", f"must be a positive integer, not {shown(multiple)}")
    if "fmu" in spec:
        fmu_path = Path(reader.string(spec, key, "fmu"))
        if not fmu_path.is_absolute():
            fmu_path = reader.path.parent.resolve() / fmu_path
        interface = spec.get("interface")
        if interface is not None:
            reader.string(spec, key, "interface", choices=INTERFACES)
        tolerance = reader.number(spec, key, "tolerance", 1e-6)
        if not MIN_TOLERANCE <= tolerance < 1:
            raise reader.error(f"{key}.tolerance", f"must lie in [{MIN_TOLERANCE:g}, 1), not {shown(tolerance)}")
        isolate = spec.get("isolate", False)
        if not isinstance(isolate, bool):
            raise reader.error(f"{key}.isolate", f"must be true or false, not {shown(isolate)}")
        if "parameters" in spec:
            raise reader.error(f"{key}.parameters", "FMU parameters are given as start values: "
                                                    f"[{key}.start]")
        try:
            slave = open_fmu(fmu_path, name, interface, tolerance, isolate)
        except CosimError as error:
            where = f"{key}.fmu" + (" (given with --fmu)" if name in reader.swapped else "")
            raise reader.error(where, str(error)) from None
    else:
        type_name = reader.string(spec, key, "type")
        for extra in ("interface", "tolerance", "isolate"):
            if extra in spec:
                raise reader.error(f"{key}.{extra}", "applies to FMU slaves only")
        try:
            cls = slave_class(type_name)
        except CosimError as error:
            raise reader.error(f"{key}.type", str(error)) from None
        parameters = spec.get("parameters", {})
        if not isinstance(parameters, dict):
            raise reader.error(f"{key}.parameters", "must be a table")
        try:
            slave = cls(name, **cls.paths_resolved(parameters, reader.path.parent))
        except ParameterError as error:
            raise reader.error(f"{key}.parameters.{error.parameter}", error.problem) from None
        except CosimError as error:
            raise reader.error(key, str(error)) from None
    return slave, multiple


def _settable(slave: Slave) -> list[str]:
    """What a start value or --set can name: a Python slave's parameters and its variables."""
    parameters = [p.name for p in slave.PARAMETERS] if isinstance(slave, PythonSlave) else []
    return parameters + list(slave.variables)


def _unknown(reader: TomlReader, slave: Slave, variable: str) -> str:
    what = "parameter or variable" if isinstance(slave, PythonSlave) else "variable"
    return (f"slave '{slave.name}'{_origin(reader, slave)} has no {what} '{shown(variable, 40, quote=False)}'"
            f"{did_you_mean(variable, _settable(slave))}")


def bound_problem(slave: str, info: VariableInfo, value: float) -> str | None:
    """What breaks an FMU's declared min or max (a negative inertia is no plant), or None."""
    if info.minimum is not None and value < info.minimum:
        return f"{shown(value)} is below the minimum {info.minimum:g} that the FMU declares for {slave}.{info.name}"
    if info.maximum is not None and value > info.maximum:
        return f"{shown(value)} is above the maximum {info.maximum:g} that the FMU declares for {slave}.{info.name}"
    return None


def _within_bounds(reader: TomlReader, key: str, slave: str, info: VariableInfo, value: float) -> None:
    problem = bound_problem(slave, info, value)
    if problem:
        raise reader.error(key, problem)


def _start_values(reader: TomlReader, name: str, spec: dict, slave: Slave) -> dict[str, object]:
    key = f"slaves.{name}.start"
    table = spec.get("start", {})
    if not isinstance(table, dict):
        raise reader.error(key, "must be a table of variable = value")
    values = {}
    for variable, value in table.items():
        if variable not in slave.variables:
            raise reader.error(f"{key}.{shown(variable, 40, quote=False)}", _unknown(reader, slave, variable))
        if slave.variables[variable].causality is Causality.OUTPUT:
            raise reader.error(f"{key}.{variable}", "an output cannot be given a start value")
        kind = slave.variables[variable].type
        if kind in TEXT_TYPES:
            if not isinstance(value, str):
                what = "a string of hex digits" if kind is VariableType.BINARY else "a string"
                raise reader.error(f"{key}.{variable}", f"must be {what}, not {shown(value)}")
            try:
                values[variable] = bytes.fromhex(value) if kind is VariableType.BINARY else value
            except ValueError:
                raise reader.error(f"{key}.{variable}", f"must be hex digits, not {shown(value)}") from None
            continue
        is_boolean = kind is VariableType.BOOLEAN
        if not (is_boolean and isinstance(value, bool)) and not finite(value):
            raise reader.error(f"{key}.{variable}", f"must be {'true, false or ' if is_boolean else ''}a finite "
                                                    f"number, not {shown(value)}")
        _within_bounds(reader, f"{key}.{variable}", name, slave.variables[variable], float(value))
        values[variable] = float(value)
    return values


def _swapped_fmu_misfits(reader: TomlReader, data: dict, slaves_table: dict, slaves: dict[str, Slave]) -> None:
    """An FMU given with --fmu is checked against every connection and start value at once, so that one
    message lists all it cannot take (not only the first)."""
    for name in reader.swapped:
        slave, problems = slaves[name], []
        entries = data.get("connections", [])
        for i, entry in enumerate(entries if isinstance(entries, list) else []):
            for end, causalities in (("from", (Causality.OUTPUT,)), ("to", (Causality.INPUT, Causality.PARAMETER))):
                ref = entry.get(end) if isinstance(entry, dict) else None
                if not isinstance(ref, str) or ref.partition(".")[0] != name:
                    continue
                variable = ref.partition(".")[2]
                info = slave.variables.get(variable)
                if info is None:
                    problems.append(f"connections[{i}].{end}: no variable '{variable}'"
                                    f"{did_you_mean(variable, slave.variables)}")
                elif info.causality not in causalities or (end == "to" and info.causality is Causality.PARAMETER
                                                           and not info.tunable):
                    problems.append(f"connections[{i}].{end}: '{variable}' is {info.causality.value}")
        table = slaves_table[name].get("start", {})
        for variable in table if isinstance(table, dict) else {}:
            info = slave.variables.get(variable)
            if info is None:
                problems.append(f"slaves.{name}.start.{variable}: no variable '{variable}'"
                                f"{did_you_mean(variable, slave.variables)}")
            elif info.causality is Causality.OUTPUT:
                problems.append(f"slaves.{name}.start.{variable}: '{variable}' is an output")
        if problems:
            raise reader.error(f"slaves.{name}.fmu (given with --fmu)",
                               f"{slave.path} cannot take {len(problems)} of the scenario's connections and start "
                               f"values: {'; '.join(problems)}")


def _connections(reader: TomlReader, data, slaves: dict[str, Slave]) -> list[Connection]:
    if not isinstance(data, list):
        raise reader.error("connections", "must be an array of tables: [[connections]] from = ..., to = ...")
    connections, driven = [], {}
    for i, entry in enumerate(data):
        key = f"connections[{i}]"
        entry = reader.table(key, CONNECTION_KEYS, entry)
        for required in REQUIRED_CONNECTION_KEYS:
            if required not in entry:
                raise reader.error(f"{key}.{required}", "is required")
        source, output = _variable_ref(reader, f"{key}.from", entry["from"], slaves)
        target, input_ = _variable_ref(reader, f"{key}.to", entry["to"], slaves)
        out_var, in_var = slaves[source].variables[output], slaves[target].variables[input_]
        if out_var.causality is not Causality.OUTPUT:
            raise reader.error(f"{key}.from", f"'{entry['from']}' is {out_var.causality.value}, not an output")
        if in_var.causality is Causality.PARAMETER and not in_var.tunable:
            raise reader.error(f"{key}.to", f"'{entry['to']}' is a parameter that is not tunable; a connection "
                                            f"can drive only inputs and tunable parameters")
        if in_var.causality not in (Causality.INPUT, Causality.PARAMETER):
            raise reader.error(f"{key}.to", f"'{entry['to']}' is {in_var.causality.value}, not an input or a "
                                            f"tunable parameter")
        if out_var.type is not in_var.type:
            raise reader.error(key, f"type mismatch: '{entry['from']}' is {out_var.type.value}, "
                                    f"'{entry['to']}' is {in_var.type.value}")
        if entry["to"] in driven:
            raise reader.error(f"{key}.to", f"'{entry['to']}' is already driven by connections[{driven[entry['to']]}]")
        driven[entry["to"]] = i
        factor, offset = (float(reader.number(entry, key, name, default)) for name, default in (("factor", 1.0),
                                                                                              ("offset", 0.0)))
        connection = Connection(source, output, target, input_, factor, offset)
        if not connection.identity and out_var.type is not VariableType.REAL:
            raise reader.error(key, f"a factor or offset applies to Real variables only; '{entry['from']}' is "
                                    f"{out_var.type.value}")
        connections.append(connection)
    return connections


def _changes(reader: TomlReader, data, slaves: dict[str, Slave], driven: set[tuple[str, str]], start: float,
             stop: float, warnings: list[str]) -> list[Change]:
    if not isinstance(data, list):
        raise reader.error("changes", "must be an array of tables: [[changes]] time = ..., set = ..., value = ...")
    changes = []
    for i, entry in enumerate(data):
        key = f"changes[{i}]"
        entry = reader.table(key, CHANGE_KEYS, entry)
        time = float(reader.number(entry, key, "time"))
        value = float(reader.number(entry, key, "value"))
        if time < start:
            raise reader.error(f"{key}.time", f"{time} is before the start time {start}")
        if time > stop:
            warnings.append(f"{shown_path(reader.path, 100)}: {key} at t = {time:g} comes after the stop time {stop:g}; "
                            f"it is not applied")
        slave, variable = _variable_ref(reader, f"{key}.set", entry.get("set"), slaves)
        if slaves[slave].variables[variable].causality is Causality.OUTPUT:
            raise reader.error(f"{key}.set", f"'{entry['set']}' is an output; only inputs and parameters can be set")
        if (slave, variable) in driven:
            raise reader.error(f"{key}.set", f"'{entry['set']}' is driven by a connection, which would overwrite "
                                             f"the change")
        _within_bounds(reader, f"{key}.value", slave, slaves[slave].variables[variable], value)
        changes.append(Change(time, slave, variable, value))
    return changes


def _record(reader: TomlReader, data: dict, slaves: dict[str, Slave], step: float, name: str):
    data = reader.table("record", RECORD_KEYS, data)
    patterns = data.get("variables", [f"{n}.*" for n in slaves])
    if not isinstance(patterns, list) or not all(isinstance(p, str) for p in patterns):
        raise reader.error("record.variables", "must be an array of 'slave.variable' strings")
    if not patterns:
        raise reader.error("record.variables", "is empty; name what to record, e.g. [\"plant.*\"] (leave the key "
                                               "out to record every output)")
    columns = []
    for i, pattern in enumerate(patterns):
        key = f"record.variables[{i}]"
        if pattern.endswith(".*") or "*" in pattern.split(".", 1)[-1]:
            slave_name, _, variable_pattern = pattern.partition(".")
            if slave_name not in slaves:
                raise reader.error(key, f"unknown slave '{slave_name}'{did_you_mean(slave_name, slaves)}")
            matches = [f"{slave_name}.{v.name}" for v in slaves[slave_name].variables.values()
                       if v.causality is Causality.OUTPUT and fnmatch.fnmatchcase(v.name, variable_pattern)]
            if not matches:
                raise reader.error(key, f"'{shown(pattern, 40, quote=False)}' matches no output of '{slave_name}'")
        else:
            _variable_ref(reader, key, pattern, slaves)
            matches = [pattern]
        columns += [m for m in matches if m not in columns]
    interval = reader.number(data, "record", "interval", step)
    ratio = interval / step
    steps = round(ratio) if math.isfinite(ratio) and ratio < MAX_STEPS else 0
    if steps < 1 or abs(steps * step - interval) > 1e-9 * max(1.0, interval):
        raise reader.error("record.interval", f"{shown(interval)} is not a positive multiple of the step {step:g}")
    file = reader.string(data, "record", "file", f"{name}.csv")
    return columns, steps, _record_file(reader, file)


def _record_file(reader: TomlReader, file: str) -> str:
    """The CSV's name inside the output folder: relative, no '..', ending in .csv (the side file takes .json)."""
    parts = PurePosixPath(file).parts
    if not file or file.startswith("/") or "\\" in file or ".." in parts or any(len(p.encode()) > 200 for p in parts):
        raise reader.error("record.file", f"must be a file name inside the output folder (relative, no '..', "
                                          f"no backslash, names of at most 200 bytes), not {shown(file)}")
    if not file.endswith(".csv") or file == ".csv" or any(ord(c) < 32 for c in file):
        raise reader.error("record.file", f"must end in .csv (the side file beside it takes .json) and hold no "
                                          f"control characters, not {shown(file)}")
    return file


def _run_steps(reader: TomlReader, key: str, start: float, stop: float, step: float) -> int:
    """How many communication steps the run takes: a whole number, after the start, at most MAX_STEPS."""
    if stop <= start:
        raise reader.error(key, f"the stop time {stop:g} must be after the start time {start:g}")
    ratio = (stop - start) / step
    if not math.isfinite(ratio) or ratio > MAX_STEPS:
        raise reader.error(key, f"the run {start:g} .. {stop:g} s holds more than 2^53 steps of {step:g} s; "
                                f"no clock counts them")
    steps = round(ratio)
    if steps < 1 or abs(steps * step - (stop - start)) > 1e-9 * max(1.0, abs(stop), abs(start)):
        raise reader.error(key, f"the run {start:g} .. {stop:g} s is not a whole number of steps of {step:g} s")
    return steps


def load_scenario(name: str | Path, stop_time: float | None = None, sets: list[str] | None = None,
                  fmus: list[str] | None = None, step: float | None = None) -> Scenario:
    """Read and validate a connection file (or an SSP archive, see cosim.ssp), with the CLI's overrides
    (--stop-time, --set, --fmu, --step) applied."""
    path = resolve_scenario_path(name)
    if path.suffix == ".ssp":
        from cosim.ssp.reader import load_ssp  # the SSP reader builds on this module

        return load_ssp(path, stop_time, sets, fmus, step)
    reader, text, data = TomlReader.read(path, "scenario", TOP_KEYS)
    return build_scenario(reader, text, data, stop_time, sets, fmus, step)


def build_scenario(reader: TomlReader, text: str, data: dict, stop_time: float | None = None,
                   sets: list[str] | None = None, fmus: list[str] | None = None,
                   step: float | None = None) -> Scenario:
    """The Scenario of a connection file's parsed tables (`data`), checked; `reader` names the file and turns
    a key into its place in the file when something is wrong."""
    path = reader.path
    simulation = reader.table("simulation", SIMULATION_KEYS, data.get("simulation", {}))
    start = float(reader.number(simulation, "simulation", "start", 0.0))
    if step is not None and not finite(step):
        raise reader.error("--step", f"must be a finite number, not {shown(step)}")
    step_key = "--step" if step is not None else "simulation.step"
    step = float(step) if step is not None else float(reader.number(simulation, "simulation", "step"))
    if step <= 0:
        raise reader.error(step_key, f"must be positive, not {step:g}")
    if stop_time is None or "stop" in simulation:  # the file's stop is checked also when --stop-time replaces it
        file_stop = float(reader.number(simulation, "simulation", "stop"))
        _run_steps(reader, "simulation.stop", start, file_stop, step)
    if stop_time is not None and not finite(stop_time):
        raise reader.error("--stop-time", f"must be a finite number, not {shown(stop_time)}")
    stop = float(stop_time) if stop_time is not None else file_stop
    stop_key = "--stop-time" if stop_time is not None else "simulation.stop"
    steps = _run_steps(reader, stop_key, start, stop, step)
    long_run = [f"{shown_path(path, 100)}: {stop_key}: the run is {steps:.3g} communication steps of {step:g} s; "
                f"at a few microseconds each (more with Model Exchange FMUs) that takes hours"] \
        if steps > LONG_RUN_STEPS else []
    algorithm = reader.string(simulation, "simulation", "algorithm", "gauss-seidel",
                              choices=("gauss-seidel", "jacobi"))
    seeds = {}
    if "seed" in simulation:
        seeds["simulation"] = reader.number(simulation, "simulation", "seed", integer=True)

    slaves_table = data.get("slaves")
    if not isinstance(slaves_table, dict) or not slaves_table:
        raise reader.error("slaves", "at least one slave is required: [slaves.NAME]")
    _apply_overrides(reader, slaves_table, sets or [], fmus or [])
    slaves, multiples = {}, {}
    for slave_name, spec in slaves_table.items():
        if not isinstance(spec, dict):
            raise reader.error(f"slaves.{slave_name}", "must be a table")
        slaves[slave_name], multiples[slave_name] = _build_slave(reader, slave_name, spec)
        for key, value in spec.get("parameters", {}).items():
            if "seed" in key:
                seeds[f"{slave_name}.{key}"] = value
    _swapped_fmu_misfits(reader, data, slaves_table, slaves)
    connections = _connections(reader, data.get("connections", []), slaves)
    start_values = {n: _start_values(reader, n, slaves_table[n], slave) for n, slave in slaves.items()}
    try:
        check_no_algebraic_loop(slaves, connections)
    except AlgebraicLoopError as error:
        raise reader.error("connections", str(error)) from None
    driven = {(c.target, c.input) for c in connections}
    warnings = long_run + [f"{shown_path(path, 100)}: input '{n}.{v}' is not connected; it keeps its start value"
                for n, slave in slaves.items() for v in slave.names(Causality.INPUT)
                if (n, v) not in driven and v not in start_values[n]]
    changes = _changes(reader, data.get("changes", []), slaves, driven, start, stop, warnings)
    columns, interval_steps, file = _record(reader, data.get("record", {}), slaves, step, path.stem)
    description = data.get("description", "")
    return Scenario(path, text, path.stem, description if isinstance(description, str) else "", start, stop,
                    step, algorithm, slaves, start_values, multiples, connections, columns, interval_steps, file,
                    changes, seeds, warnings,
                    {"stop_time": stop_time, "set": list(sets or []), "fmu": list(fmus or []),
                     **({"step": step} if step_key == "--step" else {})})

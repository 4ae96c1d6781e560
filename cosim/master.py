"""The master algorithm: fixed communication step, multi-rate slaves, Gauss-Seidel or Jacobi.

It knows slaves only through the slave protocol (cosim.slaves.base); observers watch a run, manipulators
change variables during it (libcosim's terms). Everything a step needs is prepared
in `_prepare`: per slave the transfers of its incoming connections, grouped by source slave and by when
they happen (held: at the start of the slave's step; fresh: just before it, after the producer stepped,
see cosim.ordering); the steps then run in one generated loop of straight-line calls (`_compile_loop`).
A slave that asks to terminate ends the run normally: the slaves after it in the step still make theirs,
the row at that time is observed, and `terminated` says who asked.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from cosim.errors import CosimError, SimulationError, check_argument
from cosim.interrupts import Interrupted, shielded
from cosim.ordering import Connection, check_no_algebraic_loop, fresh_connections, gauss_seidel_order
from cosim.slaves.base import Slave, Terminated

Transfer = Callable[[], None]


class Observer:
    """Watches a run (recorders, progress bars): called after initialization and each communication step."""

    def start(self, master: Master, time: float) -> None:
        """The slaves are initialized; outputs hold their values at `time`."""

    def observe(self, step_index: int, time: float) -> None:
        """Communication step `step_index` has ended at `time`."""

    def terminated(self, step_index: int, time: float, request: Terminated) -> None:
        """The run ends at `time`, after communication step `step_index`, because a slave asked to."""

    def finish(self, error: BaseException | None) -> None:
        """The run ended, successfully when `error` is None; results must be left valid on disk."""


class Manipulator:
    """Changes variables during a run (fault injection, scheduled events): called before each step."""

    def start(self, master: Master, time: float) -> None:
        """The slaves are initialized."""

    def manipulate(self, step_index: int, time: float) -> None:
        """Communication step `step_index` (from 0) is about to start at `time`."""


@dataclass
class _Stepper:
    """A slave ready to step: its step size and the transfers of its incoming connections, held (at the start
    of its macro step) and fresh (just before it steps)."""

    slave: Slave
    step: float
    multiple: int
    held: list[Transfer] = field(default_factory=list)
    fresh: list[Transfer] = field(default_factory=list)


Due = tuple  # (multiple: the slave steps when (k + 1) % multiple == 0, or 0: always; do_step, lag, length, fresh)


def _step_lines(held: Sequence[tuple[int, Sequence[Transfer]]], due: Sequence[Due],
                names: dict) -> list[tuple[str, int | None]]:
    """Communication step k (at t) as straight-line calls: the held transfers of the macro steps that begin
    at k, then per slave due at k its fresh transfers and its do_step; a slave of step multiple m > 1 under
    its condition (k % m), so that no schedule over the multiples' common period is built (99991 and 99989
    would give ten billion entries). The callables go into `names`; each line comes with the index in `due`
    of the slave whose do_step it calls (None for any other line)."""
    lines: list[tuple[str, int | None]] = []

    def add(block: list[tuple[str, int | None]], condition: str | None) -> None:
        lines.extend(block if condition is None else [(condition, None)] + [("    " + c, i) for c, i in block])

    for i, (multiple, pulls) in enumerate(held):
        block = []
        for j, pull in enumerate(pulls):
            names[f"held{i}_{j}"] = pull
            block.append((f"held{i}_{j}()", None))
        add(block, None if multiple == 1 else f"if k % {multiple} == 0:")
    for i, (multiple, do_step, lag, length, fresh) in enumerate(due):
        block = []
        for j, pull in enumerate(fresh):
            names[f"fresh{i}_{j}"] = pull
            block.append((f"fresh{i}_{j}()", None))
        names[f"step{i}"], names[f"length{i}"] = do_step, length
        block.append((f"step{i}({'t' if lag == 0 else f'start_time + (k - {lag}) * h'}, length{i})", i))
        add(block, None if multiple in (0, 1) else f"if (k + 1) % {multiple} == 0:")
    return lines


def _compile_loop(held: Sequence[tuple[int, Sequence[Transfer]]], due: Sequence[Due], start_time: float, h: float,
                  manipulators: Sequence[Manipulator], observers: Sequence[Observer]) -> Callable:
    """`loop(first, last)`: communication steps first .. last - 1 as one generated function, returning (steps
    made, the Terminated request or None, and the index in `due` of the slave whose do_step raised it: None
    when a transfer did, before that slave stepped).

    With ~8 slaves and millions of steps, the loops, tuple unpacking and look-ups this saves are the master's
    overhead over the FMUs' own calls (generated code, as the standard library's dataclasses make theirs);
    a try block costs nothing until a slave asks to terminate, and the line it was raised at says where."""
    names: dict[str, object] = {"start_time": start_time, "h": h, "manipulators": manipulators,
                                "observers": observers, "Terminated": Terminated}
    body: list[tuple[str, int | None]] = [("t = start_time + k * h", None)]
    if manipulators:
        body += [("for manipulator in manipulators:", None), ("    manipulator.manipulate(k, t)", None)]
    body += _step_lines(held, due, names)
    if observers:
        body += [(line, None) for line in ("time = start_time + (k + 1) * h", "for observer in observers:",
                                           "    observer.observe(k + 1, time)")]
    source = ["def loop(first, last):", "    k = first", "    try:", "        for k in range(first, last):"]
    stepping = {len(source) + 1 + n: i for n, (_, i) in enumerate(body) if i is not None}  # line number -> due
    names["stepping"] = stepping
    source += ["            " + line for line, _ in body]
    source += ["    except Terminated as request:",
               "        return k, request, stepping.get(request.__traceback__.tb_lineno)",
               "    return last, None, None"]
    exec("\n".join(source), names)  # noqa: S102 - the source is ours, built from names only
    return names["loop"]


def _mapped(reader: Callable[[], np.ndarray], group: Sequence[Connection]) -> Callable[[], np.ndarray]:
    """`reader` with the connections' linear maps (factor * value + offset) applied, into a buffer of its own;
    `reader` itself when every connection copies unchanged (the common case keeps its zero-copy transfer)."""
    if all(c.identity for c in group):
        return reader
    factors = np.array([c.factor for c in group])
    offsets = np.array([c.offset for c in group])
    out = np.empty(len(group))

    def read() -> np.ndarray:
        return np.add(np.multiply(reader(), factors, out=out), offsets, out=out)

    return read


class Master:
    """Steps `slaves` from start to stop with communication step `step`."""

    ALGORITHMS = ("gauss-seidel", "jacobi")

    def __init__(self, slaves: Mapping[str, Slave], connections: Sequence[Connection], step: float,
                 algorithm: str = "gauss-seidel", step_multiples: Mapping[str, int] | None = None):
        check_argument("Master", "slaves", slaves, Mapping)
        for name, slave in slaves.items():
            check_argument("Master", f"slaves[{name!r}]", slave, Slave)
        check_argument("Master", "connections", connections, (list, tuple))
        for connection in connections:
            check_argument("Master", "connections[...]", connection, Connection)
        check_argument("Master", "step", step, (int, float))
        if algorithm not in self.ALGORITHMS:
            raise CosimError(f"unknown master algorithm '{algorithm}' (use {' or '.join(self.ALGORITHMS)})")
        if not step > 0 or not math.isfinite(step):
            raise CosimError(f"the communication step must be positive, not {step}")
        self.slaves = dict(slaves)
        self.connections = list(connections)
        self.step = step
        self.algorithm = algorithm
        self.step_multiples = {name: int((step_multiples or {}).get(name, 1)) for name in self.slaves}
        for name, multiple in self.step_multiples.items():
            if multiple < 1:
                raise CosimError(f"slave '{name}': step_multiple must be a positive integer, not {multiple}")
        check_no_algebraic_loop(self.slaves, self.connections)
        self.order = gauss_seidel_order(self.slaves, self.connections)
        self.fresh = ([False] * len(self.connections) if algorithm == "jacobi"
                      else fresh_connections(self.slaves, self.connections, self.order))
        self.terminated: Terminated | None = None

    def _prepare(self) -> list[_Stepper]:
        steppers = []
        for name in self.order:
            multiple = self.step_multiples[name]
            stepper = _Stepper(self.slaves[name], self.step * multiple, multiple)
            incoming: dict[tuple[str, bool], list[Connection]] = {}
            for c, fresh in zip(self.connections, self.fresh):
                if c.target == name:
                    incoming.setdefault((c.source, fresh), []).append(c)
            for (source, fresh), group in incoming.items():
                reader = _mapped(self.slaves[source].reader([c.output for c in group]), group)
                transfer = self.slaves[name].transfer([c.input for c in group], reader)
                (stepper.fresh if fresh else stepper.held).append(transfer)
            steppers.append(stepper)
        return steppers

    def _due(self, steppers: list[_Stepper], k: int, steps: int) -> list[Due]:
        """The slaves that step in communication step k, in order (all of them in the run's last step, which
        ends every unfinished macro step early so that no slave steps past the stop time); multiple 0 marks
        a slave that steps whatever k is. For k = -1, every slave with its multiple: the generated loop's
        conditions decide.

        A slave with step multiple m makes its macro step m h during the communication step at which that
        macro step ends, so its outputs are never ahead of the master's time; it takes its held inputs when
        the macro step begins."""
        if k == steps - 1:
            ends = [(s, steps % s.multiple or s.multiple) for s in steppers]
            return [(0, s.slave.do_step, n - 1, n * self.step, tuple(s.fresh)) for s, n in ends]
        return [(s.multiple, s.slave.do_step, s.multiple - 1, s.step, tuple(s.fresh)) for s in steppers
                if k < 0 or (k + 1) % s.multiple == 0]

    def _finish_step(self, due: list[Due], asking: int | None, k: int, start_time: float) -> int:
        """The slaves due after the one that asked to terminate in its do_step (`asking`, its index in `due`)
        make their step, so the last row is at one time; returns the communication steps made. A request
        from a transfer (a Model Exchange FMU's event when its input changed) comes before the asking slave
        stepped: the run then ends at step k."""
        if asking is None:
            return k
        for multiple, do_step, lag, length, fresh in due[asking + 1:]:
            if multiple in (0, 1) or (k + 1) % multiple == 0:
                try:
                    for pull in fresh:
                        pull()
                    do_step(start_time + (k - lag) * self.step, length)
                except Terminated:
                    pass
        return k + 1

    def run(self, start_time: float, stop_time: float, start_values: Mapping[str, Mapping[str, float]] | None = None,
            observers: Sequence[Observer] = (), manipulators: Sequence[Manipulator] = ()) -> float:
        """Initialize, step until stop_time, terminate; returns the time reached."""
        for name, value in (("start_time", start_time), ("stop_time", stop_time)):
            check_argument("Master.run", name, value, (int, float))
            if not math.isfinite(value):
                raise CosimError(f"Master.run(): {name} must be finite, not {value}")
        check_argument("Master.run", "start_values", start_values, (Mapping, type(None)))
        for name, items, method in (("observers", observers, "observe"), ("manipulators", manipulators, "manipulate")):
            check_argument("Master.run", name, items, (list, tuple))
            for item in items:
                if not callable(getattr(item, method, None)):
                    raise CosimError(f"Master.run(): {name} must hold objects with a {method}() method (see "
                                     f"cosim.master), not {type(item).__name__}")
        if stop_time <= start_time:
            raise CosimError(f"the stop time ({stop_time}) must be after the start time ({start_time})")
        start_values = start_values or {}
        ratio = (stop_time - start_time) / self.step
        steps = round(ratio) if math.isfinite(ratio) and ratio <= 2 ** 53 else 0
        if steps < 1 or abs(steps * self.step - (stop_time - start_time)) > 1e-9 * max(1.0, abs(stop_time)):
            raise CosimError(f"the run from {start_time:g} to {stop_time:g} s is not a whole number of "
                             f"communication steps of {self.step:g} s")
        error: BaseException | None = None
        self.terminated = None
        try:
            for name in self.order:
                self.slaves[name].setup(start_time, stop_time, dict(start_values.get(name, {})))
            steppers = self._prepare()
            try:
                for stepper in steppers:  # initial values flow in stepping order
                    for transfer in stepper.held + stepper.fresh:
                        transfer()
                    stepper.slave.start()
            except Terminated as request:
                raise SimulationError(f"{request} during initialization: there is nothing to run") from None
            for observer in observers:
                observer.start(self, start_time)
            for manipulator in manipulators:
                manipulator.start(self, start_time)
            h = self.step
            held = [(s.multiple, s.held) for s in steppers if s.held]
            every, last = self._due(steppers, -1, steps), self._due(steppers, steps - 1, steps)
            loop = _compile_loop(held, every, start_time, h, manipulators, observers)
            final = _compile_loop(held, last, start_time, h, manipulators, observers)
            k, request, asking = loop(0, steps - 1)
            if request is None:
                k, request, asking = final(steps - 1, steps)
            time = start_time + k * h
            if request is not None:
                self.terminated = request
                made = self._finish_step(last if k == steps - 1 else every, asking, k, start_time)
                time = start_time + made * h
                for observer in observers:
                    if made > k:
                        observer.observe(made, time)
                    observer.terminated(made, time, request)
            return time
        except BaseException as caught:
            error = caught
            raise
        finally:
            with shielded() as noted:  # a second Ctrl-C must not cut the results being written
                for slave in self.slaves.values():
                    try:
                        slave.terminate()
                    except Exception as failure:  # noqa: BLE001 - the others still terminate
                        error = error or failure
                failures = []
                for observer in observers:  # every observer gets to write its results
                    try:
                        observer.finish(error)
                    except Exception as failure:
                        failures.append(failure)
            if failures and error is None:
                raise failures[0]
            if noted and error is None:
                raise Interrupted(noted[0])

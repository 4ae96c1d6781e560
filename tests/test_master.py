"""The master algorithm: stepping order, Gauss-Seidel vs Jacobi, multi-rate, algebraic loops, observers."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.errors import CosimError, SimulationError
from cosim.master import Master, Observer
from cosim.ordering import (AlgebraicLoopError, Connection, find_algebraic_loop, fresh_connections,
                            gauss_seidel_order)
from cosim.slaves.base import Causality, Terminated
from cosim.slaves.python_slave import PythonSlave


class Ramp(PythonSlave):
    """y(t) = t: no inputs."""

    def __init__(self, name):
        super().__init__(name)
        self.declare("y", Causality.OUTPUT)

    def do_step(self, time, step):
        self.values[0] = time + step


class Gain(PythonSlave):
    """y = k u, a direct feedthrough."""

    def __init__(self, name, k=2.0):
        super().__init__(name)
        self.u = self.declare("u", Causality.INPUT)
        self.y = self.declare("y", Causality.OUTPUT, depends_on=["u"])
        self.k = k

    def initialize(self, time):
        self.values[self.y] = self.k * self.values[self.u]

    def do_step(self, time, step):
        self.values[self.y] = self.k * self.values[self.u]


class Integrator(PythonSlave):
    """x' = u (forward Euler), output x: no feedthrough."""

    def __init__(self, name):
        super().__init__(name)
        self.u = self.declare("u", Causality.INPUT)
        self.x = self.declare("x", Causality.OUTPUT)
        self.steps = 0

    def do_step(self, time, step):
        self.values[self.x] += step * self.values[self.u]
        self.steps += 1


class Trace(Observer):
    def __init__(self, slave, name):
        self.slave, self.name, self.rows = slave, name, []

    def start(self, master, time):
        self.read = self.slave.reader([self.name])
        self.rows.append((time, float(self.read()[0])))

    def observe(self, step_index, time):
        self.rows.append((time, float(self.read()[0])))


def test_producer_steps_before_a_feedthrough_consumer():
    slaves = {"gain": Gain("gain"), "ramp": Ramp("ramp")}
    assert gauss_seidel_order(slaves, [Connection("ramp", "y", "gain", "u")]) == ["ramp", "gain"]


def test_in_a_feedback_loop_the_slave_without_feedthrough_steps_first():
    slaves = {"gain": Gain("gain"), "plant": Integrator("plant")}
    loop = [Connection("plant", "x", "gain", "u"), Connection("gain", "y", "plant", "u")]
    assert gauss_seidel_order(slaves, loop) == ["plant", "gain"]
    assert fresh_connections(slaves, loop, ["plant", "gain"]) == [True, False]


def test_one_producer_feeds_a_feedthrough_input_fresh_and_another_input_held():
    """Decided per connection: the source steps first for the gain's sake, the integrator still takes the
    source's value from the start of each step (zero-order hold), x_k = h * sum of ramp(t_i), i < k."""
    class Both(PythonSlave):
        def __init__(self, name):
            super().__init__(name)
            self.u = self.declare("u", Causality.INPUT)
            self.v = self.declare("v", Causality.INPUT)
            self.y = self.declare("y", Causality.OUTPUT, depends_on=["u"])
            self.x = self.declare("x", Causality.OUTPUT)

        def do_step(self, time, step):
            self.values[self.y] = self.values[self.u]
            self.values[self.x] += step * self.values[self.v]

    both, ramp = Both("both"), Ramp("ramp")
    connections = [Connection("ramp", "y", "both", "u"), Connection("ramp", "y", "both", "v")]
    traces = [Trace(both, "y"), Trace(both, "x")]
    master = Master({"both": both, "ramp": ramp}, connections, 0.1)
    assert master.order == ["ramp", "both"] and master.fresh == [True, False]
    master.run(0.0, 1.0, observers=traces)
    y, x = (np.array(t.rows) for t in traces)
    assert np.allclose(y[1:, 1], y[1:, 0])  # fresh: y(t) = ramp(t)
    times = np.arange(11) * 0.1
    assert np.allclose(x[:, 1], [0.1 * sum(times[:k]) for k in range(11)])  # held: ramp(t_k) over each step


ORDER_OF_GRAPH = """
import json, sys
from cosim.ordering import Connection, gauss_seidel_order
from cosim.slaves.base import Causality, Terminated
from cosim.slaves.python_slave import PythonSlave

class Stub(PythonSlave):
    def do_step(self, time, step):
        pass

graph, slaves = json.loads(sys.stdin.read()), {}
for name, variables in graph["slaves"].items():
    slaves[name] = Stub(name)
    for variable, causality, depends_on in variables:
        slaves[name].declare(variable, Causality(causality), depends_on=depends_on)
print(gauss_seidel_order(slaves, [Connection(*c) for c in graph["connections"]]))
"""


def test_the_order_does_not_depend_on_the_hash_seed():
    """Six hash seeds gave three orders of the multistep scenario when the order came from a set: its graph
    (variables, feedthrough, connections) ordered in processes of six hash seeds."""
    import json
    import os
    import subprocess
    import sys

    from cosim.scenario import load_scenario

    scenario = load_scenario("multistep")
    graph = json.dumps({"slaves": {name: [(v.name, v.causality.value, v.depends_on and list(v.depends_on))
                                          for v in slave.variables.values()]
                                   for name, slave in scenario.slaves.items()},
                        "connections": [(c.source, c.output, c.target, c.input) for c in scenario.connections]})
    orders = {subprocess.run([sys.executable, "-c", ORDER_OF_GRAPH], input=graph, capture_output=True, text=True,
                             check=True, env={**os.environ, "PYTHONHASHSEED": str(seed)}).stdout
              for seed in range(6)}
    assert len(orders) == 1, orders
    assert orders == {str(Master(scenario.slaves, scenario.connections, scenario.step).order) + "\n"}


def test_gauss_seidel_passes_fresh_outputs_jacobi_passes_last_steps():
    def run(algorithm):
        ramp, gain = Ramp("ramp"), Gain("gain")
        trace = Trace(gain, "y")
        Master({"ramp": ramp, "gain": gain}, [Connection("ramp", "y", "gain", "u")], 0.1, algorithm).run(
            0.0, 0.5, observers=[trace])
        return np.array(trace.rows)

    gs, jacobi = run("gauss-seidel"), run("jacobi")
    assert np.allclose(gs[:, 1], 2 * gs[:, 0])  # y(t) = 2 t exactly
    assert np.allclose(jacobi[1:, 1], 2 * (jacobi[1:, 0] - 0.1))  # one communication step late


def test_closed_loop_decays_like_the_discretized_system():
    """x' = -x through gain -1: Gauss-Seidel order gives x_k = (1 - h)^k."""
    plant, gain = Integrator("plant"), Gain("gain", k=-1.0)
    trace = Trace(plant, "x")
    master = Master({"gain": gain, "plant": plant},
                    [Connection("plant", "x", "gain", "u"), Connection("gain", "y", "plant", "u")], 0.01)
    master.run(0.0, 1.0, {"plant": {"x": 1.0}}, [trace])
    rows = np.array(trace.rows)
    assert rows[-1, 0] == pytest.approx(1.0)
    assert np.allclose(rows[:, 1], 0.99 ** np.arange(len(rows)))


def test_multi_rate_slave_steps_every_nth_communication_point():
    """Its macro step is made when it ends: outputs never run ahead of the master's time; it holds the input
    from the start of its macro step: x(0.8) = 0.4 ramp(0.4), x(1.2) = x(0.8) + 0.4 ramp(0.8)."""
    ramp, slow = Ramp("ramp"), Integrator("slow")
    trace = Trace(slow, "x")
    Master({"ramp": ramp, "slow": slow}, [Connection("ramp", "y", "slow", "u")], 0.1,
           step_multiples={"slow": 4}).run(0.0, 1.2, observers=[trace])
    assert slow.steps == 3
    values = [v for _, v in trace.rows]
    assert values[0] == values[7] == 0.0 != values[8] == values[11] != values[12]
    assert values[8] == pytest.approx(0.16) and values[12] == pytest.approx(0.48)


def test_the_last_macro_step_ends_at_the_stop_time():
    class Clock(Integrator):
        def do_step(self, time, step):
            self.calls = getattr(self, "calls", []) + [(round(time, 9), round(step, 9))]

    clock = Clock("clock")
    Master({"clock": clock}, [], 1.0, step_multiples={"clock": 3}).run(0.0, 4.0)
    assert clock.calls == [(0.0, 3.0), (3.0, 1.0)]


def test_a_run_must_be_a_whole_number_of_steps():
    with pytest.raises(CosimError, match="not a whole number of communication steps"):
        Master({"r": Ramp("r")}, [], 0.1).run(0.0, 0.25)


def test_algebraic_loop_is_reported_with_its_variables():
    slaves = {"a": Gain("a"), "b": Gain("b")}
    loop = [Connection("a", "y", "b", "u"), Connection("b", "y", "a", "u")]
    cycle = find_algebraic_loop(slaves, loop)
    assert cycle[0] == cycle[-1] and set(cycle) == {"a.y", "b.u", "b.y", "a.u"}
    with pytest.raises(AlgebraicLoopError, match=r"a\.\w -> .* -> "):
        Master(slaves, loop, 0.1)


def test_observers_finish_also_when_a_slave_fails():
    class Failing(Ramp):
        def do_step(self, time, step):
            if time >= 0.25:
                raise RuntimeError("broken")
            super().do_step(time, step)

    class Finish(Observer):
        error = "not called"

        def finish(self, error):
            self.error = error

    finish = Finish()
    with pytest.raises(RuntimeError):
        Master({"f": Failing("f")}, [], 0.1).run(0.0, 1.0, observers=[finish])
    assert isinstance(finish.error, RuntimeError)


# The stepping order and the loop search on graphs whose declaration order differs from the expected order
# (issue 17).

class Stub(PythonSlave):
    """Variables declared from (name, causality, depends_on); does nothing."""

    def __init__(self, name, *variables):
        super().__init__(name)
        for variable, causality, depends_on in variables:
            self.declare(variable, causality, depends_on=depends_on)

    def do_step(self, time, step):
        pass


def gain(name):
    return Stub(name, ("u", Causality.INPUT, None), ("y", Causality.OUTPUT, ["u"]))


def split(name):
    """y1 depends on u1, y2 on nothing: binding connections can cycle between slaves without an algebraic loop."""
    return Stub(name, ("u1", Causality.INPUT, None), ("y1", Causality.OUTPUT, ["u1"]), ("y2", Causality.OUTPUT, []))


def test_a_chain_declared_backwards_steps_from_its_source():
    slaves = {"idle": Integrator("idle"), "c": gain("c"), "b": gain("b"), "a": Ramp("a")}
    chain = [Connection("b", "y", "c", "u"), Connection("a", "y", "b", "u")]
    assert gauss_seidel_order(slaves, chain) == ["idle", "a", "b", "c"]
    assert fresh_connections(slaves, chain, ["idle", "a", "b", "c"]) == [True, True]
    assert fresh_connections(slaves, chain, ["c", "b", "a", "idle"]) == [False, False]


def test_a_held_connection_leaves_the_declaration_order():
    slaves = {"plant": Integrator("plant"), "ramp": Ramp("ramp")}
    connection = [Connection("ramp", "y", "plant", "u")]
    assert gauss_seidel_order(slaves, connection) == ["plant", "ramp"]
    assert fresh_connections(slaves, connection, ["ramp", "plant"]) == [False]


@pytest.mark.parametrize("declared", [["a", "b"], ["b", "a"]])
def test_a_binding_cycle_between_slaves_steps_its_first_declared_slave_first(declared):
    made = {"a": split("a"), "b": gain("b")}
    slaves = {name: made[name] for name in declared}
    cycle = [Connection("a", "y2", "b", "u"), Connection("b", "y", "a", "u1")]
    assert find_algebraic_loop(slaves, cycle) is None
    order = gauss_seidel_order(slaves, cycle)
    assert order == declared
    assert fresh_connections(slaves, cycle, order) == ([True, False] if declared[0] == "a" else [False, True])
    tail = Connection("b", "y", "c", "u")  # c, declared after the cycle, is fed fresh by it
    assert gauss_seidel_order({**slaves, "c": gain("c")}, cycle + [tail]) == declared + ["c"]
    # c declared first still waits for b (it stepped first, unfed, when no slave was ready)
    assert gauss_seidel_order({"c": gain("c"), **slaves}, cycle + [tail]) == \
        (["a", "b", "c"] if declared[0] == "a" else ["b", "c", "a"])


def test_a_slave_feeding_itself_neither_binds_nor_moves():
    slaves = {"late": gain("late"), "self": split("self")}
    own = [Connection("self", "y2", "self", "u1"), Connection("self", "y2", "late", "u")]
    assert gauss_seidel_order(slaves, own) == ["self", "late"]
    assert fresh_connections(slaves, own, ["self", "late"]) == [False, True]


def test_the_algebraic_loop_is_the_cycle_alone_after_a_dead_end_and_a_diamond_is_none():
    slaves = {"g1": gain("g1"), "g2": gain("g2"), "g3": gain("g3")}
    loop = [Connection("g1", "y", "g3", "u"), Connection("g1", "y", "g2", "u"), Connection("g2", "y", "g1", "u")]
    assert find_algebraic_loop(slaves, loop) == ["g1.y", "g2.u", "g2.y", "g1.u", "g1.y"]
    with pytest.raises(AlgebraicLoopError) as error:
        Master(slaves, loop, 0.1)
    assert str(error.value) == "algebraic loop between direct-feedthrough slaves: g1.y -> g2.u -> g2.y -> g1.u -> g1.y"
    adder = Stub("sum", ("a", Causality.INPUT, None), ("b", Causality.INPUT, None), ("y", Causality.OUTPUT, ["a", "b"]))
    diamond = {"g1": gain("g1"), "g2": gain("g2"), "sum": adder}
    edges = [Connection("g1", "y", "g2", "u"), Connection("g2", "y", "sum", "a"), Connection("g1", "y", "sum", "b")]
    assert find_algebraic_loop(diamond, edges) is None
    assert gauss_seidel_order(diamond, edges) == ["g1", "g2", "sum"]


# The master's contract written out call by call (issue 17): its checks and their messages, when each slave
# steps and with which input, the observers' and manipulators' calls, termination and the end of a run.

class Probe(PythonSlave):
    """Records every do_step as (time, step, u); y = u when `feedthrough`, so the input is taken fresh."""

    def __init__(self, name, feedthrough=False, stop_at=None):
        super().__init__(name)
        self.u = self.declare("u", Causality.INPUT)
        self.y = self.declare("y", Causality.OUTPUT, depends_on=["u"] if feedthrough else [])
        self.calls, self.stop_at, self.terminated = [], stop_at, 0

    def do_step(self, time, step):
        self.calls.append((round(time, 9), round(step, 9), float(self.values[self.u])))
        if self.stop_at is not None and time >= self.stop_at - 1e-9:
            raise Terminated(self.name, time + step)

    def terminate(self):
        self.terminated += 1


class Log(Observer):
    """Every call an observer or manipulator gets, in order."""

    def __init__(self, calls):
        self.calls = calls

    def start(self, master, time):
        self.master = master
        self.calls.append(("start", round(time, 9)))

    def observe(self, step_index, time):
        self.calls.append(("observe", step_index, round(time, 9)))

    def manipulate(self, step_index, time):
        self.calls.append(("manipulate", step_index, round(time, 9)))

    def terminated(self, step_index, time, request):
        self.calls.append(("terminated", step_index, round(time, 9), request.slave))

    def finish(self, error):
        self.calls.append(("finish", error))


@pytest.mark.parametrize("arguments, message", [
    (([], [], 0.1), "Master(): slaves must be Mapping, not list []"),
    (({"a": 3}, [], 0.1), "Master(): slaves['a'] must be Slave, not int 3"),
    (({}, "x", 0.1), "Master(): connections must be list or tuple, not str 'x'"),
    (({}, [("a", "y", "b", "u")], 0.1), "Master(): connections[...] must be Connection, not tuple "
                                        "('a', 'y', 'b', 'u')"),
    (({}, [], "0.1"), "Master(): step must be int or float, not str '0.1'"),
    (({}, [], 0.1, "jacoby"), "unknown master algorithm 'jacoby' (use gauss-seidel or jacobi)"),
    (({}, [], 0.0), "the communication step must be positive, not 0.0"),
    (({}, [], -1), "the communication step must be positive, not -1"),
    (({}, [], float("inf")), "the communication step must be positive, not inf"),
    (({}, [], float("nan")), "the communication step must be positive, not nan"),
])
def test_the_master_checks_its_arguments_with_messages(arguments, message):
    with pytest.raises(CosimError) as error:
        Master(*arguments)
    assert str(error.value) == message


def test_step_multiples_are_positive_integers():
    with pytest.raises(CosimError) as error:
        Master({"r": Ramp("r"), "s": Ramp("s")}, [], 0.1, step_multiples={"s": 0})
    assert str(error.value) == "slave 's': step_multiple must be a positive integer, not 0"
    master = Master({"r": Ramp("r"), "s": Ramp("s")}, [], 1e-300, "jacobi", step_multiples={"s": 2.7})
    assert master.step_multiples == {"r": 1, "s": 2} and master.step == 1e-300 and master.algorithm == "jacobi"
    assert master.terminated is None and master.connections == [] and list(master.slaves) == ["r", "s"]


@pytest.mark.parametrize("arguments, message", [
    (("0", 1.0), "Master.run(): start_time must be int or float, not str '0'"),
    ((0.0, None), "Master.run(): stop_time must be int or float, not NoneType None"),
    ((float("-inf"), 1.0), "Master.run(): start_time must be finite, not -inf"),
    ((0.0, float("nan")), "Master.run(): stop_time must be finite, not nan"),
    ((0.0, 1.0, []), "Master.run(): start_values must be Mapping or None, not list []"),
    ((0.0, 1.0, None, Log([])), "Master.run(): observers must be list or tuple, not Log"),
    ((0.0, 1.0, None, [object()]), "Master.run(): observers must hold objects with a observe() method (see "
                                   "cosim.master), not object"),
    ((0.0, 1.0, None, (), [Observer()]), "Master.run(): manipulators must hold objects with a manipulate() "
                                         "method (see cosim.master), not Observer"),
    ((1.0, 1.0), "the stop time (1.0) must be after the start time (1.0)"),
    ((0.0, 0.25), "the run from 0 to 0.25 s is not a whole number of communication steps of 0.1 s"),
    ((0.0, 1.0 + 2e-9), "the run from 0 to 1 s is not a whole number of communication steps of 0.1 s"),
])
def test_a_run_checks_its_arguments_with_messages(arguments, message):
    with pytest.raises(CosimError) as error:
        Master({"r": Ramp("r")}, [], 0.1).run(*arguments)
    assert str(error.value).startswith(message)


def test_a_run_a_hair_off_a_whole_number_of_steps_is_taken_and_an_absurd_one_is_not():
    probe = Probe("p")
    assert Master({"p": probe}, [], 0.1).run(0.0, 0.3 + 5e-10) == pytest.approx(0.3)
    assert len(probe.calls) == 3
    with pytest.raises(CosimError, match="not a whole number"):
        Master({"p": Probe("p")}, [], 1e-300).run(0.0, 1.0)  # 1e300 steps
    with pytest.raises(CosimError, match="not a whole number"):
        Master({"p": Probe("p")}, [], 0.1).run(0.0, 0.04)  # no step at all


def test_every_call_of_a_run_in_order_from_a_start_time_that_is_not_zero():
    calls = []
    ramp, probe = Ramp("ramp"), Probe("probe", feedthrough=True)
    master = Master({"probe": probe, "ramp": ramp}, [Connection("ramp", "y", "probe", "u")], 0.5)
    assert master.order == ["ramp", "probe"] and master.fresh == [True]
    observer, manipulator = Log(calls), Log(calls)
    end = master.run(2.0, 3.5, {"ramp": {"y": 7.0}, "nobody": {"x": 1.0}}, [observer], [manipulator])
    assert observer.master is master and manipulator.master is master
    assert end == 3.5 and master.terminated is None and probe.terminated == 1
    assert calls == [("start", 2.0), ("start", 2.0),
                     ("manipulate", 0, 2.0), ("observe", 1, 2.5),
                     ("manipulate", 1, 2.5), ("observe", 2, 3.0),
                     ("manipulate", 2, 3.0), ("observe", 3, 3.5), ("finish", None)]
    assert probe.calls == [(2.0, 0.5, 2.5), (2.5, 0.5, 3.0), (3.0, 0.5, 3.5)]  # fresh: the ramp's new value
    assert probe.values[probe.u] == 3.5
    jacobi = Probe("probe", feedthrough=True)
    master = Master({"probe": jacobi, "ramp": Ramp("ramp")}, [Connection("ramp", "y", "probe", "u")], 0.5, "jacobi")
    assert master.fresh == [False]
    master.run(2.0, 3.5, {"ramp": {"y": 7.0}})
    assert jacobi.calls == [(2.0, 0.5, 7.0), (2.5, 0.5, 2.5), (3.0, 0.5, 3.0)]  # the value at the step's start


@pytest.mark.parametrize("feedthrough, inputs", [(False, [0.0, 3.5, 5.0]), (True, [3.5, 5.0, 5.5])])
def test_a_multi_rate_slave_takes_held_inputs_at_its_macro_step_start_and_fresh_ones_before_it_steps(
        feedthrough, inputs):
    """h = 0.5 from t = 2, seven steps, multiple 3: macro steps [2, 3.5], [3.5, 5], and the last cut to 0.5."""
    probe = Probe("probe", feedthrough)
    calls = []
    Master({"probe": probe, "ramp": Ramp("ramp")}, [Connection("ramp", "y", "probe", "u")], 0.5,
           step_multiples={"probe": 3}).run(2.0, 5.5, observers=[Log(calls)])
    assert [(t, h) for t, h, _ in probe.calls] == [(2.0, 1.5), (3.5, 1.5), (5.0, 0.5)]
    assert [u for *_, u in probe.calls] == inputs
    assert [c[1] for c in calls if c[0] == "observe"] == list(range(1, 8))


def test_two_multi_rate_slaves_and_a_last_step_that_ends_each_macro_step():
    fast, slow = Probe("fast"), Probe("slow")
    Master({"fast": fast, "slow": slow}, [], 1.0, step_multiples={"fast": 2, "slow": 4}).run(0.0, 6.0)
    assert [(t, h) for t, h, _ in fast.calls] == [(0.0, 2.0), (2.0, 2.0), (4.0, 2.0)]
    assert [(t, h) for t, h, _ in slow.calls] == [(0.0, 4.0), (4.0, 2.0)]
    held = Probe("held")
    Master({"ramp": Ramp("ramp"), "held": held}, [Connection("ramp", "y", "held", "u")], 1.0,
           step_multiples={"held": 2}).run(0.0, 5.0)
    assert held.calls == [(0.0, 2.0, 0.0), (2.0, 2.0, 2.0), (4.0, 1.0, 4.0)]


def test_a_slave_that_asks_to_terminate_ends_the_run_after_the_others_made_their_step():
    calls = []
    first, asking, after = Probe("first"), Probe("asking", stop_at=1.0), Probe("after", stop_at=1.0)
    master = Master({"first": first, "asking": asking, "after": after}, [], 0.5)
    end = master.run(0.0, 3.0, observers=[Log(calls)])
    assert end == 1.5 and master.terminated.slave == "asking"
    assert [len(p.calls) for p in (first, asking, after)] == [3, 3, 3]  # 'after' asked too: ignored
    assert calls[-3:] == [("observe", 3, 1.5), ("terminated", 3, 1.5, "asking"), ("finish", None)]
    assert [c for c in calls if c[0] == "observe"] == [("observe", 1, 0.5), ("observe", 2, 1.0),
                                                       ("observe", 3, 1.5)]
    assert all(p.terminated == 1 for p in (first, asking, after))


def test_a_termination_in_the_last_step_or_of_a_multi_rate_slave():
    calls = []
    last, other = Probe("last", stop_at=2.5), Probe("other")
    master = Master({"last": last, "other": other}, [], 0.5)
    assert master.run(0.0, 3.0, observers=[Log(calls)]) == 3.0
    assert calls[-3:] == [("observe", 6, 3.0), ("terminated", 6, 3.0, "last"), ("finish", None)]
    assert len(other.calls) == 6
    slow, fast = Probe("slow", stop_at=1.0), Probe("fast")
    master = Master({"slow": slow, "fast": fast}, [], 0.5, step_multiples={"slow": 2})
    assert master.run(0.0, 4.0) == 2.0 and slow.calls == [(0.0, 1.0, 0.0), (1.0, 1.0, 0.0)]
    assert [t for t, *_ in fast.calls] == [0.0, 0.5, 1.0, 1.5]


@pytest.mark.parametrize("multiple", [2, 1])
def test_a_termination_from_a_held_transfer_ends_the_run_before_the_step(multiple):
    """With multiple 1 the asking slave is due in the step it refused: the slaves after it must not step
    either (they did, and the last row mixed times 1.0 and 1.5)."""

    class Refusing(Probe):
        def transfer(self, names, reader):
            pull = super().transfer(names, reader)

            def checked():
                if reader()[0] >= 1.0:
                    raise Terminated(self.name, reader()[0])
                pull()
            return checked

    calls = []
    refusing, ramp = Refusing("refusing"), Ramp("ramp")
    master = Master({"refusing": refusing, "ramp": ramp}, [Connection("ramp", "y", "refusing", "u")], 0.5,
                    step_multiples={"refusing": multiple})  # a macro step begins at k = 2 with ramp(1) = 1
    assert master.fresh == [False] and master.run(0.0, 3.0, observers=[Log(calls)]) == 1.0
    assert refusing.calls == ([(0.0, 1.0, 0.0)] if multiple == 2 else [(0.0, 0.5, 0.0), (0.5, 0.5, 0.5)])
    assert calls[-2:] == [("terminated", 2, 1.0, "refusing"), ("finish", None)]
    assert [c for c in calls if c[0] == "observe"] == [("observe", 1, 0.5), ("observe", 2, 1.0)]  # no repeat


def test_a_termination_during_initialization_is_an_error():
    class Early(Probe):
        def start(self):
            raise Terminated(self.name, 0.0)

    with pytest.raises(SimulationError) as error:
        Master({"e": Early("e")}, [], 0.5).run(0.0, 1.0)
    assert str(error.value) == "terminated by 'e' at t = 0 during initialization: there is nothing to run"


def test_every_slave_terminates_and_every_observer_finishes_whatever_failed():
    class Stubborn(Probe):
        def terminate(self):
            super().terminate()
            raise OSError("cannot close")

    class Broken(Log):
        def finish(self, error):
            super().finish(error)
            raise ValueError("disk full")

    calls, second = [], Probe("second")
    stubborn = Stubborn("stubborn")
    assert Master({"stubborn": stubborn, "second": second}, [], 0.5).run(0.0, 1.0, observers=[Log(calls)]) == 1.0
    assert stubborn.terminated == second.terminated == 1 and isinstance(calls[-1][1], OSError)
    first, later = [], []
    with pytest.raises(ValueError, match="disk full"):
        Master({"p": Probe("p")}, [], 0.5).run(0.0, 1.0, observers=[Broken(first), Log(later)])
    assert first[-1] == ("finish", None) and later[-1] == ("finish", None)
    failing = Probe("failing", stop_at=0.5)
    failing.do_step = lambda time, step: (_ for _ in ()).throw(RuntimeError("broken"))
    seen = []
    with pytest.raises(RuntimeError, match="broken"):
        Master({"failing": failing}, [], 0.5).run(0.0, 1.0, observers=[Broken(seen)])
    assert isinstance(seen[-1][1], RuntimeError) and failing.terminated == 1


def test_two_held_groups_both_arrive():
    ramp, first, second = Ramp("ramp"), Probe("first"), Probe("second")
    Master({"first": first, "second": second, "ramp": ramp},
           [Connection("ramp", "y", "first", "u"), Connection("ramp", "y", "second", "u")], 0.5).run(0.0, 1.5)
    assert [u for *_, u in first.calls] == [u for *_, u in second.calls] == [0.0, 0.5, 1.0]


def test_a_termination_in_the_first_step_or_with_a_slow_slave_after_the_asking_one():
    asking, slow = Probe("asking", stop_at=0.0), Probe("slow")
    master = Master({"asking": asking, "slow": slow}, [], 0.5, step_multiples={"slow": 2})
    assert master.run(0.0, 3.0) == 0.5 and slow.calls == []  # slow's first macro step ends at k = 1
    asking, slow = Probe("asking", stop_at=1.0), Probe("slow")
    master = Master({"asking": asking, "slow": slow}, [], 0.5, step_multiples={"slow": 3})
    assert master.run(0.0, 6.0) == 1.5 and slow.calls == [(0.0, 1.5, 0.0)]  # due at k = 2, lag 2


def test_a_run_of_one_step_and_the_tolerance_of_the_step_count():
    probe = Probe("p")
    assert Master({"p": probe}, [], 0.5).run(0.0, 0.5) == 0.5 and probe.calls == [(0.0, 0.5, 0.0)]
    long = Probe("long")
    assert Master({"long": long}, [], 0.5).run(0.0, 1000.0 + 1e-7) == 1000.0  # within 1e-9 of |stop|
    assert len(long.calls) == 2000
    with pytest.raises(CosimError, match="not a whole number"):  # 1e17 steps of 1e-22 s, whatever the span
        Master({"p": Probe("p")}, [], 1e-22).run(1e10 - 1e-5, 1e10)

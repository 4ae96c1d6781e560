"""The master algorithm: stepping order, Gauss-Seidel vs Jacobi, multi-rate, algebraic loops, observers."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.errors import CosimError
from cosim.master import Master, Observer
from cosim.ordering import (AlgebraicLoopError, Connection, find_algebraic_loop, fresh_connections,
                            gauss_seidel_order)
from cosim.slaves.base import Causality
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
from cosim.slaves.base import Causality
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

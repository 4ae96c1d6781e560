"""The master algorithm: stepping order, Gauss-Seidel vs Jacobi, multi-rate, algebraic loops, observers."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.errors import CosimError
from cosim.master import Master, Observer
from cosim.ordering import AlgebraicLoopError, Connection, find_algebraic_loop, gauss_seidel_order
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


def test_a_cycle_gives_up_only_its_own_preferences():
    """X and Y feed each other (no feedthrough): only that cycle is broken; W -> X still holds X first."""
    slaves = {"w": Integrator("w"), "x": Integrator("x"), "y": Integrator("y")}
    connections = [Connection("w", "x", "x", "u"), Connection("x", "x", "y", "u"), Connection("y", "x", "x", "u")]
    order = gauss_seidel_order(slaves, connections)
    assert order.index("x") < order.index("w")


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
    """Its macro step is made when it ends: outputs never run ahead of the master's time."""
    ramp, slow = Ramp("ramp"), Integrator("slow")
    trace = Trace(slow, "x")
    Master({"ramp": ramp, "slow": slow}, [Connection("ramp", "y", "slow", "u")], 0.1,
           step_multiples={"slow": 4}).run(0.0, 1.2, observers=[trace])
    assert slow.steps == 3
    values = [v for _, v in trace.rows]
    assert values[0] == values[3] == 0.0 != values[4] == values[7] != values[8] == values[11] != values[12]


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

"""An FMI 2.0 Co-Simulation test FMU (built with pythonfmu): y = k u (feedthrough), x = integral of u."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


class Gain(Fmi2Slave):
    author = "cosim tests"
    description = "y = k u, x = integral of u"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.k = 2.0
        self.y = 0.0
        self.x = 0.0
        self.count = 0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("k", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Real("x", causality=Fmi2Causality.output))
        self.register_variable(Integer("count", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.x += self.u * step_size
        self.y = self.k * self.u
        self.count += 1
        return True

"""An FMI 3.0 Co-Simulation test FMU (built with pythonfmu3): y = k u (feedthrough), x = integral of u."""

from pythonfmu3 import Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64


class Gain3(Fmi3Slave):
    author = "cosim tests"
    description = "y = k u, x = integral of u"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.u = 0.0
        self.k = 2.0
        self.y = 0.0
        self.x = 0.0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        self.register_variable(Float64("u", causality=Fmi3Causality.input))
        self.register_variable(Float64("k", causality=Fmi3Causality.parameter, variability=Fmi3Variability.tunable))
        self.register_variable(Float64("y", causality=Fmi3Causality.output))
        self.register_variable(Float64("x", causality=Fmi3Causality.output))

    def do_step(self, current_time, step_size):
        self.x += self.u * step_size
        self.y = self.k * self.u
        self.time = current_time + step_size
        return True

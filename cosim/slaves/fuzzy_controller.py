"""The fuzzy logic controller as a slave: static, or adapting its output range to the identified model.

Inputs: `y` (ADC count), `setpoint` (counts) and the identified ARX coefficients `a1..`, `b1..` (connected
from an arx-identification slave whose input is the code's distance from the dead zone; a static
controller ignores them, so the same scenario runs both ways).
Outputs: `code` (DAC code, direct feedthrough from y and setpoint), `gamma`, `AS` (Adaptive Space), `y1`, `y2`.
An adaptive controller re-chooses gamma every `adapt_every` seconds after `warmup`, when the model is usable
(finite, with a positive integrator gain; its pole nearest 1 is put on 1, as the plant integrates), and
applies the median of its last `median_of` choices: a model
identified online in closed loop is noisy, and a degradation is slow.
"""

from __future__ import annotations

import numpy as np

from cosim.control.adaptation import Requirement, adaptive_space, choose_gamma, output_range
from cosim.control.fuzzy import FuzzyDesign, infer, output_sets
from cosim.errors import CosimError
from cosim.identification.arx import ArxModel
from cosim.slaves.base import Causality
from cosim.slaves.python_slave import PythonSlave, register


@register("fuzzy-controller")
class FuzzyControllerSlave(PythonSlave):
    def __init__(self, name: str, adaptive: bool = True, y1: float = 99.0, y2: float = 156.0,
                 requirement: dict | None = None, adapt_every: float = 2.0, warmup: float = 5.0, na: int = 4,
                 nb: int = 4, prediction_steps: tuple[float, ...] = (100.0, -100.0), horizon: float = 8.0,
                 median_of: int = 5,
                 dt: float = 0.005):
        super().__init__(name)
        self.design = FuzzyDesign()
        try:
            self.requirement = Requirement(**(requirement or {}))
            self.design.check_range(y1, y2)
        except ValueError as error:
            raise CosimError(f"slave '{name}': {error}") from None
        if not float(adapt_every) > 0 or int(median_of) < 1 or not float(horizon) > 0:
            raise CosimError(f"slave '{name}': adapt_every and horizon must be positive, median_of at least 1")
        if not prediction_steps or not all(np.isfinite(float(step)) and step for step in prediction_steps):
            raise CosimError(f"slave '{name}': prediction_steps must be a list of non-zero step sizes (counts)")
        self.adaptive, self.nominal = bool(adaptive), (float(y1), float(y2))
        self.adapt_every, self.warmup = float(adapt_every), float(warmup)
        self.prediction_steps = tuple(float(step) for step in prediction_steps)
        self.horizon, self.dt = float(horizon), float(dt)
        self._y = self.declare("y", Causality.INPUT, description="Measured output (ADC count)")
        self._setpoint = self.declare("setpoint", Causality.INPUT, description="Setpoint (counts)")
        self.coefficients = ([f"a{i}" for i in range(1, na + 1)], [f"b{j}" for j in range(1, nb + 1)])
        for coefficient in self.coefficients[0] + self.coefficients[1]:  # a static FLC ignores them
            self.declare(coefficient, Causality.INPUT, description="identified ARX coefficient")
        self._code = self.declare("code", Causality.OUTPUT, start=127.5, depends_on=["y", "setpoint"],
                                  description="DAC code")
        self._gamma = self.declare("gamma", Causality.OUTPUT, description="adaptation factor (Eq. 12)")
        self._as = self.declare("AS", Causality.OUTPUT, start=100.0, description="Adaptive Space")
        self._y1 = self.declare("y1", Causality.OUTPUT, start=y1,
                                description="clockwise end of the range next to the dead zone")
        self._y2 = self.declare("y2", Causality.OUTPUT, start=y2,
                                description="counter-clockwise end of the range next to the dead zone")
        self._last_adaptation = -np.inf
        self.median_of = int(median_of)
        self._choices: list[float] = []
        self._set_gamma(0.0)

    def _set_gamma(self, gamma: float) -> None:
        y1, y2 = output_range(gamma, *self.nominal)
        self.sets = output_sets(y1, y2, self.design)
        self.values[[self._gamma, self._as, self._y1, self._y2]] = [gamma, adaptive_space(gamma), y1, y2]

    def model(self) -> ArxModel | None:
        """The identified model from the inputs, or None when it cannot predict anything."""
        a = self.values[self.index(self.coefficients[0])]
        b = self.values[self.index(self.coefficients[1])]
        model = ArxModel(a, b, 0, self.dt).with_integrator()
        gain = model.integrator_gain()
        return model if np.all(np.isfinite(np.r_[a, b])) and np.isfinite(gain) and gain > 0 else None

    def initialize(self, time: float) -> None:
        self._control()

    def _control(self) -> None:
        error = self.values[self._y] - self.values[self._setpoint]
        self.values[self._code] = infer(np.array([error]), self.sets, self.design)[0]

    def do_step(self, time: float, step: float) -> None:
        end = time + step
        if self.adaptive and end >= self.warmup and end - self._last_adaptation >= self.adapt_every - 1e-9:
            self._last_adaptation = end
            model = self.model()
            if model is not None:
                gamma, _ = choose_gamma(model, self.requirement, *self.nominal, self.prediction_steps,
                                        self.horizon, self.design)
                self._choices = (self._choices + [gamma])[-self.median_of:]
                self._set_gamma(float(np.median(self._choices)))
        self._control()

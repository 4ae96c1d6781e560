"""Online ARX identification as a slave: one recursive-estimator update per sample.

Inputs: `u` (DAC code) and `y` (ADC count). The plant input is the code's distance from the motor driver's
dead zone when `dead_zone` is given (what the armature voltage is proportional to), else the code less
`u_offset`; the output is taken relative to y_offset, or to the first y. With `decimation` = D > 1 the
estimator takes the means of D samples of input and output, one update per D samples (the model's sampling
time is D dt): at 200 Hz an 8-bit ADC sees the brush move a fraction of a count per sample and its noise
swamps the plant's dynamics, at 10 Hz (D = 20) the plant's motion dominates and the mean divides the noise by
sqrt(D). The plant's feedback is the grid voltage times the brush's share of it, so with `grid_reference`
the output is scaled by grid_reference / v_grid (the measured grid, an input then): the model identified
at 198 V or through a grid step is the one at the reference, and a low grid does not read as a weak motor.
Outputs hold between updates. Outputs: the coefficients a1..
and b1.., the poles and zeros of the current model (magnitude `_abs` and angle `_arg`, poles sorted by
decreasing magnitude, then angle; refreshed every `roots_every` updates, 0 leaves them out: finding them
costs more than the estimate's update, and a diagnosis that reads them once per cycle needs no more), the
integrator gain `gain` (ArxModel.integrator_gain), and the statistic
of the method's validation test (whiteness for RLS, uncorrelation for the others) and ZC with their bound
over a sliding window of the last `window` samples (of the estimator's rate), refreshed every
`validate_every` of them.
"""

from __future__ import annotations

import numpy as np

from cosim.control.motor_driver import beyond_dead_zone
from cosim.errors import CosimError, SimulationError
from cosim.identification.arx import MAX_ORDER, ArxOrder
from cosim.identification.recursive import ESTIMATORS
from cosim.identification.validation import validate
from cosim.slaves.base import Causality
from cosim.slaves.parameters import Parameter
from cosim.slaves.python_slave import PythonSlave, register


def sorted_roots(roots: np.ndarray) -> np.ndarray:
    """Roots ordered by decreasing magnitude, then angle, so that outputs keep their meaning over time."""
    return np.array(sorted(roots, key=lambda r: (-round(abs(r), 9), np.angle(r))), dtype=complex)


@register("arx-identification")
class ArxIdentification(PythonSlave):
    PARAMETERS = (
        Parameter("method", "string", "RLS", choices=tuple(ESTIMATORS), description="the recursive estimator"),
        Parameter("na", "integer", 4, minimum=0, maximum=MAX_ORDER, description="order of A (output lags)"),
        Parameter("nb", "integer", 4, minimum=1, maximum=MAX_ORDER, description="order of B (input lags)"),
        Parameter("d", "integer", 0, minimum=0, maximum=MAX_ORDER, description="dead time", unit="samples"),
        Parameter("lambda1", "real", 1.0, above=0, maximum=1, description="forgetting factor"),
        Parameter("lambda0", "real", 1.0, above=0, maximum=1, description="variable forgetting's rate"),
        Parameter("f0", "real", 1000.0, above=0, description="initial adaptation gain F(0) = f0 I"),
        Parameter("u_offset", "real", 127.5, description="input offset when no dead_zone is given (codes)"),
        Parameter("dead_zone", "reals", None, length=2,
                  description="[low, high]: the input is the code's distance from this dead zone"),
        Parameter("y_offset", "real", None, description="output offset (default: the first y)"),
        Parameter("window", "integer", 1000, minimum=1, maximum=10 ** 7, unit="samples",
                  description="samples of the sliding validation window"),
        Parameter("validate_every", "integer", 200, minimum=1, unit="samples",
                  description="refresh the validation every so many samples"),
        Parameter("dt", "real", 0.005, above=0, unit="s", description="sampling time of u and y"),
        Parameter("hold_when_idle", "boolean", False, description="hold while the input rests in the dead zone"),
        Parameter("outlier", "real", None, above=0,
                  description="hold after a normalized a-priori error above this"),
        Parameter("outlier_hold", "integer", 40, minimum=1, unit="samples", description="how long to hold"),
        Parameter("reset_on_change", "real", None, above=0,
                  description="reset the gain when the short-run error power exceeds the long-run one so many times"),
        Parameter("reset_on_drift", "real", None, above=0,
                  description="reset the gain when the CUSUM of the windows' fit test (N R^2 of the errors on the "
                              "regressors, less 2 dim(theta)) exceeds this"),
        Parameter("drift_window", "integer", 100, minimum=2, maximum=10 ** 6, unit="updates",
                  description="updates per window of the drift test"),
        Parameter("decimation", "integer", 1, minimum=1, maximum=10 ** 6, unit="samples",
                  description="one update per so many samples (their means)"),
        Parameter("roots_every", "integer", 1, minimum=0, unit="updates",
                  description="refresh the pole and zero outputs every so many updates (0: no such outputs)"),
        Parameter("grid_reference", "real", None, above=0, unit="V",
                  description="identify y as at this grid voltage: y times grid_reference / the input v_grid"),
    )

    def __init__(self, name: str, **parameters):
        super().__init__(name, **parameters)
        p = self.parameters
        na, nb = p.na, p.nb
        self.decimation, self.roots_every = p.decimation, p.roots_every
        self._block = [0.0, 0.0, 0]  # sums of input and output, samples taken
        if p.drift_window <= na + nb:
            raise self.fail("drift_window", f"must exceed the {na + nb} parameters of the model, not {p.drift_window}")
        try:
            self.order = ArxOrder(na, nb, p.d)
            self.estimator = ESTIMATORS[p.method](self.order, lambda1=p.lambda1, lambda0=p.lambda0, f0=p.f0,
                                                dt=p.dt * self.decimation, hold_when_idle=p.hold_when_idle,
                                                outlier=p.outlier, outlier_hold=p.outlier_hold,
                                                reset_on_change=p.reset_on_change, reset_on_drift=p.reset_on_drift,
                                                drift_window=p.drift_window)
        except ValueError as error:
            raise CosimError(f"slave '{name}': {error}") from None
        if p.dead_zone is not None and p.dead_zone[0] > p.dead_zone[1]:
            raise self.fail("dead_zone", f"must be [low, high], not {list(p.dead_zone)}")
        if p.window < 2 * self.order.lags + 2:
            raise self.fail("window", f"must hold at least {2 * self.order.lags + 2} samples, not {p.window}")
        self.u_offset, self.y_offset, self.dead_zone = p.u_offset, p.y_offset, p.dead_zone
        self.window, self.validate_every = p.window, p.validate_every
        self._u_in = self.declare("u", Causality.INPUT, description="Plant input (DAC code)")
        self._y_in = self.declare("y", Causality.INPUT, description="Plant output (ADC count)")
        self.grid_reference = p.grid_reference
        if self.grid_reference is not None:
            self._grid_in = self.declare("v_grid", Causality.INPUT, start=self.grid_reference, unit="V",
                                         description="measured grid voltage (RMS) the output scales with")
        coefficients = [f"a{i}" for i in range(1, na + 1)] + [f"b{j}" for j in range(1, nb + 1)]
        roots = self.roots_every > 0
        poles = [f"pole{i}_{part}" for i in range(1, na + 1) for part in ("abs", "arg")] if roots else []
        zeros = [f"zero{j}_{part}" for j in range(1, nb) for part in ("abs", "arg")] if roots else []
        for output in coefficients + poles + zeros:
            self.declare(output, Causality.OUTPUT, depends_on=["u", "y"])
        self._gain = self.declare("gain", Causality.OUTPUT, depends_on=["u", "y"],
                                  description="integrator gain: output per sample per unit of input")
        self._resets = self.declare("resets", Causality.OUTPUT, depends_on=["u", "y"],
                                    description="adaptation gain resets so far (changes of the plant detected)")
        for output, text in (("ncc", "max |RN(i)| of the method's test over the window"),
                             ("zc", "zero-crossing statistic (Eq. 10)"), ("bound", "2.17 / sqrt(N) (Eq. 11)"),
                             ("valid", "1 when both tests pass")):
            self.declare(output, Causality.OUTPUT, description=text)
        self._theta, self._poles, self._zeros = self.index(coefficients), self.index(poles), self.index(zeros)
        self._stats = self.index(["ncc", "zc", "bound", "valid"])
        self._history = np.zeros((self.window, 2))  # a ring of the last `window` samples (u, y)

    def plant_input(self, code):
        """The input the model relates to the output: beyond the dead zone, or relative to u_offset."""
        if self.dead_zone is not None:
            return beyond_dead_zone(code, self.dead_zone)
        return np.asarray(code, dtype=float) - self.u_offset

    def do_step(self, time: float, step: float) -> None:
        u, y = self.values[self._u_in], self.values[self._y_in]
        if self.grid_reference is not None:
            grid = self.values[self._grid_in]
            if not grid > 0:
                raise SimulationError(f"slave '{self.name}': the grid voltage v_grid is {grid:g} V at t = {time:g} s; "
                                      f"the output cannot be scaled to the grid_reference")
            y = y * self.grid_reference / grid
        if self.y_offset is None:
            self.y_offset = float(y)
        u, y = float(self.plant_input(u)), float(y) - self.y_offset
        block = self._block
        block[0] += u
        block[1] += y
        block[2] += 1
        if block[2] < self.decimation:
            return
        u, y = block[0] / block[2], block[1] / block[2]
        block[:] = [0.0, 0.0, 0]
        theta = self.estimator.update(u, y)
        if not np.all(np.isfinite(theta)):
            raise SimulationError(f"slave '{self.name}': the {self.estimator.name} estimate diverged at "
                                  f"t = {time + step:g} s")
        self.values[self._theta] = theta
        model = self.estimator.model
        refresh = self.roots_every and self.estimator.samples % self.roots_every == 0
        for indices, roots_of in ((self._poles, model.poles), (self._zeros, model.zeros)):
            if refresh and len(indices):
                roots = roots_of()
                slots = np.zeros(len(indices) // 2, dtype=complex)  # a vanished root reads as 0
                roots = sorted_roots(roots)[: len(slots)]
                slots[: len(roots)] = roots
                self.values[indices[0::2]] = np.abs(slots)
                self.values[indices[1::2]] = np.angle(slots)
        gain = model.integrator_gain()
        self.values[self._gain] = gain if np.isfinite(gain) else 0.0  # no integrator (yet): no slope
        self.values[self._resets] = self.estimator.resets
        samples = self.estimator.samples
        self._history[(samples - 1) % self.window] = u, y
        if samples % self.validate_every == 0 and samples >= self.window:
            window = np.roll(self._history, -(samples % self.window), axis=0)  # oldest first
            check = validate(model, window[:, 0], window[:, 1], self.estimator.name)
            self.values[self._stats] = [check.ncc, check.zc, check.bound, float(check.passed)]

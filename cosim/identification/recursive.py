"""Recursive estimators of ARX parameters, one interface: `update(u, y) -> theta` per sample.

All follow Landau's parameter adaptation algorithm (I.D. Landau, G. Zito, *Digital Control Systems*, 2006,
ch. 5; Landau & Karimi's toolbox `rls.m`, `vi_maux.m`, `oloe.m`, `xoloe.m`), written for the sample
(u(t), y(t)) with the observation vector Phi = Phi(t-1):

    a priori error     eps0(t) = y(t) - theta(t-1)^T psi(t-1)
    adaptation         theta(t) = theta(t-1) + F(t-1) Phi(t-1) nu(t)
                       nu(t) = nu0(t) / (1 + psi(t-1)^T F(t-1) Phi(t-1))
    gain               F(t) = [F - F Phi psi^T F / (lambda1/lambda2 + psi^T F Phi)] / lambda1(t)   (Eq. 7)
    forgetting         lambda1(t) = lambda0 lambda1(t-1) + 1 - lambda0,  lambda2 = 1

with psi(t-1) = [-y(t-1) .. -y(t-na), u(t-d-1) .. u(t-d-nb)] the measured regressor. With `hold_when_idle`
the adaptation pauses while the input part of the regressor is zero (a controller at rest in the dead zone):
those samples hold no information on B, and forgetting would wind the gain up (conditional updating).
When the plant changes, forgetting alone blends the old plant and the new one for as long as it remembers;
with `reset_on_change` (ChangeDetector: the error power rises) and `reset_on_drift` (DriftDetector: the
errors correlate with psi, a change too small for the power to show) F is reset to f0 I when either flags
(covariance resetting), and both then restart.
The methods differ in Phi and nu0:

- RLS (Eq. 6-8): Phi = psi, nu0 = eps0.
- IVAM, instrumental variable with auxiliary model: Phi = [-y_iv(t-1) .., u(t-d-1) ..] with the auxiliary
  model's output y_iv(t) = theta(t)^T Phi(t-1); nu0 = eps0. The instruments do not correlate with the noise.
- OEFC, output error with fixed compensator: Phi = [-yhat(t-1) .., u(t-d-1) ..] with the a posteriori
  prediction yhat(t) = theta(t)^T Phi(t-1), and psi = Phi; nu0 = eps0 + sum_i c_i eps(t-i) with the output
  errors eps = y - yhat filtered by C(z^-1) = 1 + c_1 z^-1 + ... (fixed: the A estimated during start-up,
  so that C/A - lambda2/2 is strictly positive real, the convergence condition).
- OEAC, output error with adjustable compensator: theta and Phi extended by c and [-eps(t-1) ..], so that
  nu0 = y - theta_e^T Phi_e; C adapts (towards A) and the predictor stays theta^T Phi.

IVAM, OEFC and OEAC start with `startup` samples of RLS (Landau: about 12 max(na + 1, nb + d)), from which
they take their initial theta and the compensator; their gain then restarts at f0 I, because the start-up
RLS gain has already shrunk around an estimate that coloured noise biases. F(0) = f0 I, theta(0) = 0.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from cosim.identification.arx import ArxModel, ArxOrder, SAMPLE_TIME
from cosim.identification.change_detection import ChangeDetector
from cosim.identification.drift_detection import DriftDetector


def _push(history: np.ndarray, value: float) -> None:
    """Shift a newest-first history by one sample and put `value` in front."""
    if len(history):
        history[1:] = history[:-1]
        history[0] = value


class RecursiveEstimator(ABC):
    """The common part: regressor history, forgetting, and the model view of theta."""

    name = ""

    def __init__(self, order: ArxOrder, lambda1: float = 1.0, lambda0: float = 1.0, f0: float = 1000.0,
                 dt: float = SAMPLE_TIME, hold_when_idle: bool = False, outlier: float | None = None,
                 outlier_hold: int = 40, reset_on_change: float | None = None,
                 reset_on_drift: float | None = None, drift_window: int = 100):
        if not 0.0 < lambda1 <= 1.0 or not 0.0 < lambda0 <= 1.0:
            raise ValueError("forgetting factors lambda1 and lambda0 must lie in (0, 1]")
        if outlier is not None and not outlier > 0 or outlier_hold < 1:
            raise ValueError("the outlier threshold must be positive and outlier_hold at least 1 sample")
        self.order, self.dt, self.f0 = order, dt, f0
        self.lambda1, self.lambda0 = lambda1, lambda0
        self.hold_when_idle, self.outlier, self.outlier_hold = hold_when_idle, outlier, int(outlier_hold)
        self.theta = np.zeros(order.n_parameters)
        self.F = f0 * np.eye(order.n_parameters)
        self._y = np.zeros(order.na)  # y(t-1), y(t-2), ...
        self._u = np.zeros(order.d + order.nb)  # u(t-1), u(t-2), ...
        self.samples = 0
        self._since_outlier = 2 * self.outlier_hold  # samples since the last hold began
        self.change = None if reset_on_change is None else ChangeDetector(reset_on_change)
        self.drift = None if reset_on_drift is None else \
            DriftDetector(order.n_parameters, reset_on_drift, drift_window)
        self.resets = 0

    def _psi(self) -> np.ndarray:
        return np.concatenate([-self._y, self._u[self.order.d:]])

    def _idle(self) -> bool:
        """No input in the regressor: the sample says nothing about B, and forgetting would wind F up."""
        return self.hold_when_idle and not np.any(self._u[self.order.d:])

    def _outlying(self, error: float, psi: np.ndarray) -> bool:
        """Hold the estimate for `outlier_hold` samples from an a-priori error that, normalized by its spread
        sqrt(1 + psi' F psi), exceeds `outlier`: the output moved for a reason the model has no input for
        (a grid-voltage step), and the transient would bias theta. Each hold is followed by as many samples
        that are always taken, so a plant that has really changed is still learnt."""
        self._since_outlier += 1
        if self._since_outlier <= self.outlier_hold:
            return True
        if self.outlier is None or self._since_outlier <= 2 * self.outlier_hold:
            return False
        if abs(error) > self.outlier * np.sqrt(1.0 + psi @ self.F @ psi):
            self._since_outlier = 1
            return True
        return False

    def update(self, u: float, y: float) -> np.ndarray:
        """Take the sample (u(t), y(t)) and return theta(t)."""
        if self.samples >= self.order.lags and not self._idle():
            psi, y = self._psi(), float(y)
            error = y - self.theta @ psi  # a priori
            if not self._outlying(error, psi):
                changed = self.change is not None and self.change(error)
                drifted = self.drift is not None and self.drift(error, psi)
                if changed or drifted:
                    self.F = self.f0 * np.eye(self.order.n_parameters)  # the plant changed: learn it afresh
                    self.resets += 1
                    for detector, flagged in ((self.change, changed), (self.drift, drifted)):
                        if detector is not None and not flagged:  # one that flagged has restarted itself
                            detector.restart()
                self._adapt(psi, y)
                self.lambda1 = self.lambda0 * self.lambda1 + 1.0 - self.lambda0
        self._remember(float(u), float(y))
        self.samples += 1
        return self.theta

    def _remember(self, u: float, y: float) -> None:
        _push(self._y, y)
        _push(self._u, u)

    def _adapt_gain(self, F: np.ndarray, phi: np.ndarray, psi: np.ndarray, nu0: float) -> tuple[np.ndarray, np.ndarray]:
        """The adaptation step shared by all methods: returns (theta increment, new F)."""
        f_phi = F @ phi
        s = psi @ f_phi
        increment = f_phi * (nu0 / (1.0 + s))
        new_f = (F - np.outer(f_phi, psi @ F) / (self.lambda1 + s)) / self.lambda1
        return increment, new_f

    @abstractmethod
    def _adapt(self, psi: np.ndarray, y: float) -> None:
        """Update theta and F from the measured regressor psi(t-1) and y(t)."""

    @property
    def model(self) -> ArxModel:
        return ArxModel.from_theta(self.theta, self.order, self.dt)


class RLS(RecursiveEstimator):
    """Recursive least squares with forgetting (Eq. 6-8)."""

    name = "RLS"

    def _adapt(self, psi: np.ndarray, y: float) -> None:
        increment, self.F = self._adapt_gain(self.F, psi, psi, y - self.theta @ psi)
        self.theta = self.theta + increment


class _AfterStartup(RecursiveEstimator):
    """Estimators that run RLS for `startup` samples before their own algorithm takes over."""

    def __init__(self, order: ArxOrder, startup: int | None = None, **options):
        super().__init__(order, **options)
        self.startup = startup if startup is not None else 12 * max(order.na + 1, order.nb + order.d)
        self._rls = RLS(order, **options)
        self._started = False

    def update(self, u: float, y: float) -> np.ndarray:
        if not self._started:
            self.theta = self._rls.update(u, y).copy()
            self._remember(float(u), float(y))
            self.samples += 1
            self._seed(float(y))
            if self.samples >= self.startup:
                self._started = True
                self.lambda1 = self._rls.lambda1
                self._switch()
            return self.theta
        return super().update(u, y)

    def _seed(self, y: float) -> None:
        """Fill the method's own histories during start-up, with measured outputs."""

    def _switch(self) -> None:
        """Called once when the method's own algorithm takes over."""


class IVAM(_AfterStartup):
    """Instrumental variable with auxiliary model."""

    name = "IVAM"

    def __init__(self, order: ArxOrder, **options):
        super().__init__(order, **options)
        self._y_iv = np.zeros(order.na)

    def _seed(self, y: float) -> None:
        _push(self._y_iv, y)

    def _adapt(self, psi: np.ndarray, y: float) -> None:
        instruments = np.concatenate([-self._y_iv, self._u[self.order.d:]])
        increment, self.F = self._adapt_gain(self.F, instruments, psi, y - self.theta @ psi)
        self.theta = self.theta + increment
        _push(self._y_iv, self.theta @ instruments)


class _OutputError(_AfterStartup):
    """The output-error predictor yhat(t) = theta^T [-yhat(t-1) .., u(t-d-1) ..] and its errors."""

    def __init__(self, order: ArxOrder, **options):
        super().__init__(order, **options)
        self._yhat = np.zeros(order.na)
        self._errors = np.zeros(order.na)  # a posteriori output errors eps(t-1), eps(t-2), ...

    def _phi(self) -> np.ndarray:
        return np.concatenate([-self._yhat, self._u[self.order.d:]])

    def _seed(self, y: float) -> None:
        _push(self._yhat, y)
        _push(self._errors, 0.0)

    def _record(self, y: float, phi: np.ndarray) -> None:
        """The a posteriori prediction theta(t)^T Phi(t-1) and its output error."""
        prediction = self.theta @ phi
        _push(self._yhat, prediction)
        _push(self._errors, y - prediction)


class OEFC(_OutputError):
    """Output error with fixed compensator C = the A estimated at the end of start-up."""

    name = "OEFC"

    def _switch(self) -> None:
        self.compensator = self.theta[: self.order.na].copy()

    def _adapt(self, psi: np.ndarray, y: float) -> None:
        phi = self._phi()
        nu0 = y - self.theta @ phi + self.compensator @ self._errors
        increment, self.F = self._adapt_gain(self.F, phi, phi, nu0)
        self.theta = self.theta + increment
        self._record(y, phi)


class OEAC(_OutputError):
    """Output error with adjustable compensator (extended estimate [theta, c])."""

    name = "OEAC"

    def _switch(self) -> None:
        na = self.order.na
        self.compensator = self.theta[:na].copy()
        extended = np.zeros((len(self.theta) + na,) * 2)
        extended[: len(self.theta), : len(self.theta)] = self.F
        extended[len(self.theta):, len(self.theta):] = self.F[:na, :na]
        self.F = extended

    def _adapt(self, psi: np.ndarray, y: float) -> None:
        phi = self._phi()
        phi_e = np.concatenate([phi, -self._errors])
        theta_e = np.concatenate([self.theta, self.compensator])
        increment, self.F = self._adapt_gain(self.F, phi_e, phi_e, y - theta_e @ phi_e)
        theta_e = theta_e + increment
        n = len(self.theta)
        self.theta, self.compensator = theta_e[:n], theta_e[n:]
        self._record(y, phi)


ESTIMATORS: dict[str, type[RecursiveEstimator]] = {cls.name: cls for cls in (RLS, IVAM, OEFC, OEAC)}

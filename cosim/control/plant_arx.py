"""The plant's exact discrete model as the controller sees it, derived independently of the FMU and of any
identification: Table 1 as a state space in python-control, sampled with a zero-order hold at 200 Hz, from
the DAC code's distance to the dead zone to ADC counts. A reference for what identification should find and
for testing adaptation."""

from __future__ import annotations

import control
import numpy as np

from cosim.identification.arx import ArxModel


def plant_arx(Ra=0.8, La=0.01, Ke=1e-4, Km=1.0, Jm=0.01, Bm=0.1, ks=1.0, Bs=0.2, Jl=0.02, Bl=0.4,
              dt=0.005) -> ArxModel:
    """States i, w_m, w_l, shaft twist, brush angle, feedback filter; the DAC gives 12/99 V per code beyond
    the dead zone, the ADC 255 counts per 5 V; the feedback is 0.0231725 * 220 V / 100 rad of brush."""
    volts_per_code, counts_per_volt, feedback_per_rad, t_f = 12.0 / 99, 255 / 5.0, 0.0231725 * 220.0 / 100, 0.016
    a = np.array([[-Ra / La, -Ke / La, 0, 0, 0, 0],
                  [Km / Jm, -(Bs + Bm) / Jm, Bs / Jm, -ks / Jm, 0, 0],
                  [0, Bs / Jl, -(Bs + Bl) / Jl, ks / Jl, 0, 0],
                  [0, 1, -1, 0, 0, 0],
                  [0, 0, 1, 0, 0, 0],
                  [0, 0, 0, 0, feedback_per_rad / t_f, -1 / t_f]])
    b = np.array([[volts_per_code / La], [0], [0], [0], [0], [0]])
    c = np.array([[0, 0, 0, 0, 0, counts_per_volt]])
    sampled = control.ss2tf(control.c2d(control.ss(a, b, c, 0), dt))
    numerator, denominator = np.ravel(sampled.num[0][0]), np.ravel(sampled.den[0][0])
    numerator, denominator = numerator / denominator[0], denominator / denominator[0]
    numerator = np.concatenate([np.zeros(len(denominator) - len(numerator)), numerator])
    return ArxModel(denominator[1:], numerator[1:], 0, dt)

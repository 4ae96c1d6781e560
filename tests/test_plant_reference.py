"""The exported plant FMU against the equations of the paper's Table 1 written directly in Python.

A separate code path: scipy's solve_ivp (DOP853) on the Table 1 relations, with the same piecewise-constant
inputs the ME slave holds over each communication step. Steps and ramps of all three inputs; healthy and
faulty parameters (Table 5).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cosim.slaves.fmu_slave import open_fmu

HEALTHY = dict(Ra=0.8, La=0.01, Ke=1e-4, Km=1.0, Jm=0.01, Bm=0.1, ks=1.0, Bs=0.2, Jl=0.02, Bl=0.4,
               phi_max=100.0, k_gen=10.8225, k_fb=0.0231725, T_f=0.016)
FAULTS = {
    "healthy": {},
    "21 armature resistance up": {"Ra": 1.6},
    "32 armature resistance down": {"Ra": 0.25},
    "42 bearing seizing": {"Bm": 0.9},
    "52 shaft cracked": {"Bs": 2e-3, "ks": 1e-2},
    "62 load friction": {"Bl": 1.3},
}
STEP = 0.01
TIMES = np.arange(0.0, 6.0 + STEP / 2, STEP)


def inputs(t: float) -> tuple[float, float, float]:
    """Armature voltage, grid voltage and load torque: steps and ramps of each, overlapping."""
    va = 8.0 if 0.2 <= t < 1.5 else (-5.0 if 2.0 <= t < 2.6 else 0.0)
    va += float(np.interp(t, [3.0, 4.0, 4.5], [0.0, 10.0, 0.0]))        # ramp up and down
    v_grid = 220.0 if t < 1.0 else (198.0 if t < 3.5 else 231.0)
    v_grid += float(np.interp(t, [4.5, 5.5], [0.0, -20.0]))              # grid sagging
    td = 0.5 if 1.2 <= t < 2.2 else float(np.interp(t, [5.0, 6.0], [0.0, 1.5]))
    return va, v_grid, td


def table1(t, state, p, va, v_grid, td):
    """Table 1: armature, armature-motor, motor, motor-shaft, shaft, shaft-load; then transformer and D(s)."""
    i_a, w_m, w_l, theta_s, phi, y_f = state
    e_a = p["Ke"] * w_m
    t_m = p["Km"] * i_a
    w_s = w_m - w_l
    t_s = p["ks"] * theta_s + p["Bs"] * w_s
    v_tap = v_grid * phi / p["phi_max"]
    return [(va - p["Ra"] * i_a - e_a) / p["La"],
            (t_m - t_s - p["Bm"] * w_m) / p["Jm"],
            (t_s - td - p["Bl"] * w_l) / p["Jl"],
            w_s,
            w_l,
            (p["k_fb"] * v_tap - y_f) / p["T_f"]]


def reference(p: dict, phi0: float) -> dict[str, np.ndarray]:
    state = np.array([0.0, 0.0, 0.0, 0.0, phi0, 0.0])
    rows = []
    for k, t in enumerate(TIMES):
        va, v_grid, td = inputs(t)
        v_tap = v_grid * state[4] / p["phi_max"]
        rows.append([state[5], p["k_gen"] * v_tap, state[1], state[2], state[4]])
        if k + 1 < len(TIMES):
            sol = solve_ivp(table1, (t, TIMES[k + 1]), state, method="DOP853", rtol=1e-12, atol=1e-12,
                            args=(p, va, v_grid, td))
            state = sol.y[:, -1]
    return dict(zip(["v_fb", "v_hv", "w_m", "w_l", "brush_angle"], np.array(rows).T))


def fmu_response(plant_fmu, p: dict, phi0: float) -> dict[str, np.ndarray]:
    slave = open_fmu(plant_fmu, "plant", tolerance=1e-11)
    outputs = ["v_fb", "v_hv", "w_m", "w_l", "brush_angle"]
    slave.setup(0.0, TIMES[-1], {**p, "transformer.phi": phi0})
    write, read = slave.writer(["va", "v_grid", "Td"]), slave.reader(outputs)
    rows = []
    try:
        for k, t in enumerate(TIMES):
            write(np.array(inputs(t)))
            if k == 0:
                slave.start()
            rows.append(read().copy())
            if k + 1 < len(TIMES):
                slave.do_step(t, STEP)
    finally:
        slave.terminate()
    return dict(zip(outputs, np.array(rows).T))


@pytest.mark.parametrize("fault", FAULTS)
def test_fmu_matches_table1_equations(plant_fmu, fault):
    p = {**HEALTHY, **FAULTS[fault]}
    expected = reference(p, phi0=30.0)
    actual = fmu_response(plant_fmu, p, phi0=30.0)
    for name in expected:
        scale = np.max(np.abs(expected[name]))
        assert scale > 0, f"{name} never moved: the test would prove nothing"
        relative = np.max(np.abs(actual[name] - expected[name])) / scale
        assert relative < 1e-6, f"{fault}: {name} deviates by {relative:.2e} (relative to its range)"

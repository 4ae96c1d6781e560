"""The lifetime's slaves one by one: degradation (the chain, common random numbers, the plant's parameters),
control load (rho), end of life (why and when a run ends) and prognostics (the filter of the diagnosed mode)."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.degradation.fault_growth import FaultGrowth
from cosim.errors import CosimError
from cosim.faults.fmea import HEALTHY, mode_named
from cosim.prognostics.exact_filter import ExactFilter
from cosim.prognostics.hmm_file import save_hmm
from cosim.slaves.base import Terminated
from cosim.slaves.control_load import ControlLoad
from cosim.slaves.degradation import Degradation
from cosim.slaves.end_of_life import EndOfLife
from cosim.slaves.prognostics import Prognostics
from cosim.studies.synthetic_prognostics import true_hmm
from cosim.degradation.noisy_adaptive_space import NoisyAdaptiveSpace
from cosim.degradation.synthetic_life import rho_ramp

CYCLE = 24.0


def cycles(slave, inputs: dict[str, list[float]], count: int):
    """Step a once-per-cycle slave `count` cycles, setting its inputs before each; the outputs after each."""
    slave.setup(0.0, count * CYCLE, {})
    slave.start()
    rows = []
    for k in range(count):
        if inputs:
            slave.set(list(inputs), [values[k] for values in inputs.values()])
        slave.do_step(k * CYCLE, CYCLE)
        rows.append(dict(zip(slave.variables, slave.values.tolist())))
    return rows


def test_degradation_follows_the_chain_and_drives_the_fault_parameters():
    growth = FaultGrowth.for_mode("load-friction", beta_true=0.8)
    slave = Degradation("degradation", mode="load-friction", seed=7, cycle=CYCLE, beta_true=0.8)
    rows = cycles(slave, {"rho": [1.3] * 60}, 60)
    rng = np.random.default_rng(7)
    state = growth.start(rng)
    for row in rows:  # the same draws as the chain's own steps
        state = growth.step(state, 1.3, rng)
        assert row["ds"] == state.ds
        severity = state.ds / 99
        assert row["severity"] == pytest.approx(severity)
        assert row["Bl"] == pytest.approx(mode_named("load-friction").parameters(severity)["Bl"])
        assert row["Ra"] == HEALTHY["Ra"] and row["class"] in (1, 61, 62)
    assert rows[-1]["ds"] > 0 and all(a["ds"] <= b["ds"] for a, b in zip(rows, rows[1:]))


def test_degradation_meets_the_same_stresses_whatever_the_controller_does():
    """Common random numbers: a fixed number of draws per cycle, so a harder-driven life with the same seed
    sees the same stress and barrier in every cycle and degrades at least as fast."""
    soft = cycles(Degradation("a", mode="armature-wear", seed=3, cycle=CYCLE), {"rho": [1.0] * 300}, 300)
    hard = cycles(Degradation("b", mode="armature-wear", seed=3, cycle=CYCLE), {"rho": [1.5] * 300}, 300)
    assert all(h["ds"] >= s["ds"] for s, h in zip(soft, hard)) and hard[-1]["ds"] > soft[-1]["ds"]


def test_degradation_refuses_an_unknown_mode():
    with pytest.raises(CosimError, match="'load-frictio' is not one of .*did you mean 'load-friction'"):
        Degradation("degradation", mode="load-frictio")


def test_control_load_is_the_cycles_mean_effort_over_the_reference():
    slave = ControlLoad("load", cycle=1.0, reference=2.0)
    slave.setup(0.0, 3.0, {})
    slave.start()
    for k, va in enumerate([4.0, -6.0, 1.0, 1.0, 0.5, 0.5]):  # two samples per cycle
        slave.set(["va"], [va])
        slave.do_step(k * 0.5, 0.5)
        if k == 1:
            assert slave.get(["effort", "rho"]) == [5.0, 2.5]
        if k == 3:
            assert slave.get(["effort", "rho"]) == [1.0, 1.0]  # below the reference: rho stays 1
    assert slave.get(["rho"]) == [1.0]


def test_end_of_life_stops_at_the_violating_cycle_or_the_floor():
    life = EndOfLife("life", cycle=CYCLE, adaptive_space_floor=1.0)
    with pytest.raises(Terminated, match="cycle 3: the requirement was violated"):
        cycles(life, {"cycle_met": [1, 1, 0, 1], "AS": [100, 90, 80, 70]}, 4)
    assert life.get(["cycle", "ended"]) == [3.0, 1.0]
    life = EndOfLife("life", cycle=CYCLE, adaptive_space_floor=1.0)
    with pytest.raises(Terminated, match="cycle 2: the Adaptive Space reached its floor"):
        cycles(life, {"cycle_met": [1, 1, 1], "AS": [6, 1, 1]}, 3)
    static = EndOfLife("life", cycle=CYCLE, adaptive_space_floor=0.0)  # a static FLC: only the requirement
    assert cycles(static, {"cycle_met": [1, 1], "AS": [1, 1]}, 2)[-1]["ended"] == 0


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    folder = tmp_path_factory.mktemp("hmm")
    for mode in ("armature-wear", "load-friction"):
        growth = FaultGrowth.for_mode(mode)
        hmm = true_hmm(growth, NoisyAdaptiveSpace(), rho_ramp(growth))
        save_hmm(folder / f"{mode}.json", hmm.__class__(**{**hmm.__dict__, "metadata": {"mode": mode}}))
    return folder


def test_prognostics_filters_the_diagnosed_modes_hmm(models):
    from cosim.prognostics.hmm_file import load_hmm

    observed = [100, 100, 95, 100, 90, 90, 85]
    slave = Prognostics("prognostics", models=str(models), filter="exact", cycle=CYCLE)
    rows = cycles(slave, {"AS": observed, "class": [0, 0, 21, 21, 21, 0, 21]}, len(observed))
    assert rows[0]["mode_predicted"] == rows[1]["mode_predicted"] == 0  # undecided, no fallback: nothing yet
    reference = ExactFilter(load_hmm(models / "armature-wear.json"))
    for value, row in zip(observed, rows):
        prognosis = reference.update(value)  # from the first cycle: the switch replayed what was seen
    assert rows[-1]["rul_mean"] == pytest.approx(prognosis.rul_mean)
    assert rows[-1]["rul_lower"] == prognosis.rul_lower and rows[-1]["rul_upper"] == prognosis.rul_upper
    assert rows[-1]["mode_predicted"] == 1 and rows[5]["mode_predicted"] == 1  # an undecided cycle keeps the mode
    assert 0 <= rows[-1]["p_fail"] <= 1


def test_prognostics_refuses_a_missing_folder_or_filter(models):
    with pytest.raises(CosimError, match="no folder"):
        Prognostics("prognostics", models=str(models / "nowhere"))
    with pytest.raises(CosimError, match="'particles' is not one of particle, exact"):
        Prognostics("prognostics", models=str(models), filter="particles")


def test_the_studys_replay_follows_the_modes_the_diagnosis_switched_between(models):
    """The lifetime study replays the slave's particle filter offline for the RUL distributions; where the
    diagnosis changed the mode, a new filter of that mode took the AS seen so far, and so must the replay."""
    import pandas as pd

    from cosim.prognostics.hmm_file import load_hmm
    from cosim.studies.lifetime import Life, judge

    observed = [100, 100, 95, 100, 90, 90, 85, 80, 1]
    classes = [1, 61, 41, 21, 21, 0, 61, 61, 61]  # healthy (the fallback), load, bearing (no HMM), armature, load
    slave = Prognostics("prognostics", models=str(models), mode="load-friction", particles=200, seed=7, cycle=CYCLE)
    rows = cycles(slave, {"AS": observed, "class": classes}, len(observed))
    assert [row["mode_predicted"] for row in rows] == [5, 5, 5, 1, 1, 1, 5, 5, 5]
    life = Life("load-friction", 7, True, pd.DataFrame(
        [{"life.cycle": 0, "flc.AS": 100.0, "prognostics.mode_predicted": 0.0}] +
        [{"life.cycle": k, "flc.AS": float(v), **{f"prognostics.{n}": r[n] for n in r}}
         for k, (v, r) in enumerate(zip(observed, rows), start=1)]))
    hmms = {mode: load_hmm(models / f"{mode}.json", mode) for mode in ("armature-wear", "load-friction")}
    prognosis = judge(life, hmms, particles=200)  # raises if the replay missed a switch
    assert np.allclose(prognosis.mean, [row["rul_mean"] for row in rows[:-1]])
    assert [p.hmm for p in prognosis.prognoses] == [hmms[m] for m in ["load-friction"] * 3 + ["armature-wear"] * 3 +
                                                    ["load-friction"] * 2]

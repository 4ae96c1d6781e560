"""The lifetime study end to end on a fast degradation (a life of tens of cycles instead of hundreds): lives run
to failure in co-simulation, the HMMs learnt from them, the online RUL on a held-out life, static against
adaptive; the same seed gives the same table; a life ends for the reason it reports."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from cosim.scenario import load_scenario
from cosim.simulation import run
from cosim.studies.lifetime import Life, Size, diagnosis_of, run_study

FAST = {"degradation.beta_true": 0.6, "degradation.max_jump": 5}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    size = Size(lives={"train": 1, "heldout": 1, "heldout-armature-wear": 1, "static": 1}, hmm_states=5,
                overrides=FAST)
    return run_study(tmp_path_factory.mktemp("lifetime"), full=True, workers=2, progress=False, size=size)


def test_the_study_runs_end_to_end(study):
    assert [life.mode for life in study.train] == ["load-friction", "armature-wear"]
    assert set(study.hmms) == {"load-friction", "armature-wear"}
    for life in study.train + study.heldout:
        assert life.adaptive and life.cycles >= 20 and np.all(np.diff(life.rows["degradation.ds"]) >= 0)
    assert [life.adaptive for life in study.static] == [False] and study.static[0].cycles < study.heldout[0].cycles
    assert study.extension.differences[0] == study.heldout[0].cycles - study.static[0].cycles > 0
    assert len(study.prognostics) == 2  # both held-out lives predicted online, replayed offline to the digit
    for prognosis in study.prognostics:
        assert len(prognosis.times) == prognosis.life.cycles - 1 and np.all(prognosis.lower <= prognosis.upper)
        assert np.all(prognosis.truth == prognosis.life.cycles - prognosis.times)
    names = {f.name for f in study.files}
    assert {"fig10-ds-and-as.png", "fig11-prognostics.png", "fig12-static-against-adaptive.png",
            "lifetime.md", "lives.csv", "prognostics.csv", "diagnosis.csv"} <= names
    diagnosis = pd.read_csv(next(f for f in study.files if f.name == "diagnosis.csv"))
    assert list(diagnosis["group"]) == ["train", "train", "held-out", "held-out", "static"]
    assert (diagnosis["decided_cycles"] > 0).all()  # the diagnosis ran in every life, static ones too


def test_a_life_ends_for_the_reason_it_reports(study):
    for life in study.train + study.heldout + study.static:
        last = life.rows.iloc[-1]
        if life.ended == 1:  # the requirement: the last cycle violated it, none before
            assert last["monitor.cycle_met"] == 0 and (life.rows["monitor.cycle_met"].iloc[:-1] == 1).all()
        else:  # the Adaptive Space at its floor
            assert life.ended == 2 and last["flc.AS"] <= 1 and (life.rows["flc.AS"].iloc[:-1] > 1).all()
    assert study.static[0].ended == 1  # a static FLC's AS never moves
    assert (study.static[0].rows["flc.AS"] == 100).all()


def test_the_same_seed_gives_the_same_table(tmp_path):
    sets = [f"{k}={v}" for k, v in FAST.items()]
    result = run(load_scenario("lifetime", 240.0, sets), tmp_path / "a", progress=False)
    first = result.frame
    assert set(result.summaries) >= {"flc", "monitor", "prognostics", "life"}  # what `cosim run` prints
    assert result.summaries["life"] == "still alive after 10 cycles"
    second = run(load_scenario("lifetime", 240.0, sets), tmp_path / "b", progress=False).frame
    pd.testing.assert_frame_equal(first, second)
    other = run(load_scenario("lifetime", 240.0, sets + ["degradation.seed=2"]), tmp_path / "c", progress=False).frame
    assert not other["degradation.ds"].equals(first["degradation.ds"])


def test_the_diagnosis_is_judged_against_the_class_of_the_plant_that_ran_in_the_cycle():
    # row k: the end of cycle k; the degradation's class there is the plant of cycle k + 1
    truth = [1, 1, 1, 61, 61, 61, 61, 61, 61, 62, 62]
    severity = [0, 0, 0, 0.1, 0.15, 0.2, 0.3, 0.4, 0.9, 1.0, 1.1]
    diagnosed = [21, 0, 41, 1, 1, 21, 0, 61, 21, 61, 62]  # cycle 0 (the start) is never judged
    predicted = [0, 5, 5, 5, 5, 1, 1, 5, 1, 5, 5]
    rows = pd.DataFrame({"life.cycle": range(len(truth)), "diagnosis.class": diagnosed, "degradation.class": truth,
                         "degradation.severity": severity, "prognostics.mode_predicted": predicted})
    judged = diagnosis_of(Life("load-friction", 3, True, rows))
    # cycles 1..10 ran classes 1, 1, 1, 61, 61, 61, 61, 61, 61, 62 and were called 0, 41, 1, 1, 21, 0, 61, 21, 61, 62
    assert judged["decided_cycles"] == 8 and judged["class_right"] == pytest.approx(4 / 8)
    assert judged["healthy_called_faulty"] == 1  # cycle 2: a healthy plant called a bearing fault
    assert judged["decided_faulty_cycles"] == 6
    assert judged["mode_right"] == pytest.approx(3 / 6) and judged["other_mode"] == pytest.approx(2 / 6)
    # below 0.2 of the band (cycles 4 and 5, severities 0.1 and 0.15): called healthy and armature wear
    assert judged["mode_right_early"] == 0 and judged["mode_right_later"] == pytest.approx(3 / 4)
    assert judged["first_faulty_cycle"] == 4 and judged["first_named_cycle"] == 7
    assert judged["prognostics_on_mode"] == pytest.approx(6 / 9)  # cycles 1..9: the last has nothing to predict

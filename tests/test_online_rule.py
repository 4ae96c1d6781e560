"""The online diagnosis's decision (cosim/diagnosis/votes.py) and the replay that chooses its rule
(cosim/studies/online_diagnosis.py), by hand."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from cosim import cli
from cosim.diagnosis.votes import Naming, VoteAverage
from cosim.errors import CosimError
from cosim.studies.online_diagnosis import Rule, judge, probabilities_of, ranking, replay, scan


def _decider(classes, average_of, min_probability, settle=0.0, fault_after_reset=False):
    """What the slave does at each classification: the average votes, the naming names."""
    average, naming = VoteAverage(classes, average_of, settle), Naming(min_probability, fault_after_reset)
    return lambda time, probabilities, resets=0.0: naming.name(average.vote(time, probabilities, resets), resets)


def test_the_votes_average_the_last_classifications_and_name_a_class_from_its_share():
    decide = _decider([1, 21, 61], average_of=2, min_probability=0.55)
    assert decide(0.0, np.array([0.2, 0.7, 0.1])) == (21, pytest.approx(0.7))
    assert decide(1.0, np.array([0.6, 0.3, 0.1])) == (0, pytest.approx(0.5))  # 21 holds 0.5 < 0.55: undecided
    assert decide(2.0, np.array([0.9, 0.1, 0.0])) == (1, pytest.approx(0.75))  # the first one has left the window
    exactly = _decider([1, 21], average_of=1, min_probability=0.5)
    assert exactly(0.0, np.array([0.5, 0.5])) == (1, 0.5)  # a share of exactly the threshold names (the first)
    assert VoteAverage([1, 21], 2).vote(0.0, None, 0) is None  # no model to classify: no vote
    assert Naming(0.5).name(None, 0) == (0, 0.0)  # nothing named before the first vote
    plain = VoteAverage([1, 21], 1)  # by default no settling: a reset clears nothing
    assert plain.vote(0.0, np.array([0.2, 0.8]), 0) == plain.vote(1.0, np.array([0.2, 0.8]), 1) == (21, 0.8)
    eager = Naming(0.5)  # by default a fault needs no reset
    assert eager.name((1, 0.9), 0)[0] == 1 and eager.name((21, 0.8), 0)[0] == 21


def test_the_votes_clear_and_stay_undecided_while_the_model_settles_after_a_gain_reset():
    decide = _decider([1, 21], average_of=3, min_probability=0.5, settle=2.0)
    one, two = np.array([0.9, 0.1]), np.array([0.2, 0.8])
    assert decide(10.0, one, resets=4) == (1, pytest.approx(0.9))  # the first count is only noted
    assert decide(11.0, two, resets=5) == (0, 0.0)  # a reset: undecided for 2 s, the vote not cast
    assert decide(12.0, two, resets=5) == (0, 0.0)
    assert decide(13.0, two, resets=5) == (21, pytest.approx(0.8))  # the votes before the reset are gone
    assert decide(14.0, None, resets=5) == (21, pytest.approx(0.8))  # no model to classify: the class holds
    assert decide(15.0, one, resets=6) == (0, 0.0)  # another reset ...
    assert decide(16.0, one, resets=7) == (0, 0.0)  # ... and one while settling: 2 s from this one
    assert decide(17.0, one, resets=7) == (0, 0.0)
    assert decide(18.0, one, resets=7) == (1, pytest.approx(0.9))
    edge = VoteAverage([1, 21], 1, settle=1.0 + 1e-9)  # the settling's end within the steps' 1e-9 tolerance
    assert edge.vote(-1.0, two, 0) == (21, 0.8) and edge.vote(0.0, two, 1) == (0, 0.0)
    assert edge.vote(1.0, two, 1) == (21, 0.8)  # 1e-9 s short of the end counts as the end
    never = _decider([1, 21], average_of=3, min_probability=0.5)  # no settling: resets change nothing
    assert [never(t, two, resets=t)[0] for t in range(3)] == [21, 21, 21]


def test_a_fault_after_healthy_waits_for_a_reset_of_the_identification():
    healthy, fault = np.array([0.9, 0.1, 0.0]), np.array([0.1, 0.1, 0.8])
    decide = _decider([1, 21, 41], average_of=1, min_probability=0.5, fault_after_reset=True)
    assert decide(0.0, healthy, resets=3)[0] == 1
    assert decide(1.0, fault, resets=3) == (1, pytest.approx(0.9))  # no reset since healthy: the drift unnamed
    assert decide(2.0, np.array([0.4, 0.3, 0.3]), resets=3)[0] == 0  # undecided is no fault
    assert decide(3.0, fault, resets=3)[0] == 0
    assert decide(4.0, fault, resets=4)[0] == 41  # the identification detected the change
    assert decide(5.0, np.array([0.1, 0.8, 0.1]), resets=4)[0] == 21  # from fault to fault: no wait
    assert decide(6.0, healthy, resets=4)[0] == 1  # turned healthy again (at count 4) ...
    assert decide(7.0, fault, resets=4)[0] == 1  # ... so the next fault waits for count 5
    assert decide(8.0, np.array([0.4, 0.3, 0.3]), resets=5)[0] == 0  # a reset, then a young model ...
    assert decide(9.0, healthy, resets=5)[0] == 1  # ... read as healthy: the reset is spent
    assert decide(10.0, fault, resets=5)[0] == 1
    start = _decider([1, 21, 41], average_of=1, min_probability=0.5, fault_after_reset=True)
    assert start(0.0, fault, resets=0)[0] == 41  # a plant faulty from the start: no healthy named yet


def test_the_replay_decides_row_by_row_as_the_votes_do():
    probabilities = np.array([[0.2, 0.7, 0.1], [0.6, 0.3, 0.1], [0.9, 0.1, 0.0]])
    times, resets = np.arange(3.0), np.zeros(3)
    assert replay(probabilities, [1, 21, 61], [Rule(2, 0.55)], times, resets)[0].tolist() == [21, 0, 1]
    assert replay(probabilities, [1, 21, 61], [Rule(1, 0.65)], times, resets)[0].tolist() == [21, 0, 1]
    reset = np.array([0, 1, 1])
    assert replay(probabilities, [1, 21, 61], [Rule(1, 0.65, settle=1.0)], times, reset)[0].tolist() == [21, 0, 1]
    assert replay(probabilities, [1, 21, 61], [Rule(1, 0.65, settle=1.5)], times, reset)[0].tolist() == [21, 0, 0]
    rules = [Rule(1, 0.65, settle=1.5), Rule(2, 0.55), Rule(1, 0.65, settle=1.0)]  # two averages, in order
    assert [n.tolist() for n in replay(probabilities, [1, 21, 61], rules, times, reset)] == [[21, 0, 0], [21, 0, 1],
                                                                                            [21, 0, 1]]
    healthy_then_21 = np.array([[0.9, 0.1, 0.0], [0.2, 0.8, 0.0], [0.2, 0.8, 0.0], [0.2, 0.8, 0.0]])
    waits = Rule(1, 0.5, fault_after_reset=True)
    assert replay(healthy_then_21, [1, 21, 61], [waits], np.arange(4.0), np.array([0, 0, 1, 1]))[0].tolist() == \
        [1, 1, 21, 21]  # 21 named at the reset, not before


def test_the_replay_skips_a_model_of_non_finite_features_as_the_slave_does():
    probabilities = probabilities_of(_Forest(), np.array([[np.nan, 0], [0.8, 0], [0.5, np.inf], [0.3, 0], [0.9, 0]]))
    assert np.isnan(probabilities[[0, 2]]).all() and probabilities[1].tolist() == pytest.approx([0.2, 0.8])
    assert np.isnan(probabilities_of(_Forest(), np.full((2, 2), np.nan))).all()  # no row for the forest at all
    # the last 2 at 50 %: nothing yet, 21, 21 held (the skipped row casts no vote), 21 ((0.8 + 0.3) / 2), 21
    times, resets = np.arange(5.0), np.zeros(5)
    assert replay(probabilities, [1, 21], [Rule(2, 0.5)], times, resets)[0].tolist() == [0, 21, 21, 21, 21]
    assert replay(probabilities, [1, 21], [Rule(1, 0.5)], times, resets)[0].tolist() == [0, 21, 21, 1, 21]


def test_a_run_is_judged_by_its_first_right_naming_and_its_wrong_seconds():
    times = np.arange(10.0)
    truth = np.array([1, 1, 1, 21, 21, 21, 21, 21, 21, 21])  # the fault from t = 3
    named = np.array([1, 61, 1, 0, 61, 21, 21, 61, 21, 21])
    assert judge(times, truth, named) == {"fault": 21, "named_after": 2.0, "wrong_before": 1, "wrong_after": 1,
                                          "held": 0.8, "false_alarm": 1}  # named at 4 of the 5 s from t = 5
    never = judge(times, truth, np.where(named == 21, 0, named))
    assert never["named_after"] == np.inf and never["wrong_before"] == 2 and never["wrong_after"] == 0
    assert never["held"] == 0.0
    healthy = judge(times, np.ones(10, dtype=int), np.array([0, 1, 1, 41, 41, 1, 0, 1, 1, 1]))
    assert healthy["fault"] is None and np.isnan(healthy["named_after"]) and np.isnan(healthy["held"])
    assert healthy["false_alarm"] == 2


def _row(rule, seed, fault, named_after, wrong=0, false_alarm=0, held=1.0):
    return {"classes": "replay", "average_of": rule[0], "min_probability": rule[1],
            "settle": rule[2] if len(rule) > 2 else 0.0, "fault_after_reset": len(rule) > 3 and rule[3],
            "seed": seed, "fault": fault,
            "named_after": named_after, "wrong_before": wrong, "wrong_after": 0, "false_alarm": false_alarm,
            "held": held if fault else np.nan}


def test_the_rule_is_chosen_on_the_tuning_seeds_without_false_alarm_then_by_namings_holding_wrong_time():
    fast, slow, careful = (1, 0.4), (10, 0.7), (5, 0.55)
    rows = [_row(fast, 6, 21, 10.0), _row(fast, 7, None, np.nan, false_alarm=3),  # names soonest, false alarm
            _row(slow, 6, 21, 90.0), _row(slow, 7, None, np.nan),  # no alarm, misses the 60 s
            _row(careful, 6, 21, 50.0, wrong=4), _row(careful, 7, None, np.nan),  # no alarm, within 60 s
            _row(slow, 1, 21, 5.0), _row(careful, 1, 21, 500.0)]  # reported seeds: never choose
    assert ranking(pd.DataFrame(rows))[0] == Rule(5, 0.55)
    rows.append(_row((7, 0.5), 6, 21, 55.0, wrong=1))  # as many within 60 s, less wrong time
    rows.append(_row((7, 0.5), 7, None, np.nan))
    assert ranking(pd.DataFrame(rows))[0] == Rule(7, 0.5)
    rows.append(_row((3, 0.6), 6, 21, 40.0, held=0.85))  # no wrong time, but the named fault flickers
    rows.append(_row((3, 0.6), 7, None, np.nan))
    assert ranking(pd.DataFrame(rows))[0] == Rule(7, 0.5)
    rows.append(_row((3, 0.6), 8, 61, 40.0, held=1.0))  # held 92.5 % on average
    assert ranking(pd.DataFrame(rows))[0] == Rule(3, 0.6)
    for variant in ((3, 0.6, 15.0), (3, 0.6, 0.0, True), (3, 0.6, 5.0)):  # the same figures: the shortest
        rows += [_row(variant, 6, 21, 40.0, held=0.85), _row(variant, 7, None, np.nan),  # settling, no waiting
                 _row(variant, 8, 61, 40.0, held=1.0)]  # for a reset, is the first among equals
    assert ranking(pd.DataFrame(rows))[0] == Rule(3, 0.6)
    rows.append(_row((2, 0.9, 10.0), 6, 21, 30.0))  # with settling, its worst naming the soonest: chosen
    rows.append(_row((2, 0.9, 10.0), 8, 61, 30.0))
    assert ranking(pd.DataFrame(rows))[0] == Rule(2, 0.9, 10.0)


class _Forest:
    """Stands in for the saved forest: the probabilities of classes 1 and 21 are the runs' feature `p21`."""

    classes_ = np.array([1, 21])

    def predict_proba(self, features):
        if not len(features):
            raise ValueError("0 sample(s)")  # as scikit-learn refuses
        return np.column_stack([1 - features[:, 0], features[:, 0]])


class _Definition:
    def matrix(self, run):
        return run[["p21"]].to_numpy()


def _recorded_run(point, seed, p21, slave):
    return pd.DataFrame({"campaign": "armature-wear", "point": point, "seed": seed, "time": 118.0 + np.arange(6),
                         "fault.class": [1, 1, 1, 21, 21, 21], "p21": p21, "diagnosis.class": slave,
                         "identification.resets": [0, 0, 0, 0, 1, 1]})


def test_the_scan_judges_every_rule_and_the_slaves_own_classes_and_measures_their_agreement():
    run = _recorded_run(0, 6, [0.9, 0.0, 0.2, 0.6, 0.8, 0.8], [0, 0, 1, 0, 21, 21])
    table, agreement = scan(run, _Forest(), _Definition(), after=120.0, slave_rule=Rule(2, 0.55))
    slave = table[table["classes"] == "slave"].iloc[0]  # from 120 s: [1, 0, 21, 21] against truth [1, 21, 21, 21]
    assert (slave["named_after"], slave["wrong_before"], slave["held"]) == (1.0, 0, 1.0)
    one = table[(table["classes"] == "replay") & (table["average_of"] == 1) & (table["min_probability"] == 0.55)]
    one = one[~one["fault_after_reset"]]
    assert one["named_after"].tolist() == [0.0] * 4  # 0.6 >= 0.55 names 21 at once, with any settling
    assert agreement == 0.75  # the replay of the last 2 at 55 %: 1, 1 (21 holds (0.2 + 0.6) / 2), 21, 21
    assert one["settle"].tolist() == [0.0, 5.0, 10.0, 15.0] and one["held"].tolist() == [1.0] + [1 / 3] * 3
    # the reset at 122 s: undecided from there on, the last 2 s of the 3 s from the naming
    with pytest.raises(CosimError, match="record no 'identification.resets'"):
        scan(run.drop(columns="identification.resets"), _Forest(), _Definition(), after=120.0, slave_rule=Rule(2, 0.55))
    with pytest.raises(CosimError, match="not recorded every second"):
        scan(run.drop(index=3), _Forest(), _Definition(), after=120.0, slave_rule=Rule(2, 0.55))


@pytest.mark.parametrize("option", [["--closed-loop"], ["--train", "x.toml"], ["--test", "x.toml"], ["--from-tables"]])
def test_online_takes_no_training_or_test_campaigns(capsys, option):
    assert cli.main(["diagnose", "--online", *option]) == 2
    assert capsys.readouterr().err.strip() == f"error: --online: cannot be combined with {option[0]}"

"""The online diagnosis's decision (cosim/diagnosis/votes.py) and the replay that chooses its rule
(cosim/studies/online_diagnosis.py), by hand."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from cosim import cli
from cosim.diagnosis.votes import VoteAverage
from cosim.errors import CosimError
from cosim.studies.online_diagnosis import Rule, choose, judge, probabilities_of, replay, scan


def test_the_votes_average_the_last_classifications_and_name_a_class_from_its_share():
    votes = VoteAverage([1, 21, 61], average_of=2, min_probability=0.55)
    assert votes.decide(np.array([0.2, 0.7, 0.1])) == (21, pytest.approx(0.7))
    assert votes.decide(np.array([0.6, 0.3, 0.1])) == (0, pytest.approx(0.5))  # 21 holds 0.5 < 0.55: undecided
    assert votes.decide(np.array([0.9, 0.1, 0.0])) == (1, pytest.approx(0.75))  # the first one has left the window
    exactly = VoteAverage([1, 21], average_of=1, min_probability=0.5)
    assert exactly.decide(np.array([0.5, 0.5])) == (1, 0.5)  # a share of exactly the threshold names (the first)


def test_the_replay_decides_row_by_row_as_the_votes_do():
    probabilities = np.array([[0.2, 0.7, 0.1], [0.6, 0.3, 0.1], [0.9, 0.1, 0.0]])
    assert replay(probabilities, [1, 21, 61], Rule(2, 0.55)).tolist() == [21, 0, 1]
    assert replay(probabilities, [1, 21, 61], Rule(1, 0.65)).tolist() == [21, 0, 1]


def test_the_replay_skips_a_model_of_non_finite_features_as_the_slave_does():
    probabilities = probabilities_of(_Forest(), np.array([[np.nan, 0], [0.8, 0], [0.5, np.inf], [0.3, 0], [0.9, 0]]))
    assert np.isnan(probabilities[[0, 2]]).all() and probabilities[1].tolist() == pytest.approx([0.2, 0.8])
    assert np.isnan(probabilities_of(_Forest(), np.full((2, 2), np.nan))).all()  # no row for the forest at all
    # the last 2 at 50 %: nothing yet, 21, 21 held (the skipped row casts no vote), 21 ((0.8 + 0.3) / 2), 21
    assert replay(probabilities, [1, 21], Rule(2, 0.5)).tolist() == [0, 21, 21, 21, 21]
    assert replay(probabilities, [1, 21], Rule(1, 0.5)).tolist() == [0, 21, 21, 1, 21]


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
    return {"classes": "replay", "average_of": rule[0], "min_probability": rule[1], "seed": seed, "fault": fault,
            "named_after": named_after, "wrong_before": wrong, "wrong_after": 0, "false_alarm": false_alarm,
            "held": held if fault else np.nan}


def test_the_rule_is_chosen_on_the_tuning_seeds_without_false_alarm_then_by_namings_holding_wrong_time():
    fast, slow, careful = (1, 0.4), (10, 0.7), (5, 0.55)
    rows = [_row(fast, 6, 21, 10.0), _row(fast, 7, None, np.nan, false_alarm=3),  # names soonest, false alarm
            _row(slow, 6, 21, 90.0), _row(slow, 7, None, np.nan),  # no alarm, misses the 60 s
            _row(careful, 6, 21, 50.0, wrong=4), _row(careful, 7, None, np.nan),  # no alarm, within 60 s
            _row(slow, 1, 21, 5.0), _row(careful, 1, 21, 500.0)]  # reported seeds: never choose
    assert choose(pd.DataFrame(rows)) == Rule(5, 0.55)
    rows.append(_row((7, 0.5), 6, 21, 55.0, wrong=1))  # as many within 60 s, less wrong time
    rows.append(_row((7, 0.5), 7, None, np.nan))
    assert choose(pd.DataFrame(rows)) == Rule(7, 0.5)
    rows.append(_row((3, 0.6), 6, 21, 40.0, held=0.85))  # no wrong time, but the named fault flickers
    rows.append(_row((3, 0.6), 7, None, np.nan))
    assert choose(pd.DataFrame(rows)) == Rule(7, 0.5)
    rows.append(_row((3, 0.6), 8, 61, 40.0, held=1.0))  # held 92.5 % on average
    assert choose(pd.DataFrame(rows)) == Rule(3, 0.6)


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
                         "fault.class": [1, 1, 1, 21, 21, 21], "p21": p21, "diagnosis.class": slave})


def test_the_scan_judges_every_rule_and_the_slaves_own_classes_and_measures_their_agreement():
    run = _recorded_run(0, 6, [0.9, 0.0, 0.2, 0.6, 0.8, 0.8], [0, 0, 1, 0, 21, 21])
    table, agreement = scan(run, _Forest(), _Definition(), after=120.0, slave_rule=Rule(2, 0.55))
    slave = table[table["classes"] == "slave"].iloc[0]  # from 120 s: [1, 0, 21, 21] against truth [1, 21, 21, 21]
    assert (slave["named_after"], slave["wrong_before"], slave["held"]) == (1.0, 0, 1.0)
    one = table[(table["classes"] == "replay") & (table["average_of"] == 1) & (table["min_probability"] == 0.55)]
    assert one["named_after"].item() == 0.0  # 0.6 >= 0.55 names 21 at once
    assert agreement == 0.75  # the replay of the last 2 at 55 %: 1, 1 (21 holds (0.2 + 0.6) / 2), 21, 21
    with pytest.raises(CosimError, match="not recorded every second"):
        scan(run.drop(index=3), _Forest(), _Definition(), after=120.0, slave_rule=Rule(2, 0.55))


@pytest.mark.parametrize("option", [["--closed-loop"], ["--train", "x.toml"], ["--test", "x.toml"], ["--from-tables"]])
def test_online_takes_no_training_or_test_campaigns(capsys, option):
    assert cli.main(["diagnose", "--online", *option]) == 2
    assert capsys.readouterr().err.strip() == f"error: --online: cannot be combined with {option[0]}"

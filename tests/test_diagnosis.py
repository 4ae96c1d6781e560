"""Diagnosis numerics (features, the rotated forest, the model file), the study's report and the online
diagnosis slave, on synthetic features whose answer is known."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from cosim.diagnosis.classifier import evaluate, forest, scan_trees
from cosim.diagnosis.features import FeatureDefinition
from cosim.diagnosis.model_file import load_model, save_model
from cosim.errors import CosimError
from cosim.faults.fmea import CLASSES
from cosim.slaves.diagnosis import FaultDiagnosis
from cosim.studies.diagnosis import train_and_judge

POLAR, POLYNOMIAL = FeatureDefinition(representation="polar"), FeatureDefinition(representation="polynomial")


def test_feature_definitions():
    assert POLAR.names[:2] == ["pole1_abs", "pole1_arg"] and POLAR.names[-1] == "gain" and len(POLAR.names) == 15
    assert POLYNOMIAL.names == ["a1", "a2", "a3", "a4", "b1", "b2", "b3", "b4", "gain"]
    assert POLAR.fingerprint != POLYNOMIAL.fingerprint
    assert FeatureDefinition.from_dict(json.loads(json.dumps(POLAR.as_dict()))) == POLAR
    with pytest.raises(ValueError, match="representation"):
        FeatureDefinition(representation="cartesian")


def diagonal_classes(n: int, seed: int, classes=(1, 21, 61)):
    """Classes that differ along a diagonal: x0 spreads widely, x1 follows it, offset by the class."""
    rng = np.random.default_rng(seed)
    labels = np.repeat(classes, n)
    x0 = rng.uniform(-5, 5, len(labels))
    x1 = x0 + 0.6 * np.searchsorted(classes, labels) + 0.1 * rng.standard_normal(len(labels))
    noise = rng.standard_normal((len(labels), 3))
    return np.column_stack([x0, x1, noise]), labels


def test_the_discriminant_rotation_lets_the_forest_cut_diagonal_classes():
    x, y = diagonal_classes(60, 1)
    x_test, y_test = diagonal_classes(60, 2)
    rotated = evaluate(forest(20).fit(x, y), x_test, y_test, (1, 21, 61))
    plain = evaluate(forest(20, rotation="none").fit(x, y), x_test, y_test, (1, 21, 61))
    both = evaluate(forest(20, rotation="both").fit(x, y), x_test, y_test, (1, 21, 61))
    assert rotated.accuracy > 0.97 and both.accuracy > 0.97 and plain.accuracy < rotated.accuracy - 0.05
    assert np.allclose(rotated.confusion.sum(axis=1), 1.0)


def test_tree_scan_keeps_runs_together_and_picks_a_scanned_count():
    x, y = diagonal_classes(40, 3)
    groups = np.arange(len(y)) // 2  # pairs of rows from one "run"
    scan = scan_trees(x, y, groups, counts=(1, 5, 20))
    assert list(scan.table["trees"]) == [1, 5, 20] and scan.best in (1, 5, 20)
    assert scan.table["accuracy"].between(0, 1).all()


def test_a_model_file_refuses_other_features(tmp_path):
    x, y = diagonal_classes(20, 4)
    x = np.column_stack([x, np.zeros((len(y), 4))])  # 9 columns, as the polynomial features
    paths = save_model(tmp_path / "m.joblib", forest(5).fit(x, y), POLYNOMIAL)
    model, definition, metadata = load_model(paths[0], POLYNOMIAL)
    assert definition == POLYNOMIAL and metadata["trees"] == 5 and "scikit-learn" in metadata["packages"]
    with pytest.raises(CosimError, match="trained on features"):
        load_model(paths[0], POLAR)
    side = json.loads(paths[1].read_text())
    side["features"]["na"] = 3  # edited by hand: the fingerprint no longer matches
    paths[1].write_text(json.dumps(side))
    with pytest.raises(CosimError, match="fingerprint"):
        load_model(paths[0])
    with pytest.raises(CosimError, match="side file"):
        load_model(tmp_path / "missing.joblib")
    side["features"]["na"] = 4
    side["packages"]["scikit-learn"] = "0.0"  # pickled by another scikit-learn: refused, with how to retrain
    paths[1].write_text(json.dumps(side))
    with pytest.raises(CosimError, match="trained with scikit-learn 0.0.*diagnose --from-tables"):
        load_model(paths[0])


def synthetic_campaign(points_per_class: int, seed: int) -> pd.DataFrame:
    """A campaign-like table: two rows per point; together the polynomial features separate the classes
    (each is the class's index plus noise), the polar ones are noise and the gain is barely informative."""
    rng = np.random.default_rng(seed)
    rows = []
    for point, label in enumerate(np.repeat(CLASSES, points_per_class)):
        signature = np.searchsorted(CLASSES, label)
        for time in (60.0, 90.0):
            row = {"point": point, "time": time, "status": "ok", "fault.class": label}
            row.update({f"identification.{n}": rng.standard_normal() for n in POLAR.names})
            row.update({f"identification.{n}": signature + 0.3 * rng.standard_normal()
                        for n in POLYNOMIAL.names[:-1]})
            row["identification.gain"] = signature + 3.0 * rng.standard_normal()
            rows.append(row)
    return pd.DataFrame(rows)


def test_the_study_chooses_by_cross_validation_and_writes_its_report(tmp_path):
    tests = {"nominal": synthetic_campaign(3, 2), "other": synthetic_campaign(2, 4)}
    study = train_and_judge(synthetic_campaign(6, 1), tests, tmp_path, tree_counts=(5, 50), forest_seeds=2)
    assert study.chosen.definition.representation == "polynomial" and len(study.candidates) == 6
    assert study.chosen.evaluation.accuracy == 1.0 and study.test_points == {"nominal": 33, "other": 22}
    names = {f.name for f in study.files}
    assert names == {"model.joblib", "model.json", "confusion-nominal.csv", "confusion-other.csv", "conditions.csv",
                     "seeds.csv", "tree_scan.csv", "confusion.png", "diagnosis.md"}
    confusion = pd.read_csv(tmp_path / "confusion-other.csv", index_col=0)
    assert np.allclose(confusion.sum(axis=1), 1.0) and list(confusion.index) == list(CLASSES)
    assert set(pd.read_csv(tmp_path / "tree_scan.csv")["trees"]) == {5, 50}
    seeds = pd.read_csv(tmp_path / "seeds.csv")
    assert list(seeds["seed"]) == [0, 1] and set(seeds["trees"]) <= {5, 50}
    conditions = pd.read_csv(tmp_path / "conditions.csv")
    assert list(conditions["condition"]) == ["nominal", "other"]
    assert np.allclose(conditions["seeds_mean"], seeds[["nominal", "other"]].mean())
    assert "| nominal: 220 V, 0.02 V ADC noise, severities 0.1-0.9 of the band | 33 | 66 | 100.00 % |" in \
        (tmp_path / "diagnosis.md").read_text()


def test_the_diagnosis_slave_classifies_from_its_feature_inputs(tmp_path):
    table = synthetic_campaign(6, 3)
    model = forest(10).fit(POLYNOMIAL.matrix(table), table["fault.class"])
    path = save_model(tmp_path / "m.joblib", model, POLYNOMIAL)[0]
    slave = FaultDiagnosis("diagnosis", model=str(path), every=1.0, after=2.0, average_of=3)
    assert slave.names(slave.variable("gain").causality) == POLYNOMIAL.names
    slave.setup(0.0, 10.0, {})
    slave.start()
    write, read = slave.writer(POLYNOMIAL.names), slave.reader(["class", "probability"])
    signature = np.searchsorted(CLASSES, 41)
    write(np.full(9, float(signature)))
    outputs = []
    for k in range(400):
        slave.do_step(k * 0.01, 0.01)
        outputs.append(read().copy())
    assert outputs[150][0] == 0  # before `after`, no diagnosis
    label, probability = outputs[-1]
    assert label == 41 and 0.5 < probability <= 1.0

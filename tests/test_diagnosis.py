"""Diagnosis numerics (features, the rotated forest, the model file), the study's report and the online
diagnosis slave, on synthetic features whose answer is known."""

from __future__ import annotations

import hashlib
import json
import warnings

import joblib
import numpy as np
import pandas as pd
import pytest
from sklearn.linear_model import LogisticRegression

from cosim.diagnosis.classifier import ROTATIONS, TREE_COUNTS, evaluate, forest, scan_trees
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
    with pytest.raises(CosimError, match="trained on polynomial features"):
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
    assert study.chosen.definition.representation == "polynomial" and len(study.candidates) == 9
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


def test_the_diagnosis_slave_is_undecided_for_its_settling_after_the_identification_resets(tmp_path):
    table = synthetic_campaign(6, 3)
    path = save_model(tmp_path / "m.joblib", forest(10).fit(POLYNOMIAL.matrix(table), table["fault.class"]),
                      POLYNOMIAL)[0]
    assert "resets" not in FaultDiagnosis("diagnosis", model=str(path)).variables  # no settling, nothing to read
    assert "resets" in FaultDiagnosis("diagnosis", model=str(path), fault_after_reset=True).variables
    slave = FaultDiagnosis("diagnosis", model=str(path), every=1.0, after=1.0, average_of=3, settle=2.5)
    slave.setup(0.0, 10.0, {})
    slave.start()
    features, reset, read = slave.writer(POLYNOMIAL.names), slave.writer(["resets"]), slave.reader(["class"])
    features(np.full(9, float(np.searchsorted(CLASSES, 41))))
    named = {}
    for k in range(800):
        if k == 400:  # the identification restarted its model at 4 s, on another plant
            reset(np.array([1.0]))
            features(np.full(9, float(np.searchsorted(CLASSES, 21))))
        slave.do_step(k * 0.01, 0.01)
        named[round((k + 1) * 0.01, 2)] = read()[0]
    # the first vote after the settling names 21: the three votes for 41 were cleared, not averaged with it
    assert named[1.0] == named[4.0] == 41 and named[5.0] == named[7.0] == 0 and named[8.0] == 21
    assert slave.summary().endswith("named 41 at 1 s, 0 at 5 s, 21 at 8 s")


def test_the_diagnosis_slave_says_nothing_of_a_model_of_no_gain_under_relative_features(tmp_path):
    relative = FeatureDefinition(representation="relative")
    table = synthetic_campaign(6, 3)
    path = save_model(tmp_path / "m.joblib", forest(10).fit(relative.matrix(table), table["fault.class"]),
                      relative)[0]
    slave = FaultDiagnosis("diagnosis", model=str(path), every=1.0, after=0.0)
    slave.setup(0.0, 10.0, {})
    slave.start()
    slave.writer(relative.names)(np.r_[np.ones(8), 0.0])  # B / gain is infinite
    for k in range(300):
        slave.do_step(k * 0.01, 0.01)
    assert slave.reader(["class"])()[0] == 0 and slave.summary().startswith("no diagnosis")


def test_feature_names_of_other_orders():
    """na poles and nb - 1 zeros (B of nb coefficients has nb - 1 roots) as magnitude and angle, in order."""
    assert FeatureDefinition(na=2, nb=3).names == ["pole1_abs", "pole1_arg", "pole2_abs", "pole2_arg",
                                                   "zero1_abs", "zero1_arg", "zero2_abs", "zero2_arg", "gain"]
    assert FeatureDefinition(na=1, nb=1, gain=False).names == ["pole1_abs", "pole1_arg"]
    assert FeatureDefinition(na=2, nb=3, representation="polynomial", gain=False).names == ["a1", "a2", "b1", "b2",
                                                                                              "b3"]


def test_a_definition_is_saved_with_its_names_and_fingerprinted():
    definition = FeatureDefinition(na=2, nb=1, representation="polynomial", gain=False)
    data = definition.as_dict()
    assert data == {"na": 2, "nb": 1, "representation": "polynomial", "gain": False, "names": ["a1", "a2", "b1"]}
    assert definition.fingerprint == hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]
    assert FeatureDefinition.from_dict({"na": "2", "nb": 1.0, "representation": "polynomial", "gain": 0}) == \
        definition
    assert len({FeatureDefinition(na=n).fingerprint for n in (3, 4)} | {FeatureDefinition(gain=False).fingerprint}) == 3


def test_an_unknown_representation_is_named_with_the_known_ones():
    with pytest.raises(ValueError, match=r"^a representation is one of polar, polynomial, relative, not 'cartesian'$"):
        FeatureDefinition(representation="cartesian")


def test_the_relative_features_divide_b_by_the_gain_of_the_same_row():
    relative = FeatureDefinition(na=1, nb=2, representation="relative")
    assert relative.names == FeatureDefinition(na=1, nb=2, representation="polynomial").names
    table = pd.DataFrame({"identification.a1": [0.5, 5.0], "identification.b1": [1.0, 10.0],
                          "identification.b2": [2.0, 20.0], "identification.gain": [4.0, 40.0]})
    assert relative.matrix(table).tolist() == [[0.5, 0.25, 0.5, 4.0], [5.0, 0.25, 0.5, 40.0]]
    row = np.array([1, 2, 4, 8])  # integers, one row, as a slave has
    assert relative.vectors(row).tolist() == [[1.0, 0.25, 0.5, 8.0]] and row.tolist() == [1, 2, 4, 8]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a zero gain is no warning: a non-finite feature the caller skips
        assert not np.isfinite(relative.vectors([0.5, 1.0, 0.0, 0.0])[0, 1:3]).any()
    with pytest.raises(ValueError, match=r"^a row of 3 values for the 4 features \['a1', 'b1', 'b2', 'gain'\]$"):
        relative.vectors([0.5, 1.0, 2.0])
    assert relative.fingerprint != FeatureDefinition(na=1, nb=2, representation="polynomial").fingerprint
    with pytest.raises(ValueError, match="^the relative representation divides B by the gain, so it needs the gain$"):
        FeatureDefinition(representation="relative", gain=False)


def test_the_feature_matrix_takes_the_named_columns_in_order():
    definition = FeatureDefinition(na=1, nb=2, representation="polynomial")
    table = pd.DataFrame({"identification.gain": [3.0, 30.0], "identification.b2": [2.0, 20.0],
                          "identification.a1": [0.5, 5.0], "identification.b1": [1.0, 10.0], "other": [9, 9]})
    assert definition.matrix(table).tolist() == [[0.5, 1.0, 2.0, 3.0], [5.0, 10.0, 20.0, 30.0]]
    renamed = table.rename(columns=lambda c: c.replace("identification.", "id/"))
    assert definition.matrix(renamed, prefix="id/").tolist() == [[0.5, 1.0, 2.0, 3.0], [5.0, 10.0, 20.0, 30.0]]
    whole = pd.DataFrame({f"identification.{n}": [1, 2] for n in definition.names})  # integer columns
    assert definition.matrix(whole).dtype == float
    with pytest.raises(KeyError, match=r"^'the table has no column identification\.b1'$"):
        definition.matrix(table.drop(columns=["identification.b1", "identification.b2"]))


def test_the_forest_pipelines_per_rotation():
    assert [name for name, _ in forest(3, rotation="none").steps] == ["scale", "forest"]
    assert [name for name, _ in forest(3).steps] == ["scale", "rotate", "forest"]
    both = forest(7, seed=4, rotation="both")
    assert [name for name, _ in both.named_steps["rotate"].transformer_list] == ["features", "directions"]
    assert both[-1].n_estimators == 7 and both[-1].random_state == 4 and both[-1].n_jobs == 1
    assert TREE_COUNTS == (1, 2, 5, 10, 20, 50, 100, 200) and ROTATIONS == ("none", "discriminant", "both")


def test_the_scan_takes_the_fewest_trees_among_equal_accuracies():
    y = np.repeat((1, 21, 61), 20)
    x = (30.0 * np.searchsorted((1, 21, 61), y) + np.random.default_rng(5).standard_normal(len(y)))[:, None]
    scan = scan_trees(x, y, np.arange(len(y)) % 20, counts=(5, 2, 20), folds=3)  # a row of each class a group
    assert scan.table["accuracy"].tolist() == [1.0, 1.0, 1.0] and scan.table["spread"].tolist() == [0.0] * 3
    assert scan.best == 5


def test_the_confusion_matrix_by_hand():
    class Fixed:
        def predict(self, features):
            return np.array([1, 1, 21, 21, 21, 1])

    result = evaluate(Fixed(), np.zeros((6, 1)), np.array([1, 1, 1, 21, 21, 61]), (1, 21, 61))
    assert result.accuracy == pytest.approx(4 / 6) and result.samples == 6
    assert result.confusion.values.tolist() == [[2 / 3, 1 / 3, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]
    assert result.confusion.index.name == "true" and result.confusion.columns.name == "predicted"


def test_a_model_file_names_what_is_wrong_with_it(tmp_path):
    x, y = diagonal_classes(10, 6)
    model = forest(3).fit(np.column_stack([x, np.zeros((len(y), 4))]), y)
    path, side = save_model(tmp_path / "sub" / "m.joblib", model, POLYNOMIAL, extra={"study": "unit"})
    metadata = json.loads(side.read_text())
    assert side == tmp_path / "sub" / "m.json" and metadata["classes"] == [1, 21, 61] and metadata["study"] == "unit"
    assert set(metadata["packages"]) == {"cosim", "scikit-learn", "numpy", "scipy", "joblib"}
    assert metadata["fingerprint"] == POLYNOMIAL.fingerprint and metadata["features"] == POLYNOMIAL.as_dict()
    with pytest.raises(CosimError) as refused:
        load_model(path, POLAR)
    assert str(refused.value) == (f"diagnosis model {path} was trained on polynomial features {POLYNOMIAL.names}, "
                                  f"not on polar features {POLAR.names}; train it again for these features")
    joblib.dump(LogisticRegression(), path)
    with pytest.raises(CosimError, match=r"m\.joblib holds a LogisticRegression, not a diagnosis forest$"):
        load_model(path)
    path.write_bytes(b"")
    with pytest.raises(CosimError, match=r"^cannot load the diagnosis model .*m\.joblib: "):
        load_model(path)
    side.write_text(json.dumps({**metadata, "fingerprint": "0" * 16}))
    with pytest.raises(CosimError, match=r"m\.json: the feature definition does not match its fingerprint$"):
        load_model(path)
    side.write_text("{}")
    with pytest.raises(CosimError, match=r"^cannot read the diagnosis model's side file .*m\.json: 'features'$"):
        load_model(path)


def test_the_closed_loop_training_data_is_made_as_the_lifetime_loop_makes_it():
    """The closed-loop forest applies to the lifetime's identified model only if its training runs are that
    loop: the same cycle, plant, signal chain, FLC and identification, and the same connections among them."""
    import tomllib
    from pathlib import Path

    scenarios = Path(__file__).resolve().parents[1] / "scenarios"
    data, lifetime = (tomllib.loads((scenarios / f"{n}.toml").read_text())
                      for n in ("closed-loop-fault-data", "lifetime"))
    loop = ("reference", "plant", "adc", "flc", "dac", "identification")
    for name in loop:
        assert data["slaves"][name] == lifetime["slaves"][name], name
    inside = lambda scenario: sorted((c["from"], c["to"]) for c in scenario["connections"]  # noqa: E731
                                     if c["from"].split(".")[0] in loop and c["to"].split(".")[0] in loop)
    assert inside(data) == inside(lifetime)
    diagnosis = lifetime["slaves"]["diagnosis"]["parameters"]
    assert diagnosis["model"] == "../results/diagnosis-closed-loop/model.joblib"
    _, definition, _ = load_model(scenarios / diagnosis["model"])
    assert (definition.na, definition.nb) == (lifetime["slaves"]["identification"]["parameters"]["na"],
                                              lifetime["slaves"]["identification"]["parameters"]["nb"])
    assert sorted((c["from"], c["to"]) for c in lifetime["connections"] if c["to"].startswith("diagnosis.")) == \
        sorted((f"identification.{n}", f"diagnosis.{n}") for n in definition.names)
    assert {"from": "diagnosis.class", "to": "prognostics.class"} in lifetime["connections"]


def test_a_setting_is_open_or_closed_loop_and_reads_its_identifications_orders(tmp_path):
    from cosim.studies.diagnosis import SETTINGS, diagnose

    with pytest.raises(CosimError, match="^a diagnosis setting is one of open-loop, closed-loop, not 'closed'$"):
        diagnose(tmp_path, "closed")
    assert (SETTINGS["open-loop"].na, SETTINGS["closed-loop"].na) == (4, 3)
    assert all(path.is_file() for setting in SETTINGS.values() for path in setting.training + setting.tests)

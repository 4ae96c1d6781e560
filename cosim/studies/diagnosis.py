"""The diagnosis study (paper section 2.4, Table 4): fault data from two campaigns, a random forest trained
on one and judged on the other.

The training campaign and the test campaign simulate every class of Table 5 at severities within its band,
brush positions and ADC noise seeds, each drawn by its own campaign seed, so the test set holds plants the
forest never saw. Each co-simulation identifies the ARX model online; the rows a campaign collects (the
identification's outputs at a few times) are the samples, labelled with the fault injector's true class.
The tree count is chosen by cross-validation on the training set alone (folds keep each run's rows
together); the chosen forest is then trained on all of it, judged on the test set (accuracy and the
row-normalized confusion matrix, like Table 4), and saved with its feature definition.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from sklearn.pipeline import Pipeline  # noqa: E402

from cosim.campaign import run_campaign  # noqa: E402
from cosim.diagnosis.classifier import (ROTATIONS, TREE_COUNTS, Evaluation, TreeScan, evaluate, forest,  # noqa: E402
                                        scan_trees)
from cosim.diagnosis.features import REPRESENTATIONS, FeatureDefinition  # noqa: E402
from cosim.diagnosis.model_file import save_model  # noqa: E402
from cosim.errors import CosimError  # noqa: E402
from cosim.faults.fmea import CLASSES  # noqa: E402

CAMPAIGNS = Path(__file__).resolve().parents[2] / "scenarios" / "campaigns"
LABEL = "fault.class"  # the fault injector's true class, recorded with the features
GROUP = "point"  # the campaign's point index: rows of one co-simulation


@dataclass
class Candidate:
    """One feature representation with one rotation: its tree scan, and its forest judged on the test set."""

    definition: FeatureDefinition
    rotation: str
    scan: TreeScan
    model: Pipeline
    evaluation: Evaluation

    @property
    def cross_validated(self) -> float:
        return float(self.scan.table["accuracy"].max())


@dataclass
class DiagnosisStudy:
    candidates: list[Candidate]
    chosen: Candidate  # the best cross-validated on the training set; the test set never chooses
    train_samples: int
    train_points: int
    test_points: int
    files: list[Path] = field(default_factory=list)


def _samples(table: pd.DataFrame, definition: FeatureDefinition, what: str):
    ok = table[table["status"] == "ok"] if "status" in table.columns else table
    if ok.empty:
        raise CosimError(f"the {what} campaign has no finished point to learn from")
    try:
        features = definition.matrix(ok)
    except KeyError as error:
        raise CosimError(f"the {what} campaign did not collect the features: {error.args[0]}") from None
    return features, ok[LABEL].to_numpy(dtype=int), ok[GROUP].to_numpy()


def _candidate(train: pd.DataFrame, test: pd.DataFrame, definition: FeatureDefinition, rotation: str,
               seed: int, tree_counts: tuple[int, ...]) -> Candidate:
    x_train, y_train, groups = _samples(train, definition, "training")
    x_test, y_test, _ = _samples(test, definition, "test")
    scan = scan_trees(x_train, y_train, groups, tree_counts, seed=seed, rotation=rotation)
    model = forest(scan.best, seed, rotation).fit(x_train, y_train)
    return Candidate(definition, rotation, scan, model, evaluate(model, x_test, y_test, CLASSES))


def train_and_judge(train: pd.DataFrame, test: pd.DataFrame, out_dir: str | Path, na: int = 4, nb: int = 4,
                    seed: int = 0, tree_counts: tuple[int, ...] = TREE_COUNTS) -> DiagnosisStudy:
    """Per feature representation and rotation: scan tree counts, train, judge on the test campaign; save the
    model the training set's cross-validation prefers, and write the report into `out_dir`."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    candidates = [_candidate(train, test, FeatureDefinition(na, nb, representation), rotation, seed, tree_counts)
                  for representation in REPRESENTATIONS for rotation in ROTATIONS]
    chosen = max(candidates, key=lambda c: c.cross_validated)  # the first among equals
    _, y_train, groups = _samples(train, chosen.definition, "training")
    _, _, test_groups = _samples(test, chosen.definition, "test")
    study = DiagnosisStudy(candidates, chosen, len(y_train), len(set(groups)), len(set(test_groups)))
    study.files += save_model(out_dir / "model.joblib", chosen.model, chosen.definition,
                              {"rotation": chosen.rotation, "test_accuracy": chosen.evaluation.accuracy,
                               "train_samples": len(y_train)})
    study.files += _write_report(study, out_dir)
    return study


def diagnose(out_dir: str | Path, train_campaign: str | Path = CAMPAIGNS / "diagnosis-train.toml",
             test_campaign: str | Path = CAMPAIGNS / "diagnosis-test.toml", workers: int | None = None,
             scheduler=None, progress: bool = True) -> DiagnosisStudy:
    """Run (or resume) both campaigns into `out_dir`/train and /test, then train and judge the forest."""
    out_dir = Path(out_dir)
    tables = []
    for campaign, folder in ((train_campaign, "train"), (test_campaign, "test")):
        result = run_campaign(campaign, out_dir / folder, workers, scheduler, progress)
        if result.failed:
            raise CosimError(f"{result.failed} points of the {folder} campaign failed; see {result.csv_path}")
        tables.append(result.table)
    return train_and_judge(*tables, out_dir)


def _write_report(study: DiagnosisStudy, out_dir: Path) -> list[Path]:
    chosen = study.chosen
    confusion_csv = out_dir / "confusion.csv"
    chosen.evaluation.confusion.round(4).to_csv(confusion_csv)
    scan_csv = out_dir / "tree_scan.csv"
    pd.concat([c.scan.table.assign(representation=c.definition.representation, rotation=c.rotation)
               for c in study.candidates]
              ).to_csv(scan_csv, index=False, float_format="%.4f")
    png = _heat_map(chosen.evaluation, out_dir / "confusion.png")
    md = out_dir / "diagnosis.md"
    md.write_text(_markdown(study))
    return [confusion_csv, scan_csv, png, md]


def _heat_map(evaluation: Evaluation, path: Path) -> Path:
    matrix = evaluation.confusion.to_numpy()
    labels = [str(c) for c in evaluation.confusion.index]
    figure, axes = plt.subplots(figsize=(7.5, 6.5))
    image = axes.imshow(matrix, cmap="Blues", vmin=0, vmax=1)
    axes.set_xticks(range(len(labels)), labels)
    axes.set_yticks(range(len(labels)), labels)
    axes.set_xlabel("predicted class")
    axes.set_ylabel("true class")
    axes.set_title(f"Random forest on the test campaign: accuracy {100 * evaluation.accuracy:.2f} %")
    for (i, j), value in np.ndenumerate(matrix):
        if value > 0:
            axes.text(j, i, f"{value:.2f}", ha="center", va="center", fontsize=8,
                      color="white" if value > 0.5 else "black")
    figure.colorbar(image, ax=axes, fraction=0.046, label="share of the true class")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def _markdown(study: DiagnosisStudy) -> str:
    chosen = study.chosen
    evaluation = chosen.evaluation
    classes = list(evaluation.confusion.columns)
    lines = ["# Diagnosis: random forest on pole-zero patterns", "",
             "Written by `cosim diagnose`. Training: "
             f"{study.train_samples} samples from {study.train_points} co-simulations "
             f"(`scenarios/campaigns/diagnosis-train.toml`); test: {evaluation.samples} samples from "
             f"{study.test_points} other co-simulations (`diagnosis-test.toml`).", "",
             f"**Test accuracy: {100 * evaluation.accuracy:.2f} %** with {chosen.scan.best} trees, features "
             f"`{chosen.definition.representation}`, rotation `{chosen.rotation}` (the paper: 98.06 % with 20 "
             f"trees). The saved model "
             f"(`model.joblib`, fingerprint {chosen.definition.fingerprint}) takes "
             + ", ".join(f"`{n}`" for n in chosen.definition.names) + ".", "",
             "## Candidates", "",
             "Features `polar` are the sorted pole and zero magnitudes and angles, `polynomial` the coefficients "
             "of A and B (the same roots, unsorted); both with the gain. Rotation: the forest sees the "
             "standardized features (`none`), their discriminant directions (`discriminant`) or both. The "
             "candidate is chosen by cross-validation on the training set; the test set only judges.", "",
             "| features | rotation | best cross-validated accuracy | trees | test accuracy |",
             "| --- | --- | --- | --- | --- |"]
    lines += [f"| {c.definition.representation} | {c.rotation} | {100 * c.cross_validated:.2f} % | "
              f"{c.scan.best} | {100 * c.evaluation.accuracy:.2f} % |" for c in study.candidates]
    lines += ["", f"## Tree count ({chosen.definition.representation}, {chosen.rotation}; 5-fold cross-validation "
              "on the training "
              "set, folds keep each co-simulation's rows together)", "",
              "| trees | accuracy | spread |", "| --- | --- | --- |"]
    lines += [f"| {int(r.trees)} | {100 * r.accuracy:.2f} % | {100 * r.spread:.2f} % |"
              for r in chosen.scan.table.itertuples()]
    lines += ["", f"The best mean accuracy (the fewest trees among equals): {chosen.scan.best} trees.", "",
              "## Confusion matrix on the test set (rows: true class, each row sums to 1; like Table 4)", "",
              "| true \\ predicted | " + " | ".join(map(str, classes)) + " |",
              "| --- |" + " --- |" * len(classes)]
    for true, row in evaluation.confusion.iterrows():
        lines.append(f"| **{true}** | " + " | ".join("" if v == 0 else f"{v:.2f}" for v in row) + " |")
    return "\n".join(lines) + "\n"

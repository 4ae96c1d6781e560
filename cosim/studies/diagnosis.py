"""The diagnosis study (paper section 2.4, Table 4): fault data from campaigns, a random forest trained on
some and judged on the others, one test campaign per operating condition.

The training campaigns simulate every class of Table 5 at nominal conditions (`diagnosis-train.toml`) and
over the whole operating envelope (`diagnosis-train-envelope.toml`: the grid within -10 % .. +5 %, 1 to 2 LSB
of ADC noise, severities over the whole band); each test campaign holds plants the forest never saw, at one
condition (nominal, low and high grid, noisy ADC, either edge of the severity bands). Each co-simulation
identifies the ARX model online, its output scaled to the nominal grid by the measured grid voltage; the rows
a campaign collects (the identification's outputs at a few times) are the samples, labelled with the fault
injector's true class. The feature representation, the rotation and the tree count are chosen by
cross-validation on the training set alone (folds keep each run's rows together); the chosen forest is trained
on all of it, judged per condition (accuracy and the row-normalized confusion matrix, like Table 4) and saved
with its feature definition. As a forest is random, the choice and the accuracies are repeated over
FOREST_SEEDS seeds and reported as mean and spread; the saved model is seed 0's.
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

from cosim.campaign import load_campaign, run_campaign  # noqa: E402
from cosim.campaign.store import TEXT_COLUMNS  # noqa: E402
from cosim.diagnosis.classifier import (ROTATIONS, TREE_COUNTS, Evaluation, TreeScan, evaluate, forest,  # noqa: E402
                                        scan_trees)
from cosim.diagnosis.features import REPRESENTATIONS, FeatureDefinition  # noqa: E402
from cosim.diagnosis.model_file import save_model  # noqa: E402
from cosim.errors import CosimError  # noqa: E402
from cosim.faults.fmea import CLASSES  # noqa: E402

CAMPAIGNS = Path(__file__).resolve().parents[2] / "scenarios" / "campaigns"
CONDITIONS = {"nominal": "220 V, 0.02 V ADC noise, severities 0.1-0.9 of the band",
              "low-grid": "grid 198 V (-10 %)", "high-grid": "grid 231 V (+5 %)",
              "noisy-adc": "ADC noise 0.04 V (2 LSB)", "band-low": "severities 0-0.1 of the band",
              "band-high": "severities 0.9-1.0 of the band",
              "closed-loop": "the lifetime's cycle under the adaptive FLC, 220 / 198 V, severities 0.1-0.9"}


@dataclass(frozen=True)
class Setting:
    """Where a diagnosis learns and is judged: its campaigns, the orders of the identified model it reads,
    and how the data is made (for the report)."""

    training: tuple[Path, ...]
    tests: tuple[Path, ...]  # the nominal condition first
    na: int
    nb: int
    command: str
    data: str


SETTINGS = {
    "open-loop": Setting(
        (CAMPAIGNS / "diagnosis-train.toml", CAMPAIGNS / "diagnosis-train-envelope.toml"),
        tuple(CAMPAIGNS / f"diagnosis-test{c}.toml" for c in ("", "-low-grid", "-high-grid", "-noisy-adc",
                                                              "-band-low", "-band-high")),
        4, 4, "cosim diagnose",
        "the plant driven open loop by a PRBS (`scenarios/fault-data.toml`), its 4th-order model identified online; "
        "training: nominal conditions and the operating envelope (`scenarios/campaigns/diagnosis-train*.toml`); "
        "test: one campaign of other plants per operating condition (`diagnosis-test*.toml`). The identification "
        "scales its output to the 220 V grid by the measured grid voltage."),
    "closed-loop": Setting(
        (CAMPAIGNS / "diagnosis-train-closed-loop.toml",), (CAMPAIGNS / "diagnosis-test-closed-loop.toml",),
        3, 3, "cosim diagnose --closed-loop",
        "the lifetime study's operating cycle under the adaptive FLC, no excitation added "
        "(`scenarios/closed-loop-fault-data.toml`), the FLC's own 3rd-order model identified online as in "
        "`lifetime.toml`; training: `scenarios/campaigns/diagnosis-train-closed-loop.toml` (severities over the "
        "whole band); test: other plants (`diagnosis-test-closed-loop.toml`)."),
}
FOREST_SEEDS = 10
PAPER = "98.06 % with 20 trees"
LABEL = "fault.class"  # the fault injector's true class, recorded with the features
GROUP = "point"  # the campaign's point index: rows of one co-simulation
SOURCE = "campaign"  # which campaign a row of several campaigns' tables comes from


def folder_of(campaign: Path) -> str:
    """The folder of a campaign's table in the study's output: its file name less `diagnosis-`."""
    return campaign.stem.removeprefix("diagnosis-")


def condition_of(campaign: Path) -> str:
    """A test campaign's operating condition: its name less `diagnosis-test-` (`nominal` for none)."""
    return folder_of(campaign).removeprefix("test").removeprefix("-") or "nominal"


@dataclass
class Candidate:
    """One feature representation with one rotation: its tree scan, and its forest judged per condition."""

    definition: FeatureDefinition
    rotation: str
    scan: TreeScan
    model: Pipeline
    evaluations: dict[str, Evaluation]

    @property
    def cross_validated(self) -> float:
        return float(self.scan.table["accuracy"].max())

    @property
    def evaluation(self) -> Evaluation:
        """On the first test campaign (the nominal conditions)."""
        return next(iter(self.evaluations.values()))


@dataclass
class DiagnosisStudy:
    candidates: list[Candidate]
    chosen: Candidate  # the best cross-validated on the training set; the test sets never choose
    seeds: pd.DataFrame  # per forest seed: the scan's tree count and the accuracy per condition
    train_samples: int
    train_points: int
    test_points: dict[str, int]
    setting: Setting
    files: list[Path] = field(default_factory=list)


def _samples(table: pd.DataFrame, definition: FeatureDefinition, what: str):
    ok = table[table["status"] == "ok"] if "status" in table.columns else table
    if ok.empty:
        raise CosimError(f"the {what} campaign has no finished point to learn from")
    try:
        features = definition.matrix(ok)
    except KeyError as error:
        raise CosimError(f"the {what} campaign did not collect the features: {error.args[0]}") from None
    groups = ok[GROUP].astype(str)
    if SOURCE in ok.columns:
        groups = ok[SOURCE].astype(str) + ":" + groups
    return features, ok[LABEL].to_numpy(dtype=int), groups.to_numpy()


def _candidate(train: pd.DataFrame, tests: dict[str, pd.DataFrame], definition: FeatureDefinition,
               rotation: str, seed: int, tree_counts: tuple[int, ...]) -> Candidate:
    x_train, y_train, groups = _samples(train, definition, "training")
    scan = scan_trees(x_train, y_train, groups, tree_counts, seed=seed, rotation=rotation)
    model = forest(scan.best, seed, rotation).fit(x_train, y_train)
    evaluations = {name: evaluate(model, *_samples(test, definition, name)[:2], CLASSES)
                   for name, test in tests.items()}
    return Candidate(definition, rotation, scan, model, evaluations)


def _over_seeds(chosen: Candidate, train: pd.DataFrame, tests: dict[str, pd.DataFrame], seeds: int,
                tree_counts: tuple[int, ...]) -> pd.DataFrame:
    """The chosen representation and rotation with other forest seeds: the tree count each seed's scan picks
    and the accuracy per condition (seed 0 is the chosen candidate itself)."""
    rows = []
    for seed in range(seeds):
        candidate = chosen if seed == 0 else _candidate(train, tests, chosen.definition, chosen.rotation, seed,
                                                        tree_counts)
        rows.append({"seed": seed, "trees": candidate.scan.best,
                     **{name: e.accuracy for name, e in candidate.evaluations.items()}})
    return pd.DataFrame(rows)


def train_and_judge(train: pd.DataFrame, tests: dict[str, pd.DataFrame], out_dir: str | Path,
                    setting: Setting = SETTINGS["open-loop"], tree_counts: tuple[int, ...] = TREE_COUNTS,
                    forest_seeds: int = FOREST_SEEDS) -> DiagnosisStudy:
    """Per feature representation and rotation: scan tree counts, train, judge on each test table (by
    condition name, the nominal first); repeat the preferred one over `forest_seeds` seeds; save seed 0's
    model, the one the training set's cross-validation prefers, and write the report into `out_dir`."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    candidates = [_candidate(train, tests, FeatureDefinition(setting.na, setting.nb, representation), rotation, 0,
                             tree_counts) for representation in REPRESENTATIONS for rotation in ROTATIONS]
    chosen = max(candidates, key=lambda c: c.cross_validated)  # the first among equals
    seeds = _over_seeds(chosen, train, tests, forest_seeds, tree_counts)
    _, y_train, groups = _samples(train, chosen.definition, "training")
    test_points = {name: len(set(_samples(test, chosen.definition, name)[2])) for name, test in tests.items()}
    study = DiagnosisStudy(candidates, chosen, seeds, len(y_train), len(set(groups)), test_points, setting)
    study.files += save_model(out_dir / "model.joblib", chosen.model, chosen.definition,
                              {"rotation": chosen.rotation, "train_samples": len(y_train),
                               "test_accuracy": {n: e.accuracy for n, e in chosen.evaluations.items()}})
    study.files += _write_report(study, out_dir)
    return study


def _table(campaign: Path, out_dir: Path, from_tables: bool, workers, scheduler, progress: bool) -> pd.DataFrame:
    """The campaign's table: run (or resume) the campaign, or read the table already written."""
    folder = out_dir / folder_of(campaign)
    if from_tables:
        path = folder / f"{load_campaign(campaign).name}.csv"
        try:
            return pd.read_csv(path, dtype=TEXT_COLUMNS, keep_default_na=False, na_values=[""])
        except OSError as error:
            raise CosimError(f"cannot read the campaign table {path} ({error.strerror or error}); run "
                             f"`cosim diagnose` without --from-tables to run the campaign") from None
    result = run_campaign(campaign, folder, workers, scheduler, progress)
    if result.failed:
        raise CosimError(f"{result.failed} points of the {folder.name} campaign failed; see {result.csv_path}")
    return result.table


def diagnose(out_dir: str | Path, setting: str = "open-loop", train_campaigns: tuple[Path, ...] | None = None,
             test_campaigns: tuple[Path, ...] | None = None, workers: int | None = None, scheduler=None,
             progress: bool = True, from_tables: bool = False) -> DiagnosisStudy:
    """Run (or resume) the setting's campaigns (or the ones given) into `out_dir`/<campaign name less
    diagnosis->, or with `from_tables` read the tables they wrote, then train on the training campaigns and
    judge on each test campaign."""
    if setting not in SETTINGS:
        raise CosimError(f"a diagnosis setting is one of {', '.join(SETTINGS)}, not '{setting}'")
    config = SETTINGS[setting]
    train_campaigns, test_campaigns = train_campaigns or config.training, test_campaigns or config.tests
    out_dir = Path(out_dir)
    train = pd.concat([_table(Path(c), out_dir, from_tables, workers, scheduler, progress).assign(
        **{SOURCE: folder_of(Path(c))}) for c in train_campaigns], ignore_index=True)
    tests = {condition_of(Path(c)): _table(Path(c), out_dir, from_tables, workers, scheduler, progress)
             for c in test_campaigns}
    return train_and_judge(train, tests, out_dir, config)


def _write_report(study: DiagnosisStudy, out_dir: Path) -> list[Path]:
    chosen = study.chosen
    files = []
    for name, evaluation in chosen.evaluations.items():
        files.append(out_dir / f"confusion-{name}.csv")
        evaluation.confusion.round(4).to_csv(files[-1])
    files.append(out_dir / "conditions.csv")
    _conditions(study).to_csv(files[-1], index=False, float_format="%.4f")
    files.append(out_dir / "seeds.csv")
    study.seeds.to_csv(files[-1], index=False, float_format="%.4f")
    files.append(out_dir / "tree_scan.csv")
    pd.concat([c.scan.table.assign(representation=c.definition.representation, rotation=c.rotation)
               for c in study.candidates]).to_csv(files[-1], index=False, float_format="%.4f")
    files.append(_heat_maps(chosen.evaluations, out_dir / "confusion.png"))
    files.append(out_dir / "diagnosis.md")
    files[-1].write_text(_markdown(study))
    return files


def _conditions(study: DiagnosisStudy) -> pd.DataFrame:
    """Per condition: the saved model's accuracy, and the mean, spread and range over the forest seeds."""
    rows = []
    for name, evaluation in study.chosen.evaluations.items():
        over_seeds = study.seeds[name]
        rows.append({"condition": name, "plants": study.test_points[name], "samples": evaluation.samples,
                     "accuracy": evaluation.accuracy, "seeds_mean": over_seeds.mean(),
                     "seeds_sd": over_seeds.std(ddof=1) if len(over_seeds) > 1 else 0.0,
                     "seeds_min": over_seeds.min(), "seeds_max": over_seeds.max()})
    return pd.DataFrame(rows)


def _heat_maps(evaluations: dict[str, Evaluation], path: Path) -> Path:
    columns = min(3, len(evaluations))
    rows = -(-len(evaluations) // columns)
    figure, grid = plt.subplots(rows, columns, figsize=(6.2 * columns, 5.6 * rows), squeeze=False)
    for axes in grid.flat[len(evaluations):]:
        axes.set_visible(False)
    for axes, (name, evaluation) in zip(grid.flat, evaluations.items()):
        matrix = evaluation.confusion.to_numpy()
        labels = [str(c) for c in evaluation.confusion.index]
        image = axes.imshow(matrix, cmap="Blues", vmin=0, vmax=1)
        axes.set_xticks(range(len(labels)), labels, fontsize=8)
        axes.set_yticks(range(len(labels)), labels, fontsize=8)
        axes.set_xlabel("predicted class")
        axes.set_ylabel("true class")
        axes.set_title(f"{name}: accuracy {100 * evaluation.accuracy:.2f} %")
        for (i, j), value in np.ndenumerate(matrix):
            if value > 0:
                axes.text(j, i, f"{value:.2f}", ha="center", va="center", fontsize=7,
                          color="white" if value > 0.5 else "black")
    figure.colorbar(image, ax=grid.ravel().tolist(), fraction=0.02, label="share of the true class")
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path


def _confusion_lines(evaluation: Evaluation) -> list[str]:
    classes = list(evaluation.confusion.columns)
    lines = ["| true \\ predicted | " + " | ".join(map(str, classes)) + " |", "| --- |" + " --- |" * len(classes)]
    for true, row in evaluation.confusion.iterrows():
        lines.append(f"| **{true}** | " + " | ".join("" if v == 0 else f"{v:.2f}" for v in row) + " |")
    return lines


def _markdown(study: DiagnosisStudy) -> str:
    chosen = study.chosen
    conditions = _conditions(study)
    trees = study.seeds["trees"]
    lines = ["# Diagnosis: random forest on pole-zero patterns", "",
             f"Written by `{study.setting.command}`. {study.train_samples} training samples from "
             f"{study.train_points} co-simulations of {study.setting.data}", "",
             f"The saved model: {chosen.scan.best} trees, features `{chosen.definition.representation}`, rotation "
             f"`{chosen.rotation}` (fingerprint {chosen.definition.fingerprint}), taking "
             + ", ".join(f"`{n}`" for n in chosen.definition.names) + f". The paper: {PAPER}.", "",
             "## Accuracy per operating condition", "",
             f"The saved model (forest seed 0), and the same choice of features and rotation with "
             f"{len(study.seeds)} forest seeds (each scanning its own tree count: {trees.min()}-{trees.max()} "
             f"trees, median {int(trees.median())}): mean ± sd and range. Requirement: at least 98 % at every "
             "condition.", "",
             "| condition | plants | samples | saved model | over seeds: mean ± sd | range | >= 98 % |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for row in conditions.itertuples():
        lines.append(f"| {row.condition}: {CONDITIONS.get(row.condition, '')} | {row.plants} | {row.samples} | "
                     f"{100 * row.accuracy:.2f} % | {100 * row.seeds_mean:.2f} ± {100 * row.seeds_sd:.2f} % | "
                     f"{100 * row.seeds_min:.2f}-{100 * row.seeds_max:.2f} % | "
                     f"{'yes' if row.seeds_min >= 0.98 else 'no'} |")
    lines += ["", "## Candidates", "",
              "Features `polar` are the sorted pole and zero magnitudes and angles, `polynomial` the coefficients "
              "of A and B (the same roots, unsorted), `relative` the same with B divided by the gain (a function "
              "of the time constants, free of the gain); all with the gain. Rotation: the forest sees the "
              "standardized features (`none`), their discriminant directions (`discriminant`) or both. The "
              "candidate is chosen by cross-validation on the training set (forest seed 0); the test sets only "
              "judge.", "",
              "| features | rotation | best cross-validated accuracy | trees | " +
              " | ".join(chosen.evaluations) + " |", "| --- | --- | --- | --- |" + " --- |" * len(chosen.evaluations)]
    lines += [f"| {c.definition.representation} | {c.rotation} | {100 * c.cross_validated:.2f} % | {c.scan.best} | "
              + " | ".join(f"{100 * e.accuracy:.2f} %" for e in c.evaluations.values()) + " |"
              for c in study.candidates]
    lines += ["", f"## Tree count ({chosen.definition.representation}, {chosen.rotation}, seed 0; 5-fold "
              "cross-validation on the training set, folds keep each co-simulation's rows together)", "",
              "| trees | accuracy | spread |", "| --- | --- | --- |"]
    lines += [f"| {int(r.trees)} | {100 * r.accuracy:.2f} % | {100 * r.spread:.2f} % |"
              for r in chosen.scan.table.itertuples()]
    lines += ["", f"The best mean accuracy (the fewest trees among equals): {chosen.scan.best} trees; over "
              f"{len(study.seeds)} seeds the scan picks " + ", ".join(map(str, trees)) + " trees.", ""]
    for name, evaluation in chosen.evaluations.items():
        lines += [f"## Confusion matrix, {name} (the saved model; rows: true class, each row sums to 1; like "
                  "Table 4)", "", *_confusion_lines(evaluation), ""]
    return "\n".join(lines)

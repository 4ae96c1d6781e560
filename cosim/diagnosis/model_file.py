"""A trained diagnosis model on disk: the forest (joblib) and, beside it, what it needs to be trusted.

The JSON side file holds the feature definition and its fingerprint, the classes, the tree count and the
versions of the packages that trained it. Loading refuses a model whose feature definition differs from the
one the caller will feed it: a forest applied to other features answers, but its answers mean nothing. It
refuses one pickled by another scikit-learn too: scikit-learn supports unpickling only with the version that
pickled (another may load it with a warning, fail, or predict otherwise), and retraining from the committed
campaign tables takes a minute.
"""

from __future__ import annotations

import json
from importlib.metadata import version
from pathlib import Path

import joblib
from sklearn.ensemble import RandomForestClassifier
from sklearn.pipeline import Pipeline

from cosim.diagnosis.features import FeatureDefinition
from cosim.errors import CosimError

PACKAGES = ("cosim", "scikit-learn", "numpy", "scipy", "joblib")


def side_file(path: Path) -> Path:
    return Path(path).with_suffix(".json")


def save_model(path: str | Path, model: Pipeline, definition: FeatureDefinition,
               extra: dict | None = None) -> list[Path]:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    joblib.dump(model, path)
    metadata = {"features": definition.as_dict(), "fingerprint": definition.fingerprint,
                "classes": [int(c) for c in model.classes_], "trees": model[-1].n_estimators,
                "packages": {p: version(p) for p in PACKAGES}, **(extra or {})}
    side_file(path).write_text(json.dumps(metadata, indent=2) + "\n")
    return [path, side_file(path)]


def load_model(path: str | Path, expected: FeatureDefinition | None = None
               ) -> tuple[Pipeline, FeatureDefinition, dict]:
    """The forest, its feature definition and metadata; a CosimError when missing, not for `expected`, or
    pickled by another scikit-learn than the installed one."""
    path = Path(path)
    try:
        metadata = json.loads(side_file(path).read_text())
        definition = FeatureDefinition.from_dict(metadata["features"])
    except (OSError, ValueError, KeyError) as error:
        raise CosimError(f"cannot read the diagnosis model's side file {side_file(path)}: {error}") from None
    if definition.fingerprint != metadata.get("fingerprint"):
        raise CosimError(f"{side_file(path)}: the feature definition does not match its fingerprint")
    if expected is not None and definition != expected:
        raise CosimError(f"diagnosis model {path} was trained on {definition.representation} features "
                         f"{definition.names}, not on {expected.representation} features {expected.names}; "
                         f"train it again for these features")
    trained_with, installed = metadata.get("packages", {}).get("scikit-learn"), version("scikit-learn")
    if trained_with != installed:
        raise CosimError(f"diagnosis model {path} was trained with scikit-learn {trained_with}, not the installed "
                         f"{installed}; retrain it from the committed campaign tables with `python -m cosim "
                         f"diagnose --from-tables --out {path.parent}`")
    try:
        model = joblib.load(path)
    except (OSError, ValueError, EOFError) as error:
        raise CosimError(f"cannot load the diagnosis model {path}: {error}") from None
    if not isinstance(model, Pipeline) or not isinstance(model[-1], RandomForestClassifier):
        raise CosimError(f"{path} holds a {type(model).__name__}, not a diagnosis forest")
    return model, definition, metadata

"""The random forest that maps a pole-zero pattern to a class of Table 5 (scikit-learn), its tree-count scan
and its evaluation like the paper's Table 4.

A forest splits along one feature at a time, but the faults' signatures can run diagonally: at 8 bits an
armature fault and a load fault lower the gain alike and differ by how much a pole moves *at that gain*.
So the standardized features may be rotated onto the classes' discriminant directions (linear discriminant
analysis, fitted on the training data like the forest) before the forest sees them: ROTATIONS are "none",
"discriminant" (the forest sees the discriminant directions only) and "both" (the features and the
directions). Which serves best depends on the data; the diagnosis study lets cross-validation choose.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
from sklearn.ensemble import RandomForestClassifier
from sklearn.metrics import accuracy_score, confusion_matrix
from sklearn.model_selection import GroupKFold, cross_val_score
from sklearn.pipeline import FeatureUnion, Pipeline
from sklearn.preprocessing import StandardScaler

#: the tree counts scanned; the paper found 20 best
TREE_COUNTS = (1, 2, 5, 10, 20, 50, 100, 200)


ROTATIONS = ("none", "discriminant", "both")


def forest(trees: int, seed: int = 0, rotation: str = "discriminant") -> Pipeline:
    """Standardize, rotate as `rotation` says, classify with `trees` trees."""
    rotate = {"none": [], "discriminant": [("rotate", LinearDiscriminantAnalysis())],
              "both": [("rotate", FeatureUnion([("features", "passthrough"),
                                                ("directions", LinearDiscriminantAnalysis())]))]}[rotation]
    return Pipeline([("scale", StandardScaler()), *rotate,
                     ("forest", RandomForestClassifier(n_estimators=trees, random_state=seed, n_jobs=1))])


@dataclass
class TreeScan:
    table: pd.DataFrame  # trees, accuracy (mean over folds), spread (std over folds)
    best: int  # the tree count of the best mean accuracy (the fewest among equals)


def scan_trees(features: np.ndarray, labels: np.ndarray, groups: np.ndarray,
               counts: Sequence[int] = TREE_COUNTS, folds: int = 5, seed: int = 0,
               rotation: str = "discriminant") -> TreeScan:
    """Cross-validated accuracy per tree count, on the training set only.

    Folds keep each co-simulation's rows together (`groups`): snapshots of one run are alike, and a fold
    that tested on a run it also trained on would flatter the forest."""
    splitter = GroupKFold(n_splits=folds)
    rows = []
    for trees in counts:
        scores = cross_val_score(forest(trees, seed, rotation), features, labels, groups=groups, cv=splitter)
        rows.append((trees, float(np.mean(scores)), float(np.std(scores))))
    table = pd.DataFrame(rows, columns=["trees", "accuracy", "spread"])
    return TreeScan(table, int(table.loc[table["accuracy"].idxmax(), "trees"]))


@dataclass
class Evaluation:
    accuracy: float
    confusion: pd.DataFrame  # rows: true class, columns: predicted class, each row sums to 1
    samples: int


def evaluate(model: Pipeline, features: np.ndarray, labels: np.ndarray,
             classes: Sequence[int]) -> Evaluation:
    """Accuracy and the row-normalized confusion matrix (Table 4) on data the model never saw."""
    predicted = model.predict(features)
    matrix = confusion_matrix(labels, predicted, labels=list(classes), normalize="true")
    confusion = pd.DataFrame(matrix, index=pd.Index(classes, name="true"), columns=pd.Index(classes, name="predicted"))
    return Evaluation(float(accuracy_score(labels, predicted)), confusion, len(labels))

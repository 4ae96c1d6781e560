"""The features a diagnosis classifies: the pole-zero pattern of an identified ARX model, and its gain.

Three representations of the same pattern, all made of outputs of the identification slave:
- "polar": the poles and zeros sorted by decreasing magnitude, then angle, as magnitude and angle pairs
  (`pole1_abs`, `pole1_arg`, ...), the paper's root-locus view;
- "polynomial": the coefficients of A and B (`a1..`, `b1..`), the symmetric functions of the same poles
  and zeros. They carry the pattern without the sorting, whose order flips when two roots cross in
  magnitude or a real pair turns complex, and which a forest's axis-parallel splits find hard;
- "relative": the same coefficients, those of B divided by the gain. The gain is sum(B) over A's slope
  at its integrator, so B/gain is B's shape times that slope: a function of the time constants alone, free
  of the gain. Armature wear and load friction both lower the gain. With this plant's small back EMF the
  motor is a torque source whose mechanical time constant is about J/B: friction shortens it, armature wear
  leaves it (and shortens only the electrical La/Ra). B/gain sees that at any gain, where B alone moves
  with the gain, which also moves with the severity.
A pole-zero pattern fixes a transfer function up to its gain; the integrator gain (`gain`, output per
sample per unit of input) completes it, and it is the feature in which the armature, bearing and load
faults differ most. The definition is saved with a trained model, and a model is only ever applied to features of
the same definition.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd


REPRESENTATIONS = ("polar", "polynomial", "relative")


@dataclass(frozen=True)
class FeatureDefinition:
    """Which outputs of an ARX identification with orders na, nb (`names`, in order) form a feature vector,
    and how (`vectors`)."""

    na: int = 4
    nb: int = 4
    representation: str = "polar"
    gain: bool = True

    def __post_init__(self):
        if self.representation not in REPRESENTATIONS:
            raise ValueError(f"a representation is one of {', '.join(REPRESENTATIONS)}, not "
                             f"'{self.representation}'")
        if self.representation == "relative" and not self.gain:
            raise ValueError("the relative representation divides B by the gain, so it needs the gain")

    @property
    def names(self) -> list[str]:
        if self.representation == "polar":
            roots = [f"pole{i}_{part}" for i in range(1, self.na + 1) for part in ("abs", "arg")]
            roots += [f"zero{j}_{part}" for j in range(1, self.nb) for part in ("abs", "arg")]
        else:
            roots = [f"a{i}" for i in range(1, self.na + 1)] + [f"b{j}" for j in range(1, self.nb + 1)]
        return roots + (["gain"] if self.gain else [])

    def vectors(self, values: np.ndarray) -> np.ndarray:
        """The feature rows of rows of the outputs `names`, in that order (a copy; a zero gain gives
        non-finite relative features, which a caller skips)."""
        values = np.array(values, dtype=float, ndmin=2)
        if values.shape[1] != len(self.names):
            raise ValueError(f"a row of {values.shape[1]} values for the {len(self.names)} features {self.names}")
        if self.representation == "relative":
            gain = self.names.index("gain")
            with np.errstate(divide="ignore", invalid="ignore"):
                values[:, self.na:self.na + self.nb] /= values[:, [gain]]
        return values

    def as_dict(self) -> dict:
        return {**asdict(self), "names": self.names}

    @property
    def fingerprint(self) -> str:
        """A short hash of the definition: equal fingerprints, interchangeable features."""
        return hashlib.sha256(json.dumps(self.as_dict(), sort_keys=True).encode()).hexdigest()[:16]

    @classmethod
    def from_dict(cls, data: dict) -> FeatureDefinition:
        return cls(int(data["na"]), int(data["nb"]), str(data["representation"]), bool(data["gain"]))

    def matrix(self, table: pd.DataFrame, prefix: str = "identification.") -> np.ndarray:
        """The feature rows of a results table whose columns are `prefix` + feature name."""
        missing = [prefix + n for n in self.names if prefix + n not in table.columns]
        if missing:
            raise KeyError(f"the table has no column {missing[0]}")
        return self.vectors(table[[prefix + n for n in self.names]].to_numpy())

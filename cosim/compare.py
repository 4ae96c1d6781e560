"""Compare two result CSVs over time with a tolerance tube: |a - b| <= atol + rtol * |b| (b the reference).

Both files are interpolated onto the reference's time points inside the common time span. A signal's
worst point is reported with its time, so a failing comparison says where to look.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from cosim.errors import CosimError


@dataclass
class SignalComparison:
    name: str
    max_error: float
    time_of_max: float
    allowed: float  # the tolerance at the worst point
    ratio: float  # error / allowed at the worst point; > 1 is outside the tube

    @property
    def passed(self) -> bool:
        return self.ratio <= 1.0


@dataclass
class Comparison:
    signals: list[SignalComparison]
    only_in_a: list[str]
    only_in_b: list[str]

    @property
    def passed(self) -> bool:
        return all(s.passed for s in self.signals)

    @property
    def worst(self) -> SignalComparison:
        return max(self.signals, key=lambda s: s.ratio)


def read_result(path: str | Path) -> pd.DataFrame:
    path = Path(path)
    try:
        frame = pd.read_csv(path)
    except FileNotFoundError:
        raise CosimError(f"result file not found: {path}") from None
    except OSError as error:
        raise CosimError(f"cannot read {path}: {error.strerror or error}") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as error:
        raise CosimError(f"{path} is not a result CSV: {error}") from None
    if "time" not in frame.columns:
        raise CosimError(f"{path} has no 'time' column")
    if len(frame) == 0:
        raise CosimError(f"{path} has no rows")
    text = [c for c in frame.columns if not pd.api.types.is_numeric_dtype(frame[c])]
    if text:
        raise CosimError(f"{path}: column '{text[0]}' is not numeric")
    return frame


def compare_frames(a: pd.DataFrame, b: pd.DataFrame, rtol: float = 1e-3, atol: float = 1e-6) -> Comparison:
    """Compare the common columns of `a` against the reference `b`."""
    common = [c for c in b.columns if c in a.columns and c != "time"]
    if not common:
        raise CosimError("the two results have no signal in common")
    t_a, t_b = a["time"].to_numpy(float), b["time"].to_numpy(float)
    lo, hi = max(t_a[0], t_b[0]), min(t_a[-1], t_b[-1])
    if hi < lo:
        raise CosimError(f"the time spans do not overlap ({t_a[0]}..{t_a[-1]} vs {t_b[0]}..{t_b[-1]})")
    inside = (t_b >= lo - 1e-12) & (t_b <= hi + 1e-12)
    times = t_b[inside]
    signals = []
    for name in common:
        reference = b[name].to_numpy(float)[inside]
        values = np.interp(times, t_a, a[name].to_numpy(float))
        error = np.abs(values - reference)
        allowed = atol + rtol * np.abs(reference)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(allowed > 0, error / allowed, np.where(error > 0, np.inf, 0.0))
        ratio = np.where(np.isnan(values) != np.isnan(reference), np.inf, np.nan_to_num(ratio))
        i = int(np.argmax(ratio))
        signals.append(SignalComparison(name, float(error[i]), float(times[i]), float(allowed[i]), float(ratio[i])))
    return Comparison(signals, [c for c in a.columns if c not in b.columns],
                      [c for c in b.columns if c not in a.columns])


def compare_files(a: str | Path, b: str | Path, rtol: float = 1e-3, atol: float = 1e-6) -> Comparison:
    return compare_frames(read_result(a), read_result(b), rtol, atol)

"""Compare a result CSV with a reference over time: |a - b| <= atol + rtol * |b| (b the reference).

A must cover the reference's time span: a truncated or interrupted run fails, whatever its values. Numeric
signals are interpolated onto the reference's times; text and Boolean signals (true/false) are compared
exactly, A's value held from its last sample at or before each reference time. Columns match by name, or by
name after a prefix (`var` in one file, `plant.var` in the other, with prefix "plant."), or by an explicit
mapping. Every signal's worst point is reported with its time, so a failing comparison says where to look.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from cosim.errors import CosimError


@dataclass
class SignalComparison:
    name: str  # the reference's column
    max_error: float  # for an exact signal: the number of differing samples
    time_of_max: float
    allowed: float  # the tolerance at the worst point (0 for an exact signal)
    ratio: float  # error / allowed at the worst point; > 1 is outside the tube
    exact: bool = False
    a_name: str = ""

    @property
    def passed(self) -> bool:
        return self.ratio <= 1.0


@dataclass
class Comparison:
    signals: list[SignalComparison]
    only_in_a: list[str]
    only_in_b: list[str]
    span_a: tuple[float, float] = (0.0, 0.0)
    span_b: tuple[float, float] = (0.0, 0.0)
    skipped: list[str] = field(default_factory=list)

    @property
    def covered(self) -> bool:
        """A starts no later and ends no earlier than the reference (to a billionth of its span)."""
        slack = 1e-9 * max(1.0, abs(self.span_b[1]), self.span_b[1] - self.span_b[0])
        return self.span_a[0] <= self.span_b[0] + slack and self.span_a[1] >= self.span_b[1] - slack

    @property
    def passed(self) -> bool:
        return self.covered and all(s.passed for s in self.signals)

    @property
    def worst(self) -> SignalComparison:
        return max(self.signals, key=lambda s: s.ratio)


def _booleans(column: pd.Series) -> pd.Series | None:
    """The column as booleans when it holds only true/false (any case), else None."""
    if pd.api.types.is_bool_dtype(column):
        return column
    if not pd.api.types.is_numeric_dtype(column):
        lowered = column.astype(str).str.strip().str.lower()
        if lowered.isin(["true", "false"]).all():
            return lowered == "true"
    return None


def _zero_one(column: pd.Series) -> pd.Series | None:
    """A numeric column of 0 and 1 only (how cosim writes a Boolean) as booleans, else None."""
    if pd.api.types.is_numeric_dtype(column) and column.isin([0, 1]).all():
        return column == 1
    return None


def read_result(path: str | Path) -> pd.DataFrame:
    path = Path(path)
    try:
        frame = pd.read_csv(path, keep_default_na=False, na_values=["nan", "NaN", ""])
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
    if not pd.api.types.is_numeric_dtype(frame["time"]):
        raise CosimError(f"{path}: column 'time' is not numeric")
    return frame


def _pairs(a: pd.DataFrame, b: pd.DataFrame, prefix: str, mapping: Mapping[str, str]) -> list[tuple[str, str]]:
    """(A's column, B's column) pairs: the mapping first, then equal names, then names equal after `prefix`."""
    pairs = [(x, y) for x, y in mapping.items()]
    for name, columns in (("A", a.columns), ("the reference", b.columns)):
        missing = [c for c in (x if name == "A" else y for x, y in pairs) if c not in columns]
        if missing:
            raise CosimError(f"--map names '{missing[0]}', which is not a column of {name}")
    taken_a, taken_b = {x for x, _ in pairs}, {y for _, y in pairs}
    for y in b.columns:
        if y == "time" or y in taken_b:
            continue
        for x in (y, prefix + y, y[len(prefix):] if prefix and y.startswith(prefix) else None):
            if x and x in a.columns and x not in taken_a and x != "time":
                pairs.append((x, y))
                taken_a.add(x)
                break
    return pairs


def _check_tolerance(name: str, value: float) -> None:
    if not math.isfinite(value) or value < 0:
        raise CosimError(f"--{name} must be a finite number >= 0, not {value}")


def compare_frames(a: pd.DataFrame, b: pd.DataFrame, rtol: float = 1e-3, atol: float = 1e-6, prefix: str = "",
                   mapping: Mapping[str, str] | None = None) -> Comparison:
    """Compare the matched columns of `a` against the reference `b`."""
    _check_tolerance("rtol", rtol)
    _check_tolerance("atol", atol)
    pairs = _pairs(a, b, prefix, mapping or {})
    if not pairs:
        raise CosimError("the two results have no signal in common (try --prefix or --map)")
    t_a, t_b = a["time"].to_numpy(float), b["time"].to_numpy(float)
    lo, hi = max(t_a[0], t_b[0]), min(t_a[-1], t_b[-1])
    if hi < lo:
        raise CosimError(f"the time spans do not overlap ({t_a[0]:g}..{t_a[-1]:g} s against the reference's "
                         f"{t_b[0]:g}..{t_b[-1]:g} s)")
    inside = (t_b >= lo - 1e-12) & (t_b <= hi + 1e-12)
    times = t_b[inside]
    held = np.clip(np.searchsorted(t_a, times + 1e-12 * max(1.0, abs(hi)), side="right") - 1, 0, len(t_a) - 1)
    signals, skipped = [], []
    for x, y in pairs:
        column_a, column_b = a[x], b[y]
        numeric = pd.api.types.is_numeric_dtype(column_a) and pd.api.types.is_numeric_dtype(column_b) \
            and not pd.api.types.is_bool_dtype(column_a) and not pd.api.types.is_bool_dtype(column_b)
        if numeric:
            signals.append(_tube(y, x, times, t_a, column_a.to_numpy(float), column_b.to_numpy(float)[inside],
                                 rtol, atol))
            continue
        bools_a, bools_b = _booleans(column_a), _booleans(column_b)
        if bools_a is None and bools_b is not None:
            bools_a = _zero_one(column_a)
        if bools_b is None and bools_a is not None:
            bools_b = _zero_one(column_b)
        if (bools_a is None) != (bools_b is None):
            skipped.append(f"'{y}' is {'Boolean' if bools_b is not None else 'text'} in the reference but not in A")
            continue
        values_a = (bools_a if bools_a is not None else column_a.astype(str)).to_numpy()[held]
        values_b = (bools_b if bools_b is not None else column_b.astype(str)).to_numpy()[inside]
        differ = np.flatnonzero(values_a != values_b)
        first = float(times[differ[0]]) if len(differ) else float(times[0])
        signals.append(SignalComparison(y, float(len(differ)), first, 0.0, np.inf if len(differ) else 0.0, True, x))
    used_a, used_b = {x for x, _ in pairs}, {y for _, y in pairs}
    return Comparison(signals, [c for c in a.columns if c not in used_a and c != "time"],
                      [c for c in b.columns if c not in used_b and c != "time"],
                      (float(t_a[0]), float(t_a[-1])), (float(t_b[0]), float(t_b[-1])), skipped)


def _tube(name: str, a_name: str, times: np.ndarray, t_a: np.ndarray, a: np.ndarray, reference: np.ndarray,
          rtol: float, atol: float) -> SignalComparison:
    values = np.interp(times, t_a, a)
    error = np.abs(values - reference)
    allowed = atol + rtol * np.abs(reference)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(allowed > 0, error / allowed, np.where(error > 0, np.inf, 0.0))
    ratio = np.where(np.isnan(values) != np.isnan(reference), np.inf, np.nan_to_num(ratio))
    i = int(np.argmax(ratio))
    return SignalComparison(name, float(error[i]), float(times[i]), float(allowed[i]), float(ratio[i]), False,
                            a_name)


def compare_files(a: str | Path, b: str | Path, rtol: float = 1e-3, atol: float = 1e-6, prefix: str = "",
                  mapping: Mapping[str, str] | None = None) -> Comparison:
    return compare_frames(read_result(a), read_result(b), rtol, atol, prefix, mapping)

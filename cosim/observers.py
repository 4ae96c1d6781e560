"""Observers of a run: the CSV recorder with its JSON side file, and the progress bar."""

from __future__ import annotations

import hashlib
import json
import time as wallclock
from collections.abc import Sequence
from datetime import datetime, timezone
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from cosim.errors import CosimError, SimulationError
from cosim.master import Master, Observer

PACKAGES = ("cosim", "fmpy", "numpy", "scipy", "pandas", "casadi", "pymoca", "control", "scikit-learn",
            "hmmlearn")


def package_versions() -> dict[str, str]:
    versions = {}
    for package in PACKAGES:
        try:
            versions[package] = version(package)
        except PackageNotFoundError:
            versions[package] = "not installed"
    return versions


class Recorder(Observer):
    """Samples `slave.variable` columns every `interval_steps` communication steps into a CSV file.

    The CSV (time first) and its JSON side file are written when the run ends, also when it fails:
    the rows recorded until then stay valid, and the side file says what went wrong. A NaN in a recorded
    value stops the run; rows from the first NaN on are not written. Rows go into preallocated blocks
    that are checked for NaN a block at a time, which keeps sampling cheap.
    """

    BLOCK = 256

    def __init__(self, columns: Sequence[str], interval_steps: int, csv_path: str | Path,
                 metadata: dict | None = None):
        self.columns = list(columns)
        self.interval_steps = interval_steps
        self.csv_path = Path(csv_path)
        self.metadata = dict(metadata or {})
        self.blocks: list[np.ndarray] = []
        self._block = np.empty((self.BLOCK, len(self.columns) + 1))
        self._filled = 0

    def start(self, master: Master, time: float) -> None:
        self._started = wallclock.perf_counter()
        by_slave: dict[str, list[int]] = {}
        for i, column in enumerate(self.columns):
            by_slave.setdefault(column.split(".", 1)[0], []).append(i + 1)
        self._reads = [(np.array(positions), master.slaves[slave].reader(
            [self.columns[i - 1].split(".", 1)[1] for i in positions])) for slave, positions in by_slave.items()]
        self.sample(time)

    def sample(self, time: float) -> None:
        row = self._block[self._filled]
        row[0] = time
        for positions, read in self._reads:
            row[positions] = read()
        self._filled += 1
        if self._filled == self.BLOCK:
            self._keep_block()

    def _keep_block(self) -> None:
        """Move the filled rows to `blocks`; raise at the first row holding a NaN (it is not kept)."""
        block = self._block[: self._filled]
        bad_rows = np.flatnonzero(np.isnan(block).any(axis=1))
        if len(bad_rows):
            first = bad_rows[0]
            self.blocks.append(block[:first].copy())
            self._filled = 0
            bad = [self.columns[i - 1] for i in np.flatnonzero(np.isnan(block[first])) if i > 0]
            raise SimulationError(f"NaN in {', '.join(bad)} at t = {block[first, 0]:g}")
        self.blocks.append(block.copy())
        self._filled = 0

    def observe(self, step_index: int, time: float) -> None:
        if step_index % self.interval_steps == 0:
            self.sample(time)

    @property
    def rows(self) -> int:
        return sum(len(b) for b in self.blocks)

    def frame(self) -> pd.DataFrame:
        data = np.concatenate(self.blocks) if self.blocks else np.empty((0, len(self.columns) + 1))
        return pd.DataFrame(data, columns=["time", *self.columns])

    def finish(self, error: BaseException | None) -> None:
        """Write CSV and side file; a NaN found only now, in the last rows, still fails the run."""
        nan_error = None
        if self._filled:
            try:
                self._keep_block()
            except SimulationError as found:
                nan_error = None if error else found
                error = error or found
        try:
            self.csv_path.parent.mkdir(parents=True, exist_ok=True)
            self.frame().to_csv(self.csv_path, index=False, float_format="%.10g")
        except OSError as failure:
            raise CosimError(f"cannot write {self.csv_path}: {failure.strerror or failure}") from None
        side = dict(self.metadata)
        side.update({
            "csv": self.csv_path.name,
            "columns": ["time", *self.columns],
            "rows": self.rows,
            "status": "ok" if error is None else "failed",
            "error": None if error is None else str(error) or type(error).__name__,
            "wall_time_s": round(wallclock.perf_counter() - getattr(self, "_started", wallclock.perf_counter()), 3),
            "finished": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "versions": package_versions(),
        })
        try:
            self.csv_path.with_suffix(".json").write_text(json.dumps(side, indent=2) + "\n")
        except OSError as failure:
            raise CosimError(f"cannot write {self.csv_path.with_suffix('.json')}: {failure.strerror or failure}") \
                from None
        if nan_error is not None:
            raise nan_error


def scenario_metadata(path: Path, text: str, seeds: dict) -> dict:
    """What the side file says of the scenario: where it is, its hash, and the seeds in it."""
    return {"scenario": str(path), "scenario_sha256": hashlib.sha256(text.encode()).hexdigest(), "seeds": seeds}


class ProgressBar(Observer):
    """A tqdm bar on stderr that appears only when a run lasts longer than `delay` seconds."""

    def __init__(self, total_steps: int, label: str, delay: float = 2.0):
        self.total_steps, self.label, self.delay = total_steps, label, delay
        self.stride = max(1, total_steps // 200)

    def start(self, master: Master, time: float) -> None:
        self.bar = tqdm(total=self.total_steps, desc=self.label, unit="step", delay=self.delay, leave=False)

    def observe(self, step_index: int, time: float) -> None:
        if step_index % self.stride == 0:
            self.bar.update(step_index - self.bar.n)

    def finish(self, error: BaseException | None) -> None:
        if hasattr(self, "bar"):
            self.bar.close()

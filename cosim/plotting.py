"""Plots of result CSVs, for when a person would rather look than read."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402


def plot_result(frame: pd.DataFrame, path: str | Path, title: str = "") -> Path:
    """One panel per signal over time, stacked, written as PNG."""
    signals = [c for c in frame.columns if c != "time"]
    figure, axes = plt.subplots(len(signals), 1, sharex=True, figsize=(9, 1.6 * len(signals) + 0.8),
                                squeeze=False)
    for axis, name in zip(axes[:, 0], signals):
        axis.plot(frame["time"], frame[name], linewidth=1.0)
        axis.set_ylabel(name, rotation=0, ha="right", va="center", fontsize=8)
        axis.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time (s)")
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    path = Path(path)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path

"""Real signals to a running `cosim run` and `cosim campaign`: what is on disk afterwards, and that no process
and no scratch folder is left behind (issue 14 items 2-4, 6 and 13).

The run is open-loop's Model Exchange plant for 5000 s (about 10 minutes), so a signal lands inside CVode's
callbacks most of the time; rows reach the CSV every half second.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil
import pytest

from conftest import ROOT

CAMPAIGN = """
scenario = "{scenario}"
stop = 2000.0
seeds = 4
seed_parameters = ["adc.seed"]

[results]
variables = ["plant.w_m"]
"""


@pytest.fixture
def scratch():
    """A short TMPDIR for the command (a forkserver's socket path must stay under 108 characters)."""
    folder = Path(tempfile.mkdtemp(prefix="t14-", dir="/tmp"))
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


def start(scratch: Path, *args: str) -> subprocess.Popen:
    env = dict(os.environ, TMPDIR=str(scratch))
    return subprocess.Popen([sys.executable, "-m", "cosim", *args, "--no-progress"], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def rows_on_disk(csv: Path) -> int:
    return max(0, len(csv.read_bytes().splitlines()) - 1) if csv.exists() else 0


def wait_for(condition, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


def descendants(process: subprocess.Popen) -> list[psutil.Process]:
    return psutil.Process(process.pid).children(recursive=True)


def assert_all_gone(processes: list[psutil.Process], scratch: Path) -> None:
    """Every process the command started has ended, and every scratch folder is gone (within a few seconds:
    the janitor and the campaign's workers notice a killed parent within half a second)."""
    def gone() -> bool:
        alive = [p for p in processes if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
        return not alive and not list(scratch.iterdir())

    wait_for(gone, timeout=15)


@pytest.mark.parametrize("signals, code", [(["SIGINT"], 130), (["SIGINT", "SIGINT"], 130), (["SIGTERM"], 143)])
def test_a_signalled_run_keeps_every_row_and_says_so(tmp_path, scratch, signals, code):
    csv = tmp_path / "open-loop.csv"
    process = start(scratch, "run", "open-loop", "--stop-time", "5000", "--out", str(tmp_path))
    wait_for(lambda: rows_on_disk(csv) > 2000)  # a few flushes in
    children = descendants(process)
    on_disk = rows_on_disk(csv)
    for name in signals:
        process.send_signal(getattr(signal, name))
        time.sleep(0.1)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == code, stderr
    rows = rows_on_disk(csv)
    side = json.loads(csv.with_suffix(".json").read_text())
    assert rows >= on_disk  # what was on disk, and the rows since the last flush (none on a starved machine)
    assert side["status"] == f"interrupted ({signals[0]})" and side["rows"] == rows
    times = [float(line.split(",")[0]) for line in csv.read_text().splitlines()[1:]]
    assert times[-1] == side["time_reached"]
    assert max(abs(b - a - 0.005) for a, b in zip(times, times[1:])) < 1e-9  # no row lost between flushes
    assert stderr.strip().splitlines() == [f"interrupted ({signals[0]}); wrote {rows} rows (to t = "
                                           f"{side['time_reached']:g} s) to {csv} and its side file"]
    assert_all_gone(children, scratch)


def test_a_killed_run_keeps_all_but_the_last_second(tmp_path, scratch):
    csv = tmp_path / "open-loop.csv"
    process = start(scratch, "run", "open-loop", "--stop-time", "5000", "--out", str(tmp_path))
    wait_for(lambda: rows_on_disk(csv) > 2000)
    children = descendants(process)
    on_disk = rows_on_disk(csv)
    time.sleep(1.0)
    process.kill()
    process.communicate(timeout=60)
    rows = rows_on_disk(csv)
    assert rows > on_disk  # rows of the second before the kill reached the disk
    assert csv.read_bytes().endswith(b"\n")  # whole rows only
    side = json.loads(csv.with_suffix(".json").read_text())
    assert side["status"] == "running" and 0 < side["rows"] <= rows
    assert_all_gone(children, scratch)  # the janitor removed the extracted FMU


def test_ctrl_c_before_the_first_row_says_what_was_written(tmp_path, scratch):
    """Ctrl-C while the plant is being instantiated: the header and a side file exist and the message says so
    (main said "results recorded so far were written" and had written nothing)."""
    csv = tmp_path / "open-loop.csv"
    process = start(scratch, "run", "open-loop", "--stop-time", "5000", "--out", str(tmp_path))
    wait_for(lambda: csv.with_suffix(".json").exists())
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130 and "Traceback" not in stderr
    side = json.loads(csv.with_suffix(".json").read_text())
    assert side["status"] == "interrupted (SIGINT)" and side["rows"] == rows_on_disk(csv)
    assert stderr.strip().splitlines() == [line for line in stderr.strip().splitlines()
                                           if line.startswith(f"interrupted (SIGINT); wrote {side['rows']} rows")]


@pytest.mark.parametrize("signals, code", [(["SIGINT"], 130), (["SIGINT", "SIGINT"], 130), (["SIGTERM"], 143),
                                           (["SIGKILL"], -9)])
def test_a_signalled_campaign_leaves_no_process_behind(tmp_path, scratch, signals, code):
    campaign = tmp_path / "long.toml"
    campaign.write_text(CAMPAIGN.format(scenario=ROOT / "tests" / "campaigns" / "noisy-plant.toml"))
    process = start(scratch, "campaign", str(campaign), "--workers", "2", "--out", str(tmp_path / "out"))
    wait_for(lambda: len(descendants(process)) >= 4 and (tmp_path / "out" / "long.json").exists())
    time.sleep(1.0)  # the workers are running points
    children = descendants(process)
    for name in signals:
        process.send_signal(getattr(signal, name))
        time.sleep(0.1)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == code, stderr
    if signals[0] != "SIGKILL":
        side = json.loads((tmp_path / "out" / "long.json").read_text())
        assert side["status"] == f"interrupted ({signals[0]})" and side["finished_points"] == 0
        assert stderr.strip().splitlines() == [f"interrupted ({signals[0]}); 0 of 4 points are finished and stored "
                                               f"in {tmp_path / 'out' / 'points'}; run the campaign again to run "
                                               f"the others"]
    assert_all_gone(children, scratch)


def test_a_signal_at_a_callbacks_first_bytecode_is_kept_not_lost_in_ctypes():
    """Python may handle a signal at a callback's first bytecode, before its `try` (CI saw exit 4 and exit 0
    after a Ctrl-C): the handler, given that frame, keeps the interrupt; the next callback stops at once and
    the interrupt is raised as soon as no callback runs."""
    from cosim import interrupts

    frames, errors = [], []
    callback = interrupts.guarded(lambda: frames.append(sys._getframe(1)), lambda error: errors.append(error) or -1)
    callback()  # frames[0]: the callback's own frame, as the handler would see it at its first bytecode
    with interrupts.signals_stop_the_run():
        interrupts._stop(signal.SIGINT, frames[0])  # does not raise: it would have raised into ctypes
        assert callback() == -1 and len(frames) == 1 and isinstance(errors[0], interrupts.Interrupted)
        with pytest.raises(interrupts.Interrupted):
            time.sleep(1.0)  # the kept interrupt is raised here, outside any callback
    assert interrupts._pending is None

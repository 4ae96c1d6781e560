"""Run a campaign: check it, skip the points already finished, run the rest, collect one table.

The table `<out>/<name>.csv` has a row per point and result time (point, id, seed, the parameters, time,
the collected columns, status, error), sorted by point and time; `<out>/<name>.json` says what ran where.
Every finished point is stored in `<out>/points/` as it completes, so a campaign that is stopped and run
again reruns only what is missing or failed.
"""

from __future__ import annotations

import json
import time as wallclock
from collections import Counter
from dataclasses import dataclass
from datetime import datetime, timezone
from importlib.metadata import version
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from cosim.campaign.executors import Executor, executor
from cosim.campaign.fingerprints import fingerprints
from cosim.captured_output import captured_output
from cosim.campaign.points import Point, expand
from cosim.campaign.spec import Campaign, load_campaign
from cosim.campaign.store import PointStore
from cosim.campaign.worker import Job, failed_result, run_point
from cosim.errors import CosimError, check_argument
from cosim.interrupts import Interrupted
from cosim.observers import package_versions, portable_path
from cosim.scenario import Scenario, bound_problem, load_scenario


@dataclass
class CampaignResult:
    campaign: Campaign
    table: pd.DataFrame
    csv_path: Path
    points: int
    ok: int
    failed: int
    reused: int  # points whose stored result was taken instead of running them again
    ran: int  # co-simulations run this time
    executor: str  # where the points ran; "" when none had to
    wall_time: float


def _refused(campaign: Campaign, sets: list[str]) -> bool:
    try:
        load_scenario(campaign.scenario, campaign.stop, sets)
    except CosimError:
        return True
    return False


def _culprit(campaign: Campaign, point: Point) -> str:
    """The campaign key the scenario refuses: the stop time, else the first parameter it refuses on its own."""
    if _refused(campaign, []):
        return "stop" if campaign.stop is not None else "scenario"
    for key, assignment in zip(campaign.parameter_keys(), point.sets):
        if _refused(campaign, [assignment]):
            return key
    return "scenario"


def _check_declared_bounds(campaign: Campaign, scenario: Scenario, points: list[Point]) -> None:
    """Every point's value for an FMU variable within the min and max the FMU declares, checked for all
    points before anything runs (the scenario loader sees only the first point's)."""
    for point in points:
        for name, value in point.parameters.items():
            slave, _, variable = name.partition(".")
            info = scenario.slaves[slave].variables.get(variable) if slave in scenario.slaves else None
            if info is None or isinstance(value, (bool, str)):
                continue
            problem = bound_problem(slave, info, value)
            if problem:
                raise campaign.error(f"{'grid' if name in campaign.grid else 'sample'}.{name}",
                                     f"point {point.index}: {problem}")


def prepare_jobs(campaign: Campaign) -> list[Job]:
    """One job per point, after loading the scenario with the first point's values: an unknown parameter,
    a bad stop time, a value outside an FMU's declared bounds or a result column that is not recorded fails
    here, before anything runs. The loaded scenario's fingerprints (its FMUs, code and packages) go into the
    points' ids."""
    first = expand(campaign)[0]
    try:
        scenario = load_scenario(campaign.scenario, campaign.stop, list(first.sets))
    except CosimError as error:
        raise campaign.error(_culprit(campaign, first), str(error)) from None
    points = expand(campaign, fingerprints(scenario))
    _check_declared_bounds(campaign, scenario, points)
    columns = tuple(campaign.columns(scenario.record_columns))
    times = campaign.result_times(scenario.start, scenario.stop)
    return [Job(str(campaign.scenario), campaign.stop, columns, times, point) for point in points]


def _identified(point: Point, result: pd.DataFrame) -> pd.DataFrame:
    """The stored result with the columns that say which point it belongs to in front."""
    identity = pd.DataFrame({"point": point.index, "id": point.id, "seed": point.seed, **point.parameters},
                            index=result.index)
    return pd.concat([identity, result], axis=1)


def _write_side_file(path: Path, campaign: Campaign, summary: dict) -> None:
    versions = package_versions() | {name: version(name) for name in ("dask", "distributed")}
    side = {"campaign": portable_path(campaign.path), "campaign_sha256": campaign.sha256,
            "scenario": portable_path(campaign.scenario), "scenario_sha256": campaign.scenario_sha256, **summary,
            "finished": datetime.now(timezone.utc).isoformat(timespec="seconds"), "versions": versions}
    try:
        path.write_text(json.dumps(side, indent=2) + "\n")
    except OSError as error:
        raise CosimError(f"cannot write {path}: {error.strerror or error}") from None


def _run(chosen: Executor, pending: list[Job], store: PointStore, points_per_id: Counter, bar: tqdm) -> None:
    """Run the jobs, storing each result as it arrives (a lost worker's job is a failed result too)."""
    counts = {"ok": 0, "failed": 0}
    for job, outcome in chosen.completed(run_point, pending):
        result = outcome if isinstance(outcome, pd.DataFrame) else failed_result(job, outcome)
        store.save(job.point.id, result)
        counts[result["status"].iloc[0]] += points_per_id[job.point.id]
        bar.set_postfix(counts, refresh=False)
        bar.update(points_per_id[job.point.id])


def run_campaign(campaign: Campaign | str | Path, out_dir: str | Path, workers: int | None = None,
                 scheduler: Any = None, progress: bool = True) -> CampaignResult:
    """Run every point not yet finished in `out_dir` on a process pool of `workers` processes (default: one per
    core), or on the Dask cluster of `scheduler` (an address or a `distributed.Client`); write the table."""
    started = wallclock.perf_counter()
    check_argument("run_campaign", "campaign", campaign, (Campaign, str, Path))
    check_argument("run_campaign", "out_dir", out_dir, (str, Path))
    check_argument("run_campaign", "workers", workers, (int, type(None)))
    check_argument("run_campaign", "progress", progress, bool)
    campaign = campaign if isinstance(campaign, Campaign) else load_campaign(campaign)
    jobs = prepare_jobs(campaign)
    points = [job.point for job in jobs]
    out_dir = Path(out_dir)
    store = PointStore(out_dir / "points")
    first = jobs[0]
    rows = None if first.times is None else len(first.times)  # None: every recorded row (results.times = "all")
    finished = {p.id for p in points if store.finished(p.id, first.columns, rows) is not None}
    pending = list({job.point.id: job for job in jobs if job.point.id not in finished}.values())
    reused = sum(p.id in finished for p in points)
    chosen = executor(workers, scheduler, at_most=len(pending))
    csv_path = out_dir / f"{campaign.name}.csv"
    side_path = csv_path.with_suffix(".json")
    log: list[str] = []
    if pending:
        _write_side_file(side_path, campaign, {"status": "running", "executor": chosen.description,
                                               "points": len(points), "reused": reused})
        try:  # what the pool's processes print (a worker killed while it starts, say) goes into the log
            with captured_output() as output:
                try:
                    with chosen, tqdm(total=len(points), initial=reused, desc=campaign.name, unit="point",
                                      disable=None if progress else True) as bar:  # None: off unless a TTY
                        _run(chosen, pending, store, Counter(p.id for p in points), bar)
                finally:
                    log = output.lines()
        except KeyboardInterrupt as error:
            stopped = error if isinstance(error, Interrupted) else Interrupted()
            done = sum(store.finished(p.id, first.columns, rows) is not None for p in points)
            _write_side_file(side_path, campaign, {"status": f"interrupted ({stopped.signal_name})",
                                                   "executor": chosen.description, "points": len(points),
                                                   "finished_points": done, "log": log})
            stopped.written = (f"{done} of {len(points)} points are finished and stored in {store.directory}; "
                               f"run the campaign again to run the others")
            raise stopped from None
    stored = {p.id: store.load(p.id) for p in points}
    table = pd.concat([_identified(p, stored[p.id]) for p in points], ignore_index=True)
    try:
        table.to_csv(csv_path, index=False)
    except OSError as error:
        raise CosimError(f"cannot write {csv_path}: {error.strerror or error}") from None
    ok = sum(bool((stored[p.id]["status"] == "ok").all()) for p in points)
    result = CampaignResult(campaign, table, csv_path, len(points), ok, len(points) - ok, reused, len(pending),
                            chosen.description if pending else "", wallclock.perf_counter() - started)
    _write_side_file(side_path, campaign, {
        "status": "ok" if not result.failed else "points failed", "executor": result.executor, "points": result.points, "ok": result.ok, "failed": result.failed,
        "reused": result.reused, "ran": result.ran, "columns": list(table.columns),
        "wall_time_s": round(result.wall_time, 3), "log": log})
    return result

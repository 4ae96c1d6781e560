"""Campaign throughput: co-simulations per second with 1 and 2 pool workers, and the scaling efficiency.

    python benchmarks/campaign.py               # 8 points of 20 s of the identification scenario
    python benchmarks/campaign.py --repeat 3    # best of three for each worker count

The campaign (load frictions x ADC noise seeds) runs once to start the forkserver, which imports the package
once per process; that start-up is reported on its own, and each timed run writes into a fresh folder, so
no point is reused. Efficiency = (throughput with 2 workers / throughput with 1) / 2: 1.0 is perfect
scaling. This machine has 2 cores and is shared with other work, so the figures vary from run to run.
A Dask LocalCluster with 2 worker processes runs the same campaign for comparison.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from cosim.campaign import expand, load_campaign, run_campaign  # noqa: E402

CAMPAIGN = """
scenario = "{scenario}"
stop = {stop}
seeds = 2
seed_parameters = ["adc.seed"]

[grid]
"plant.Bl" = [0.4, 0.6, 0.8, 1.0]

[results]
variables = ["identification.*"]
"""


def timed(campaign: Path, out: Path, **executor) -> float:
    started = time.perf_counter()
    result = run_campaign(campaign, out, progress=False, **executor)
    elapsed = time.perf_counter() - started
    if result.failed or result.reused:
        raise SystemExit(f"benchmark campaign: {result.failed} points failed, {result.reused} reused")
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1, help="runs per worker count, best kept (default 1)")
    parser.add_argument("--stop", type=float, default=20.0, help="simulated seconds per point (default 20)")
    args = parser.parse_args()
    load_before = os.getloadavg()[0]

    scenario = HERE.parent / "scenarios" / "identification.toml"
    with tempfile.TemporaryDirectory(prefix="cosim-campaign-bench-") as folder:
        work = Path(folder)
        campaign, warm_up = work / "bench.toml", work / "warm-up.toml"
        campaign.write_text(CAMPAIGN.format(scenario=scenario, stop=args.stop))
        warm_up.write_text(CAMPAIGN.format(scenario=scenario, stop=0.5))
        points = len(expand(load_campaign(campaign)))
        start_up = timed(warm_up, work / "warm-up", workers=1)
        best = {workers: min(timed(campaign, work / f"run-{workers}-{k}", workers=workers) for k in range(args.repeat))
                for workers in (1, 2)}
        throughput = {workers: points / seconds for workers, seconds in best.items()}

        from distributed import LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
            timed(warm_up, work / "dask-warm-up", scheduler=cluster.scheduler_address)
            dask_seconds = timed(campaign, work / "dask", scheduler=cluster.scheduler_address)

    print(f"campaign: {points} points of {args.stop:g} s of scenarios/identification.toml; {os.cpu_count()} cores, "
          f"shared (load average {load_before:.1f} before, {os.getloadavg()[0]:.1f} after); best of {args.repeat}")
    print(f"pool start-up (forkserver importing the package, once per process, not in the times below): "
          f"{start_up:.1f} s")
    for workers in (1, 2):
        print(f"process pool, {workers} worker{'s' if workers > 1 else ' '}: {best[workers]:6.2f} s  "
              f"{throughput[workers]:.2f} co-simulations/s")
    print(f"Dask LocalCluster, 2 workers: {dask_seconds:6.2f} s  {points / dask_seconds:.2f} co-simulations/s")
    print(f"scaling efficiency (throughput_2 / throughput_1) / 2 = {throughput[2] / throughput[1] / 2:.2f}")


if __name__ == "__main__":
    main()

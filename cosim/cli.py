"""The `cosim` command: run scenarios, inspect FMUs, compare results, export Modelica models and Python slaves
as FMUs.

Every error the user can cause is one line on stderr and a non-zero exit code, never a traceback.
"""

from __future__ import annotations

import argparse
import os
import select
import signal
import sys
import time
from pathlib import Path

import numpy as np

from cosim import __version__
from cosim.errors import CosimError, SimulationError, shown
from cosim.export import INTERFACES
from cosim.interrupts import signals_stop_the_run

EXIT_ERROR = 2  # a mistake in the input
EXIT_OUTSIDE_TOLERANCE = 1
EXIT_POINTS_FAILED = 1
EXIT_INTERNAL = 3
EXIT_RUN_FAILED = 4  # a slave failed during the run (an FMU error, a NaN); the rows so far are written
EXIT_SIGNAL = 128  # plus the signal's number: 130 after Ctrl-C, 143 after SIGTERM, as a shell reports them


def _run(args: argparse.Namespace) -> int:
    from cosim.scenario import load_scenario
    from cosim.simulation import run

    started = time.perf_counter()
    scenario = load_scenario(args.scenario, args.stop_time, args.set, args.fmu, args.step)
    for warning in scenario.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    csv_path = Path(args.out) / scenario.record_file
    try:
        result = run(scenario, args.out, progress=not args.no_progress)
    finally:
        if args.verbose:
            _show_log(csv_path.with_suffix(".json"))
    written = [result.csv_path.with_suffix(".json").name]
    if args.plot:
        from cosim.plotting import plot_result

        units = {column: scenario.unit_of(column) for column in scenario.record_columns}
        written.append(plot_result(result.frame, result.csv_path.with_suffix(".png"), scenario.name, units).name)
    ended = f"; {result.terminated}" if result.terminated else ""
    print(f"{result.scenario.name}: wrote {result.csv_path} ({result.rows} rows, {len(scenario.record_columns) + 1} "
          f"columns) and {', '.join(written)} in {time.perf_counter() - started:.1f} s{ended}")
    for name, text in result.summaries.items():
        print(f"  {name}: {text}")
    return 0


def _first_sentence(path: Path) -> str:
    """A connection or campaign file's description up to its first full stop (not an abbreviation's), on one
    line of at most 100 characters."""
    import re
    import textwrap
    import tomllib

    try:
        description = tomllib.loads(path.read_text(encoding="utf-8")).get("description", "")
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        return f"(unreadable: {shown(str(error), 60, quote=False)})"
    text = " ".join(str(description).split())
    first = re.split(r"(?<!Fig)(?<!Eq)(?<!e\.g)(?<!i\.e)\.\s+(?=[A-Z(])", text)[0].rstrip(".")
    return textwrap.shorten(first + ".", 100, placeholder=" ...") if text else "(no description)"


def _list(args: argparse.Namespace) -> int:
    from cosim.observers import REPOSITORY

    folder = REPOSITORY / "scenarios"
    for title, files, how in (("scenarios", sorted(folder.glob("*.toml")), "cosim run NAME"),
                              ("campaigns", sorted((folder / "campaigns").glob("*.toml")),
                               "cosim campaign scenarios/campaigns/NAME.toml")):
        print(f"{title} ({how}):")
        width = max((len(f.stem) for f in files), default=0)
        for file in files:
            print(f"  {file.stem:<{width}}  {_first_sentence(file)}")
    return 0


def _show_log(side_file: Path) -> None:
    """-v: what the FMUs, the solver and the numerics printed during the run (kept in the side file)."""
    import json

    try:
        lines = json.loads(side_file.read_text()).get("log", [])
    except (OSError, ValueError):
        return
    for line in lines:
        print(f"log: {line}", file=sys.stderr)


_KIND_LABELS = {"CoSimulation": "Co-Simulation", "ModelExchange": "Model Exchange",
                "ScheduledExecution": "Scheduled Execution"}


def _slave_type_info(type_name: str) -> int:
    """`cosim info TYPE`: a Python slave type's parameters, from their declarations."""
    from cosim.slaves.python_slave import slave_class

    cls = slave_class(type_name)
    print(f"{type_name} (Python slave {cls.__module__}.{cls.__name__})")
    print(f"  {(cls.__doc__ or sys.modules[cls.__module__].__doc__ or '').strip().splitlines()[0]}")
    print()
    width = max([len(p.name) for p in cls.PARAMETERS] + [9])
    print(f"  {'parameter':<{width}}  {'kind':<7}  {'default':<16}  {'allowed':<24}  {'unit':<6}  description")
    for p in cls.PARAMETERS:
        print(f"  {p.name:<{width}}  {p.kind:<7}  {p.default_text():<16}  {p.range_text() or '-':<24}  "
              f"{p.unit:<6}  {p.description}")
    return 0


def _ssp_info(path: Path) -> int:
    """`cosim info SYSTEM.ssp`: the system's run, components, connections and parameters, checked against
    SSP 1.0 (the FMUs are not opened: that is the run's check)."""
    from cosim.ssp.system_structure import read_system_structure

    system = read_system_structure(path)
    step = f"step {system.experiment['step']} s" if "step" in system.experiment else "no step (give --step)"
    stop = "no stop (give --stop-time)" if system.stop is None else f"{system.stop:g} s"
    print(f"{path}")
    print(f"  system       {system.name}{f': {system.description}' if system.description else ''}")
    print(f"  run          {system.start or 0.0:g} .. {stop}, {step}")
    print(f"\n  components ({len(system.components)})")
    width = max(len(name) for name in system.components)
    for name, c in system.components.items():
        kinds = [k.kind for k in c.connectors.values()]
        counts = ", ".join(f"{kinds.count(k)} {k}s" for k in dict.fromkeys(kinds))
        print(f"    {name:<{width}}  {c.source}  {c.interface or 'any'}  {counts or 'no connectors'}")
    print(f"\n  connections ({len(system.links)})")
    for link in system.links:
        mapped = "" if (link.factor, link.offset) == (1.0, 0.0) else f"  (x {link.factor:g} + {link.offset:g})"
        print(f"    {'.'.join(link.source)} -> {'.'.join(link.target)}{mapped}")
    parameters = [(f"{name}.{v}", value) for name, c in system.components.items() for v, value in c.start.items()]
    print(f"\n  parameters ({len(parameters)})")
    for name, value in parameters:
        print(f"    {name} = {value!r}")
    return 0


def _export_ssp(args: argparse.Namespace) -> int:
    from cosim.scenario import load_scenario
    from cosim.ssp.writer import export_ssp

    scenario = load_scenario(args.scenario, sets=args.set)
    path = export_ssp(scenario, args.output, args.python_slaves_as_fmus)
    print(f"wrote {path} ({len(scenario.slaves)} components, {len(scenario.connections)} connections, "
          f"{sum(len(v) for v in scenario.start_values.values())} parameters)")
    return 0


def _info(args: argparse.Namespace) -> int:
    from cosim.slaves.fmi_variables import clocks, declared_variables
    from cosim.slaves.fmu_slave import offered_kinds, read_fmu
    from cosim.slaves.python_slave import registered_types

    if args.fmu in registered_types() and not Path(args.fmu).exists():
        return _slave_type_info(args.fmu)
    if args.fmu.endswith(".ssp"):
        return _ssp_info(Path(args.fmu))
    description = read_fmu(args.fmu)
    print(f"{args.fmu}")
    print(f"  model        {description.modelName}")
    if description.description:
        print(f"  description  {description.description}")
    print(f"  FMI version  {description.fmiVersion}")
    print(f"  kind         {', '.join(_KIND_LABELS[k] for k in offered_kinds(description))}")
    print(f"  states       {description.numberOfContinuousStates}")
    print(f"  generated by {description.generationTool or 'unknown'}")
    if clocks(description):
        print(f"  clocks       {', '.join(clocks(description))} (not supported: cosim activates no clocks)")
    variables, _ = declared_variables(description)
    shown = ("input", "output", "parameter") + (("local",) if args.all else ())
    rows = [v for v in variables.values() if v.causality.value in shown]
    rows.sort(key=lambda v: shown.index(v.causality.value))
    width = max([len(v.name) for v in rows] + [8])
    print()
    print(f"  {'variable':<{width}}  {'causality':<9}  {'type':<11}  {'unit':<9}  {'start':>10}  description")
    for v in rows:
        start = "" if v.start is None else (f"{v.start:.6g}" if isinstance(v.start, float) else
                                             v.start.hex() if isinstance(v.start, bytes) else repr(v.start))
        print(f"  {v.name:<{width}}  {v.causality.value:<9}  {v.fmi_type:<11}  {v.unit:<9}  {start:>10}  "
              f"{v.description}")
    hidden = len(variables) - len(rows)
    if hidden and not args.all:
        print(f"\n  ({hidden} local variables not shown; use --all)")
    return 0


def _compare(args: argparse.Namespace) -> int:
    from cosim.compare import compare_files

    mapping = {}
    for item in args.map:
        a_name, sep, b_name = item.partition("=")
        if not sep or not a_name or not b_name:
            raise CosimError(f"--map {item}: expected A_COLUMN=REFERENCE_COLUMN")
        mapping[a_name] = b_name
    comparison = compare_files(args.a, args.b, args.rtol, args.atol, args.prefix, mapping)
    for name in comparison.only_in_a + comparison.only_in_b:
        print(f"note: '{name}' is in only one of the files; not compared", file=sys.stderr)
    for note in comparison.skipped:
        print(f"note: {note}; not compared", file=sys.stderr)
    (a0, a1), (b0, b1) = comparison.span_a, comparison.span_b
    print(f"time span: {a0:g} .. {a1:g} s, reference {b0:g} .. {b1:g} s"
          f"{'' if comparison.covered else ': does NOT cover the reference (truncated result)'}")
    width = max(len(s.name) for s in comparison.signals)
    print(f"  {'signal':<{width}}  {'max |error|':>12}  {'at t':>10}  {'allowed':>10}  verdict")
    for s in comparison.signals:
        error = f"{s.max_error:.0f} differ" if s.exact else f"{s.max_error:.4g}"
        allowed = "exact" if s.exact else f"{s.allowed:.4g}"
        print(f"  {s.name:<{width}}  {error:>12}  {s.time_of_max:>10g}  {allowed:>10}  "
              f"{'ok' if s.passed else 'OUTSIDE'}")
    outside = [s for s in comparison.signals if not s.passed]
    verdict = "within" if comparison.passed else "OUTSIDE"
    print(f"{len(comparison.signals)} signals compared, {len(outside)} outside the tube "
          f"(rtol={args.rtol:g}, atol={args.atol:g}){'' if comparison.covered else ', time span not covered'}: "
          f"{verdict} tolerance")
    worst = comparison.worst
    print(f"worst signal: {worst.name}: |error| = {worst.max_error:.4g} at t = {worst.time_of_max:g} "
          f"(allowed {worst.allowed:.4g})")
    return 0 if comparison.passed else EXIT_OUTSIDE_TOLERANCE


def _identify(args: argparse.Namespace) -> int:
    from cosim.studies.identification import identify

    started = time.perf_counter()
    study = identify(args.scenario, args.out, args.set, progress=not args.no_progress)
    best = study.best
    print(f"{study.scenario.name}: order {study.scan.chosen} chosen at {study.rate:g} Hz; best model {best.method}: "
          f"{best.validation.test} {best.validation.ncc:.5f}, ZC {best.validation.zc:+.5f}, bound {best.validation.bound:.5f} "
          f"({'pass' if best.validation.passed else 'FAIL'}); wrote {', '.join(str(f) for f in study.files)} "
          f"in {time.perf_counter() - started:.1f} s")
    return 0


def _performance(args: argparse.Namespace) -> int:
    from cosim.studies.performance import evaluate

    started = time.perf_counter()
    study = evaluate(args.scenario, args.out, args.set, progress=not args.no_progress)
    unjudged = 0
    for step in study.steps:
        unjudged += not step.judged
        for figure, (value, limit) in step.violations.items():
            verdict = "violated" if step.judged else "not judged (during the controller's warm-up)"
            print(f"{verdict}: step at t = {step.start:g} s to {step.setpoint:g}: {figure} {value:.3g} > {limit:g}")
    judged = len(study.steps) - unjudged
    print(f"{study.scenario.name}: {judged} judged steps, requirement {'met' if study.met else 'VIOLATED'}"
          f"{f' ({unjudged} during the warm-up not judged)' if unjudged else ''}, Adaptive Space at the end "
          f"{study.final_as:g}; wrote "
          f"{', '.join(str(f) for f in study.files)} in {time.perf_counter() - started:.1f} s")
    return 0 if study.met else EXIT_OUTSIDE_TOLERANCE


def _campaign(args: argparse.Namespace) -> int:
    from cosim.campaign import load_campaign, run_campaign

    campaign = load_campaign(args.campaign)
    result = run_campaign(campaign, args.out or Path("out") / campaign.name, args.workers, args.scheduler,
                          progress=not args.no_progress)
    failed = result.table[result.table["status"] == "failed"].drop_duplicates("point")
    for _, row in failed.head(5).iterrows():
        print(f"failed: point {row['point']} ({row['id']}): {row['error']}", file=sys.stderr)
    if len(failed) > 5:
        print(f"failed: ... and {len(failed) - 5} more points; see the table", file=sys.stderr)
    where = f" on {result.executor}" if result.ran else ""
    print(f"{campaign.name}: {result.points} points, {result.ok} ok, {result.failed} failed ({result.reused} "
          f"reused, {result.ran} run{where}); wrote {result.csv_path} and "
          f"{result.csv_path.with_suffix('.json').name} in {result.wall_time:.1f} s")
    return EXIT_POINTS_FAILED if result.failed else 0


def _diagnose(args: argparse.Namespace) -> int:
    started = time.perf_counter()
    if args.online:
        return _online_diagnosis(args, started)
    from cosim.studies.diagnosis import diagnose

    campaigns = {k: tuple(v) for k, v in (("train_campaigns", args.train), ("test_campaigns", args.test)) if v}
    setting = "closed-loop" if args.closed_loop else "open-loop"
    out = args.out or Path("out") / ("diagnosis-closed-loop" if args.closed_loop else "diagnosis")
    study = diagnose(out, setting, workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress,
                     from_tables=args.from_tables, **campaigns)
    chosen = study.chosen
    accuracies = ", ".join(f"{name} {100 * e.accuracy:.2f} %" for name, e in chosen.evaluations.items())
    print(f"diagnosis: {chosen.scan.best} trees on {chosen.definition.representation} features "
          f"({study.train_points} training co-simulations); test accuracy {accuracies}; wrote "
          f"{', '.join(str(f) for f in study.files)} in {time.perf_counter() - started:.1f} s")
    return 0


def _adaptation(args: argparse.Namespace) -> int:
    from cosim.studies.adaptation import run_study

    started = time.perf_counter()
    study = run_study(args.out, args.workers, args.scheduler, progress=not args.no_progress)
    for s in study.summaries:
        floor = "never" if s.floor is None else f"from severity {s.floor:g} ({s.parameter} = {s.value_at(s.floor):.4g})"
        print(f"{s.mode}: AS at its floor {floor}; fail limit {s.parameter} = {s.fail_limit:g}")
    print(f"adaptation: wrote {', '.join(str(f) for f in study.files)} in {time.perf_counter() - started:.1f} s")
    return 0


def _lifetime(args: argparse.Namespace) -> int:
    from cosim.studies.lifetime import run_study

    started = time.perf_counter()
    study = run_study(args.out, args.full, args.workers, args.scheduler, progress=not args.no_progress)
    ext = study.extension
    low, high = ext.interval()
    for seed, static, adaptive in zip(ext.seeds, ext.static, ext.adaptive):
        if len(ext.seeds) <= 3:
            print(f"seed {seed}: static FLC {static:.0f} cycles, adaptive FLC {adaptive:.0f} cycles")
    interval = f" (95 % interval {low:.0f} .. {high:.0f}, {len(ext.seeds)} seeds)" if np.isfinite(low) else ""
    print(f"lifetime: static FLC {ext.static.mean():.0f} cycles, adaptive FLC {ext.adaptive.mean():.0f} cycles: "
          f"extension {ext.differences.mean():+.0f} cycles{interval} (the paper: +514 for one life)")
    for prognosis in study.prognostics[:1] if not study.full else []:
        print(f"online RUL of seed {prognosis.life.seed}: the 97 % band covers the true RUL in "
              f"{prognosis.coverage:.0%} of its {len(prognosis.times)} cycles")
    print(f"lifetime: wrote {', '.join(str(f) for f in study.files)} in {time.perf_counter() - started:.0f} s")
    return 0


def _online_diagnosis(args: argparse.Namespace, started: float) -> int:
    from cosim.studies.online_diagnosis import online_study

    for option in ("closed_loop", "train", "test", "from_tables"):
        if getattr(args, option):
            raise CosimError(f"--online: cannot be combined with --{option.replace('_', '-')}")
    study = online_study(args.out or Path("out") / "diagnosis-online", workers=args.workers,
                         scheduler=args.scheduler, progress=not args.no_progress)
    print(f"online diagnosis: chosen {study.chosen} (the scenario applies {study.scenario_rule}); the replay "
          f"agrees with the slave in {100 * study.agreement:.1f} % of the seconds; wrote "
          f"{', '.join(str(f) for f in study.files)} in {time.perf_counter() - started:.1f} s")
    return 0


def _executor_arguments(command: argparse.ArgumentParser) -> None:
    """Where campaign points run, shared by the commands that run campaigns."""
    command.add_argument("--workers", type=int, metavar="N",
                         help="processes of the local pool (default: one per core)")
    command.add_argument("--scheduler", metavar="ADDRESS",
                         help="run on the Dask cluster of this scheduler, e.g. tcp://10.0.0.5:8786, instead")
    command.add_argument("--no-progress", action="store_true", help="no progress bar")


CAMPAIGN_FORMAT = """\
the campaign file (TOML):
  scenario = "../scenarios/open-loop.toml"  # relative to the campaign file, or a scenario name
  stop = 5.0                                # optional: instead of the scenario's stop time
  seeds = 3                                 # optional: seeds first_seed .. first_seed + seeds - 1 (default 1)
  first_seed = 1                            # optional (default 1)
  seed_parameters = ["adc.seed"]            # the parameters that take a point's seed

  [grid]                                    # every combination of these values
  "plant.Bl" = [0.4, 0.8]

  [sample]                                  # count draws per grid combination, seeded by seed
  count = 4
  seed = 7
  "plant.Ra" = { uniform = [0.8, 2.0] }     # or { loguniform | integers = [low, high] }, { choice = [values] }

  [results]
  variables = ["plant.w_m", "identification.pole*"]   # recorded columns (patterns); default all
  times = [4.0, 5.0]                        # a row per time per point (the nearest recorded); default the stop;
                                            # "all": every recorded row (a life run to failure)

Parameters are set as with `cosim run --set`. DIR/NAME.csv holds a row per point and time (point, id,
seed, the parameters, time, the columns, status, error), DIR/NAME.json what ran where. Finished points are
kept in DIR/points/ and not run again when the campaign is run again; failed points are retried. Exit code
1 when a point failed (the table is still written).
"""


def _build_fmu(args: argparse.Namespace) -> int:
    from cosim.export.fmu_builder import build_fmu

    output = args.output or Path("fmus") / f"{args.model.rpartition('.')[2]}.fmu"
    started = time.perf_counter()
    path = build_fmu(args.modelica_file, args.model, output, args.fmi_version, args.interface)
    kind = {"model-exchange": "Model Exchange", "co-simulation": "Co-Simulation"}[args.interface]
    print(f"wrote {path} (FMI {args.fmi_version}.0 {kind}, validated) in {time.perf_counter() - started:.1f} s")
    return 0


def _export_slave(args: argparse.Namespace) -> int:
    from cosim.export.slave_fmu import export_slave
    from cosim.scenario import parse_value
    from cosim.slaves.parameters import ParameterError

    parameters = {}
    for item in args.set:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise CosimError(f"--set {shown(item, quote=False)}: expected NAME=VALUE")
        parameters[name] = parse_value(text)
    started = time.perf_counter()
    try:
        path = export_slave(args.type, parameters, args.output, args.fmi)
    except ParameterError as error:
        raise CosimError(f"--set {error.parameter}: {error.problem}") from None
    print(f"wrote {path} ({args.type} as an FMI {args.fmi}.0 Co-Simulation FMU, validated) in "
          f"{time.perf_counter() - started:.1f} s; it runs where a Python has cosim {__version__} installed")
    return 0


def _scenario_arguments(command: argparse.ArgumentParser, default_out: str) -> None:
    """The argument and options every command that runs a scenario shares."""
    command.add_argument("scenario", metavar="SCENARIO")
    command.add_argument("--out", default=default_out, metavar="DIR",
                         help=f"where to write results (default: ./{default_out})")
    command.add_argument("--set", action="append", default=[], metavar="SLAVE.NAME=VALUE",
                         help="override a start value or parameter (repeatable), e.g. --set plant.Bl=0.8")
    command.add_argument("--no-progress", action="store_true", help="no progress bar")


def _slave_types_epilog() -> str:
    from cosim.slaves.python_slave import registered_types

    return f"Python slave types (their parameters: cosim info TYPE): {', '.join(registered_types())}"


class _Parser(argparse.ArgumentParser):
    """argparse, but a mistake in the arguments is one line (and exit 2), as every other input mistake; with
    `lists_slave_types`, the help ends with the Python slave types (imported only when the help is shown)."""

    lists_slave_types = False

    def format_help(self) -> str:
        return super().format_help() + (f"\n{_slave_types_epilog()}\n" if self.lists_slave_types else "")

    def error(self, message: str):
        self.exit(2, f"error: {self.prog}: {shown(message, 200, quote=False)} (see {self.prog} --help)\n")


def parser() -> argparse.ArgumentParser:
    main = _Parser(
        prog="cosim", description="FMI co-simulation of the anode voltage regulator: run scenarios written as "
                                  "TOML connection files, inspect and export FMUs, compare results.")
    main.add_argument("--version", action="version", version=f"cosim {__version__}")
    commands = main.add_subparsers(dest="command", required=True, metavar="COMMAND")

    listing = commands.add_parser("list", help="list the scenarios and campaigns there are, with what each does",
                                  description="List the project's scenarios (scenarios/*.toml, run by bare name) "
                                              "and campaigns (scenarios/campaigns/*.toml), each with the first "
                                              "sentence of its description, cut to 100 characters.")
    listing.set_defaults(handler=_list)

    run = commands.add_parser("run", help="run a scenario and write its CSV and JSON side file",
                              description="Run a scenario. SCENARIO is a path to a .toml connection file, an "
                                          ".ssp archive (SSP 1.0, docs/ssp.md) or a "
                                          "bare name looked up as scenarios/NAME.toml. Rows are written as the "
                                          "run goes; Ctrl-C or SIGTERM stops it with every row so far kept.")
    run.lists_slave_types = True
    _scenario_arguments(run, "out")
    run.add_argument("--stop-time", type=float, metavar="T", help="stop at T seconds instead of the file's stop")
    run.add_argument("--step", type=float, metavar="H",
                     help="communication step of H seconds instead of the file's (an .ssp not written by cosim "
                          "has none)")
    run.add_argument("-v", "--verbose", action="store_true",
                     help="show what the FMUs, the solver and the numerics printed during the run (their log)")
    run.add_argument("--fmu", action="append", default=[], metavar="SLAVE=PATH",
                     help="swap the FMU of a slave; its interface is checked against the connections first")
    run.add_argument("--plot", action="store_true", help="also write a PNG plot of the recorded signals")
    run.set_defaults(handler=_run)

    identify = commands.add_parser(
        "identify", help="run an identification scenario and write the order scan, model pool and report",
        description="Run a scenario holding an arx-identification slave, then analyse the recorded plant input "
                    "and output: AIC/FPE order scan (the paper's Fig. 8), the model pool of RLS, IVAM, OEFC and "
                    "OEAC with NCC/ZC validation (Table 3), and the re-convergence after a [[changes]] entry.")
    _scenario_arguments(identify, "out/identification")
    identify.set_defaults(handler=_identify)

    performance = commands.add_parser(
        "performance", help="run a closed-loop scenario and check every setpoint step against the requirement",
        description="Run a scenario holding a fuzzy-controller slave and measure rise time, settling time, "
                    "overshoot and steady-state error of every setpoint step against the controller's "
                    "requirement; write the CSV, a plot and a markdown table. Exits 1 when a step violates it.")
    _scenario_arguments(performance, "out/performance")
    performance.set_defaults(handler=_performance)

    campaign = commands.add_parser(
        "campaign", help="run a grid or random sample over a scenario's parameters and seeds, in parallel",
        description="Run a campaign: every point (a grid combination x a sample draw x a seed) is one\n"
                    "co-simulation, run on a local process pool or on a Dask cluster; the rows at the result\n"
                    "times are collected into one table.",
        epilog=CAMPAIGN_FORMAT, formatter_class=argparse.RawDescriptionHelpFormatter)
    campaign.add_argument("campaign", metavar="CAMPAIGN", help="the campaign file (.toml)")
    campaign.add_argument("--out", type=Path, metavar="DIR", help="where to write results (default: ./out/NAME)")
    _executor_arguments(campaign)
    campaign.set_defaults(handler=_campaign)

    diagnose = commands.add_parser(
        "diagnose", help="train and judge the random-forest fault diagnosis on campaigns",
        description="Run (or resume) the training campaigns and one test campaign per operating condition of "
                    "fault data (every class of Table 5 at severities within its band), scan the forest's tree "
                    "count by cross-validation on the training set, repeat it over forest seeds, judge it on "
                    "each test campaign and write the model, the confusion matrices (CSV, PNG, markdown), the "
                    "accuracy per condition and seed and the tree scan into DIR. The fault data is open loop "
                    "(a PRBS drives the plant) unless --closed-loop says otherwise.")
    diagnose.add_argument("--closed-loop", action="store_true",
                          help="learn from the closed loop instead: the lifetime's operating cycle under the "
                               "adaptive FLC and its own identified model, without excitation (default campaigns "
                               "scenarios/campaigns/diagnosis-*-closed-loop.toml, default DIR "
                               "./out/diagnosis-closed-loop); the model the lifetime scenario diagnoses with")
    diagnose.add_argument("--online", action="store_true",
                          help="choose the online diagnosis's decision rule instead (how many classifications it averages, "
                               "the share that names a class, how long it waits after a gain reset, whether a fault "
                               "needs a reset): run "
                               "scenarios/fault-diagnosis.toml with a mild armature wear, a mild load friction "
                               "and a healthy plant (scenarios/campaigns/online-diagnosis-*.toml), replay the "
                               "forest that scenario loads (results/diagnosis/model.joblib, written by `cosim "
                               "diagnose --out results/diagnosis`) with every rule, choose on seeds 6-15, report "
                               "the slave's own classes on every seed (default DIR ./out/diagnosis-online)")
    diagnose.add_argument("--train", type=Path, metavar="CAMPAIGN", action="append",
                          help="a training campaign, repeatable (default: scenarios/campaigns/diagnosis-train.toml "
                               "and diagnosis-train-envelope.toml; with --closed-loop "
                               "diagnosis-train-closed-loop.toml)")
    diagnose.add_argument("--test", type=Path, metavar="CAMPAIGN", action="append",
                          help="a test campaign, repeatable, the nominal first (default: "
                               "scenarios/campaigns/diagnosis-test.toml, then diagnosis-test-CONDITION.toml for the "
                               "low-grid, high-grid, noisy-adc, band-low and band-high conditions; with "
                               "--closed-loop diagnosis-test-closed-loop.toml)")
    diagnose.add_argument("--out", type=Path, metavar="DIR",
                          help="where to write results (default: ./out/diagnosis, with --closed-loop "
                               "./out/diagnosis-closed-loop)")
    diagnose.add_argument("--from-tables", action="store_true",
                          help="train from the campaign tables already in DIR instead of running the campaigns")
    _executor_arguments(diagnose)
    diagnose.set_defaults(handler=_diagnose)

    adaptation = commands.add_parser(
        "adaptation", help="the Adaptive Space against the severity of every failure mode",
        description="Run (or resume) two campaigns of the multistep scenario with each failure mode held at "
                    "severities from healthy to past Table 5's fail limit, the adaptive FLC (three ADC noise seeds) "
                    "and the static FLC; write the Adaptive Space and the requirement's verdicts per mode and "
                    "severity (CSV, PNG, markdown) into DIR.")
    adaptation.add_argument("--out", type=Path, default=Path("out") / "adaptation", metavar="DIR",
                            help="where to write results (default: ./out/adaptation)")
    _executor_arguments(adaptation)
    adaptation.set_defaults(handler=_adaptation)

    lifetime = commands.add_parser(
        "lifetime", help="the lifetime study: lives run to failure, the learnt HMMs, online RUL, static vs adaptive",
        description="The paper's lifetime study (Fig. 10-12). Quick form (default, about a minute on an idle "
                    "machine): one life of the "
                    "load friction on one seed with the adaptive FLC (online RUL from the committed HMMs) and with "
                    "the static FLC, the lifetime extension and the three figures. --full: ten training lives per "
                    "studied mode, the degradation HMMs by Baum-Welch, held-out lives with the online prognostics "
                    "and Saxena's metrics, the static FLC on twenty seeds and the extension's 95 % interval.")
    lifetime.add_argument("--full", action="store_true", help="the full study (about an hour on 2 cores)")
    lifetime.add_argument("--out", type=Path, default=Path("out") / "lifetime", metavar="DIR",
                          help="where to write results (default: ./out/lifetime); resumes what it finds there")
    _executor_arguments(lifetime)
    lifetime.set_defaults(handler=_lifetime)

    info = commands.add_parser("info", help="show an FMU's kind and variables, a Python slave type's parameters, "
                                            "or what an .ssp holds",
                               description="Show an FMU's FMI version, kind and its inputs, outputs and "
                                           "parameters with causality, unit and start value; or, for a Python "
                                           "slave type, its parameters with kind, default, range and unit; or, "
                                           "for an .ssp archive, its run, components, connections and "
                                           "parameters, checked against SSP 1.0 (cosim run also checks them "
                                           "against the FMUs' variables).")
    info.lists_slave_types = True
    info.add_argument("fmu", metavar="FMU|TYPE|SSP")
    info.add_argument("--all", action="store_true", help="also show local variables (states, derivatives)")
    info.set_defaults(handler=_info)

    compare = commands.add_parser("compare", help="compare two result CSVs within a tolerance tube",
                                  description="Compare the common columns of A against the reference B over "
                                              "time: |a - b| <= atol + rtol |b| after interpolating A onto B's "
                                              "times; text and Boolean columns must be equal. Exits 1 when a "
                                              "signal leaves the tube or A does not cover B's time span.")
    compare.add_argument("a", metavar="A.csv")
    compare.add_argument("b", metavar="B.csv", help="the reference")
    compare.add_argument("--rtol", type=float, default=1e-3, help="relative tolerance (default 1e-3)")
    compare.add_argument("--atol", type=float, default=1e-6, help="absolute tolerance (default 1e-6)")
    compare.add_argument("--prefix", default="", metavar="P",
                         help="also match a column 'x' with 'Px' in the other file, e.g. --prefix plant.")
    compare.add_argument("--map", action="append", default=[], metavar="A_COLUMN=REFERENCE_COLUMN",
                         help="compare these two columns (repeatable)")
    compare.set_defaults(handler=_compare)

    export = commands.add_parser(
        "export-ssp", help="write a scenario's FMUs, start values and connections as an SSP 1.0 archive",
        description="Write SCENARIO as an .ssp archive that another SSP tool can load: every FMU slave a "
                    "component with its FMU embedded, its start values a parameter set (.ssv), the connections "
                    "with their factor and offset, the start and stop time; cosim's step, algorithm and record "
                    "list in an annotation that cosim run reads back. Python slaves have no SSP form of their "
                    "own: --python-slaves-as-fmus exports each as an FMI 3.0 FMU (as cosim export-slave does; "
                    "running it needs this cosim), otherwise a scenario holding one is refused, as are "
                    "[[changes]].")
    export.add_argument("scenario", metavar="SCENARIO")
    export.add_argument("-o", "--output", type=Path, required=True, metavar="FILE.ssp")
    export.add_argument("--set", action="append", default=[], metavar="SLAVE.NAME=VALUE",
                        help="override a start value before writing (repeatable)")
    export.add_argument("--python-slaves-as-fmus", action="store_true",
                        help="export the Python slaves as FMUs and write them as components too")
    export.set_defaults(handler=_export_ssp)

    build = commands.add_parser("build-fmu", help="export a Modelica model as a Model Exchange or Co-Simulation FMU",
                                description="Parse and flatten MODEL from MODELICA_FILE with pymoca, solve its "
                                            "algebraic equations with CasADi, generate C code and compile it "
                                            "with fmpy.build (cmake + gcc) into a validated FMU. A Co-Simulation "
                                            "FMU steps itself with the exact zero-order-hold discretization of "
                                            "a model affine in its states (parameter solver_step).")
    build.add_argument("modelica_file", metavar="MODELICA_FILE")
    build.add_argument("model", metavar="MODEL", help="the model's full name, e.g. AnodeRegulator.AnodePlant")
    build.add_argument("-o", "--output", type=Path, metavar="FMU", help="default: fmus/MODEL.fmu")
    build.add_argument("--fmi-version", type=int, choices=(2, 3), default=3, help="FMI 3.0 (default) or 2.0")
    build.add_argument("--interface", choices=INTERFACES, default=INTERFACES[0],
                       help="model-exchange (default; the master integrates it) or co-simulation (it steps itself)")
    build.set_defaults(handler=_build_fmu)

    export = commands.add_parser(
        "export-slave", help="export a Python slave type as a Co-Simulation FMU for other FMI masters",
        description="Write the Python slave TYPE as an FMI 3.0 (pythonfmu3) or 2.0 (pythonfmu) Co-Simulation FMU "
                    "whose class delegates to cosim's slave: its parameters become FMU parameters (the --set "
                    "values their start values), its inputs and outputs FMU variables with their units and "
                    "descriptions. The FMU embeds no interpreter: it runs in a Python with this cosim installed.")
    export.lists_slave_types = True
    export.add_argument("type", metavar="TYPE", help="a Python slave type (cosim info TYPE: its parameters)")
    export.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="a parameter's value (repeatable), e.g. --set na=3 --set dead_zone=[100,155]")
    export.add_argument("--fmi", type=int, choices=(3, 2), default=3, help="FMI 3.0 (default) or 2.0")
    export.add_argument("-o", "--output", type=Path, required=True, metavar="FILE.fmu")
    export.set_defaults(handler=_export_slave)
    return main


def _stdout_closed() -> bool:
    """Whether the reader of stdout has gone (`cosim list | head -2`): a pipe whose reading end is closed
    polls as an error, which no file or terminal does."""
    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(events & select.POLLERR for _, events in poller.poll(0))
    except (AttributeError, OSError, ValueError):  # no file descriptor behind stdout (a test's capture)
        return False


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        with signals_stop_the_run():
            status = args.handler(args)
            sys.stdout.flush()  # a closed pipe is found here, not in the interpreter's exit
            return status
    except BrokenPipeError as error:
        if not _stdout_closed():  # another pipe (a worker's): a defect, said as one
            return _unexpected(error)
        # The reader has what it wanted; later writes, and the exit's flush, go nowhere, quietly.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except SimulationError as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_RUN_FAILED
    except CosimError as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt as error:
        name = getattr(error, "signal_name", "SIGINT")
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the message and the exit are not to be cut either
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        print(f"interrupted ({name}); {getattr(error, 'written', '') or 'nothing was written'}", file=sys.stderr)
        return EXIT_SIGNAL + getattr(signal, name, signal.SIGINT)
    except Exception as error:  # a defect of ours, or an input no check foresaw: still one line
        if os.environ.get("COSIM_DEBUG"):
            raise
        return _unexpected(error)


def _unexpected(error: Exception) -> int:
    print(f"error: unexpected {type(error).__name__}: {error} (set COSIM_DEBUG=1 for the traceback)", file=sys.stderr)
    return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())

"""The online diagnosis's decision rule, chosen by replaying the forest on recorded runs.

The fault-diagnosis slave names a class from the mean of its last `average_of` classifications when that
class holds `min_probability` of the votes (`cosim/diagnosis/votes.py`); it names none for `settle` seconds
after the identification resets its gain, and with `fault_after_reset` no fault before such a reset since it
last named healthy. Fewer classifications, a lower share and a shorter settling name a fault sooner and a
wrong class more often. The rule is chosen by running
`scenarios/fault-diagnosis.toml` once per seed (the campaigns `online-diagnosis-*.toml`: mild armature wear
and mild load friction on seeds 1-15, a healthy plant at 198, 220 and 231 V on seeds 1-9), then applying the
saved forest to every recorded second of the identified model and deciding with every rule of RULES. The
identified model does not depend on the rule, so one run serves them all. The rule is chosen on the tuning
seeds (TUNING); the report gives the slave's own classes on every seed, and how often the replay of the
scenario's rule names the slave's class (most seconds, not all: the replay reads the model recorded at each
second, the slave the inputs of its own step).
"""

from __future__ import annotations

import itertools
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np
import pandas as pd

from cosim.campaign import run_campaign
from cosim.diagnosis.model_file import load_model
from cosim.diagnosis.votes import UNDECIDED, Naming, VoteAverage
from cosim.errors import CosimError
from cosim.faults.fmea import HEALTHY_CLASS
from cosim.scenario import load_scenario

CAMPAIGNS = Path(__file__).resolve().parents[2] / "scenarios" / "campaigns"
RUNS = tuple(CAMPAIGNS / f"online-diagnosis-{kind}.toml" for kind in ("armature-wear", "load-friction", "healthy"))
SCENARIO = "fault-diagnosis"
TUNING = range(6, 16)  # the seeds that choose; the others only report
WITHIN = 60.0  # s: how soon a mild fault is to be named
HOLD = 0.9  # a named fault stays named in this share of the seconds after (on average): no flicker
SHOWN = 30  # rules of the scan in the report


@dataclass(frozen=True)
class Rule:
    average_of: int
    min_probability: float
    settle: float = 0.0  # s undecided after a reset of the identification's gain
    fault_after_reset: bool = False  # a fault only once the identification has reset since healthy was named

    def __str__(self) -> str:
        return f"the last {self.average_of}, {100 * self.min_probability:g} %" + \
            (f", {self.settle:g} s settling after a reset" if self.settle else "") + \
            (", a fault only after a reset" if self.fault_after_reset else "")


KEYS = tuple(f.name for f in fields(Rule))  # a rule's columns in the scan
RULES = tuple(Rule(*values) for values in itertools.product(
    (1, 2, 3, 5, 7, 10, 15), (0.4, 0.5, 0.55, 0.6, 0.7, 0.8, 0.9), (0.0, 5.0, 10.0, 15.0), (False, True)))


def probabilities_of(forest, features: np.ndarray) -> np.ndarray:
    """The forest's class probabilities per row of features; NaN where a feature is not finite, a model the
    slave does not classify."""
    finite = np.isfinite(features).all(axis=1)
    probabilities = np.full((len(features), len(forest.classes_)), np.nan)
    if finite.any():
        probabilities[finite] = forest.predict_proba(features[finite])
    return probabilities


def replay(probabilities: np.ndarray, classes, rules: Sequence[Rule], times: np.ndarray,
           resets: np.ndarray) -> list[np.ndarray]:
    """The classes the slave would name by each of `rules`, one per row of forest probabilities at `times`,
    with the identification's reset counts `resets`; a row of NaN (no classification) leaves the class named
    before, as the slave's output does. Rules of the same `average_of` and `settle` share the average's votes."""
    rows = [None if np.isnan(row).any() else row for row in probabilities]
    by_average = defaultdict(list)
    for rule in rules:
        by_average[rule.average_of, rule.settle].append(rule)
    named = {}
    for (average_of, settle), namings in by_average.items():
        average = VoteAverage(classes, average_of, settle)
        votes = [average.vote(time, row, count) for time, row, count in zip(times, rows, resets)]
        for rule in namings:
            naming = Naming(rule.min_probability, rule.fault_after_reset)
            named[rule] = np.array([naming.name(vote, count)[0] for vote, count in zip(votes, resets)], dtype=int)
    return [named[rule] for rule in rules]


def judge(times: np.ndarray, truth: np.ndarray, named: np.ndarray) -> dict:
    """How one run's named classes follow its true class: the first naming of the fault after it happened
    (seconds, inf for never), the seconds a wrong fault class was named before and after that naming, the
    share of the seconds from that naming on in which the fault is named (`held`: not a wrong class, nor
    healthy or undecided), and the seconds a fault was named on the healthy plant (a false alarm)."""
    faulty = truth != HEALTHY_CLASS
    alarm = (named != UNDECIDED) & (named != HEALTHY_CLASS)
    false_alarm = int(np.sum(alarm & ~faulty))
    if not faulty.any():
        return {"fault": None, "named_after": np.nan, "wrong_before": 0, "wrong_after": 0, "held": np.nan,
                "false_alarm": false_alarm}
    fault = int(truth[faulty][0])
    right = np.flatnonzero(faulty & (named == fault))
    first = float(times[right[0]]) if len(right) else np.inf
    wrong = faulty & alarm & (named != fault)
    return {"fault": fault, "named_after": first - float(times[faulty][0]),
            "wrong_before": int(np.sum(wrong & (times < first))), "wrong_after": int(np.sum(wrong & (times >= first))),
            "held": float(np.mean(named[faulty & (times >= first)] == fault)) if len(right) else 0.0,
            "false_alarm": false_alarm}


def scan(runs: pd.DataFrame, forest, definition, after: float, slave_rule: Rule) -> tuple[pd.DataFrame, float]:
    """A row per rule and run (`classes` "replay"): its campaign, point and seed and `judge`'s figures, from
    `after` on (the slave's first classification); a row per run of the slave's own classes (`classes`
    "slave", which it named by `slave_rule`); and the share of the seconds in which the replay of
    `slave_rule` names the slave's class. Rows are seconds: the campaigns record every second."""
    if "identification.resets" not in runs:
        raise CosimError("the online campaigns record no 'identification.resets', which the settling reads: add it to "
                         "their [results] variables")
    rows, same = [], []
    for (source, point), run in runs.groupby(["campaign", "point"], sort=False):
        run = run[run["time"] >= after - 1e-9]
        times, truth = run["time"].to_numpy(), run["fault.class"].to_numpy(dtype=int)
        if not np.allclose(np.diff(times), 1.0):
            raise CosimError(f"the {source} campaign's point {point} is not recorded every second from {after:g} s")
        probabilities = probabilities_of(forest, definition.matrix(run))
        resets = run["identification.resets"].to_numpy()
        grid = run["source.signals.v_grid"].iloc[0] if "source.signals.v_grid" in run else np.nan
        base = {"campaign": source, "point": point, "seed": int(run["seed"].iloc[0]), "grid": grid}
        slave = run["diagnosis.class"].to_numpy(dtype=int)
        rows.append({**base, "classes": "slave", **asdict(slave_rule), **judge(times, truth, slave)})
        for rule, named in zip(RULES, replay(probabilities, forest.classes_, RULES, times, resets)):
            rows.append({**base, "classes": "replay", **asdict(rule), **judge(times, truth, named)})
            if rule == slave_rule:
                same.append(named == slave)
    return pd.DataFrame(rows), float(np.mean(np.concatenate(same))) if same else np.nan


def ranking(table: pd.DataFrame) -> list[Rule]:
    """The rules in the study's order, on the tuning seeds: no false alarm, then the most faults named within
    WITHIN, then a named fault held for HOLD of the time after, then the fewest seconds of a wrong class, then
    the soonest worst naming; among equals, the fewest classifications, the lowest share, the shortest
    settling, no waiting for a reset."""
    tuning = table[table["seed"].isin(TUNING) & (table["classes"] == "replay")]
    summary = tuning.groupby(list(KEYS)).apply(lambda g: pd.Series({
        "false_alarm": g["false_alarm"].sum(),
        "missed": (g["fault"].notna() & ~(g["named_after"] <= WITHIN)).sum(),
        "flickers": g["held"].mean() < HOLD,
        "wrong": (g["wrong_before"] + g["wrong_after"]).sum(),
        "worst": g.loc[g["fault"].notna(), "named_after"].max()}), include_groups=False)
    order = summary.sort_values(["false_alarm", "missed", "flickers", "wrong", "worst"], kind="stable").index
    return [Rule(int(n), float(share), float(settle), bool(wait)) for n, share, settle, wait in order]


@dataclass
class OnlineStudy:
    table: pd.DataFrame  # scan's rows
    ranked: list[Rule]  # the rules in the study's order: the first is chosen
    scenario_rule: Rule  # the rule fault-diagnosis.toml applies
    agreement: float  # share of the seconds in which the replay of the scenario's rule names the slave's class
    files: list[Path] = field(default_factory=list)

    @property
    def chosen(self) -> Rule:
        return self.ranked[0]


def online_study(out_dir: str | Path, workers: int | None = None, scheduler=None,
                 progress: bool = True) -> OnlineStudy:
    """Run (or resume) the online campaigns into `out_dir`, replay every rule, choose one and write the
    scan (`scan.csv`) and the report (`online.md`)."""
    out_dir = Path(out_dir)
    tables = []
    for campaign in RUNS:
        result = run_campaign(campaign, out_dir / campaign.stem, workers, scheduler, progress)
        if result.failed:
            raise CosimError(f"{result.failed} points of the {campaign.stem} campaign failed; see {result.csv_path}")
        tables.append(result.table.assign(campaign=campaign.stem.removeprefix("online-diagnosis-")))
    runs = pd.concat(tables, ignore_index=True)
    slave = load_scenario(SCENARIO).slaves["diagnosis"]
    forest, definition, _ = load_model(slave.parameters.model)
    scenario_rule = Rule(**{key: getattr(slave.parameters, key) for key in KEYS})  # the slave's parameters
    table, agreement = scan(runs, forest, definition, slave.parameters.after, scenario_rule)
    study = OnlineStudy(table, ranking(table), scenario_rule, agreement)
    table.to_csv(out_dir / "scan.csv", index=False)
    (out_dir / "online.md").write_text(_markdown(study))
    study.files += [out_dir / "scan.csv", out_dir / "online.md"]
    return study


def _summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per rule and campaign: the runs, the faults named within WITHIN, the worst naming, the wrong-class
    seconds, the mean share held and the false-alarm seconds."""
    return table.groupby([*KEYS, "campaign"], sort=False).apply(lambda g: pd.Series({
        "runs": len(g), "within": int((g["named_after"] <= WITHIN).sum()), "worst": g["named_after"].max(),
        "wrong": int((g["wrong_before"] + g["wrong_after"]).sum()), "held": g["held"].mean(),
        "false_alarm": int(g["false_alarm"].sum())}),
        include_groups=False).reset_index()


def _seconds(value: float) -> str:
    return "never" if not np.isfinite(value) else f"{value:.0f}"


def _markdown(study: OnlineStudy) -> str:
    table = study.table[study.table["classes"] == "replay"]
    tuning = _summary(table[table["seed"].isin(TUNING)])
    lines = ["# Online diagnosis: the decision rule", "",
             "Written by `cosim diagnose --online`. The saved forest of `results/diagnosis/` replayed on every "
             "recorded second of `scenarios/fault-diagnosis.toml` (mild faults at 180 s; a healthy plant at 198, "
             "220 and 231 V; diagnosed from 120 s to 600 s), deciding with each rule. The tuning seeds "
             f"({TUNING.start}-{TUNING.stop - 1}) choose: no false alarm, then the most faults named within "
             f"{WITHIN:g} s, then a named fault held (named, not undecided nor another class) in {100 * HOLD:g} % "
             "of the seconds after its first naming, on average, then the fewest seconds of a wrong class, then "
             "the soonest worst naming. A rule's settling is how long it stays undecided, its votes cleared, after "
             "the identification resets its gain (`identification.resets`, recorded by the campaigns).", "",
             f"**Chosen: {study.chosen}.** The scenario applies {study.scenario_rule}"
             + (" (the same)." if study.chosen == study.scenario_rule else
                " (not the study's choice; `average_of`, `min_probability`, `settle` and `fault_after_reset` "
                "in `scenarios/fault-diagnosis.toml` set the rule, and the slave's figures below are for the scenario's).")
             + f" The replay of the scenario's rule names the class the slave named in {100 * study.agreement:.1f} % "
               "of the seconds.", "",
             f"## The slave's own classes ({study.scenario_rule}), every run", "",
             "| run | seed | named after (s) | wrong class before (s) | wrong class after (s) | held | false alarm (s) |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    slave = study.table[study.table["classes"] == "slave"].sort_values(["campaign", "seed"], kind="stable")
    for _, row in slave.iterrows():
        run = f"{row['campaign']} ({row['fault']:.0f})" if pd.notna(row["fault"]) else \
            f"{row['campaign']}" + (f" at {row['grid']:g} V" if pd.notna(row["grid"]) else "")
        held = "" if pd.isna(row["held"]) else f"{100 * row['held']:.0f} %"
        lines.append(f"| {run} | {row['seed']}{'' if row['seed'] in TUNING else ' (reported)'} | "
                     f"{_seconds(row['named_after']) if pd.notna(row['fault']) else ''} | {row['wrong_before']} | "
                     f"{row['wrong_after']} | {held} | {row['false_alarm']} |")
    shown = study.ranked[:SHOWN] + ([study.scenario_rule] if study.scenario_rule not in study.ranked[:SHOWN] else [])
    lines += ["", f"## The scan, on the tuning seeds: the first {SHOWN} of the {len(study.ranked)} rules in the "
              "study's order" + (", and the scenario's" if len(shown) > SHOWN else ""), "",
              "(Every rule and run is in `scan.csv`.)", "",
              "| rank | last | share | settling (s) | a fault only after a reset | armature wear within 60 s | worst (s) | "
              "wrong (s) | held | load friction within 60 s | worst (s) | wrong (s) | held | false alarms, healthy (s) |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    by_rule = tuning.set_index([*KEYS, "campaign"]).sort_index()
    for rule in shown:
        by = by_rule.loc[tuple(asdict(rule).values())]
        cells = [f"{by.loc[c, 'within']:.0f} of {by.loc[c, 'runs']:.0f} | {_seconds(by.loc[c, 'worst'])} | "
                 f"{by.loc[c, 'wrong']:.0f} | {100 * by.loc[c, 'held']:.0f} %" for c in ("armature-wear", "load-friction")]
        lines.append(f"| {study.ranked.index(rule) + 1} | {rule.average_of} | {100 * rule.min_probability:g} % | "
                     f"{rule.settle:g} | {'yes' if rule.fault_after_reset else 'no'} | {' | '.join(cells)} | "
                     f"{by['false_alarm'].sum():.0f} |")
    return "\n".join(lines) + "\n"

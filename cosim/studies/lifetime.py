"""The lifetime study (the paper's section 2.5, Fig. 10-12): run-to-failure lives in co-simulation, the
degradation HMMs learnt from them, the online RUL on held-out lives, and the static against the adaptive FLC.

1. Training (`lifetime-train.toml`): ten lives of the adaptive regulator per studied failure mode, each run
   until the end-of-life slave ends it (one row per 24 s cycle).
2. A degradation HMM per mode by Baum-Welch (cosim.prognostics.baum_welch) from the training lives' AS
   sequences, written as JSON to `DIR/hmm/<mode>.json`, the folder the lifetime scenario's prognostics read.
3. Held-out lives (other seeds; `lifetime-heldout*.toml`): the prognostics slave predicts online, each cycle;
   the RUL and its 97 % band are judged against the life's truth (the cycle it ended), with Saxena's metrics.
   Coverage, RUL error, relative accuracy and the PHM08 score come from the online outputs; alpha-lambda and
   the prognostic horizon need the predicted distribution, which the study gets by replaying the same filter
   (same seed, same AS) offline.
4. The static FLC on the load-friction held-out seeds (`lifetime-static.toml`): the same stresses and noise
   (common random numbers), so the lifetime extension is a paired difference, given with its 95 % interval.

A life's AS sequence runs from the first cycle to the last; the last observation is the failure (AS = 1) also
where the requirement ended the life first: the HMM's failed state is the end of life.
The quick form (`cosim lifetime` without --full) runs one seed, adaptive and static, with the committed HMMs.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import scipy.stats  # noqa: E402

from cosim.campaign import load_campaign, run_campaign  # noqa: E402
from cosim.control.adaptation import GAMMAS, adaptive_space  # noqa: E402
from cosim.degradation.fault_growth import FaultGrowth  # noqa: E402
from cosim.errors import CosimError  # noqa: E402
from cosim.faults.fmea import mode_number, mode_numbered, mode_of_class  # noqa: E402
from cosim.prognostics.baum_welch import fit_hmm  # noqa: E402
from cosim.prognostics.degradation_hmm import DegradationHmm  # noqa: E402
from cosim.prognostics.first_passage import expected_cycles_to_failure  # noqa: E402
from cosim.prognostics.hmm_file import load_hmm, save_hmm  # noqa: E402
from cosim.prognostics.metrics import (RulDistribution, alpha_lambda, coverage, phm08_score,  # noqa: E402
                                       prognostic_horizon, relative_accuracy)
from cosim.prognostics.mode_switching import ModeSwitchingFilter  # noqa: E402
from cosim.prognostics.particle_filter import ParticleFilter  # noqa: E402
from cosim.prognostics.prognosis import Prognosis  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
CAMPAIGNS = SCENARIOS / "campaigns"
#: the values the Adaptive Space takes (one per gamma of the adaptation's grid), the HMMs' alphabet
ALPHABET = np.array(sorted({adaptive_space(g) for g in GAMMAS}))
#: the HMM's size and emission model, those the synthetic study chose by held-out log-likelihood
HMM_STATES, HMM_EMISSION = 50, "gaussian"
#: the end-of-life slave's reasons (cosim.slaves.end_of_life)
ENDED = {1: "requirement violated", 2: "AS at its floor", 3: "max cycles"}
#: the requirement's limits (scenarios/lifetime.toml), drawn in Fig. 12
LIMITS = {"rise_time": 3.0, "settling_time": 5.0, "overshoot": 1.0, "steady_state_error": 2.0}
#: a fault's severity (its position in the class's band) below which the diagnosis is judged apart
EARLY = 0.2
#: the paper's figures
PAPER = {"extension": 514, "life": 514, "accuracy_level": 0.97}


@dataclass
class Life:
    """One life: its campaign's identity and one row per cycle (cycle 0 is the start, before any cycle)."""

    mode: str
    seed: int
    adaptive: bool
    rows: pd.DataFrame

    @property
    def cycles(self) -> int:
        """The cycle the life ended in: its end of life."""
        return int(self.rows["life.cycle"].iloc[-1])

    @property
    def ended(self) -> int:
        return int(self.rows["life.ended"].iloc[-1])

    def adaptive_space(self) -> np.ndarray:
        """AS after each cycle 1 .. end of life, the last one the failure (AS = 1) whatever ended the life."""
        values = self.rows["flc.AS"].to_numpy()[1:].astype(float)
        values[-1] = 1.0
        return values


def lives_of(table: pd.DataFrame, what: str) -> list[Life]:
    """The lives of a campaign table (one per point), refusing failed points and lives that did not end."""
    failed = table[table["status"] != "ok"]
    if len(failed):
        raise CosimError(f"the {what} campaign has {failed['point'].nunique()} failed points; first: "
                         f"{failed['error'].iloc[0]}")
    lives = []
    for _, rows in table.groupby("point", sort=True):
        rows = rows.sort_values("time").reset_index(drop=True)
        life = Life(str(rows["degradation.mode"].iloc[0]), int(rows["seed"].iloc[0]),
                    bool(rows["flc.adaptive"].iloc[0]) if "flc.adaptive" in rows else True, rows)
        if life.ended == 0:
            raise CosimError(f"the {what} campaign's life of seed {life.seed} ({life.mode}) did not end within the "
                             f"scenario's stop time")
        lives.append(life)
    return lives


def learn_hmms(lives: list[Life], folder: Path, states: int = HMM_STATES, seed: int = 0) -> dict[str, DegradationHmm]:
    """A degradation HMM per mode from its lives' AS sequences, written to `folder/<mode>.json`."""
    hmms = {}
    for mode in dict.fromkeys(life.mode for life in lives):
        sequences = [life.adaptive_space() for life in lives if life.mode == mode]
        try:
            hmm = fit_hmm(sequences, states=states, emission=HMM_EMISSION, alphabet=ALPHABET, seed=seed,
                          mode=mode)
        except ValueError as error:
            raise CosimError(f"learning the {mode} HMM: {error}") from None
        save_hmm(folder / f"{mode}.json", hmm)
        hmms[mode] = hmm
    return hmms


def chain_life(lives: list[Life], growth: FaultGrowth) -> float:
    """The fault-growth chain's own expected life under the loop's measured load: E[cycles from DS 0 until DS
    reaches the median DS at which the lives ended], with each DS's rho the mean the lives' control load had
    there (interpolated between the DS values they visited). What the learnt HMM's expected life estimates."""
    rows = pd.concat([life.rows.iloc[1:] for life in lives])
    by_ds = rows.groupby("degradation.ds")["load.rho"].mean()
    rho = np.interp(np.arange(growth.states), by_ds.index.to_numpy(float), by_ds.to_numpy(float))
    end = np.median([life.rows["degradation.ds"].iloc[-1] for life in lives])
    times = expected_cycles_to_failure(growth.transition_matrix(rho), growth.ds_of_state() >= end)
    return float(growth.start_distribution() @ times)


def _digest(folder: Path) -> str:
    return hashlib.sha256(b"".join(p.read_bytes() for p in sorted(folder.glob("*.json")))).hexdigest()


@dataclass
class Prognostics:
    """The prognostics of one held-out life, cycle by cycle from cycle 1 to the end of life - 1."""

    life: Life
    times: np.ndarray  # cycles
    truth: np.ndarray  # true RUL
    mean: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    prognoses: list[Prognosis] = field(repr=False)  # the filter's, replayed offline
    distributions: list[RulDistribution] = field(repr=False)

    @property
    def coverage(self) -> float:
        return coverage(self.lower, self.upper, self.truth)

    def alpha_lambda(self, lam: float = 0.5) -> bool:
        return alpha_lambda(self.times, self.distributions, self.life.cycles, 0.2, 0.5, lam)

    @property
    def horizon(self) -> float | None:
        return prognostic_horizon(self.times, self.distributions, self.life.cycles, 0.2, 0.5, sustained=False)

    def relative_accuracy(self, lam: float = 0.5) -> float:
        at = int(np.searchsorted(self.times, self.times[0] + lam * (self.life.cycles - self.times[0])))
        return float(relative_accuracy(self.times[at:at + 1], self.distributions[at:at + 1], self.life.cycles)[0])

    @property
    def cumulative_relative_accuracy(self) -> float:
        return float(np.mean(1.0 - np.abs(self.truth - self.mean) / self.truth))

    @property
    def phm08(self) -> float:
        return phm08_score(self.mean, self.truth)

    @property
    def end_foreseen(self) -> bool:
        """Whether the last prediction before the end gave the end any probability (the filter follows a life
        that ends where its HMM holds the failure out of reach, but that life's end came as a surprise)."""
        return self.distributions[-1].mass_within(0, self.truth[-1]) > 0


def replay(life: Life, hmms: dict[str, DegradationHmm], particles: int = 1000) -> list[Prognosis]:
    """The prognostics slave's filter replayed offline on the life's AS, cycles 1 .. end - 1, on the mode it
    predicted for in each cycle (`prognostics.mode_predicted`), switching as the slave switched (the same seed)."""
    switching = ModeSwitchingFilter(lambda mode: ParticleFilter(hmms[mode], particles, seed=life.seed))
    prognoses = []
    for cycle, (value, number) in enumerate(zip(life.adaptive_space(), life.rows["prognostics.mode_predicted"]
                                                .iloc[1:-1].astype(int)), start=1):
        try:
            mode = mode_numbered(number).name
        except ValueError:
            mode = None
        if mode not in hmms:
            raise CosimError(f"life {life.seed} ({life.mode}) predicted for no learnt mode at cycle {cycle} "
                             f"(mode_predicted {number})")
        prognoses.append(switching.update(value, mode))
    return prognoses


def judge(life: Life, hmms: dict[str, DegradationHmm], particles: int = 1000) -> Prognostics:
    """The life's online predictions (the prognostics slave's outputs) and the same filter replayed offline
    for the distributions; the replay must agree with the online means (the same seed, the same AS)."""
    rows = life.rows.iloc[1:-1]  # cycles 1 .. end - 1: at the end there is nothing left to predict
    times = rows["life.cycle"].to_numpy(dtype=float)
    prognoses = replay(life, hmms, particles)
    distributions = [RulDistribution.from_pmf(p.rul_pmf) for p in prognoses]
    mean = rows["prognostics.rul_mean"].to_numpy()
    offline = np.array([p.rul_mean for p in prognoses])
    if not np.allclose(mean, offline, rtol=1e-9, atol=1e-9):
        worst = int(np.argmax(np.abs(mean - offline)))
        raise CosimError(f"the offline replay of life {life.seed} ({life.mode}) does not reproduce its online RUL at "
                         f"cycle {times[worst]:g} ({offline[worst]:.3f} against {mean[worst]:.3f})")
    return Prognostics(life, times, life.cycles - times, mean, rows["prognostics.rul_lower"].to_numpy(),
                       rows["prognostics.rul_upper"].to_numpy(), prognoses, distributions)


@dataclass
class Extension:
    """Static against adaptive on the same seeds: lifetimes in cycles and the paired difference."""

    seeds: list[int]
    static: np.ndarray
    adaptive: np.ndarray

    @property
    def differences(self) -> np.ndarray:
        return self.adaptive - self.static

    def interval(self, level: float = 0.95) -> tuple[float, float]:
        """The mean difference's t interval (a single pair: no interval)."""
        d = self.differences
        if len(d) < 2:
            return float("nan"), float("nan")
        half = scipy.stats.t.ppf(0.5 + level / 2, len(d) - 1) * d.std(ddof=1) / np.sqrt(len(d))
        return float(d.mean() - half), float(d.mean() + half)


def extension_of(adaptive: list[Life], static: list[Life]) -> Extension:
    by_seed = {life.seed: life for life in adaptive}
    pairs = sorted((life.seed, life.cycles, by_seed[life.seed].cycles) for life in static if life.seed in by_seed)
    if not pairs:
        raise CosimError("no seed has both a static and an adaptive life")
    seeds, static_cycles, adaptive_cycles = zip(*pairs)
    return Extension(list(seeds), np.array(static_cycles, float), np.array(adaptive_cycles, float))


@dataclass
class LifetimeStudy:
    full: bool
    train: list[Life]
    heldout: list[Life]
    static: list[Life]
    hmms: dict[str, DegradationHmm]
    prognostics: list[Prognostics]
    extension: Extension
    chain_lives: dict[str, float] = field(default_factory=dict)  # the true chain's expected life per mode
    wall_times: dict[str, tuple[float, int]] = field(default_factory=dict)  # campaign -> (seconds, lives run)
    files: list[Path] = field(default_factory=list)


@dataclass(frozen=True)
class Size:
    """How much the study runs: lives per campaign (None: the campaign file's), the HMMs' states, and values
    every life takes (`overrides`, as --set would give them: a faster degradation for a test)."""

    lives: dict[str, int] = field(default_factory=dict)
    hmm_states: int = HMM_STATES
    overrides: dict[str, object] = field(default_factory=dict)


def _run(name: str, out: Path, size: Size, workers, scheduler, progress, wall_times,
         grid: dict | None = None) -> list[Life]:
    campaign = load_campaign(CAMPAIGNS / f"lifetime-{name}.toml")
    grid = {**campaign.grid, **{k: (v,) for k, v in size.overrides.items()}, **(grid or {})}
    campaign = dataclasses.replace(campaign, grid=grid, seeds=size.lives.get(name, campaign.seeds))
    result = run_campaign(campaign, out / name, workers, scheduler, progress=progress)
    if result.ran:  # a campaign whose points were all stored says nothing of what a life costs
        wall_times[name] = (result.wall_time, result.ran)
    return lives_of(result.table, name)


def run_study(out_dir: str | Path, full: bool = False, workers: int | None = None, scheduler=None,
              progress: bool = True, hmm_folder: str | Path | None = None, size: Size = Size()) -> LifetimeStudy:
    """The full study into `out_dir` (its HMMs into out_dir/hmm), or the quick form with the HMMs of
    `hmm_folder` (default: the committed results/lifetime/hmm)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    wall_times: dict[str, tuple[float, int]] = {}
    run = lambda name, grid=None: _run(name, out, size, workers, scheduler, progress, wall_times, grid)  # noqa: E731
    if full:
        folder = out / "hmm"
        folder.mkdir(exist_ok=True)  # the training lives predict nothing: no HMM is learnt yet
        train = run("train", _models(folder))
        hmms = learn_hmms(train, folder, size.hmm_states)
        digest, marker = _digest(folder), out / "hmm.sha256"
        models = _models(folder)
        if not marker.exists() or marker.read_text().strip() != digest:  # new HMMs: predict again
            for name in ("heldout", "heldout-armature-wear", "quick"):
                shutil.rmtree(out / name / "points", ignore_errors=True)
            marker.write_text(digest + "\n")
        heldout = run("heldout", models) + run("heldout-armature-wear", models)
        static = run("static")
    else:
        folder = Path(hmm_folder) if hmm_folder else ROOT / "results" / "lifetime" / "hmm"
        if not any(folder.glob("*.json")):
            raise CosimError(f"no learnt HMM in {folder}: run `cosim lifetime --full` first")
        hmms = {path.stem: load_hmm(path, path.stem) for path in sorted(folder.glob("*.json"))}
        lives = run("quick", _models(folder))
        train, heldout, static = [], [life for life in lives if life.adaptive], [l for l in lives if not l.adaptive]
    prognostics = [judge(life, hmms) for life in heldout if life.mode in hmms]
    extension = extension_of([life for life in heldout if life.mode == "load-friction"], static)
    growth = {k.split(".", 1)[1]: v for k, v in size.overrides.items() if k.split(".", 1)[0] == "degradation" and
              k.split(".", 1)[1] in ("beta_true", "beta_spread", "max_jump", "creep")}
    chain_lives = {mode: chain_life([life for life in train if life.mode == mode], FaultGrowth.for_mode(mode, **growth))
                   for mode in dict.fromkeys(life.mode for life in train)}
    study = LifetimeStudy(full, train, heldout, static, hmms, prognostics, extension, chain_lives, wall_times)
    _write(study, out)
    return study


def _models(folder: Path) -> dict[str, tuple[str]]:
    """The prognostics slave's HMM folder as a campaign grid value, relative to the scenario as its paths are:
    a point's identity (and the tables) then do not hold this machine's folders."""
    return {"prognostics.models": (os.path.relpath(folder.resolve(), SCENARIOS),)}


# -- figures and report -----------------------------------------------------------------------------------------

def _fig10(lives: list[Life], path: Path, title: str) -> None:
    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    for life in lives:
        cycles = life.rows["life.cycle"]
        left.plot(cycles, life.rows["degradation.ds"], linewidth=0.8)
        right.plot(cycles, life.rows["flc.AS"], linewidth=0.8, label=f"seed {life.seed}")
    left.set_xlabel("operating cycle")
    left.set_ylabel("degradation state DS (0 .. 99)")
    right.set_xlabel("operating cycle")
    right.set_ylabel("Adaptive Space AS")
    for axis in (left, right):
        axis.grid(True, alpha=0.3)
    if len(lives) <= 10:
        right.legend(fontsize=7)
    figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def _fig11(prognosis: Prognostics, path: Path) -> None:
    """AS predicted with its 97 % band from three cycles (on the HMM the prognostics then predicted with), and
    the RUL with its band against the truth."""
    life, end = prognosis.life, prognosis.life.cycles
    observed = life.adaptive_space()
    starts = [1, max(1, end // 2), max(1, int(0.8 * end))]
    figure, axes = plt.subplots(1, 4, figsize=(15, 3.8))
    for axis, start in zip(axes[:3], starts):
        forecast = prognosis.prognoses[start - 1]
        hmm = forecast.hmm
        horizon = np.arange(0, end - start + 40)
        pmfs = np.array([forecast.observation_forecast(int(k)) for k in horizon])
        cdf = np.cumsum(pmfs, axis=1)
        low = hmm.alphabet[np.argmax(cdf >= 0.015, axis=1)]
        high = hmm.alphabet[np.argmax(cdf >= 0.985, axis=1)]
        mean = pmfs @ hmm.alphabet
        axis.fill_between(start + horizon, low, high, alpha=0.25, label="predicted 97 % band")
        axis.plot(start + horizon, mean, label="predicted mean")
        axis.plot(np.arange(1, end + 1), observed, "k.", markersize=2, label="AS observed")
        axis.axvline(start, color="grey", linewidth=0.8)
        axis.set_title(f"AS predicted at cycle {start} ({hmm.metadata.get('mode', '?')} HMM)", fontsize=9)
        axis.set_xlabel("operating cycle")
        axis.set_ylabel("Adaptive Space")
        axis.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    ax = axes[3]
    ax.fill_between(prognosis.times, prognosis.lower, prognosis.upper, alpha=0.25, label="RUL 97 % band")
    ax.plot(prognosis.times, prognosis.mean, label="RUL mean (online)")
    ax.plot(prognosis.times, prognosis.truth, "k--", label="true RUL")
    ax.fill_between(prognosis.times, 0.8 * prognosis.truth, 1.2 * prognosis.truth, color="tab:green", alpha=0.15,
                    label="alpha = 0.2 cone")
    ax.set_xlabel("operating cycle")
    ax.set_ylabel("remaining useful life (cycles)")
    ax.set_title(f"RUL, life of seed {life.seed} ({life.mode})", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def _fig12(static: Life, adaptive: Life, path: Path) -> None:
    figure, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True)
    names = {"rise_time": "rise time (s)", "settling_time": "settling time (s)", "overshoot": "overshoot (%)",
             "steady_state_error": "steady-state error (counts)"}
    for axis, (figure_name, label) in zip(axes.ravel(), names.items()):
        for life, style in ((static, "tab:orange"), (adaptive, "tab:blue")):
            rows = life.rows.iloc[2:]  # the first cycles hold no judged response yet
            values = rows[f"monitor.cycle_{figure_name}"].replace(np.inf, np.nan)
            axis.plot(rows["life.cycle"], values, color=style, linewidth=0.8,
                      label=f"{'adaptive' if life.adaptive else 'static'} FLC (ends at cycle {life.cycles})")
        axis.axhline(LIMITS[figure_name], color="red", linestyle="--", linewidth=1, label="requirement")
        axis.set_ylabel(label)
        axis.grid(True, alpha=0.3)
    for axis in axes[1]:
        axis.set_xlabel("operating cycle")
    axes[0, 0].legend(fontsize=7)
    figure.suptitle(f"The worst response of each cycle, static against adaptive FLC (seed {static.seed})")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def _lives_table(study: LifetimeStudy) -> pd.DataFrame:
    rows = []
    for group, lives in (("train", study.train), ("held-out", study.heldout), ("static", study.static)):
        for life in lives:
            end = life.rows.iloc[-1]
            rows.append({"group": group, "mode": life.mode, "seed": life.seed, "adaptive": life.adaptive,
                         "cycles": life.cycles, "ended": ENDED.get(life.ended, "?"), "ds_at_end": int(end["degradation.ds"]),
                         "rho_at_end": float(end["load.rho"])})
    return pd.DataFrame(rows)


def diagnosis_of(life: Life) -> dict:
    """How the closed-loop diagnosis followed the life's true class, cycle by cycle from cycle 1: a cycle's
    diagnosis (`diagnosis.class` at its end, 0 undecided) is of the plant that ran in it, whose class the
    degradation gave at the end of the cycle before. Over the decided cycles: the share naming the true
    class; over the decided cycles of a faulty plant: the share naming the life's mode (also apart below
    EARLY of the band, where the open-loop diagnosis is weak too) and the share naming another; the first
    cycle naming the mode against the first faulty one; and the share of cycles the prognostics predicted
    on the life's mode."""
    rows = life.rows.iloc[1:]
    diagnosed = rows["diagnosis.class"].astype(int)
    truth = life.rows["degradation.class"].shift(1).iloc[1:].astype(int)
    severity = life.rows["degradation.severity"].shift(1).iloc[1:]
    decided = diagnosed != 0
    named = diagnosed.map(lambda c: getattr(mode_of_class(c), "name", None) if c else None)
    faulty = decided & (truth != 1)
    right_mode = faulty & (named == life.mode)
    early = faulty & (severity < EARLY)
    cycles = rows["life.cycle"].astype(int)
    share = lambda hits, among: float(hits[among].mean()) if among.any() else float("nan")  # noqa: E731
    predicted = rows["prognostics.mode_predicted"] if "prognostics.mode_predicted" in rows else None
    return {"mode": life.mode, "seed": life.seed, "adaptive": life.adaptive, "cycles": life.cycles,
            "decided_cycles": int(decided.sum()), "class_right": share(diagnosed == truth, decided),
            "decided_faulty_cycles": int(faulty.sum()), "mode_right": share(right_mode, faulty),
            "mode_right_early": share(right_mode, early), "mode_right_later": share(right_mode, faulty & ~early),
            "other_mode": share(named.notna() & (named != life.mode), faulty),
            "healthy_called_faulty": int((decided & (truth == 1) & (diagnosed != 1)).sum()),
            "first_faulty_cycle": int(cycles[truth != 1].iloc[0]) if (truth != 1).any() else None,
            "first_named_cycle": int(cycles[right_mode].iloc[0]) if right_mode.any() else None,
            "prognostics_on_mode": float("nan") if predicted is None else
            float((predicted.astype(int) == mode_number(life.mode)).iloc[:-1].mean())}


def _diagnosis_table(study: LifetimeStudy) -> pd.DataFrame:
    table = pd.DataFrame([{"group": group, **diagnosis_of(life)}
                          for group, lives in (("train", study.train), ("held-out", study.heldout),
                                               ("static", study.static)) for life in lives])
    return table.astype({"first_faulty_cycle": "Int64", "first_named_cycle": "Int64"}) if len(table) else table


def _metrics_table(study: LifetimeStudy) -> pd.DataFrame:
    return pd.DataFrame([{"mode": p.life.mode, "seed": p.life.seed, "cycles": p.life.cycles,
                          "coverage_97": p.coverage, "alpha_lambda_0.5": p.alpha_lambda(),
                          "relative_accuracy_0.5": p.relative_accuracy(),
                          "cumulative_relative_accuracy": p.cumulative_relative_accuracy,
                          "prognostic_horizon": p.horizon, "phm08": p.phm08, "end_foreseen": p.end_foreseen,
                          "mean_abs_rul_error": float(np.mean(np.abs(p.truth - p.mean)))} for p in study.prognostics])


def _write(study: LifetimeStudy, out: Path) -> None:
    lives = _lives_table(study)
    lives.to_csv(out / "lives.csv", index=False)
    metrics = _metrics_table(study)
    metrics.to_csv(out / "prognostics.csv", index=False)
    diagnosis = _diagnosis_table(study)
    diagnosis.to_csv(out / "diagnosis.csv", index=False, float_format="%.4f")
    figure_lives = [life for life in (study.train or study.heldout) if life.mode == "load-friction"][:10]
    _fig10(figure_lives, out / "fig10-ds-and-as.png",
           f"DS and AS of {len(figure_lives)} {'training' if study.train else 'adaptive'} lives (load friction)")
    shown = next((p for p in study.prognostics if p.life.mode == "load-friction"), None)
    if shown is not None:
        _fig11(shown, out / "fig11-prognostics.png")
    static = {life.seed: life for life in study.static}
    pair = next((life for life in study.heldout if life.seed in static and life.mode == "load-friction"), None)
    if pair is not None:
        _fig12(static[pair.seed], pair, out / "fig12-static-against-adaptive.png")
    (out / "lifetime.md").write_text(report(study, lives, metrics, diagnosis))
    study.files += [out / n for n in ("lives.csv", "prognostics.csv", "diagnosis.csv", "fig10-ds-and-as.png",
                                       "fig11-prognostics.png", "fig12-static-against-adaptive.png", "lifetime.md")
                    if (out / n).exists()]


def _number(value: float) -> str:
    """Cycles as whole numbers, small figures to three digits, huge ones (PHM08) in powers of ten."""
    return f"{value:.2g}" if abs(value) >= 1e5 else f"{value:.0f}" if abs(value) >= 10 else f"{value:.3g}"


def _mean_sd(values) -> str:
    values = np.asarray(values, dtype=float)
    if not len(values):
        return "-"
    return f"{_number(values.mean())} ± {_number(values.std(ddof=1))}" if len(values) > 1 else _number(values.mean())


def report(study: LifetimeStudy, lives: pd.DataFrame, metrics: pd.DataFrame, diagnosis: pd.DataFrame) -> str:
    ext = study.extension
    low, high = ext.interval()
    command = "cosim lifetime --full" if study.full else "cosim lifetime"
    lines = [f"# The lifetime study{'' if study.full else ' (quick form: one seed)'}", "",
             f"Written by `{command}`. Each life runs the lifetime scenario (24 s operating cycles: setpoint 120 -> "
             f"220 -> 120 counts, the grid 220 -> 198 -> 220 V) until the end-of-life slave ends it: the first cycle "
             f"violating the requirement (rise 3 s, settling 5 s, overshoot 1 %, steady-state error 2 counts), or, "
             f"for the adaptive FLC, AS at its floor (1).", "",
             "## Static against adaptive FLC (common random numbers)", "",
             "| | ours | paper |", "| --- | --- | --- |",
             f"| static FLC's life (cycles) | {_mean_sd(ext.static)} over {len(ext.seeds)} seeds | fails at t = 1 "
             f"(rise and settling time), steady-state error at t = 348 |",
             f"| adaptive FLC's life (cycles) | {_mean_sd(ext.adaptive)} | about {PAPER['life']} |",
             f"| extension (cycles) | {ext.differences.mean():.1f}"
             + (f", 95 % interval {low:.1f} .. {high:.1f} (paired t, {len(ext.seeds)} seeds)" if np.isfinite(low) else "")
             + f" | +{PAPER['extension']} (one life) |", ""]
    if len(lives):
        counts = lives.groupby(["group", "mode", "adaptive", "ended"]).size().reset_index(name="lives")
        lines += ["## How the lives ended", "", "| group | mode | FLC | ended by | lives |", "| --- | --- | --- | --- | --- |"]
        for _, row in counts.iterrows():
            lines.append(f"| {row['group']} | {row['mode']} | {'adaptive' if row['adaptive'] else 'static'} | "
                         f"{row['ended']} | {row['lives']} |")
        lines.append("")
    if len(metrics):
        lines += ["## Online prognostics on held-out lives (Saxena et al.)", "",
                  "| mode | lives | coverage of the 97 % band | alpha-lambda passes (alpha 0.2, lambda 0.5) | "
                  "RA at lambda 0.5 | cumulative RA | prognostic horizon (cycles) | mean RUL error (cycles) | PHM08, median "
                  "(range) |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        for mode, group in metrics.groupby("mode"):
            pooled = np.concatenate([(p.lower <= p.truth) & (p.truth <= p.upper) for p in study.prognostics
                                     if p.life.mode == mode])
            horizons = group["prognostic_horizon"].dropna()
            lines.append(f"| {mode} | {len(group)} | {pooled.mean():.1%} of {len(pooled)} (life, cycle) pairs | "
                         f"{int(group['alpha_lambda_0.5'].sum())} of {len(group)} | "
                         f"{_mean_sd(group['relative_accuracy_0.5'])} | {_mean_sd(group['cumulative_relative_accuracy'])} | "
                         f"{_mean_sd(horizons) if len(horizons) else 'none'} | {_mean_sd(group['mean_abs_rul_error'])} | "
                         f"{_number(group['phm08'].median())} ({_number(group['phm08'].min())} .. "
                         f"{_number(group['phm08'].max())}) |")
        foreseen = metrics.groupby("mode")["end_foreseen"].agg(["sum", "size"])
        lines += ["", "Ends foreseen (the last prediction, one cycle before the end, gave the end a probability): " +
                  ", ".join(f"{mode} {int(row['sum'])} of {int(row['size'])}" for mode, row in foreseen.iterrows()) +
                  ". An end the HMM held out of reach is the failure nonetheless (AS = 1 is failure by definition): "
                  "the filter moves there."]
        lines += ["", f"The paper predicts with 1000 particles at {PAPER['accuracy_level']:.0%}; it shows the predictions "
                      f"of one life at t = 1, 200 and 400 (Fig. 11), no coverage figure.", ""]
    if len(diagnosis):
        lines += _diagnosis_lines(diagnosis)
    if study.hmms:
        lines += ["## The learnt HMMs against the true chain and the lives", "",
                  "| mode | states | expected life, learnt HMM (cycles) | expected life, the true chain under the "
                  "measured rho(DS) (cycles) | mean life of the held-out lives (cycles) | training lives |",
                  "| --- | --- | --- | --- | --- | --- |"]
        for mode, hmm in study.hmms.items():
            heldout = [life.cycles for life in study.heldout if life.mode == mode]
            chain = f"{study.chain_lives[mode]:.1f}" if mode in study.chain_lives else "-"
            lines.append(f"| {mode} | {hmm.states} | {hmm.expected_cycles_to_failure():.1f} | {chain} | "
                         f"{_mean_sd(heldout) if heldout else '-'} | {hmm.metadata.get('lives', '-')} |")
        lines += ["", "The true chain's life runs from DS 0 to the median DS at which the training lives ended (the "
                      "end of life is where the loop failed, not DS 99), each DS under the mean rho the training "
                      "lives' control load had there.", ""]
    if study.wall_times:
        lines += ["Campaign wall times (of the lives this run ran, not reused): " + ", ".join(
            f"{k} {seconds:.0f} s for {ran} lives" for k, (seconds, ran) in study.wall_times.items()) + ".", ""]
    return "\n".join(lines)


def _diagnosis_lines(diagnosis: pd.DataFrame) -> list[str]:
    lines = ["## Diagnosis in the closed loop", "",
             "The fault-diagnosis slave classifies the FLC's own identified model once per cycle (its `after`, "
             "`average_of` and `min_probability` in `scenarios/lifetime.toml`) with the forest of `cosim diagnose "
             "--closed-loop`, trained on faults held over five cycles of this operating cycle, no "
             "excitation added. Its class feeds the prognostics: they predict on the HMM of the last mode it named "
             "that has one, and on the campaign's mode (the life's) until it names one. A cycle is judged against "
             "the class of the plant that ran in it. Per group of lives, mean ± sd over the lives:", "",
             f"| group | mode | lives | cycles decided | right class | decided faulty cycles naming the life's "
             f"mode: all | severity below {EARLY:g} | from {EARLY:g} | naming another mode | healthy cycles called "
             "faulty | first faulty cycle | first cycle naming the mode | cycles the prognostics predicted on the "
             "life's mode |", "| --- |" + " --- |" * 12]
    for (group, mode), rows in diagnosis.groupby(["group", "mode"], sort=False):
        named = rows["first_named_cycle"].dropna()
        first_named = "never" if named.empty else _mean_sd(named) + (
            "" if len(named) == len(rows) else f" ({len(named)} lives)")
        lines.append(f"| {group} | {mode} | {len(rows)} | {_mean_sd(rows['decided_cycles'])} | "
                     f"{_percent(rows['class_right'])} | {_percent(rows['mode_right'])} | "
                     f"{_percent(rows['mode_right_early'])} | {_percent(rows['mode_right_later'])} | "
                     f"{_percent(rows['other_mode'])} | {_mean_sd(rows['healthy_called_faulty'])} | "
                     f"{_mean_sd(rows['first_faulty_cycle'].dropna())} | {first_named} | "
                     f"{_percent(rows['prognostics_on_mode'])} |")
    return lines + [""]


def _percent(values) -> str:
    """Shares as percent, mean ± sd over the lives that have one."""
    values = 100 * pd.Series(values, dtype=float).dropna().to_numpy()
    if not len(values):
        return "-"
    return f"{values.mean():.1f} ± {values.std(ddof=1):.1f} %" if len(values) > 1 else f"{values.mean():.1f} %"

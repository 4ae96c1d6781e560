"""The prognostics chain judged on synthetic lives (no co-simulation): the fault growth is the truth, the noisy
AS its observation, and the HMM learnt from 10 lives is judged against what the simulator knows.

    python -m cosim.studies.synthetic_prognostics --out results/prognostics [--seeds 3] [--workers 1]

For each seed, from lives each drawn with its own generator (training, validation and test sets apart):
- model selection: on 10 validation lives, the held-out log-likelihood of the AS (per observation) of the
  candidate emission models, state counts, jump widths, sojourn shapes (substates) and stress regimes, and of the
  homogeneous-chain baseline, and the log score and the coverage of their RUL predictions;
- per growth law, the HMM learnt from 10 lives that the validation lives' RUL log score chose among the
  candidates (the baseline apart): its expected cycles to failure against the true chain's, and on 50 test
  lives the coverage of the 97 % RUL intervals over (life, prediction time) pairs, the share of lives passing
  alpha-lambda (alpha 0.2, beta 0.5, lambda 0.5), the prognostic horizon, the cumulative relative accuracy
  and the RUL log score, for the particle filter, the exact filter and the true chain as the oracle;
- the particle filter against the exact filter: total-variation distances of the DS posterior and of the RUL
  pmf, averaged over each life's cycles, at N = 100, 1000, 10000.
The rho of every life is `rho_ramp` (1 healthy, 1.75 at failure). The filters take every cycle's AS; their
prognoses are judged at every 5th cycle before the failure (the oracle's at every 25th). The sustained
prognostic horizon is judged up to t_EoL - 1 / alpha, after which the alpha band is narrower than a cycle and
no pmf over whole cycles can hold half its mass in it.

Why the RUL log score chooses, not the AS log-likelihood: the AS likelihood is spent where AS is precise (the
long healthy start), so its best HMM resolves the end of life coarsely, in a few states each left after a
geometric time, and its remaining-life law late in life is several times wider than the truth's (the intervals
then hold the true RUL nearly always). It cannot tell the sojourn shapes apart, which set that width; the log
score of the RUL predictions, a proper scoring rule, sees it: it rewards calibrated and sharp RUL laws.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from cosim.degradation.fault_growth import FaultGrowth
from cosim.degradation.noisy_adaptive_space import NoisyAdaptiveSpace
from cosim.degradation.synthetic_life import Life, rho_ramp, simulate_lives
from cosim.prognostics.baum_welch import fit_hmm
from cosim.prognostics.degradation_hmm import DegradationHmm
from cosim.prognostics.exact_filter import ExactFilter
from cosim.prognostics.metrics import (RulDistribution, alpha_lambda, cumulative_relative_accuracy, log_score,
                                       phm08_score, prognostic_horizon)
from cosim.prognostics.particle_filter import ParticleFilter

TRAINING, VALIDATION, TEST = 10, 10, 50
#: the modes share two growth laws, by their stress exposure (`FaultGrowth.for_mode`): one mode judges each
LAWS = {"armature-wear": "unbounded stress (armature-wear, armature-short, bearing)",
        "load-friction": "bounded and unbounded stress (shaft-crack, load-friction)"}
#: (emission, states, max_jump, homogeneous, substates, regimes): the candidates of the model selection, the last
#: the homogeneous baseline (100 states, 2 or 3 substates and 2 stress regimes only with 50 states: each such fit
#: takes 10 to 40 s)
CANDIDATES = tuple((e, k, b, False, 1, 1) for e, k, b in
                   [("gaussian", k, b) for k in (25, 50) for b in (1, 2, 3)]
                   + [("gaussian", 100, 2), ("categorical", 25, 2), ("categorical", 50, 2)]) \
    + tuple(("gaussian", 50, 2, False, k, 1) for k in (2, 3)) \
    + tuple(("gaussian", 50, b, False, 1, 2) for b in (2, 3)) + (("gaussian", 50, 2, True, 1, 1),)
ALPHA, BETA, LAMBDA = 0.2, 0.5, 0.5
#: prognoses are judged at every STRIDE-th cycle (the filters take every cycle's AS)
STRIDE = 5
#: ... and the true chain's at every 25th: with a bounded stress it has 1000 joint states, and one RUL pmf
#: reads its 1000 x 3500 first-passage table (5 ms)
ORACLE_STRIDE = 25


def true_hmm(growth: FaultGrowth, observation: NoisyAdaptiveSpace, rho: float | np.ndarray) -> DegradationHmm:
    """The simulator's own chain as an HMM: the oracle (joint (DS, walk) states where the stress is bounded)."""
    return DegradationHmm(growth.start_distribution(), growth.transition_matrix(rho),
                          observation.table(growth.fail_state)[growth.ds_of_state()], growth.failed(),
                          ds_of_state=growth.ds_of_state(), metadata={"model": "true chain"})


def lives_of(mode: str, seed: int) -> dict[str, list[Life]]:
    """Training, validation and test lives of a mode; each set has its own seeds."""
    growth = FaultGrowth.for_mode(mode)
    sizes = {"training": TRAINING, "validation": VALIDATION, "test": TEST}
    return {name: simulate_lives(count, growth, NoisyAdaptiveSpace(), [seed, index], rho_ramp(growth))
            for index, (name, count) in enumerate(sizes.items())}


@dataclass(frozen=True)
class LifeScore:
    failure: int
    predictions: int
    coverage: float  # share of this life's prediction times whose 97 % interval holds the true RUL
    alpha_lambda: bool
    horizon: float | None  # first time the alpha-beta criterion is met
    sustained_horizon: float | None  # ... and kept up to t_EoL - 1 / alpha
    cumulative_relative_accuracy: float
    log_score: float  # mean log Pr(RUL = the true RUL) over this life's predictions
    phm08: float  # PHM08 score of the RUL mean at t_lambda (exponential in the error: its median is reported)


def score_life(life: Life, make_filter: Callable[[], ExactFilter | ParticleFilter], stride: int = STRIDE) -> LifeScore:
    """The prognoses of one life at every `stride`-th cycle (the filter takes every cycle's AS), judged against
    its true failure."""
    flt = make_filter()
    every = [flt.update(a) for a in life.adaptive_space[:-1]]
    times = np.arange(0, life.failure, stride)
    prognoses = [every[t] for t in times]
    truth = life.failure - times
    rul = [RulDistribution.from_pmf(p.rul_pmf) for p in prognoses]
    inside = [p.rul_lower <= r <= p.rul_upper for p, r in zip(prognoses, truth)]
    judged = truth >= math.ceil(1 / ALPHA)
    at_lambda = int(np.searchsorted(times, times[0] + LAMBDA * (life.failure - times[0])))
    return LifeScore(life.failure, len(times), float(np.mean(inside)),
                     alpha_lambda(times, rul, life.failure, ALPHA, BETA, LAMBDA),
                     prognostic_horizon(times, rul, life.failure, ALPHA, BETA, sustained=False),
                     prognostic_horizon(times[judged], [r for r, j in zip(rul, judged) if j], life.failure,
                                        ALPHA, BETA, sustained=True),
                     cumulative_relative_accuracy(times, rul, life.failure), log_score(times, rul, life.failure),
                     phm08_score([prognoses[at_lambda].rul_mean], [truth[at_lambda]]))


def total_variation(hmm: DegradationHmm, life: Life, particles: int, seed: int) -> tuple[float, float]:
    """Mean over a life's cycles of the TV distance between the particle and the exact filter: DS posterior, RUL."""
    exact, particle = ExactFilter(hmm), ParticleFilter(hmm, particles, seed=seed)
    ds, rul = [], []
    for a in life.adaptive_space[:-1]:
        e, p = exact.update(a), particle.update(a)
        ds.append(0.5 * np.abs(e.ds_posterior - p.ds_posterior).sum())
        rul.append(0.5 * np.abs(e.rul_pmf - p.rul_pmf).sum())
    return float(np.mean(ds)), float(np.mean(rul))


def held_out_log_likelihood(hmm: DegradationHmm, lives: Sequence[Life]) -> float:
    """Per observation, so that figures over different lives compare."""
    return sum(hmm.log_likelihood(life.adaptive_space) for life in lives) / sum(len(life.ds) for life in lives)


def pooled(scores: Sequence[LifeScore], name: str) -> float:
    """A per-life score over all (life, prediction time) pairs: the lives weighted by their predictions."""
    return float(np.average([getattr(s, name) for s in scores], weights=[s.predictions for s in scores]))


def model_selection(mode: str, seed: int,
                    candidates: Sequence[tuple] = CANDIDATES) -> tuple[list[dict], DegradationHmm]:
    """Every candidate learnt from the training lives and judged on the validation lives; the rows, and the
    candidate (the baseline apart) whose exact filter's RUL predictions have the best log score."""
    lives = lives_of(mode, seed)
    training = [life.adaptive_space for life in lives["training"]]
    rows, hmms = [], []
    for emission, states, jump, homogeneous, substates, regimes in candidates:
        hmm = fit_hmm(training, states, emission, jump, homogeneous, seed=seed, mode=mode, substates=substates,
                      regimes=regimes)
        scores = [score_life(life, lambda: ExactFilter(hmm)) for life in lives["validation"]]
        rows.append({"seed": seed, "mode": mode, "emission": emission, "states": states, "max_jump": jump,
                     "homogeneous": homogeneous, "substates": substates, "regimes": regimes,
                     "held_out_log_likelihood": held_out_log_likelihood(hmm, lives["validation"]),
                     "rul_log_score": pooled(scores, "log_score"), "validation_coverage": pooled(scores, "coverage"),
                     "expected_life": hmm.expected_cycles_to_failure()})
        hmms.append(hmm)
    chosen = int(np.argmax([-np.inf if row["homogeneous"] else row["rul_log_score"] for row in rows]))
    for index, row in enumerate(rows):
        row["chosen"] = index == chosen
    return rows, hmms[chosen]


def judge_mode(mode: str, seed: int, learnt: DegradationHmm) -> tuple[dict, list[dict]]:
    """The chosen HMM of one mode: its expected life against the truth, and every test life's scores."""
    growth = FaultGrowth.for_mode(mode)
    lives = lives_of(mode, seed)
    oracle = true_hmm(growth, NoisyAdaptiveSpace(), rho_ramp(growth))
    structure = {name: learnt.metadata[key] for name, key in
                 [("emission", "emission_model"), ("states", "levels"), ("max_jump", "max_jump"),
                  ("substates", "substates"), ("regimes", "regimes")]}
    summary = {"seed": seed, "mode": mode, **structure, "true_life": oracle.expected_cycles_to_failure(),
               "training_mean_life": float(np.mean([life.failure for life in lives["training"]])),
               "learnt_life": learnt.expected_cycles_to_failure()}
    filters = {"particle": (lambda: ParticleFilter(learnt, seed=seed), STRIDE),
               "exact": (lambda: ExactFilter(learnt), STRIDE), "oracle": (lambda: ExactFilter(oracle), ORACLE_STRIDE)}
    rows = [{"seed": seed, "mode": mode, "filter": name, "life": index, **asdict(score_life(life, make, stride))}
            for name, (make, stride) in filters.items() for index, life in enumerate(lives["test"])]
    return summary, rows


def study_law(mode: str, seed: int) -> tuple[list[dict], dict, list[dict]]:
    """One growth law and seed: the model selection's rows, the chosen HMM's summary and its test lives' rows."""
    rows, chosen = model_selection(mode, seed)
    return (rows, *judge_mode(mode, seed, chosen))


def filter_agreement(seed: int, lives: int = 5) -> list[dict]:
    """PF against exact on the true 100-state chain of armature wear and on the learnt HMM of load friction."""
    rows = []
    growth = FaultGrowth.for_mode("armature-wear")
    hmms = {"armature-wear true chain": (true_hmm(growth, NoisyAdaptiveSpace(), rho_ramp(growth)),
                                         lives_of("armature-wear", seed)["test"][:lives])}
    friction = lives_of("load-friction", seed)
    hmms["load-friction learnt"] = (fit_hmm([life.adaptive_space for life in friction["training"]], seed=seed),
                                    friction["test"][:lives])
    for name, (hmm, judged) in hmms.items():
        for particles in (100, 1000, 10000):
            for index, life in enumerate(judged):
                ds, rul = total_variation(hmm, life, particles, seed=seed * 100 + index)
                rows.append({"seed": seed, "hmm": name, "states": hmm.states, "particles": particles,
                             "life": index, "tv_ds": ds, "tv_rul": rul})
    return rows


def spread(values: pd.Series) -> str:
    return f"{values.mean():.3f} ± {values.std(ddof=1):.3f}" if len(values) > 1 else f"{values.mean():.3f}"


def report(selection: pd.DataFrame, summaries: pd.DataFrame, scores: pd.DataFrame, agreement: pd.DataFrame,
           seeds: int) -> str:
    lines = ["# Prognostics on synthetic lives", "",
             "The modes share two growth laws; " + "; ".join(f"`{m}` stands for {law}" for m, law in LAWS.items())
             + ".", "",
             f"Written by `python -m cosim.studies.synthetic_prognostics --seeds {seeds}`; every figure is the mean "
             f"± standard deviation over {seeds} seeds (lives drawn anew for each).", "",
             "## Model selection (10 validation lives)", "",
             "The AS log-likelihood is per observation; the RUL log score (mean log probability of the true RUL) "
             "and the coverage of the 97 % interval are the exact filter's at every 5th cycle. Each seed's HMM is "
             "the candidate with the best RUL log score (the homogeneous baseline apart).", "",
             "| mode | emission | states | max_jump | substates | regimes | chain | held-out AS log-likelihood | "
             "RUL log score | validation coverage | expected life | chosen |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    keys = ["mode", "emission", "states", "max_jump", "substates", "regimes", "homogeneous"]
    for key, group in selection.groupby(keys, sort=False):
        mode, emission, states, jump, substates, regimes, homogeneous = key
        lines.append(f"| {mode} | {emission} | {states} | {jump} | {substates} | {regimes} | "
                     f"{'homogeneous' if homogeneous else 'free'} | {spread(group.held_out_log_likelihood)} | "
                     f"{spread(group.rul_log_score)} | {spread(100 * group.validation_coverage)} % | "
                     f"{spread(group.expected_life)} | {int(group.chosen.sum())} of {len(group)} seeds |")
    lines += ["", "## Expected cycles to failure: learnt from 10 lives against the true chain", "",
              "| mode | chosen HMMs (emission, states, max_jump, substates, regimes: seeds) | true chain | "
              "mean of the 10 training lives | learnt HMM | error of the HMM | within 10 % |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    summaries = summaries.assign(error=(summaries.learnt_life - summaries.true_life) / summaries.true_life)
    for mode, group in summaries.groupby("mode", sort=False):
        chosen = group.groupby(["emission", "states", "max_jump", "substates", "regimes"]).size()
        structures = "; ".join(f"{e} {k} {b} {m} {r}: {n}" for (e, k, b, m, r), n in chosen.items())
        lines.append(f"| {mode} | {structures} | {group.true_life.iloc[0]:.1f} | {spread(group.training_mean_life)} | "
                     f"{spread(group.learnt_life)} | {spread(100 * group.error)} % | "
                     f"{int((group.error.abs() <= 0.10).sum())} of {len(group)} seeds |")
    lines += ["", "## 50 test lives per mode and seed (the paper: 97 % band, RUL within it at t = 1, 200, 400)", "",
              "| mode | filter | coverage of the 97 % interval | seeds within 95-99 % | lives passing alpha-lambda | "
              "prognostic horizon (first) | sustained horizon | cumulative RA | median PHM08 score at t_lambda |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for (mode, name), group in scores.groupby(["mode", "filter"], sort=False):
        per_seed = group.groupby("seed").agg(
            coverage=("coverage", lambda c: np.average(c, weights=group.loc[c.index, "predictions"])),
            alpha=("alpha_lambda", "mean"), horizon=("horizon", "mean"),
            sustained=("sustained_horizon", lambda h: h.fillna(0).mean()),
            cra=("cumulative_relative_accuracy", "mean"), phm=("phm08", "median"))
        within = int(per_seed.coverage.between(0.95, 0.99).sum())
        lines.append(f"| {mode} | {name} | {spread(100 * per_seed.coverage)} % | {within} of {len(per_seed)} | "
                     f"{spread(100 * per_seed.alpha)} % | "
                     f"{spread(per_seed.horizon)} | {spread(per_seed.sustained)} | {spread(per_seed.cra)} | "
                     f"{spread(per_seed.phm)} |")
    lines += ["", "Coverage counts every (life, prediction time) pair; a horizon is in cycles (a life that never "
              "meets the criterion counts 0 in the sustained horizon).", "",
              "## Particle filter against the exact filter (mean over each life's cycles, then over lives)", "",
              "| HMM | states | particles | TV of the DS posterior | TV of the RUL pmf |",
              "| --- | --- | --- | --- | --- |"]
    for (name, particles), group in agreement.groupby(["hmm", "particles"], sort=False):
        per_seed = group.groupby("seed")[["tv_ds", "tv_rul"]].mean()
        lines.append(f"| {name} | {group.states.iloc[0]} | {particles} | {spread(per_seed.tv_ds)} | "
                     f"{spread(per_seed.tv_rul)} |")
    return "\n".join(lines) + "\n"


def _positive(text: str) -> int:
    """An argparse type: a whole number of at least 1 (a pool of 0 workers or 0 seeds would fail later)."""
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number of at least 1, not {text!r}")
    return int(text)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    parser.add_argument("--out", type=Path, default=Path("out/prognostics"),
                        help="folder of the tables and the report (default: out/prognostics)")
    parser.add_argument("--seeds", type=_positive, default=3,
                        help="seeds 1..N, each drawing every life anew; figures are mean and sd over them")
    parser.add_argument("--workers", type=_positive, default=1,
                        help="processes sharing the laws and seeds (each seeds its own lives: the same tables)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    seeds = range(1, args.seeds + 1)
    laws, law_seeds = zip(*[(mode, seed) for seed in seeds for mode in LAWS])
    with ProcessPoolExecutor(args.workers) as pool:
        studied = []
        for done, result in enumerate(pool.map(study_law, laws, law_seeds), 1):  # in order: progress per law
            studied.append(result)
            print(f"{laws[done - 1]}, seed {law_seeds[done - 1]}: studied ({done} of {len(laws)})", file=sys.stderr)
        agreement = list(pool.map(filter_agreement, seeds))
    tables = {"model_selection": pd.DataFrame([row for rows, _, _ in studied for row in rows]),
              "expected_life": pd.DataFrame([summary for _, summary, _ in studied]),
              "test_lives": pd.DataFrame([row for _, _, rows in studied for row in rows]),
              "filter_agreement": pd.DataFrame([row for rows in agreement for row in rows])}
    for name, table in tables.items():
        table.to_csv(args.out / f"{name}.csv", index=False)
    text = report(tables["model_selection"], tables["expected_life"], tables["test_lives"],
                  tables["filter_agreement"], args.seeds)
    (args.out / "synthetic-prognostics.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()

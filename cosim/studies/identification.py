"""The identification study: run a scenario with an online ARX identification slave, then analyse its data.

From the recorded plant input and output (the columns connected to the identification slave's `u` and `y`):
- the order scan (AIC, FPE; the paper's Fig. 8) on the data before the first [[changes]] entry,
- the model pool at the chosen order, and the best model with its NCC and ZC figures (the paper's Table 3),
- a deliberately low order, which must fail validation,
- after a change (a fault), how many samples the online estimate of the integrator gain needs to re-converge
  to the value a batch fit of the same structure gives on the changed plant.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from cosim.errors import CosimError  # noqa: E402
from cosim.identification.arx import ArxModel, ArxOrder  # noqa: E402
from cosim.identification.model_pool import Candidate, run_pool  # noqa: E402
from cosim.identification.order_selection import OrderScan, least_squares, scan_orders  # noqa: E402
from cosim.plotting import plot_result  # noqa: E402
from cosim.scenario import Scenario, load_scenario  # noqa: E402
from cosim.simulation import run  # noqa: E402
from cosim.slaves.identification import ArxIdentification  # noqa: E402

#: a 1-second median smooths the online estimate before it is compared with the batch value
SMOOTHING_S = 1.0
#: the order the paper identified (Fig. 8, Table 3)
PAPER_ORDER = 4


@dataclass
class Reconvergence:
    change_time: float
    before: float  # batch integrator gain before the change
    after: float  # batch integrator gain after it
    tolerance: float
    samples: int | None  # None: never re-converged


@dataclass
class IdentificationStudy:
    scenario: Scenario
    samples: int
    scan: OrderScan
    pool: list[Candidate]
    paper_order: Candidate  # the best of the pool at the paper's order 4
    wrong_order: Candidate  # the best of the pool at a deliberately low order
    reconvergence: Reconvergence | None
    files: list[Path] = field(default_factory=list)

    @property
    def best(self) -> Candidate:
        return self.pool[0]


def _identification_slave(scenario: Scenario) -> tuple[str, ArxIdentification, str, str]:
    """The identification slave and the 'slave.variable' columns that feed its u and y."""
    for name, slave in scenario.slaves.items():
        if isinstance(slave, ArxIdentification):
            return (name, slave, *scenario.feeds(name, ["u", "y"]))
    raise CosimError(f"{scenario.path}: the scenario has no arx-identification slave")


def _integrator_gains(frame: pd.DataFrame, name: str, order: ArxOrder) -> np.ndarray:
    """ArxModel.integrator_gain of the online estimate at every recorded sample."""
    columns = [f"{name}.a{i}" for i in range(1, order.na + 1)] + [f"{name}.b{j}" for j in range(1, order.nb + 1)]
    return np.array([ArxModel.from_theta(theta, order).integrator_gain() for theta in frame[columns].to_numpy()])


def _reconvergence(frame, name, slave, u, y, change_time, step) -> Reconvergence:
    """Samples after the change until the smoothed online gain stays within the band it kept while steady.

    The band is three standard deviations of the online estimate's relative deviation from the batch value
    over the second half of the time before the change: re-converged means as close to the new plant as
    the estimator ever was to the old one.
    """
    time = frame["time"].to_numpy()
    before, after = time <= change_time, time > change_time
    gains = [least_squares(u[part], y[part], slave.order)[0].integrator_gain() for part in (before, after)]
    online = pd.Series(_integrator_gains(frame, name, slave.order)).rolling(
        max(1, round(SMOOTHING_S / step)), min_periods=1).median().to_numpy()
    steady = before & (time > (time[0] + change_time) / 2)
    tolerance = 3.0 * float(np.std(online[steady] / gains[0] - 1.0))
    inside = np.abs(online - gains[1]) <= tolerance * abs(gains[1])
    indices = np.flatnonzero(after)
    outside_after = indices[~inside[indices]]
    if len(outside_after) and outside_after[-1] == indices[-1]:
        samples = None
    else:
        last_outside = outside_after[-1] if len(outside_after) else indices[0] - 1
        samples = int(last_outside + 1 - indices[0])
    return Reconvergence(change_time, gains[0], gains[1], tolerance, samples)


def identify(name: str | Path, out_dir: str | Path, sets: list[str] | None = None, wrong_order: int = 2,
             progress: bool = True) -> IdentificationStudy:
    """Run the scenario and write the study's tables, plots and report into `out_dir`."""
    scenario = load_scenario(name, sets=sets)
    ident_name, slave, u_column, y_column = _identification_slave(scenario)
    if scenario.record_interval_steps != 1:
        raise CosimError(f"{scenario.path}: record.interval must be the step ({scenario.step:g} s) for "
                         f"identification: the analysis needs every sample")
    scenario.record_also([u_column, y_column])
    result = run(scenario, out_dir, progress)
    frame = result.frame
    u = slave.plant_input(frame[u_column].to_numpy())
    y = frame[y_column].to_numpy()
    y = y - (slave.y_offset if slave.y_offset is not None else y[0])
    changes = [c for c in scenario.changes if c.time < scenario.stop]
    change = changes[0] if changes else None
    healthy = frame["time"].to_numpy() <= (change.time if change else np.inf)
    minimum = 200  # samples on each side, for 8 orders of up to 16 parameters
    if healthy.sum() < minimum or (change and (~healthy).sum() < minimum):
        where = f"before or after the change at t = {change.time:g} s" if change else "in the run"
        raise CosimError(f"{scenario.path}: fewer than {minimum} samples {where} for the analysis")
    u_healthy, y_healthy = u[healthy], y[healthy]
    scan = scan_orders(u_healthy, y_healthy, d=slave.order.d)
    window = min(slave.window, len(y_healthy))
    pool = run_pool(u_healthy, y_healthy, ArxOrder(scan.chosen, scan.chosen, slave.order.d),
                    validation_samples=window, dt=scenario.step)
    paper, low = (run_pool(u_healthy, y_healthy, ArxOrder(n, n, slave.order.d), validation_samples=window,
                           dt=scenario.step)[0] for n in (PAPER_ORDER, wrong_order))
    reconvergence = _reconvergence(frame, ident_name, slave, u, y, change.time, scenario.step) if change else None
    study = IdentificationStudy(scenario, int(healthy.sum()), scan, pool, paper, low, reconvergence,
                                [result.csv_path])
    _write(study, Path(out_dir), frame, ident_name, slave)
    return study


def _write(study: IdentificationStudy, out: Path, frame: pd.DataFrame, name: str, slave) -> None:
    table = study.scan.table.copy()
    table.to_csv(out / "order_scan.csv", index=False, float_format="%.8g")
    figure, left = plt.subplots(figsize=(6, 4))
    left.plot(table["order"], table["AIC"], "o-", label="AIC (Eq. 4)")
    left.set_xlabel("model order n (na = nb = n)")
    left.set_ylabel("AIC")
    right = left.twinx()
    right.plot(table["order"], table["FPE"], "s--", color="tab:red", label="FPE (Eq. 5)")
    right.set_ylabel("FPE")
    left.axvline(study.scan.chosen, color="grey", linewidth=0.8)
    figure.legend(loc="center right", bbox_to_anchor=(0.85, 0.6))
    figure.suptitle(f"Order scan on {study.samples} samples: order {study.scan.chosen} chosen")
    figure.tight_layout()
    figure.savefig(out / "order_scan.png", dpi=110)
    plt.close(figure)

    pool = pd.DataFrame([{"method": c.method, "order": c.model.order.na, "NCC": c.validation.ncc,
                          "ZC": c.validation.zc, "bound": c.validation.bound, "passed": c.validation.passed,
                          "residual variance": c.variance, "integrator gain": c.model.integrator_gain()}
                         for c in study.pool + [study.paper_order, study.wrong_order]])
    pool.to_csv(out / "model_pool.csv", index=False, float_format="%.8g")

    gains = _integrator_gains(frame, name, slave.order)
    coefficients = [f"{name}.a{i}" for i in range(1, slave.order.na + 1)] + \
                   [f"{name}.b{j}" for j in range(1, slave.order.nb + 1)]
    estimates = pd.DataFrame({"time": frame["time"], f"{name}.integrator_gain": gains,
                              **{c: frame[c] for c in coefficients}})
    plot_result(estimates, out / "estimates.png", f"online {slave.estimator.name} estimates")
    (out / "model.md").write_text(report(study))
    study.files += [out / n for n in ("order_scan.csv", "order_scan.png", "model_pool.csv", "estimates.png",
                                       "model.md")]


def _polynomial(coefficients, lead: str) -> str:
    terms = [lead] if lead else []
    terms += [f"{c:+.10f} z^-{i}" for i, c in enumerate(coefficients, 1)]
    return " ".join(terms).lstrip("+ ")


def report(study: IdentificationStudy) -> str:
    """The study as markdown: the chosen model like the paper's Table 3, the pool, the order scan."""
    best, check = study.best, study.best.validation
    verdict = lambda passed: "pass" if passed else "fail"  # noqa: E731
    lines = [
        f"# Identification: {study.scenario.name}",
        "",
        f"Written by `cosim identify {study.scenario.name}`; {study.samples} samples at "
        f"{1 / study.scenario.step:g} Hz before the first change. Input u = the DAC code's distance from the dead "
        f"zone (or the code less an offset), output y = ADC count less its first value.",
        "",
        f"## Model properties (like the paper's Table 3): {best.method}, order {best.model.order.na}",
        "",
        "| Variable | Value |",
        "| --- | --- |",
        f"| B(z^-1) | {_polynomial(best.model.b, '')} |",
        f"| A(z^-1) | {_polynomial(best.model.a, '1')} |",
        f"| poles | {', '.join(f'{p:.4f}' for p in best.model.poles())} |",
        f"| NCC | {check.ncc:.5f} {'<' if check.ncc_passed else '>'} {check.bound:.5f} ({verdict(check.ncc_passed)}) |",
        f"| ZC test | {abs(check.zc):.5f} {'<' if check.zc_passed else '>'} {check.bound:.5f} "
        f"({verdict(check.zc_passed)}) |",
        "",
        f"Validated on the last {check.samples} samples with one-step-ahead prediction residuals.",
        "",
        "## Model pool (best first)",
        "",
        "| method | order | NCC | ZC | bound | result |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for c in study.pool + [study.paper_order, study.wrong_order]:
        v = c.validation
        lines.append(f"| {c.method} | {c.model.order.na} | {v.ncc:.5f} | {v.zc:+.5f} | {v.bound:.5f} | "
                     f"{verdict(v.passed)} |")
    lines += ["", f"The last two rows are the best of the pool at the paper's order {PAPER_ORDER} and at the "
                  f"deliberately low order {study.wrong_order.model.order.na}.",
              "", "## Order scan (like the paper's Fig. 8)", "", "| order | AIC | FPE |", "| --- | --- | --- |"]
    for _, row in study.scan.table.iterrows():
        lines.append(f"| {int(row['order'])} | {row['AIC']:.5f} | {row['FPE']:.5f} |")
    lines += ["", f"Chosen order {study.scan.chosen}: {study.scan.explain()}."]
    r = study.reconvergence
    if r:
        when = "never" if r.samples is None else f"{r.samples} samples ({r.samples * study.scenario.step:.1f} s)"
        lines += ["", "## Re-convergence after the change", "",
                  f"At t = {r.change_time:g} s the batch integrator gain moves from {r.before:.6f} to {r.after:.6f} "
                  f"counts per sample per code. The online estimate ({SMOOTHING_S:g} s median) stays within "
                  f"{r.tolerance:.0%} of the new value (the band of three standard deviations it kept around the old "
                  f"value while the plant was steady) after {when}."]
    return "\n".join(lines) + "\n"

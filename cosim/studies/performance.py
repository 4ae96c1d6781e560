"""The performance study: run a closed-loop scenario and measure every setpoint step against the
requirement of its fuzzy-controller slave (rise time, settling time, overshoot, steady-state error).

Steps that start before the controller's warm-up (its first adaptation) are listed but not judged, for a
static and an adaptive controller alike. Each step is the segment from a setpoint change to the next one,
at most `window` seconds long; its
response is the plant's output from its value at the change towards the new setpoint. The output is judged
where the ADC takes it, before quantization and noise (the analog feedback in counts), since the figures
describe the regulator, not the converter. The four figures are those of cosim.control.adaptation's
performance_of (python-control's step_info).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cosim.control.adaptation import Performance, Requirement, performance_of  # noqa: E402
from cosim.errors import CosimError  # noqa: E402
from cosim.scenario import Scenario, load_scenario  # noqa: E402
from cosim.simulation import run  # noqa: E402
from cosim.slaves.fuzzy_controller import FuzzyControllerSlave  # noqa: E402
from cosim.slaves.signal_chain import Adc  # noqa: E402


@dataclass
class StepResult:
    start: float
    setpoint: float
    size: float
    performance: Performance
    violations: dict[str, tuple[float, float]]
    judged: bool = True  # False for a step before the controller's warm-up ended


@dataclass
class PerformanceStudy:
    scenario: Scenario
    requirement: Requirement
    steps: list[StepResult]
    final_as: float
    files: list[Path] = field(default_factory=list)

    @property
    def met(self) -> bool:
        return not any(step.violations for step in self.steps if step.judged)


def _controller(scenario: Scenario) -> tuple[str, FuzzyControllerSlave, str, float, str]:
    """The controller, the analog column behind its measured output with its scale to counts, its setpoint."""
    for name, slave in scenario.slaves.items():
        if isinstance(slave, FuzzyControllerSlave):
            measured, setpoint = scenario.feeds(name, ["y", "setpoint"])
            scale = 1.0
            converter = scenario.slaves[measured.split(".", 1)[0]]
            analog = scenario.source_of(converter.name, "voltage") if isinstance(converter, Adc) else None
            if analog:
                measured, scale = analog, converter.scale
            return name, slave, measured, scale, setpoint
    raise CosimError(f"{scenario.path}: the scenario has no fuzzy-controller slave")


def step_results(time: np.ndarray, y: np.ndarray, setpoint: np.ndarray, requirement: Requirement,
                 window: float, minimum_size: float = 5.0) -> list[StepResult]:
    """The figures of every setpoint step of at least `minimum_size` counts, over at most `window` s."""
    changes = np.flatnonzero(np.diff(setpoint)) + 1
    bounds = list(changes) + [len(time)]
    results = []
    for begin, end in zip(bounds[:-1], bounds[1:]):
        end = min(end, int(np.searchsorted(time, time[begin] + window - 1e-9)))
        size = setpoint[begin] - y[begin - 1]
        if abs(size) < minimum_size:
            continue
        response = (y[begin:end] - y[begin - 1]) * np.sign(size)
        figures = performance_of(time[begin:end] - time[begin], response, abs(size))
        results.append(StepResult(float(time[begin]), float(setpoint[begin]), float(size), figures,
                                  requirement.violations(figures)))
    return results


def evaluate(name: str | Path, out_dir: str | Path, sets: list[str] | None = None, window: float = 9.5,
             progress: bool = True) -> PerformanceStudy:
    """Run the scenario, measure each step, write the CSV, a plot and a markdown table into `out_dir`."""
    scenario = load_scenario(name, sets=sets)
    flc_name, flc, y_column, scale, setpoint_column = _controller(scenario)
    needed = [setpoint_column, y_column, f"{flc_name}.code", f"{flc_name}.AS", f"{flc_name}.gamma"]
    scenario.record_also(needed)
    result = run(scenario, out_dir, progress)
    frame = result.frame
    frame["output (counts)"] = frame[y_column] * scale
    y_column = "output (counts)"
    steps = step_results(frame["time"].to_numpy(), frame[y_column].to_numpy(), frame[setpoint_column].to_numpy(),
                         flc.requirement, window)
    for step in steps:  # an adaptive controller is judged once it has had the time to adapt
        step.judged = step.start >= flc.warmup
    study = PerformanceStudy(scenario, flc.requirement, steps, float(frame[f"{flc_name}.AS"].iloc[-1]),
                             [result.csv_path])
    out = Path(out_dir)
    _plot(frame, y_column, setpoint_column, flc_name, out / f"{scenario.name}.png", scenario.name)
    (out / f"{scenario.name}.md").write_text(report(study, flc))
    study.files += [out / f"{scenario.name}.png", out / f"{scenario.name}.md"]
    return study


def _plot(frame, y_column, setpoint_column, flc_name, path: Path, title: str) -> None:
    figure, axes = plt.subplots(3, 1, sharex=True, figsize=(9, 7))
    axes[0].plot(frame["time"], frame[setpoint_column], "k--", linewidth=1, label="setpoint")
    axes[0].plot(frame["time"], frame[y_column], linewidth=1, label="output (analog feedback in counts)")
    axes[0].set_ylabel("counts")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[1].plot(frame["time"], frame[f"{flc_name}.code"], linewidth=0.8)
    axes[1].axhspan(100, 155, color="grey", alpha=0.2, label="dead zone")
    axes[1].set_ylabel("DAC code")
    axes[1].legend(loc="upper right", fontsize=8)
    axes[2].plot(frame["time"], frame[f"{flc_name}.AS"], linewidth=1)
    axes[2].set_ylabel("Adaptive Space")
    axes[2].set_xlabel("time (s)")
    for axis in axes:
        axis.grid(True, alpha=0.3)
    figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def report(study: PerformanceStudy, flc: FuzzyControllerSlave) -> str:
    r = study.requirement
    lines = [f"# Performance: {study.scenario.name}", "",
             f"Written by `cosim performance {study.scenario.name}`; {'adaptive' if flc.adaptive else 'static'} FLC. "
             f"Requirement: rise time <= {r.rise_time:g} s, settling time <= {r.settling_time:g} s, overshoot <= "
             f"{r.overshoot:g} %, steady-state error <= {r.steady_state_error:g} counts.", "",
             "| step at (s) | setpoint | size (counts) | rise time (s) | settling time (s) | overshoot (%) | "
             "steady-state error | requirement |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for step in study.steps:
        p = step.performance
        verdict = "met" if not step.violations else "violated: " + ", ".join(step.violations)
        if not step.judged:
            verdict = f"(warm-up, not judged) {verdict}"
        lines.append(f"| {step.start:g} | {step.setpoint:g} | {step.size:+.0f} | {p.rise_time:.3f} | "
                     f"{p.settling_time:.3f} | {p.overshoot:.2f} | {p.steady_state_error:.2f} | {verdict} |")
    lines += ["", f"Requirement {'met at every judged step' if study.met else 'violated'}; Adaptive Space at the "
                  f"end: {study.final_as:g}."]
    return "\n".join(lines) + "\n"

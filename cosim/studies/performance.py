"""The performance study: run a closed-loop scenario and measure every setpoint step and every recovery
from a disturbance against the requirement of its fuzzy-controller slave (rise time, settling time,
overshoot, steady-state error).

Responses that start before the controller's warm-up (its first adaptation) are listed but not judged, for a
static and an adaptive controller alike. The responses are cut and measured by cosim.control.performance; the
disturbances are the outputs of signal sources that drive the plant (the grid voltage). The output is judged
where the ADC takes it, before quantization and noise (the analog feedback in counts), since the figures
describe the regulator, not the converter.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cosim.control.performance import Requirement, Response, responses  # noqa: E402
from cosim.errors import CosimError  # noqa: E402
from cosim.scenario import Scenario, load_scenario  # noqa: E402
from cosim.simulation import run  # noqa: E402
from cosim.slaves.fuzzy_controller import FuzzyControllerSlave  # noqa: E402
from cosim.slaves.signal_chain import Adc  # noqa: E402
from cosim.slaves.signal_source import SignalSource  # noqa: E402


@dataclass
class PerformanceStudy:
    scenario: Scenario
    requirement: Requirement
    steps: list[Response]
    final_as: float
    files: list[Path] = field(default_factory=list)

    @property
    def met(self) -> bool:
        return not any(step.violations for step in self.steps if step.judged)


@dataclass(frozen=True)
class Loop:
    """Where a study finds the closed loop in a scenario's columns."""

    controller: str  # the fuzzy-controller slave
    measured: str  # the analog column behind its measured output
    scale: float  # from that column to counts
    setpoint: str
    disturbances: tuple[str, ...]  # signal-source columns that drive the plant


def find_loop(scenario: Scenario) -> tuple[Loop, FuzzyControllerSlave]:
    """The controller, the analog column behind its measured output with its scale to counts, its setpoint,
    and the disturbances: outputs of signal sources connected to the plant (the slave measured)."""
    for name, slave in scenario.slaves.items():
        if isinstance(slave, FuzzyControllerSlave):
            measured, setpoint = scenario.feeds(name, ["y", "setpoint"])
            scale = 1.0
            converter = scenario.slaves[measured.split(".", 1)[0]]
            analog = scenario.source_of(converter.name, "voltage") if isinstance(converter, Adc) else None
            if analog:
                measured, scale = analog, converter.scale
            plant = measured.split(".", 1)[0]
            disturbances = tuple(f"{c.source}.{c.output}" for c in scenario.connections
                                 if c.target == plant and isinstance(scenario.slaves[c.source], SignalSource))
            return Loop(name, measured, scale, setpoint, disturbances), slave
    raise CosimError(f"{scenario.path}: the scenario has no fuzzy-controller slave")


def evaluate(name: str | Path, out_dir: str | Path, sets: list[str] | None = None, window: float = 9.5,
             progress: bool = True) -> PerformanceStudy:
    """Run the scenario, measure each step, write the CSV, a plot and a markdown table into `out_dir`."""
    scenario = load_scenario(name, sets=sets)
    loop, flc = find_loop(scenario)
    flc_name, setpoint_column = loop.controller, loop.setpoint
    needed = [setpoint_column, loop.measured, *loop.disturbances, f"{flc_name}.code", f"{flc_name}.AS",
              f"{flc_name}.gamma"]
    scenario.record_also(needed)
    result = run(scenario, out_dir, progress)
    frame = result.frame
    frame["output (counts)"] = frame[loop.measured] * loop.scale
    y_column = "output (counts)"
    steps = responses(frame["time"].to_numpy(), frame[y_column].to_numpy(), frame[setpoint_column].to_numpy(),
                         flc.requirement, window, [frame[c].to_numpy() for c in loop.disturbances])
    for step in steps:  # an adaptive controller is judged once it has had the time to adapt
        step.judged = step.start >= flc.warmup
    study = PerformanceStudy(scenario, flc.requirement, steps, float(frame[f"{flc_name}.AS"].iloc[-1]),
                             [result.csv_path])
    out = Path(out_dir)
    units = {column: scenario.unit_of(column) for column in loop.disturbances}
    _plot(frame, y_column, setpoint_column, flc_name, units, out / f"{scenario.name}.png", scenario.name)
    (out / f"{scenario.name}.md").write_text(report(study, flc))
    study.files += [out / f"{scenario.name}.png", out / f"{scenario.name}.md"]
    return study


def _plot(frame, y_column, setpoint_column, flc_name, disturbance_units: dict[str, str], path: Path,
          title: str) -> None:
    figure, axes = plt.subplots(3, 1, sharex=True, figsize=(9, 7))
    axes[0].plot(frame["time"], frame[setpoint_column], "k--", linewidth=1, label="setpoint")
    axes[0].plot(frame["time"], frame[y_column], linewidth=1, label="output (analog feedback in counts)")
    for column, unit in disturbance_units.items():  # mark where a disturbance changes, with its new value
        values = frame[column].to_numpy()
        changes = np.flatnonzero(np.diff(values)) + 1
        for number, index in enumerate(changes):
            time = frame["time"].iloc[index]
            axes[0].axvline(time, color="tab:orange", linewidth=0.8, linestyle=":",
                            label=f"{column} changes" if number == 0 else None)
            axes[0].annotate(f"{values[index]:g} {unit}".strip(), (time, 1), xycoords=("data", "axes fraction"),
                             xytext=(2, -10), textcoords="offset points", fontsize=7, color="tab:orange")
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
             "Recoveries are timed from the largest deviation a disturbance's change caused.", "",
             "| at (s) | response | setpoint | size (counts) | rise time (s) | settling time (s) | overshoot (%) | "
             "steady-state error | requirement |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for step in study.steps:
        p = step.performance
        verdict = "met" if not step.violations else "violated: " + ", ".join(step.violations)
        if not step.judged:
            verdict = f"(warm-up, not judged) {verdict}"
        lines.append(f"| {step.start:g} | {step.kind} | {step.setpoint:g} | {step.size:+.0f} | {p.rise_time:.3f} | "
                     f"{p.settling_time:.3f} | {p.overshoot:.2f} | {p.steady_state_error:.2f} | {verdict} |")
    lines += ["", f"Requirement {'met at every judged step' if study.met else 'violated'}; Adaptive Space at the "
                  f"end: {study.final_as:g}."]
    return "\n".join(lines) + "\n"

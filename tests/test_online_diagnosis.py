"""The online diagnosis of scenarios/fault-diagnosis.toml with the committed model of results/diagnosis/
(written by `cosim diagnose --out results/diagnosis`): healthy, then a fault injected at 180 s that the
forest names within a minute, as the identification resets its gain on the change."""

from __future__ import annotations

import pytest

from cosim.scenario import load_scenario
from cosim.simulation import run


# the load-friction failure: the forest calls the blend after the gain's reset a failed bearing (42) for 10 s,
# which the scenario's settling (undecided for 15 s after a reset) keeps from being named
@pytest.mark.parametrize("mode, severity, expected", [("bearing", 0.5, 41), ("load-friction", 1.25, 62)])
def test_the_online_diagnosis_names_a_fault_injected_mid_run(tmp_path, mode, severity, expected):
    scenario = load_scenario("fault-diagnosis", None, [f'fault.mode="{mode}"', f"fault.severity={severity}"])
    result = run(scenario, tmp_path, progress=False)
    frame = result.frame.set_index("time")
    diagnosed, truth = frame["diagnosis.class"], frame["fault.class"]
    assert (diagnosed.loc[:119] == 0).all()  # nothing before `after`
    assert (diagnosed.loc[120:180] == 1).all()  # healthy
    assert (truth.loc[181:] == expected).all()
    first = diagnosed.loc[181:][diagnosed.loc[181:] == expected].index[0]
    assert first - 180 < 60  # the gain reset on the change: no minutes of a blended model
    assert set(diagnosed.loc[first:]) <= {expected}  # once named, it stays named
    summary = result.summaries["diagnosis"]  # what `cosim run` prints: the class and since when
    named = float(summary.split("named ")[1].split(f"{expected} at ")[1].split(" s")[0])  # its first naming
    assert summary.startswith(f"class {expected} ({mode} ") and 180 < named <= first
    assert set(diagnosed.loc[181:]) <= {1, 0, expected}  # on the way: healthy or undecided, never another class


@pytest.mark.parametrize("mode, severity", [("armature-wear", 0.2), ("load-friction", 0.3)])
def test_a_mild_fault_resets_the_identification_within_two_drift_windows(tmp_path, mode, severity):
    """A test-size run of the scenario, the fault at 45 s: the a-priori errors of a mild fault never rise
    threefold, yet they correlate with the regressors, and the drift test resets the adaptation gain once,
    within two of its 10-s windows (then the estimate learns the faulty plant as from the start)."""
    scenario = load_scenario("fault-diagnosis", 75.0, [f'fault.mode="{mode}"', f"fault.severity={severity}",
                                                       "fault.at=45.0"])
    resets = run(scenario, tmp_path, progress=False).frame.set_index("time")["identification.resets"]
    assert (resets.loc[:45] == 0).all() and (resets.loc[65:] == 1).all()


GRIDS = {"198V": "198.0", "220V": "220.0", "231V": "231.0",
         "steps": "{ steps = [[0, 220], [200, 198], [330, 231], [460, 198], [590, 220]] }"}


@pytest.mark.parametrize("grid", GRIDS.values(), ids=list(GRIDS))
def test_a_healthy_plant_is_diagnosed_healthy_for_600_s_over_the_grid_range(tmp_path, grid):
    """No false alarm anywhere in the grid range the paper specifies (-10 % .. +5 %), nor through its steps:
    the identification scales its output by the measured grid voltage; nor does it ever reset its gain (no
    change detected on the healthy plant)."""
    scenario = load_scenario("fault-diagnosis", 720.0, ["fault.severity=0.0", f"source.signals.v_grid={grid}"])
    frame = run(scenario, tmp_path, progress=False).frame.set_index("time")
    assert (frame["fault.class"] == 1).all()
    assert (frame["diagnosis.class"].loc[120:] == 1).all()  # 600 s from the first diagnosis on
    assert (frame["identification.resets"] == 0).all()

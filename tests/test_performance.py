"""The adaptive FLC in the closed loop: healthy it meets the requirement; with the load friction raised
towards its fail limit (Bl = 1.0 of Table 5's 1.2) the static FLC violates it, the adaptive one keeps it
while its Adaptive Space falls."""

from __future__ import annotations

import pytest

from cosim.studies.performance import evaluate


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    cases = {"healthy": [], "degraded adaptive": ["plant.Bl=1.0"],
             "degraded static": ["plant.Bl=1.0", "flc.adaptive=false"]}
    return {name: evaluate("multistep", tmp_path_factory.mktemp(name.replace(" ", "-")), sets, progress=False)
            for name, sets in cases.items()}


def test_the_healthy_run_meets_the_requirement(runs):
    study = runs["healthy"]
    assert study.met and len([s for s in study.steps if s.judged]) >= 4


def test_degraded_static_violates_and_adaptive_keeps_the_requirement(runs):
    static, adaptive = runs["degraded static"], runs["degraded adaptive"]
    assert not static.met
    assert sum(bool(s.violations) for s in static.steps if s.judged) >= 2
    assert adaptive.met
    assert static.final_as == 100  # a static controller never moves its range
    assert adaptive.final_as < runs["healthy"].final_as  # the degraded plant used up adaptive space


def test_the_study_writes_csv_plot_and_table(runs):
    names = {f.name for f in runs["healthy"].files}
    assert names == {"multistep.csv", "multistep.png", "multistep.md"}

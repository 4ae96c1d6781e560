"""Campaigns: points from grid x sample x seeds, the same table on a process pool and on Dask, resuming,
failing points, and one-line errors for malformed campaign files."""

from __future__ import annotations

import shutil

import pandas as pd
import pytest

from cosim.campaign import expand, fingerprints, load_campaign, run_campaign
from cosim.campaign.runner import prepare_jobs
from cosim.campaign.points import toml_literal
from cosim.errors import ScenarioError
from cosim.scenario import parse_value
from conftest import ROOT
from test_cli import assert_one_line_error, cosim

CAMPAIGNS = ROOT / "tests" / "campaigns"
SMALL = CAMPAIGNS / "small.toml"
NOISY_PLANT = CAMPAIGNS / "noisy-plant.toml"

SAMPLED = f"""
scenario = "{NOISY_PLANT}"
seeds = 2
first_seed = 5
seed_parameters = ["adc.seed"]

[grid]
"plant.Bl" = [0.4, 0.8]
"plant.Jl" = [0.02, 0.03, 0.04]

[sample]
count = 4
seed = 7
"plant.Ra" = {{ uniform = [0.8, 2.0] }}
"plant.Bm" = {{ loguniform = [0.1, 0.85] }}
"adc.noise_std" = {{ choice = [0.0, 0.02, 0.05] }}
"""


def write(tmp_path, text: str, name: str = "campaign.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_points_are_grid_times_draws_times_seeds_in_a_stable_order(tmp_path):
    points = expand(load_campaign(write(tmp_path, SAMPLED)))
    assert len(points) == 2 * 3 * 4 * 2 and [p.index for p in points] == list(range(48))
    assert len({p.id for p in points}) == 48
    assert [p.seed for p in points[:4]] == [5, 6, 5, 6]  # seeds innermost
    assert points[0].parameters["plant.Ra"] == points[1].parameters["plant.Ra"] != points[2].parameters["plant.Ra"]
    assert [p.parameters["plant.Jl"] for p in points[::8]] == [0.02, 0.03, 0.04] * 2  # the last grid key fastest
    assert [p.parameters["plant.Bl"] for p in points[::24]] == [0.4, 0.8]
    assert "adc.seed=6" in points[1].sets and "plant.Bl=0.4" in points[1].sets
    for p in points:
        assert 0.8 <= p.parameters["plant.Ra"] <= 2.0 and 0.1 <= p.parameters["plant.Bm"] <= 0.85
        assert p.parameters["adc.noise_std"] in (0.0, 0.02, 0.05)
    ra = [p.parameters["plant.Ra"] for p in points[::2]]
    assert len(set(ra)) == 24  # every draw of every combination is its own
    assert min(p.parameters["plant.Bm"] for p in points) < 0.3  # log-uniform: a third of the draws below 0.25

    assert expand(load_campaign(write(tmp_path, SAMPLED))) == points  # reproducible from the sampler seed
    reseeded = expand(load_campaign(write(tmp_path, SAMPLED.replace("seed = 7", "seed = 8"))))
    assert [p.parameters["plant.Ra"] for p in reseeded] != [p.parameters["plant.Ra"] for p in points]
    widened = expand(load_campaign(write(tmp_path, SAMPLED.replace("0.04]", "0.04, 0.05]"))))
    assert len(widened) == 64 and {p.id for p in points} < {p.id for p in widened}  # old points stay as they were


@pytest.mark.parametrize("value", [0.1, 1e-06, 1.2345678901234567e20, -0.0, 3, 2 ** 60, True, 'say "hi" \\ again'])
def test_values_reach_the_scenario_unchanged(value):
    parsed = parse_value(toml_literal(value))
    assert type(parsed) is type(value) and repr(parsed) == repr(value)  # repr tells -0.0 from 0.0


@pytest.fixture(scope="module")
def pool_table(tmp_path_factory):
    out = tmp_path_factory.mktemp("pool")
    result = run_campaign(SMALL, out, workers=2, progress=False)
    return result, (out / "small.csv").read_bytes()


def test_the_same_campaign_gives_identical_tables_on_the_pool_and_on_dask(pool_table, tmp_path):
    from distributed import LocalCluster

    result, pool_bytes = pool_table
    assert result.ok == 4 and result.failed == 0 and result.ran == 4 and "2 workers" in result.executor
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        on_dask = run_campaign(SMALL, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    assert on_dask.ran == 4 and on_dask.executor.startswith("Dask cluster at tcp://")
    assert (tmp_path / "dask" / "small.csv").read_bytes() == pool_bytes
    run_campaign(SMALL, tmp_path / "one", workers=1, progress=False)
    assert (tmp_path / "one" / "small.csv").read_bytes() == pool_bytes

    table = result.table
    assert list(table.columns) == ["point", "id", "seed", "plant.Bl", "time", "plant.w_m", "adc.code", "status",
                                   "error"]
    assert list(table["point"]) == [0, 0, 1, 1, 2, 2, 3, 3] and list(table["time"]) == [0.5, 1.0] * 4
    by_seed = table.set_index(["plant.Bl", "seed", "time"])
    for bl in (0.4, 1.2):
        # the seed moves the noisy ADC counts but not the plant; the load friction moves the plant
        assert (by_seed.loc[(bl, 1), "adc.code"] != by_seed.loc[(bl, 2), "adc.code"]).all()
        assert (by_seed.loc[(bl, 1), "plant.w_m"] == by_seed.loc[(bl, 2), "plant.w_m"]).all()
    assert (by_seed.loc[(1.2, 1), "plant.w_m"] < by_seed.loc[(0.4, 1), "plant.w_m"]).all()


def test_a_resumed_campaign_runs_only_the_missing_points(pool_table, tmp_path):
    _, pool_bytes = pool_table
    first = run_campaign(SMALL, tmp_path, workers=2, progress=False)
    (tmp_path / "points" / f"{first.table['id'][2]}.csv").unlink()
    again = run_campaign(SMALL, tmp_path, workers=2, progress=False)
    assert (again.reused, again.ran, again.ok) == (3, 1, 4)
    assert (tmp_path / "small.csv").read_bytes() == pool_bytes
    assert run_campaign(SMALL, tmp_path, progress=False).ran == 0


def test_a_failing_point_is_recorded_and_the_others_go_on(tmp_path):
    path = write(tmp_path, SMALL.read_text().replace('"noisy-plant.toml"', f'"{NOISY_PLANT}"').replace(
        '[grid]\n"plant.Bl" = [0.4, 1.2]', '[grid]\n"adc.noise_std" = [0.2, -1.0]'), "failing.toml")
    result = cosim("campaign", path, "--out", tmp_path, "--workers", "2", "--no-progress")
    assert result.returncode == 1, result.stderr
    assert "4 points, 2 ok, 2 failed" in result.stdout and "failed: point 2 (" in result.stderr
    table = pd.read_csv(tmp_path / "failing.csv")
    assert list(table["status"]) == ["ok", "ok", "ok", "ok", "failed", "failed"]
    failed = table[table["status"] == "failed"]
    assert list(failed["point"]) == [2, 3] and failed["time"].isna().all()
    assert failed["error"].str.contains("slaves.adc.parameters.noise_std (given with --set or by a campaign): must be >= 0, not -1.0", regex=False).all()
    assert table.loc[table["status"] == "ok", "error"].isna().all()
    retried = run_campaign(path, tmp_path, workers=1, progress=False)
    assert (retried.reused, retried.ran, retried.failed) == (2, 2, 2)  # failed points are run again


@pytest.mark.parametrize("change, fragments", [
    (("seeds = 2", "seed = 2"), ["campaign.toml: seed: unknown key (did you mean 'seeds'?)"]),
    (('"plant.Bl" =', '"plant.Bll" ='), ["campaign.toml: grid.plant.Bll: ",
                                         "has no variable 'Bll' (did you mean 'Bl'?)"]),
    (('[results]', '[sample]\ncount = 2\n"plant.Ra" = { normal = [0.8, 2.0] }\n\n[results]'),
     ["campaign.toml: sample.plant.Ra.normal: unknown distribution (did you mean"]),
    (('"adc.*"', '"adc.cod"'), ["campaign.toml: results.variables[1]: 'adc.cod' matches no recorded column of "
                                "noisy-plant.toml (did you mean 'adc.code'?)"]),
])
def test_malformed_campaigns_are_one_line_errors(tmp_path, change, fragments):
    text = SMALL.read_text().replace('"noisy-plant.toml"', f'"{NOISY_PLANT}"')
    assert change[0] in text
    result = cosim("campaign", write(tmp_path, text.replace(*change)), "--out", tmp_path, "--no-progress")
    assert result.returncode == 2
    assert_one_line_error(result, *fragments)
    assert not (tmp_path / "points").exists()  # nothing ran


@pytest.mark.parametrize("text, key, problem", [
    ('scenario = "missing.toml"', "scenario", "no such file"),
    (SAMPLED.replace('[0.8, 2.0]', '[2.0, 0.8]'), "sample.plant.Ra.uniform", "low < high"),
    (SAMPLED.replace('[0.1, 0.85]', '[0.0, 0.85]'), "sample.plant.Bm.loguniform", "0 < low < high"),
    (SAMPLED.replace("count = 4\n", ""), "sample.count", "is required"),
    (SAMPLED.replace('uniform = [0.8, 2.0]', 'integers = [1, 2.5]'), "sample.plant.Ra.integers", "integers"),
    (SAMPLED.replace('"adc.noise_std" =', '"adc.seed" ='), "seed_parameters[0]", "is also in [sample]"),
    (SAMPLED.replace('seed_parameters = ["adc.seed"]', ""), "seed_parameters", "the 2 seeds would run the same"),
    (SAMPLED.replace('[0.4, 0.8]', '[0.4, 0.4]'), "grid.plant.Bl", "holds a value twice"),
    (SAMPLED.replace('"plant.Bl"', '"Bl"'), "grid.Bl", "must be 'slave.name'"),
    (SAMPLED.replace("count = 4", "cont = 4"), "sample.cont", "did you mean 'count'"),
    (SAMPLED + "[results]\ntimes = [0.5, 0.5]\n", "results.times", "holds a time twice"),
    (SAMPLED + "[results]\nvariabels = []\n", "results.variabels", "did you mean 'variables'"),
    (SAMPLED + "[results.variables]\n" + "".join(f"k{i} = {i}\n" for i in range(60)), "results.variables",
     "must be an array of strings, not {'k0': 0, 'k1': 1,"),  # the value cut: found by the fuzz suite
    (SAMPLED + "[results.times]\n" + "".join(f"t{i} = {i}\n" for i in range(60)), "results.times",
     "must be a non-empty array of times or \"all\", not {'t0': 0,"),
])
def test_campaign_files_are_checked_before_anything_runs(tmp_path, text, key, problem):
    with pytest.raises(ScenarioError) as raised:
        load_campaign(write(tmp_path, text))
    assert raised.value.key == key and problem in raised.value.problem and len(raised.value.problem) <= 120


def test_an_integer_draw_gives_every_point_a_seed_of_its_own(tmp_path):
    text = SAMPLED.replace('seeds = 2\nfirst_seed = 5\nseed_parameters = ["adc.seed"]\n', "").replace(
        '"adc.noise_std" = { choice = [0.0, 0.02, 0.05] }', '"adc.seed" = { integers = [1, 1000000] }')
    points = expand(load_campaign(write(tmp_path, text)))
    seeds = [p.parameters["adc.seed"] for p in points]
    assert len(points) == 24 and len(set(seeds)) == 24 and all(isinstance(s, int) and 1 <= s <= 10**6 for s in seeds)
    assert seeds == [p.parameters["adc.seed"] for p in expand(load_campaign(write(tmp_path, text, "again.toml")))]


def test_result_times_outside_the_run_are_refused(tmp_path):
    path = write(tmp_path, SMALL.read_text().replace('"noisy-plant.toml"', f'"{NOISY_PLANT}"').replace(
        "times = [0.5, 1.0]", "times = [0.5, 1.5]"))
    with pytest.raises(ScenarioError, match=r"results.times\[1\]: 1.5 lies outside the run 0 .. 1 s"):
        run_campaign(path, tmp_path, progress=False)


def test_help_explains_the_campaign_file():
    help_text = cosim("campaign", "--help").stdout
    for fragment in ("--scheduler ADDRESS", "--workers N", "[grid]", "[sample]", "loguniform", "seed_parameters",
                     "[results]", "DIR/points/"):
        assert fragment in help_text


def _ids(campaign_path) -> list[str]:
    return [job.point.id for job in prepare_jobs(load_campaign(campaign_path))]


def test_point_ids_change_with_the_fmu_the_slaves_code_and_the_packages(tmp_path, monkeypatch):
    """A resumed campaign must not reuse points that another FMU, slave code or package version would
    change; a change the co-simulation never runs (a study) keeps them."""
    plant = tmp_path / "plant.fmu"
    shutil.copy(ROOT / "fmus" / "AnodePlant.fmu", plant)
    scenario = write(tmp_path, NOISY_PLANT.read_text().replace("../../fmus/AnodePlant.fmu", str(plant)),
                     "scenario.toml")
    campaign = write(tmp_path, SAMPLED.replace(str(NOISY_PLANT), str(scenario)))
    ids = _ids(campaign)
    assert len(set(ids)) == len(ids)
    shutil.copy(ROOT / "fmus" / "AnodePlantCS.fmu", plant)  # the same interface, another file
    assert not set(_ids(campaign)) & set(ids)
    shutil.copy(ROOT / "fmus" / "AnodePlant.fmu", plant)
    assert _ids(campaign) == ids

    source = tmp_path / "cosim"
    shutil.copytree(fingerprints.PACKAGE, source, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(fingerprints, "PACKAGE", source)
    assert _ids(campaign) == ids
    (source / "studies" / "diagnosis.py").write_text("# a study is not part of a co-simulation\n")
    assert _ids(campaign) == ids
    with (source / "slaves" / "signal_chain.py").open("a") as file:  # the ADC's module
        file.write("# changed\n")
    assert not set(_ids(campaign)) & set(ids)

    monkeypatch.setattr(fingerprints, "PACKAGE", ROOT / "cosim")
    versions = fingerprints.package_versions()
    monkeypatch.setattr(fingerprints, "package_versions", lambda: versions | {"numpy": "0.0"})
    assert not set(_ids(campaign)) & set(ids)

"""The points of a campaign: grid combinations x sample draws x seeds, each one co-simulation.

The order is deterministic (the grid's last parameter varies fastest, then the draws, then the seeds), and
so is every value: draw j of a grid combination comes from numpy's Generator seeded by the sampler's seed,
the combination's values and j alone, so adding grid values or draws leaves the other points as they were.
A point's id hashes what the co-simulation depends on (the scenario file, stop time, result selection,
parameter values and seed, and the fingerprints of the FMUs, the code and the packages the runner passes),
which is how a resumed campaign recognises the points it has already run, and reruns those a change affects.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass

import numpy as np

from cosim.campaign.spec import Campaign, Value


@dataclass(frozen=True)
class Point:
    index: int
    id: str
    seed: int
    parameters: dict[str, Value]
    sets: tuple[str, ...]  # the parameters and the seed as `--set SLAVE.NAME=VALUE` strings


def toml_literal(value: Value) -> str:
    """The value as TOML writes it, so that the scenario loader parses back exactly this value."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string
    return repr(value)  # repr round-trips a float; TOML reads 1e-06 and 1e+20 as Python writes them


def _digest(data: object, length: int = 16) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:length]


def _draws(campaign: Campaign, combination: dict[str, Value]) -> list[dict[str, Value]]:
    if not campaign.sample:
        return [{}]
    combination_key = int(_digest(combination), 16)
    draws = []
    for j in range(campaign.sample_count):
        random = np.random.default_rng([campaign.sample_seed, combination_key, j])
        draws.append({name: distribution.draw(random) for name, distribution in campaign.sample.items()})
    return draws


def expand(campaign: Campaign, fingerprints: dict | None = None) -> list[Point]:
    """Every point of the campaign, in order, with its index, id, seed and --set strings; `fingerprints`
    (campaign.fingerprints of the loaded scenario) go into every id."""
    setup = {"scenario_sha256": campaign.scenario_sha256, "stop": campaign.stop,
             "variables": campaign.variables, "times": campaign.times, "fingerprints": fingerprints}
    points = []
    for values in itertools.product(*campaign.grid.values()):
        combination = dict(zip(campaign.grid, values))
        for draw in _draws(campaign, combination):
            parameters = combination | draw
            for seed in range(campaign.first_seed, campaign.first_seed + campaign.seeds):
                sets = tuple(f"{name}={toml_literal(value)}" for name, value in parameters.items()) + \
                    tuple(f"{name}={seed}" for name in campaign.seed_parameters)
                point_id = _digest({"setup": setup, "sets": sets, "seed": seed}, 12)
                points.append(Point(len(points), point_id, seed, parameters, sets))
    return points

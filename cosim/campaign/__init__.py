"""Campaigns: a grid or random sample over a scenario's parameters and seeds, each point one co-simulation,
run on a local process pool or a Dask cluster, collected into one table (`cosim campaign CAMPAIGN.toml`).

`spec` reads the campaign file, `points` expands it into points, `worker` runs one point, `executors` are
where points run, `store` keeps finished points for resuming, and `runner` puts them together.
"""

from cosim.campaign.points import Point, expand
from cosim.campaign.runner import CampaignResult, run_campaign
from cosim.campaign.spec import Campaign, load_campaign

__all__ = ["Campaign", "CampaignResult", "Point", "expand", "load_campaign", "run_campaign"]

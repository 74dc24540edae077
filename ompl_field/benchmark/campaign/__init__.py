"""Benchmark campaigns: many problems x planners x time limits x seeded runs, each run a
task in a fresh process on a Dask cluster (or a LocalCluster), results streamed into one
Planner Arena SQLite database that a re-run resumes.

:mod:`~ompl_field.benchmark.campaign.config` (the TOML/YAML file, the tasks and their seeds),
:mod:`~ompl_field.benchmark.campaign.worker` (one task in a fresh process),
:mod:`~ompl_field.benchmark.campaign.database` (the campaign database) and
:mod:`~ompl_field.benchmark.campaign.runner` (:func:`run_campaign`, the summary and plots).
"""

from __future__ import annotations

from .config import CampaignConfig, CampaignConfigError, Problem, load_config, parse_config, task_key, task_seed
from .database import CampaignDB
from .runner import CampaignResult, run_campaign, summarize
from .worker import execute_task

__all__ = ["run_campaign", "CampaignResult", "CampaignConfig", "CampaignConfigError", "Problem", "load_config",
           "parse_config", "task_key", "task_seed", "execute_task", "CampaignDB", "summarize"]

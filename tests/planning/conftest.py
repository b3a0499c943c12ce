"""Shared planning fixtures: a small synthetic capsule vine and one plan on it (built once)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from prunebot.planning.cut_plan import CutPlan
from prunebot.planning.planner import plan_cuts
from prunebot.planning.planning_settings import PlanningSettings
from prunebot.planning.robot import Robot
from prunebot.planning.synthetic_vine import SyntheticVine, synthetic_vine
from prunebot.planning.vine_obstacles import VineObstacles


@pytest.fixture(scope="session")
def small_vine() -> SyntheticVine:
    return synthetic_vine(n_cuts=5, seed=3, n_dominated=1)


@pytest.fixture(scope="session")
def small_obstacles(
    small_vine: SyntheticVine, tmp_path_factory: pytest.TempPathFactory
) -> VineObstacles:
    path = Path(tmp_path_factory.mktemp("vine")) / "vine.json"
    path.write_text(json.dumps(small_vine.description))
    return VineObstacles.from_file(path)


@pytest.fixture(scope="session")
def small_plan(ur5: Robot, small_vine: SyntheticVine, small_obstacles: VineObstacles) -> CutPlan:
    return plan_cuts(small_vine.targets, ur5, small_obstacles, PlanningSettings())

"""Transits: collision-free joint paths between two configurations (cut to cut, home to cut).

First the straight joint-space segment, checked densely (every `check_step` [rad] of the largest
joint motion). When it collides, OMPL's RRTConnect plans in the joint-limit box within a time
budget, its path is simplified (shortcutting, within `simplify_time`), and the simplified polyline
is checked again at the same density before it is returned.

Seeding: OMPL's random generator is global to the process and can only be seeded before its first
use, so `random_seed` takes effect for the first planner of a process (`ompl.util.RNG.setSeed`);
later plans in the same process continue that random sequence.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Literal

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from prunebot.planning.cartesian_path import densify
from prunebot.planning.collision_world import CollisionChecker, ExceptionZone

logger = logging.getLogger(__name__)

_seeded = False


@dataclass(frozen=True)
class TransitPath:
    """A checked joint path.

    Attributes:
        method: `straight` (one segment) or `rrt` (RRTConnect + simplification).
        waypoints: the polyline's vertices, shape (K, nq), start and goal included.
        reason: why no path was found (then `waypoints` is empty); None on success.

    """

    method: Literal["straight", "rrt", "none"]
    waypoints: np.ndarray
    reason: str | None = None

    @property
    def success(self) -> bool:
        """Whether a path was found."""
        return self.reason is None


class TransitPlanner:
    """Straight segment first, RRTConnect when it collides."""

    def __init__(
        self,
        checker: CollisionChecker,
        *,
        check_step: float,
        time_budget: float,
        simplify_time: float,
        planner_range: float = 0.0,
        random_seed: int = 0,
    ) -> None:
        """`check_step` [rad], `time_budget` and `simplify_time` [s], `planner_range` [rad]."""
        self.checker = checker
        self.check_step = check_step
        self.time_budget = time_budget
        self.simplify_time = simplify_time
        self.planner_range = planner_range
        _seed_once(random_seed)
        ou.setLogLevel(ou.LogLevel.LOG_WARN)

    def is_free(self, waypoints: np.ndarray, zone: ExceptionZone | None = None) -> bool:
        """Whether the polyline through `waypoints` is collision-free at the check density."""
        dense = densify(np.asarray(waypoints, dtype=float), max_step=self.check_step)
        return self.checker.path_contact(dense, zone) is None

    def plan(self, q_start: np.ndarray, q_goal: np.ndarray) -> TransitPath:
        """A collision-free path from `q_start` to `q_goal` (both must be free)."""
        straight = np.vstack((q_start, q_goal))
        if self.is_free(straight):
            return TransitPath("straight", straight)
        path = self._rrt(q_start, q_goal)
        if path is None:
            return TransitPath(
                "none",
                np.zeros((0, len(q_start))),
                f"RRTConnect found no path in {self.time_budget:.2f} s",
            )
        if not self.is_free(path):
            return TransitPath(
                "none", np.zeros((0, len(q_start))), "the RRT path collides when checked densely"
            )
        return TransitPath("rrt", path)

    def _rrt(self, q_start: np.ndarray, q_goal: np.ndarray) -> np.ndarray | None:
        robot = self.checker.robot
        n = robot.nq
        space = ob.RealVectorStateSpace(n)
        bounds = ob.RealVectorBounds(n)
        for i in range(n):
            bounds.setLow(i, float(robot.limits.lower[i]))
            bounds.setHigh(i, float(robot.limits.upper[i]))
        space.setBounds(bounds)
        setup = og.SimpleSetup(space)
        checker = self.checker

        def valid(state: ob.State) -> bool:
            return not checker.in_collision(np.array([state[i] for i in range(n)]))

        setup.setStateValidityChecker(valid)
        information = setup.getSpaceInformation()
        information.setStateValidityCheckingResolution(
            self.check_step / max(space.getMaximumExtent(), 1e-9)
        )
        start, goal = space.allocState(), space.allocState()
        for i in range(n):
            start[i] = float(q_start[i])
            goal[i] = float(q_goal[i])
        setup.setStartAndGoalStates(start, goal)
        planner = og.RRTConnect(information)
        if self.planner_range > 0:
            planner.setRange(self.planner_range)
        setup.setPlanner(planner)
        solved = setup.solve(self.time_budget)
        if not solved or not setup.haveExactSolutionPath():
            return None
        setup.simplifySolution(self.simplify_time)
        result = setup.getSolutionPath()
        states = [result.getState(k) for k in range(result.getStateCount())]
        path = np.array([[state[i] for i in range(n)] for state in states])
        logger.debug("RRTConnect: %d waypoints after simplification", len(path))
        return path


def _seed_once(seed: int) -> None:
    global _seeded
    if not _seeded:
        ou.RNG.setSeed(seed)
        _seeded = True

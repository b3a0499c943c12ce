"""Transits: collision-free joint paths between two configurations (cut to cut, home to cut).

First the straight joint-space segment, checked densely (every `check_step` [rad] of the largest
joint motion). When it collides, the segments through each given via configuration (the plan's
start pose, known to be free and away from the vine; or a sequence of them, e.g. both ends backed
off along their approach axes) are checked the same way; the first free path is used. When none
is, OMPL's RRTConnect plans in the joint-limit box within a time budget (validity checked at half
the dense step), its path is simplified (shortcutting, within `simplify_time`), and the simplified
polyline is checked again at the dense step before it is returned; a run that finds nothing or
fails that check is repeated up to `attempts` times.

Seeding: OMPL's random generator is global to the process and can only be seeded before its first
use, so `random_seed` takes effect for the first planner of a process (`ompl.util.RNG.setSeed`);
later plans in the same process continue that random sequence.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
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
        method: `straight` (one segment), `via` (segments through via configurations) or
            `rrt` (RRTConnect + simplification).
        waypoints: the polyline's vertices, shape (K, nq), start and goal included.
        reason: why no path was found (then `waypoints` is empty); None on success.

    """

    method: Literal["straight", "via", "rrt", "none"]
    waypoints: np.ndarray
    reason: str | None = None

    @property
    def success(self) -> bool:
        """Whether a path was found."""
        return self.reason is None


class TransitPlanner:
    """Straight segment first, then through a via configuration, RRTConnect when both collide."""

    def __init__(
        self,
        checker: CollisionChecker,
        *,
        check_step: float,
        time_budget: float,
        simplify_time: float,
        planner_range: float = 0.0,
        random_seed: int = 0,
        attempts: int = 2,
    ) -> None:
        """`check_step` [rad], `time_budget` and `simplify_time` [s], `planner_range` [rad].

        `attempts`: RRTConnect runs before giving up, when a path is not found or fails the dense
        check (each run has the whole `time_budget`).
        """
        self.checker = checker
        self.attempts = max(1, attempts)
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

    def plan(
        self, q_start: np.ndarray, q_goal: np.ndarray, *, via: Sequence[np.ndarray] = ()
    ) -> TransitPath:
        """A collision-free path from `q_start` to `q_goal` (both must be free).

        `via`: middle vertices tried in order before RRTConnect, each a configuration, shape
        (nq,), or a sequence of them, shape (m, nq) (the path then has m + 1 straight segments).
        """
        straight = np.vstack((q_start, q_goal))
        if self.is_free(straight):
            return TransitPath("straight", straight)
        for q_via in via:
            middle = np.atleast_2d(np.asarray(q_via, dtype=float))
            if any(np.allclose(m, q_start) or np.allclose(m, q_goal) for m in middle):
                continue
            through = np.vstack((q_start, middle, q_goal))
            if self.is_free(through):
                return TransitPath("via", through)
        reason = "no RRTConnect attempt"
        for _ in range(self.attempts):
            path = self._rrt(q_start, q_goal)
            if path is None:
                reason = f"RRTConnect found no path in {self.time_budget:.2f} s"
            elif not self.is_free(path):
                reason = "the RRT path collides when checked densely"
            else:
                return TransitPath("rrt", path)
            logger.debug("transit attempt failed: %s", reason)
        return TransitPath("none", np.zeros((0, len(q_start))), reason)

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
        # Half the dense check's step, so that OMPL's path usually passes that check too.
        information.setStateValidityCheckingResolution(
            0.5 * self.check_step / max(space.getMaximumExtent(), 1e-9)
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

"""Transits: collision-free joint paths between two configurations (cut to cut, home to cut).

First the straight joint-space segment, checked densely (every `check_step` [rad] of the largest
joint motion). When it collides, the segments through each given via configuration (the plan's
start pose, known to be free and away from the vine; or a sequence of them, e.g. both ends backed
off along their approach axes) are checked the same way; the first free path is used. When none
is, OMPL's RRTConnect plans in the joint-limit box (validity checked at the dense step) until it
has spent `max_checks` validity checks, its path is simplified (OMPL's shortcutting, stopped after
`simplify_max_checks` more), and the simplified polyline is checked again at the dense step
before it is returned; a run that finds nothing or fails that check is repeated up to `attempts`
times.

Exits: a cut's pre-cut pose sits among canes, where a joint-space RRT needs many samples to find
the way out. When both ends have an exit (the configuration backed off along the approach axis)
and the straight segments to them are free, RRTConnect plans between the exits instead, in the
open space in front of the vine, and the path goes start -> exit ... exit -> goal.

Reproducible: the budgets are counts, not seconds, and every run draws its random numbers from a
seed of its own, made from `random_seed`, its two ends and the attempt's number. OMPL seeds each
new generator from one process-wide seed generator; `ompl.util.RNG.setSeed` resets that just
before the run builds its planner, sampler and simplifier. So a transit is the same on a loaded
or a fast machine, in whatever order a process plans, and in a process of its own.
"""

from __future__ import annotations

import hashlib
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
        max_checks: int,
        simplify_max_checks: int,
        planner_range: float = 0.0,
        random_seed: int = 1,
        attempts: int = 2,
    ) -> None:
        """`check_step` [rad], the budgets in validity checks, `planner_range` [rad].

        `max_checks`: validity checks one RRTConnect run may spend; `simplify_max_checks`: those
        its path's simplification may spend after it. `attempts`: RRTConnect runs before giving
        up, when a path is not found or fails the dense check (each run has the whole budget).
        `random_seed`: the seed every run's own seed is made from.
        """
        self.checker = checker
        self.attempts = max(1, attempts)
        self.check_step = check_step
        self.max_checks = max(1, max_checks)
        self.simplify_max_checks = max(0, simplify_max_checks)
        self.planner_range = planner_range
        self.random_seed = random_seed
        ou.setLogLevel(ou.LogLevel.LOG_WARN)

    def is_free(self, waypoints: np.ndarray, zone: ExceptionZone | None = None) -> bool:
        """Whether the polyline through `waypoints` is collision-free at the check density."""
        dense = densify(np.asarray(waypoints, dtype=float), max_step=self.check_step)
        return self.checker.path_contact(dense, zone) is None

    def plan(
        self,
        q_start: np.ndarray,
        q_goal: np.ndarray,
        *,
        via: Sequence[np.ndarray] = (),
        exits: tuple[np.ndarray | None, np.ndarray | None] = (None, None),
    ) -> TransitPath:
        """A collision-free path from `q_start` to `q_goal` (both must be free).

        `via`: middle vertices tried in order before RRTConnect, each a configuration, shape
        (nq,), or a sequence of them, shape (m, nq) (the path then has m + 1 straight segments).
        `exits`: the exit configurations of the start and the goal (or None), shape (nq,), where
        RRTConnect starts and ends when the straight segments to them are free.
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
        lead_in, lead_out = self._exit_segments(q_start, q_goal, exits)
        reason = "no RRTConnect attempt"
        for attempt in range(self.attempts):
            found = self._rrt(lead_in[-1], lead_out[0], attempt)
            path = None if found is None else np.vstack((lead_in[:-1], found, lead_out[1:]))
            if path is None:
                reason = f"RRTConnect found no path in {self.max_checks} validity checks"
            elif not self.is_free(path):
                reason = "the RRT path collides when checked densely"
            else:
                return TransitPath("rrt", path)
            logger.debug("transit attempt failed: %s", reason)
        return TransitPath("none", np.zeros((0, len(q_start))), reason)

    def _exit_segments(
        self,
        q_start: np.ndarray,
        q_goal: np.ndarray,
        exits: tuple[np.ndarray | None, np.ndarray | None],
    ) -> tuple[np.ndarray, np.ndarray]:
        """(start [-> exit], [exit ->] goal): each end's free straight way out, if it has one."""
        ends = []
        for q, q_exit, outward in ((q_start, exits[0], True), (q_goal, exits[1], False)):
            if q_exit is None or not self.is_free(np.vstack((q, q_exit))):
                ends.append(np.atleast_2d(q))
            else:
                ends.append(np.vstack((q, q_exit) if outward else (q_exit, q)))
        return ends[0], ends[1]

    def _rrt(self, q_start: np.ndarray, q_goal: np.ndarray, attempt: int) -> np.ndarray | None:
        """RRTConnect's simplified path from `q_start` to `q_goal`, or None within the budget."""
        _seed_run(run_seed(self.random_seed, q_start, q_goal, attempt))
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
        spent = [0]

        def valid(state: ob.State) -> bool:
            spent[0] += 1
            return not checker.in_collision(np.array([state[i] for i in range(n)]))

        def spent_by(limit: int) -> ob.PlannerTerminationCondition:
            return ob.PlannerTerminationCondition(lambda: spent[0] >= limit)

        setup.setStateValidityChecker(valid)
        information = setup.getSpaceInformation()
        # The dense check's step. OMPL measures it in the Euclidean norm of the joint motion, which
        # is at least the largest joint's motion the dense check steps by: as dense or denser.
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
        solved = setup.solve(spent_by(self.max_checks))
        if not solved or not setup.haveExactSolutionPath():
            logger.debug("RRTConnect: no path in %d validity checks", spent[0])
            return None
        result = setup.getSolutionPath()
        found_after = spent[0]
        # Stopped at its own budget (SimpleSetup.simplifySolution always finishes one whole
        # round, which takes seconds on long paths with this checker).
        simplifier = og.PathSimplifier(information)
        simplifier.simplify(result, spent_by(found_after + self.simplify_max_checks), False)
        states = [result.getState(k) for k in range(result.getStateCount())]
        path = np.array([[state[i] for i in range(n)] for state in states])
        logger.debug(
            "RRTConnect: %d waypoints after %d + %d validity checks",
            len(path),
            found_after,
            spent[0] - found_after,
        )
        return path


def run_seed(random_seed: int, q_start: np.ndarray, q_goal: np.ndarray, attempt: int) -> int:
    """The seed of one RRTConnect run: a hash of `random_seed`, both ends and the attempt (>= 1)."""
    digest = hashlib.blake2b(digest_size=4)
    digest.update(np.asarray([random_seed, attempt], dtype=np.int64).tobytes())
    for q in (q_start, q_goal):
        digest.update(np.ascontiguousarray(q, dtype=np.float64).tobytes())
    return int.from_bytes(digest.digest(), "little") or 1


def _seed_run(seed: int) -> None:
    """Reset OMPL's seed generator to `seed`, quietly.

    The generators built after this (the planner's, its sampler's, the simplifier's) draw their
    seeds from it. OMPL logs an error when it is reset after its first use, though it is reset
    all the same; that is what this module wants, so the log is silenced around the call.
    """
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    try:
        ou.RNG.setSeed(seed)
    finally:
        ou.setLogLevel(level)

"""`CutPlan`: the planner's result - cuts in order, skipped cuts with reasons, one trajectory."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from prunebot.formats.plan_folder import PLAN_SCHEMA
from prunebot.formats.targets import CutTarget
from prunebot.planning.cut_candidates import CutCandidate
from prunebot.planning.safety_gate import GateReport
from prunebot.planning.trajectory import JointTrajectory


@dataclass(frozen=True)
class PlannedCut:
    """A cut in the plan: its target, the candidate chosen and when the shear closes [s].

    `search` is the candidate search's report (`SearchReport.to_dict`), when it ran.
    """

    target: CutTarget
    candidate: CutCandidate
    t_shear_close: float
    search: dict[str, Any] | None = None


@dataclass(frozen=True)
class SkippedCut:
    """A target left out of the plan, why, and what its candidate search tried (when it ran)."""

    target_id: str
    reason: str
    search: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """plan.json's record: `target_id`, `reason` and, when the search ran, `search`."""
        record: dict[str, Any] = {"target_id": self.target_id, "reason": self.reason}
        if self.search is not None:
            record["search"] = self.search
        return record


@dataclass(frozen=True)
class PlanStatistics:
    """Figures of one planning run.

    Attributes:
        stage_times: wall time per stage [s] (candidates, ordering, transits, timing, gate).
        planning_time: total wall time [s].
        execution_time: trajectory duration [s].
        ordering_method: how the order was found.
        ordering_cost: estimated transit time [s] of the chosen order (ruckig, straight).
        naive_cost: the same for the naive left-to-right order, first candidates.
        optimal_cost: the exact optimum (Held-Karp) when the cut count allows; else None.
        transit_methods: how many transits were straight / RRT.
        replans: cuts dropped by the safety gate (or a failed transit), every candidate tried.
        candidate_retries: plans made again with a cut's next candidate after its candidate
            failed the gate or a transit.
        collision_checks: configurations checked.

    """

    stage_times: dict[str, float]
    planning_time: float
    execution_time: float
    ordering_method: str
    ordering_cost: float
    naive_cost: float
    optimal_cost: float | None
    transit_methods: dict[str, int]
    replans: int
    collision_checks: int
    candidate_retries: int = 0


@dataclass(frozen=True)
class CutPlan:
    """A cut plan whose trajectory passed the safety gate (not yet validated in simulation).

    Attributes:
        robot_name: the robot it was planned for.
        cuts: the cuts, in execution order.
        skipped: targets left out, with reasons.
        trajectory: the whole-vine trajectory (passed the safety gate).
        gate: the safety gate's report on it.
        statistics: timings and ordering figures.
        notes: plan-level remarks (an empty target list, ...).

    """

    robot_name: str
    cuts: list[PlannedCut]
    skipped: list[SkippedCut]
    trajectory: JointTrajectory
    gate: GateReport
    statistics: PlanStatistics
    notes: list[str] = field(default_factory=list)

    @property
    def execution_time_per_cut(self) -> float:
        """Execution time [s] divided by the planned cuts (0 without cuts)."""
        return self.statistics.execution_time / len(self.cuts) if self.cuts else 0.0

    def to_dict(self) -> dict[str, Any]:
        """The plan.json content (`prunebot.formats.plan_folder`; the samples go to .csv / .npz)."""
        stats = self.statistics
        return {
            "schema": PLAN_SCHEMA,
            "version": 1,
            "robot": self.robot_name,
            "joint_names": list(self.trajectory.joint_names),
            "cuts": [
                {
                    "order": i,
                    "target": cut.target.to_dict(),
                    "candidate": cut.candidate.to_dict(),
                    "t_shear_close": cut.t_shear_close,
                    "search": cut.search,
                }
                for i, cut in enumerate(self.cuts)
            ],
            "skipped": [s.to_dict() for s in self.skipped],
            "segments": [vars(s) for s in self.trajectory.segments],
            "events": [vars(e) for e in self.trajectory.events],
            "rate_hz": self.trajectory.rate_hz,
            "gate": self.gate.to_dict(),
            "statistics": {
                "stage_times": stats.stage_times,
                "planning_time": stats.planning_time,
                "execution_time": stats.execution_time,
                "execution_time_per_cut": self.execution_time_per_cut,
                "ordering_method": stats.ordering_method,
                "ordering_cost": stats.ordering_cost,
                "naive_cost": stats.naive_cost,
                "optimal_cost": stats.optimal_cost,
                "transit_methods": stats.transit_methods,
                "replans": stats.replans,
                "candidate_retries": stats.candidate_retries,
                "collision_checks": stats.collision_checks,
            },
            "notes": self.notes,
        }

import numpy as np
import pinocchio as pin
import pytest

from prunebot.errors import InvalidInputError
from prunebot.formats.targets import CutTarget
from prunebot.planning import planner as planner_module
from prunebot.planning.cut_plan import CutPlan
from prunebot.planning.planner import plan_cuts
from prunebot.planning.transit import TransitPath
from prunebot.planning.vine_obstacles import VineObstacles
from prunebot.robot.model import Robot
from prunebot.sim.capsule_vine import SyntheticVine


def test_plan_passes_the_gate_and_skips_the_dominated_cut(
    small_plan: CutPlan, small_vine: SyntheticVine
) -> None:
    assert small_plan.gate.passed and small_plan.gate.samples == len(small_plan.trajectory.t)
    child = next(t for t in small_vine.targets if t.ancestor_ids)
    skipped = {s.target_id: s.reason for s in small_plan.skipped}
    assert "dominated" in skipped[child.id]
    assert child.id not in {c.target.id for c in small_plan.cuts}
    kinds = [s.kind for s in small_plan.trajectory.segments]
    assert kinds[:4] == ["transit", "approach", "cut", "retreat"] and kinds[-1] == "transit"
    closes = [e for e in small_plan.trajectory.events if e.kind == "shear_close"]
    assert len(closes) == len(small_plan.cuts)
    # The TCP is at the cut pose when the shear closes.
    for cut in small_plan.cuts:
        i = int(np.argmin(np.abs(small_plan.trajectory.t - cut.t_shear_close)))
        q = small_plan.trajectory.q[i]
        assert np.allclose(q, cut.candidate.q_cut, atol=1e-6)
    assert small_plan.statistics.optimal_cost == pytest.approx(small_plan.statistics.ordering_cost)


def test_unreachable_cut_gets_a_reason(
    ur5: Robot, small_obstacles: VineObstacles, small_vine: SyntheticVine
) -> None:
    far = CutTarget(id="far", T_base_cut=pin.SE3(np.eye(3), np.array([3.0, 0.0, 0.4])), cane_id="x")
    plan = plan_cuts([small_vine.targets[0], far], ur5, small_obstacles)
    reasons = {s.target_id: s.reason for s in plan.skipped}
    assert "deciding rejection: out of reach (" in reasons["far"]  # beyond the arm: no IK run
    assert [c.target.id for c in plan.cuts] == [small_vine.targets[0].id]


def test_empty_target_list_gives_a_clear_note(ur5: Robot) -> None:
    plan = plan_cuts([], ur5)
    assert plan.cuts == [] and plan.gate.passed
    assert "no cut targets" in plan.notes[0]
    assert np.allclose(plan.trajectory.q, ur5.q_home)


def test_start_in_collision_is_misuse(ur5: Robot) -> None:
    from prunebot.planning.vine_obstacles import box_piece

    p = ur5.tcp_pose(ur5.q_home).translation
    obstacles = VineObstacles((box_piece(p, np.array([0.1, 0.1, 0.1]), name="b"),))
    with pytest.raises(InvalidInputError, match="start configuration"):
        plan_cuts([], ur5, obstacles)


def test_a_cut_whose_candidate_cannot_be_reached_is_planned_with_its_next_one(
    ur5: Robot,
    small_obstacles: VineObstacles,
    small_vine: SyntheticVine,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    target = small_vine.targets[0]
    first = plan_cuts([target], ur5, small_obstacles)
    (cut,) = first.cuts
    refused = {"first": True, "any": False}
    transit = planner_module._transit

    def no_way_to(context: object, q_from: np.ndarray, q_to: np.ndarray) -> TransitPath:
        to_first = np.array_equal(q_to, cut.candidate.q_precut)
        to_start = np.array_equal(q_to, ur5.q_home)
        if (refused["first"] and to_first) or (refused["any"] and not to_start):
            return TransitPath("none", np.empty((0, ur5.nq)), "no path (refused)")
        return transit(context, q_from, q_to)  # type: ignore[arg-type]

    monkeypatch.setattr(planner_module, "_transit", no_way_to)
    retried = plan_cuts([target], ur5, small_obstacles)
    (again,) = retried.cuts
    assert not np.array_equal(again.candidate.q_precut, cut.candidate.q_precut)
    assert retried.statistics.candidate_retries == 1 and retried.statistics.replans == 0
    assert retried.gate.passed and retried.skipped == []
    # A cut none of whose candidates can be reached is dropped with the reason.
    refused["any"] = True
    dropped = plan_cuts([target], ur5, small_obstacles)
    assert dropped.cuts == [] and dropped.statistics.replans == 1
    assert dropped.statistics.candidate_retries >= 1
    (skipped,) = dropped.skipped
    assert skipped.reason.startswith("no transit to the pre-cut pose: no path (refused)")

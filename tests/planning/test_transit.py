import numpy as np

from prunebot.planning.cartesian_path import densify
from prunebot.planning.collision_world import CollisionChecker
from prunebot.planning.transit import TransitPlanner
from prunebot.planning.vine_obstacles import VineObstacles, box_piece
from prunebot.robot.model import Robot


def _blocked_swing(
    ur5: Robot,
) -> tuple[np.ndarray, np.ndarray, CollisionChecker, TransitPlanner]:
    """A 1.6 rad base-joint swing whose straight path runs through a 12 cm block."""
    q_a = ur5.q_home.copy()
    q_b = ur5.q_home + np.array([1.6, 0, 0, 0, 0, 0])
    mid = ur5.tcp_pose(ur5.q_home + np.array([0.8, 0, 0, 0, 0, 0])).translation
    wall = box_piece(mid, np.array([0.12, 0.12, 0.12]), name="block")
    checker = CollisionChecker(ur5, VineObstacles((wall,)))
    planner = TransitPlanner(
        checker, check_step=np.radians(1.0), max_checks=20_000, simplify_max_checks=400
    )
    return q_a, q_b, checker, planner


def test_colliding_straight_transit_is_replanned_collision_free(ur5: Robot) -> None:
    q_a, q_b, checker, planner = _blocked_swing(ur5)
    assert not planner.is_free(np.vstack((q_a, q_b)))
    path = planner.plan(q_a, q_b)
    assert path.success and path.method == "rrt"
    assert np.allclose(path.waypoints[0], q_a) and np.allclose(path.waypoints[-1], q_b)
    # Oracle: four times denser than the planner's own check.
    dense = densify(path.waypoints, max_step=np.radians(0.25))
    assert not any(checker.in_collision(q) for q in dense)


def test_free_transit_is_straight(ur5: Robot) -> None:
    planner = TransitPlanner(
        CollisionChecker(ur5), check_step=np.radians(1.0), max_checks=100, simplify_max_checks=10
    )
    path = planner.plan(ur5.q_home, ur5.q_home + 0.2)
    assert path.method == "straight" and len(path.waypoints) == 2


def test_a_free_via_configuration_is_used_before_rrt(ur5: Robot) -> None:
    q_a, q_b, checker, planner = _blocked_swing(ur5)
    blocked = ur5.q_home + np.array([0.8, 0, 0, 0, 0, 0])  # in the block: never used
    lifted = ur5.q_home + np.array([0.8, -0.6, 0, 0, 0, 0])
    path = planner.plan(q_a, q_b, via=[blocked, lifted])
    assert path.method == "via" and np.allclose(path.waypoints[1], lifted)
    dense = densify(path.waypoints, max_step=np.radians(0.25))
    assert not any(checker.in_collision(q) for q in dense)


def test_rrt_runs_between_the_exits_when_their_ways_out_are_free(ur5: Robot) -> None:
    q_a, q_b, checker, planner = _blocked_swing(ur5)
    exit_a = q_a + np.array([0.0, -0.5, 0, 0, 0, 0])
    exit_b = q_b + np.array([0.0, -0.5, 0, 0, 0, 0])
    path = planner.plan(q_a, q_b, exits=(exit_a, exit_b))
    assert path.success and path.method == "rrt"
    assert np.allclose(path.waypoints[1], exit_a) and np.allclose(path.waypoints[-2], exit_b)
    dense = densify(path.waypoints, max_step=np.radians(0.25))
    assert not any(checker.in_collision(q) for q in dense)


def test_an_exit_whose_way_out_collides_is_not_used(ur5: Robot) -> None:
    q_a, q_b, checker, planner = _blocked_swing(ur5)
    through_block = ur5.q_home + np.array([1.0, 0, 0, 0, 0, 0])
    path = planner.plan(q_a, q_b, exits=(through_block, None))
    assert path.success and path.method == "rrt"
    assert not any(np.allclose(w, through_block) for w in path.waypoints)
    dense = densify(path.waypoints, max_step=np.radians(0.25))
    assert not any(checker.in_collision(q) for q in dense)


def test_an_rrt_transit_is_the_same_whatever_was_planned_before(ur5: Robot) -> None:
    q_a, q_b, checker, planner = _blocked_swing(ur5)
    first = planner.plan(q_a, q_b)
    # Other runs draw from OMPL's random generators in between.
    planner.plan(q_b, q_a)
    planner.plan(q_a + np.array([0.0, -0.2, 0, 0, 0, 0]), q_b)
    again = TransitPlanner(
        checker, check_step=np.radians(1.0), max_checks=20_000, simplify_max_checks=400
    ).plan(q_a, q_b)
    assert first.method == again.method == "rrt"
    assert np.array_equal(first.waypoints, again.waypoints)


def test_an_rrt_run_stops_at_its_validity_check_budget(ur5: Robot) -> None:
    q_a, q_b, checker, _ = _blocked_swing(ur5)
    planner = TransitPlanner(
        checker, check_step=np.radians(1.0), max_checks=5, simplify_max_checks=0, attempts=2
    )
    before = checker.checks
    path = planner.plan(q_a, q_b)
    assert not path.success
    assert path.reason == "RRTConnect found no path in 5 validity checks"
    # The straight segment's dense check, then two runs that stop near their 5 checks each (a
    # motion OMPL has begun checking is finished first).
    straight = len(densify(np.vstack((q_a, q_b)), max_step=np.radians(1.0)))
    assert checker.checks - before < straight + 2 * 200

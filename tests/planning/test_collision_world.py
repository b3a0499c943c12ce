from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from prunebot.errors import ObstacleFileError
from prunebot.planning.collision_world import CollisionChecker, Throat
from prunebot.planning.vine_obstacles import (
    VineObstacles,
    cane_pieces,
    capsule_pieces,
    cylinder_mesh,
    write_obj,
)
from prunebot.robot.model import Robot


def _cane_at_tcp(robot: Robot, *, cane_id: str = "c") -> tuple[VineObstacles, np.ndarray]:
    """A vertical cane through the home TCP (between the jaws)."""
    p = robot.tcp_pose(robot.q_home).translation
    pieces = cane_pieces(
        [p - np.array([0, 0, 0.2]), p + np.array([0, 0, 0.2])],
        radius=0.004,
        cane_id=cane_id,
        max_length=0.02,
    )
    return VineObstacles(tuple(pieces)), p


def test_exception_zone_lets_only_the_jaws_touch_the_target_cane(ur5: Robot) -> None:
    obstacles, p = _cane_at_tcp(ur5)
    checker = CollisionChecker(ur5, obstacles, margin=0.0)
    # The cane sits between the open jaws but touches them through the 8-sided jaw boxes? It must
    # collide when the jaws are widened by a margin, and never with the exception zone.
    wide = CollisionChecker(ur5, obstacles, margin=0.02)
    assert wide.in_collision(ur5.q_home)
    zone = wide.exception_zone(target_id="t", p_base_cut=p, radius=0.04, cane_id="c")
    assert not wide.in_collision(ur5.q_home, zone)
    other = wide.exception_zone(target_id="t", p_base_cut=p, radius=0.04, cane_id="another")
    assert wide.in_collision(ur5.q_home, other)
    assert checker.min_distance(ur5.q_home) > 0.0


def _cane_through_the_body(robot: Robot) -> tuple[VineObstacles, np.ndarray]:
    """A vertical cane through the shear body at home (0.12 m behind the TCP)."""
    T = robot.tcp_pose(robot.q_home)
    body = T.translation - 0.12 * T.rotation[:, 2]
    pieces = cane_pieces(
        [body - np.array([0, 0, 0.1]), body + np.array([0, 0, 0.1])],
        radius=0.004,
        cane_id="c",
        max_length=0.02,
    )
    return VineObstacles(tuple(pieces)), body


def test_body_is_never_exempt(ur5: Robot) -> None:
    obstacles, body = _cane_through_the_body(ur5)
    checker = CollisionChecker(ur5, obstacles)
    zone = checker.exception_zone(target_id="t", p_base_cut=body, radius=0.05, cane_id="c")
    contact = checker.contact(ur5.q_home, zone)
    assert contact is not None and contact.robot_geometry.startswith("shear_body")


def test_obj_mesh_and_capsules_agree(ur5: Robot, tmp_path: Path) -> None:
    p = ur5.tcp_pose(ur5.q_home).translation
    path = tmp_path / "vine.obj"
    write_obj(
        path,
        [
            cylinder_mesh(
                p + np.array([0.1, -0.2, -0.3]), p + np.array([0.1, 0.2, 0.3]), radius=0.02
            )
        ],
    )
    mesh = VineObstacles.from_file(path)
    checker = CollisionChecker(ur5, mesh)
    rng = np.random.default_rng(0)
    hits = [checker.in_collision(ur5.q_home + rng.normal(0, 0.2, 6)) for _ in range(40)]
    assert any(hits) and not all(hits)


def test_bad_obstacle_files(tmp_path: Path) -> None:
    bad = tmp_path / "vine.txt"
    bad.write_text("x")
    with pytest.raises(ObstacleFileError, match="unknown obstacle file type"):
        VineObstacles.from_file(bad)
    desc = tmp_path / "vine.yaml"
    desc.write_text("version: 1\nvine: {canes: [{id: a, radius: -1, points: [[0,0,0],[0,0,1]]}]}\n")
    with pytest.raises(ObstacleFileError, match="radius"):
        VineObstacles.from_file(desc)


def test_the_shear_alone_is_checked_at_tcp_poses(ur5: Robot) -> None:
    T = ur5.tcp_pose(ur5.q_home)
    checker = CollisionChecker(ur5, _cane_through_the_body(ur5)[0])
    aside = pin.SE3(T.rotation, T.translation + np.array([0.0, 0.3, 0.0]))
    hit = checker.tool_collisions([T, aside, T])
    assert hit.tolist() == [True, False, True]
    # Whatever the arm does, a configuration holding the TCP there collides as well.
    assert checker.in_collision(ur5.q_home)
    # The shear's own geometries are the ones checked: a cane across the upper arm is not seen.
    elbow = ur5.frame_pose(ur5.q_home, ur5.frame_id("forearm_link")).translation
    arm_cane = cane_pieces(
        [elbow - np.array([0.2, 0, 0]), elbow + np.array([0.2, 0, 0])],
        radius=0.01,
        cane_id="a",
        max_length=0.02,
    )
    arm_only = CollisionChecker(ur5, VineObstacles(tuple(arm_cane)))
    assert arm_only.in_collision(ur5.q_home)
    assert not arm_only.tool_collisions([T]).any()


def test_the_tool_scene_around_a_point_finds_the_contacts_the_whole_scene_does(
    ur5: Robot,
) -> None:
    # Canes every 3 cm in a 0.6 m wide row in front of the home TCP.
    p = ur5.tcp_pose(ur5.q_home).translation
    pieces = []
    for k, y in enumerate(np.arange(-0.3, 0.3, 0.03)):
        a, b = p + np.array([0.05, y, -0.3]), p + np.array([0.05, y, 0.3])
        pieces += cane_pieces([a, b], radius=0.005, cane_id=str(k), max_length=0.02)
    checker = CollisionChecker(ur5, VineObstacles(tuple(pieces)))
    rng = np.random.default_rng(0)
    reach = 0.12
    local = checker.tool_scene(p, reach)
    assert 0 < len(local.pieces) < len(pieces)
    poses = []
    for _ in range(200):
        rotation = pin.exp3(rng.normal(size=3))
        offset = rng.normal(size=3)
        offset *= rng.uniform(0.0, reach) / np.linalg.norm(offset)
        poses.append(pin.SE3(rotation, p + offset))
    whole = checker.tool_contacts(poses)
    assert any(c is not None for c in whole) and any(c is None for c in whole)
    assert checker.tool_contacts(poses, scene=local) == whole


def test_the_throat_holds_the_target_cane_only(ur5: Robot) -> None:
    T = ur5.tcp_pose(ur5.q_home)
    x = T.rotation[:, 0]  # the closing direction
    target, p = _cane_at_tcp(ur5, cane_id="target")

    def checker_with(offset_m: float) -> tuple[CollisionChecker, object]:
        neighbour = cane_pieces(
            [p + offset_m * x - 0.2 * T.rotation[:, 1], p + offset_m * x + 0.2 * T.rotation[:, 1]],
            radius=0.004,
            cane_id="4",
            max_length=0.02,
        )
        checker = CollisionChecker(ur5, target.merged(VineObstacles(tuple(neighbour))))
        zone = checker.exception_zone(target_id="t", p_base_cut=p, radius=0.04, cane_id="target")
        return checker, zone

    alone = CollisionChecker(ur5, target)
    zone = alone.exception_zone(target_id="t", p_base_cut=p, radius=0.04, cane_id="target")
    assert alone.throat_contacts([T], zone) == [[]]
    # A second cane 8 mm beside the target, inside the 30 mm opening: it would be cut too.
    checker, zone = checker_with(0.008)
    ((contact, *_),) = checker.throat_contacts([T], zone)
    assert contact.obstacle_label == "cane 4" and contact.robot_geometry == "throat"
    # 25 mm away it lies outside the opening (15 mm + its 4 mm radius).
    checker, zone = checker_with(0.025)
    assert checker.throat_contacts([T], zone) == [[]]


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_a_probe_on_any_link_surface_is_a_collision(name: str) -> None:
    """Every mesh vertex lies in the checker's hull: a 1 mm probe there always collides."""
    robot = Robot.load(name)
    q = robot.q_home
    data = robot.model.createData()
    cdata = robot.collision_model.createData()
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, cdata, q)
    rng = np.random.default_rng(0)
    for index, obj in enumerate(robot.collision_model.geometryObjects):
        if not hasattr(obj.geometry, "num_vertices"):
            continue
        vertices = np.asarray(obj.geometry.vertices())
        placement = robot.T_world_base.actInv(cdata.oMg[index])
        world = vertices @ np.asarray(placement.rotation).T + np.asarray(placement.translation)
        for k in rng.choice(len(world), size=min(12, len(world)), replace=False):
            p = world[k]
            probe = capsule_pieces(
                p, p + 1e-4, radius=0.001, max_length=1.0, name="probe", exemptible=False
            )
            scene = CollisionChecker(
                robot, VineObstacles(tuple(probe)), margin=0.0, self_collision=False
            )
            assert scene.in_collision(q), f"{obj.name}: vertex {k} at {p} not seen"


def test_a_line_is_cut_where_it_crosses_the_blade_plane_inside_the_throat() -> None:
    throat = Throat(opening_m=0.03, thickness_m=0.004, depth_m=(-0.015, 0.025))
    radii = np.full(2, 0.003)
    across = np.array([[0.01, -0.02, 0.0], [0.01, 0.02, 0.0]])  # through the plane, in the mouth
    assert throat.is_crossed_by(across, radii)
    # Ending 3 mm short of the blade plane: near it, but not cut.
    short = np.array([[0.01, -0.02, 0.0], [0.01, -0.003, 0.0]])
    assert not throat.is_crossed_by(short, radii)
    # Crossing beside the jaws (beyond the opening) or past their depth.
    assert not throat.is_crossed_by(across + np.array([0.03, 0.0, 0.0]), radii)
    assert not throat.is_crossed_by(across + np.array([0.0, 0.0, 0.04]), radii)

"""The scan views of a station (`prunebot.planning.scan_views`)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from prunebot.camera import CameraModel
from prunebot.planning.collision_world import CollisionChecker
from prunebot.planning.occupancy_obstacles import depth_surface_obstacles
from prunebot.planning.scan_views import (
    ARRIVAL_VIEW,
    PlannedView,
    ScanPlan,
    ScanSettings,
    ScanView,
    plan_arrival,
    plan_scan,
    travel_configuration,
    view_camera_pose,
)
from prunebot.planning.timing import Limits
from prunebot.planning.vine_obstacles import VineObstacles, box_piece, floor_piece
from prunebot.robot.model import Robot
from prunebot.settings import load_settings
from prunebot.sim.vine_settings import SimSettings

DT = 0.008
STEP = math.radians(1.0)


@pytest.fixture(scope="module")
def q_capture(ur5: Robot) -> np.ndarray:
    return np.asarray(load_settings(SimSettings).camera.capture_q["ur5_shear"], dtype=float)


def _scan(
    robot: Robot, q: np.ndarray, settings: ScanSettings, obstacles: VineObstacles
) -> ScanPlan:
    checker = CollisionChecker(robot, obstacles)
    return plan_scan(
        robot, q, checker, settings, limits=Limits.of(robot.limits), dt=DT, check_step_rad=STEP
    )


def test_a_view_moves_the_camera_in_the_image_plane_and_looks_at_the_aim_point() -> None:
    T = np.eye(4)
    T[:3, :3] = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]  # looking along +x
    T[:3, 3] = [0.2, 0.1, 0.3]
    assert np.allclose(view_camera_pose(T, ScanView(name="c"), 0.45), T)
    left_up = view_camera_pose(T, ScanView(name="lu", right_m=-0.1, up_m=0.05), 0.45)
    # Right in the image is the base's -y, up is +z.
    assert np.allclose(left_up[:3, 3], [0.2, 0.2, 0.35])
    aim = T[:3, 3] + 0.45 * T[:3, 2]
    ray = aim - left_up[:3, 3]
    assert np.allclose(left_up[:3, 2], ray / np.linalg.norm(ray))
    assert left_up[:3, 1] @ np.array([0.0, 0.0, 1.0]) < 0.0  # image-up stays up


def test_a_turned_view_keeps_its_centre_and_pans_then_tilts() -> None:
    T = np.eye(4)
    T[:3, :3] = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]  # looking along +x
    T[:3, 3] = [0.2, 0.1, 0.3]
    right = view_camera_pose(T, ScanView(name="r", pan_deg=90.0), 0.45)
    assert np.allclose(right[:3, 3], T[:3, 3])
    assert np.allclose(right[:3, 2], T[:3, 0])  # looks where the capture's image-right was
    assert np.allclose(right[:3, 1], T[:3, 1])  # image-down unchanged by a pan
    up = view_camera_pose(T, ScanView(name="u", tilt_deg=30.0), 0.45)
    assert np.allclose(up[:3, 2], [math.cos(math.radians(30)), 0.0, math.sin(math.radians(30))])
    right_up = view_camera_pose(T, ScanView(name="ru", pan_deg=55.0, tilt_deg=30.0), 0.45)
    forward = right_up[:3, 2]
    assert forward[2] == pytest.approx(math.sin(math.radians(30)))  # tilted up 30 deg
    assert forward[1] < 0.0  # and turned to the capture's right (-y here)
    assert right_up[:3, 0] @ np.array([0.0, 0.0, 1.0]) == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(right_up[:3, :3].T @ right_up[:3, :3], np.eye(3))


def test_the_ur5_reaches_the_shipped_views_with_its_camera(
    ur5: Robot, q_capture: np.ndarray
) -> None:
    views = [
        ScanView(name="left", right_m=-0.15),
        ScanView(name="up", up_m=0.15),
        ScanView(name="pan-left-up", pan_deg=-55.0, tilt_deg=30.0),
    ]
    scan = _scan(ur5, q_capture, ScanSettings(views=views), VineObstacles((floor_piece(-0.8),)))
    assert [v.name for v in scan.views] == ["left", "up", "pan-left-up"] and scan.skipped == {}
    T_capture = np.asarray(ur5.camera_pose(q_capture).homogeneous)
    for view, wanted in zip(scan.views, views, strict=True):
        reached = np.asarray(ur5.camera_pose(view.q).homogeneous)
        expected = view_camera_pose(T_capture, wanted, 0.45)
        assert np.allclose(view.T_base_camera, expected)
        assert np.linalg.norm(reached[:3, 3] - expected[:3, 3]) <= 0.002
        assert np.allclose(reached[:3, :3], expected[:3, :3], atol=1e-3)
        assert np.all(view.q >= ur5.limits.lower) and np.all(view.q <= ur5.limits.upper)
        assert view.move_s > 0.0
    # The moves out, between the views and back to the capture configuration.
    assert scan.scan_time_s > sum(v.move_s for v in scan.views)
    data = scan.to_dict()
    assert [v["name"] for v in data["views"]] == ["left", "up", "pan-left-up"]


def test_views_out_of_reach_or_colliding_are_left_out_and_the_scan_goes_on(
    ur5: Robot, q_capture: np.ndarray
) -> None:
    T_capture = np.asarray(ur5.camera_pose(q_capture).homogeneous)
    up = ScanView(name="up", up_m=0.15)
    camera_up = view_camera_pose(T_capture, up, 0.45)[:3, 3]
    # A post where the "up" view's camera would be; "far" asks for 2 m of reach.
    post = box_piece(camera_up, np.array([0.1, 0.1, 0.1]), name="post")
    views = [ScanView(name="far", up_m=0.5, right_m=0.5), up, ScanView(name="left", right_m=-0.15)]
    scan = _scan(ur5, q_capture, ScanSettings(views=views), VineObstacles((post,)))
    assert [v.name for v in scan.views] == ["left"]
    assert set(scan.skipped) == {"far", "up"}
    assert "collision" in scan.skipped["up"] and "post" in scan.skipped["up"]
    assert "reach" in scan.skipped["far"] or "missed" in scan.skipped["far"]


def test_no_views_no_scan(ur5: Robot, q_capture: np.ndarray) -> None:
    scan = _scan(ur5, q_capture, ScanSettings(), VineObstacles())
    assert scan.views == () and scan.skipped == {} and scan.scan_time_s == 0.0


def test_view_names_must_be_folder_names_and_differ() -> None:
    with pytest.raises(ValueError, match="name"):
        ScanView(name="../up")
    with pytest.raises(ValueError, match="must differ"):
        ScanSettings(views=[ScanView(name="up"), ScanView(name="up", up_m=0.1)])
    with pytest.raises(ValueError, match="arrival view"):
        ScanSettings(views=[ScanView(name=ARRIVAL_VIEW, up_m=0.1)])


def test_what_the_capture_saw_blocks_the_scan_moves(ur5: Robot, q_capture: np.ndarray) -> None:
    camera = CameraModel.from_fov(
        width=64,
        height=36,
        hfov_deg=69.0,
        vfov_deg=42.0,
        T_base_camera=np.asarray(ur5.camera_pose(q_capture).homogeneous),
    )
    views = [ScanView(name="left", right_m=-0.15), ScanView(name="up", up_m=0.15)]
    # A wall 12 cm in front of the camera, across the whole image: the shear reaches into it.
    wall = depth_surface_obstacles(np.full((36, 64), 0.12), camera, stride_px=1)
    (piece,) = wall.pieces
    assert piece.name == "seen surface" and not piece.exemptible
    scan = _scan(ur5, q_capture, ScanSettings(views=views), wall)
    assert scan.views == () and set(scan.skipped) == {"left", "up"}
    assert all("seen surface" in reason for reason in scan.skipped.values())
    # Holes and what lies beyond the range add nothing.
    far = np.full((36, 64), 2.0)
    far[:, :10] = np.nan
    assert len(depth_surface_obstacles(far, camera)) == 0


def test_what_a_view_saw_blocks_the_moves_after_it(ur5: Robot, q_capture: np.ndarray) -> None:
    views = [ScanView(name="left", right_m=-0.15), ScanView(name="up", up_m=0.15)]
    T_capture = np.asarray(ur5.camera_pose(q_capture).homogeneous)
    camera_up = view_camera_pose(T_capture, views[1], 0.45)[:3, 3]
    # What the "left" view sees: a post where the "up" view's camera would be.
    post = box_piece(camera_up, np.array([0.1, 0.1, 0.1]), name="left surface")
    looked: list[str] = []

    def observe(view: PlannedView) -> CollisionChecker:
        looked.append(view.name)
        return CollisionChecker(ur5, VineObstacles((post,)))

    checker = CollisionChecker(ur5, VineObstacles())
    scan = plan_scan(
        ur5,
        q_capture,
        checker,
        ScanSettings(views=views),
        limits=Limits.of(ur5.limits),
        dt=DT,
        check_step_rad=STEP,
        observe=observe,
    )
    assert looked == ["left"] and [v.name for v in scan.views] == ["left"]
    assert "left surface" in scan.skipped["up"]
    # Without what the view saw the same move is free.
    blind = _scan(ur5, q_capture, ScanSettings(views=views), VineObstacles())
    assert [v.name for v in blind.views] == ["left", "up"]


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_the_travel_pose_holds_the_camera_back_along_its_axis(name: str) -> None:
    robot = Robot.load(name)
    sim = load_settings(SimSettings)
    q = np.asarray(sim.camera.capture_q[robot.spec.name], dtype=float)
    q_travel = travel_configuration(robot, q, ScanSettings(arrival_back_m=0.15))
    assert not isinstance(q_travel, str)
    T_capture = np.asarray(robot.camera_pose(q).homogeneous)
    T_travel = np.asarray(robot.camera_pose(q_travel).homogeneous)
    assert np.allclose(T_travel[:3, 3], T_capture[:3, 3] - 0.15 * T_capture[:3, 2], atol=2e-3)
    assert np.allclose(T_travel[:3, :3], T_capture[:3, :3], atol=1e-3)


def test_the_way_on_to_the_capture_is_checked_against_what_the_arrival_saw(
    ur5: Robot, q_capture: np.ndarray
) -> None:
    q_travel = travel_configuration(ur5, q_capture, ScanSettings())
    assert not isinstance(q_travel, str)
    limits = Limits.of(ur5.limits)
    free = plan_arrival(
        CollisionChecker(ur5, VineObstacles()),
        q_travel,
        q_capture,
        limits=limits,
        dt=DT,
        check_step_rad=STEP,
    )
    assert free.route is not None and free.problem is None and not free.blocked
    assert np.array_equal(free.route, np.vstack([q_travel, q_capture])) and free.move_s > 0.0
    # A cane where the shear stands at the capture, seen by the arrival view.
    tcp = np.asarray(ur5.tcp_pose(q_capture).homogeneous)[:3, 3]
    cane = box_piece(tcp, np.array([0.01, 0.3, 0.01]), name="arrival surface")
    blocked = plan_arrival(
        CollisionChecker(ur5, VineObstacles((cane,))),
        q_travel,
        q_capture,
        limits=limits,
        dt=DT,
        check_step_rad=STEP,
    )
    assert blocked.blocked and blocked.route is None and blocked.move_s == 0.0
    assert blocked.problem is not None and "arrival surface" in blocked.problem
    # The arrival's move, there and back, is part of the scan's time.
    scan = ScanPlan((), scan_time_s=1.0).with_arrival(free)
    assert scan.scan_time_s == pytest.approx(1.0 + 2.0 * free.move_s)
    saved = scan.to_dict()["arrival"]
    assert isinstance(saved, dict) and saved["route"] == free.route.tolist()
    assert ScanPlan(()).with_arrival(None).to_dict()["arrival"] is None

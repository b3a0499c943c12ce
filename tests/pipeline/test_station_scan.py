"""A station's arrival, capture and scan in the simulator (`prunebot.pipeline.station_scan`)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from prunebot.camera import CameraModel
from prunebot.formats.scene_folder import SimScene
from prunebot.pipeline.station_scan import (
    SCAN_FILE,
    sim_row_description,
    sim_trunk,
    simulate_station,
)
from prunebot.planning.planning_settings import PlanningSettings
from prunebot.planning.scan_views import ARRIVAL_VIEW, ScanSettings
from prunebot.robot.model import Robot
from prunebot.settings import load_settings
from prunebot.sim.generate import capture_configuration
from prunebot.sim.growth import grow_vine
from prunebot.sim.vine_settings import SimSettings
from tests.sim.conftest import small_settings


def _no_views(planning: PlanningSettings) -> PlanningSettings:
    scan = ScanSettings(arrival_back_m=planning.scan.arrival_back_m)
    return planning.model_copy(update={"scan": scan})


def test_the_arm_arrives_looks_and_moves_on_to_the_capture(ur5: Robot, tmp_path: Path) -> None:
    sim = small_settings()
    planning = _no_views(load_settings(PlanningSettings))
    capture, plan = simulate_station(4, ur5, sim, planning, tmp_path)
    arrival = plan.arrival
    assert arrival is not None and arrival.route is not None and arrival.problem is None
    assert arrival.q_travel is not None
    assert np.allclose(arrival.route[-1], capture_configuration(ur5, sim))
    assert np.array_equal(capture.q_capture, arrival.route[-1])
    # The travel pose: the capture camera 0.15 m back along its axis, turned the same way.
    T_capture = np.asarray(ur5.camera_pose(arrival.route[-1]).homogeneous)
    T_travel = np.asarray(ur5.camera_pose(arrival.q_travel).homogeneous)
    back = T_capture[:3, 3] - T_travel[:3, 3]
    assert np.allclose(back, planning.scan.arrival_back_m * T_capture[:3, 2], atol=2e-3)
    assert np.allclose(T_travel[:3, :3], T_capture[:3, :3], atol=1e-3)
    # The arrival view is kept beside the capture, not among the scene's views; the move there
    # and back is the scan's time.
    assert SimScene.load(tmp_path).views == ()
    arrived = CameraModel.load_yaml(tmp_path / ARRIVAL_VIEW / "camera.yaml")
    assert np.allclose(arrived.T_base_camera, T_travel)
    assert (tmp_path / ARRIVAL_VIEW / "depth.npy").is_file()
    saved = json.loads((tmp_path / SCAN_FILE).read_text())
    assert saved["arrival"]["route"] == arrival.route.tolist() and saved["views"] == []
    assert plan.scan_time_s == 2.0 * arrival.move_s > 0.0


def test_a_blocked_way_to_the_capture_captures_from_the_travel_pose(
    ur5: Robot, tmp_path: Path
) -> None:
    # The row 0.35 m ahead of the base, its cordon wire at the shear's height: at the capture
    # configuration the wire runs through the shear, 0.15 m back it does not.
    sim = small_settings(
        scene={"other_rows": 0, "T_base_row": {"xyz": [0.35, 0.0, -0.8]}},
        vine={"trellis": {"cordon_wire_height_m": 1.07}},
    )
    planning = _no_views(load_settings(PlanningSettings))
    capture, plan = simulate_station(4, ur5, sim, planning, tmp_path)
    arrival = plan.arrival
    assert arrival is not None and arrival.blocked and arrival.q_travel is not None
    assert arrival.problem is not None and "way to the capture" in arrival.problem
    scene = SimScene.load(tmp_path)
    assert np.allclose(scene.q_capture, arrival.q_travel) and np.allclose(
        capture.q_capture, arrival.q_travel
    )
    camera = CameraModel.load_yaml(scene.camera)
    assert np.allclose(
        camera.T_base_camera, np.asarray(ur5.camera_pose(arrival.q_travel).homogeneous)
    )
    assert scene.views == () and plan.scan_time_s == 0.0
    assert not (tmp_path / ARRIVAL_VIEW).exists()
    assert json.loads((tmp_path / SCAN_FILE).read_text())["arrival"]["route"] is None


def test_no_arrival_no_scan_file(ur5: Robot, tmp_path: Path) -> None:
    planning = load_settings(PlanningSettings)
    planning = planning.model_copy(update={"scan": ScanSettings(arrival_back_m=0.0)})
    _, plan = simulate_station(4, ur5, small_settings(), planning, tmp_path)
    assert plan.arrival is None and not (tmp_path / SCAN_FILE).exists()


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_the_surveyed_trunk_holds_the_simulated_trunk(seed: int) -> None:
    settings = SimSettings().vine
    vine = grow_vine(settings, seed=seed, with_nodes=False)
    trunks = sim_row_description(settings.trellis, vine).trunks
    assert len(trunks) == 1  # the first arm rises from the ground; the second leaves the head
    assert sim_trunk(vine.cordons[1]) is None
    trunk = trunks[0]
    wire = settings.trellis.cordon_wire_height_m
    assert wire - 0.1 < trunk.height_m < wire + 0.05
    tube = vine.cordons[0].tube
    rise = int(np.argmax(tube.points[:, 2] > trunk.height_m))  # the trunk up to its top
    below = np.arange(len(tube.points)) < rise
    assert rise > 10
    off_axis = np.hypot(
        tube.points[below, 0] - trunk.lateral_m, tube.points[below, 1] - trunk.along_m
    )
    assert np.all(off_axis + tube.radii[below] <= trunk.diameter_m / 2.0 + 1e-9)
    assert trunk.diameter_m < 2.5 * 2.0 * tube.radii[below].max()  # a fit, not a wall
    assert sim_row_description(settings.trellis).trunks == ()

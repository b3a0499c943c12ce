import numpy as np
import pinocchio as pin
import pytest

from prunebot.camera import CameraModel
from prunebot.planning.collision_world import CollisionChecker
from prunebot.planning.unexplained_surface import (
    UnexplainedSurfaceSettings,
    unexplained_points,
    unexplained_surface,
)
from prunebot.planning.vine_obstacles import VineObstacles, box_piece, cane_pieces
from prunebot.robot.model import Robot
from tests.planning.test_occupancy_obstacles import CANE_RADIUS_M, Q_CAPTURE, _render

SETTINGS = UnexplainedSurfaceSettings(stride_px=1)
"""Every pixel: these 320 x 180 images sample the wood as every 4th pixel of a 1280 x 720 one."""

MODELLED = np.array([[0.6, -0.05, 0.15], [0.6, -0.05, 0.45]])
"""An upright cane in the capture view that the model has (base frame, its two ends)."""

MISSED = np.array([[0.6, 0.08, 0.15], [0.6, 0.08, 0.45]])
"""An upright cane in the view that the model lacks."""


def _capture(ur5: Robot, canes: list[np.ndarray]) -> tuple[np.ndarray, CameraModel]:
    """The capture's depth of `canes` before a wall beyond the depth range (no return there)."""
    camera = CameraModel.d435_colour(
        width=320, height=180, T_base_camera=ur5.camera_pose(Q_CAPTURE).homogeneous
    )
    return _render(camera, wall_x_m=3.0, canes=canes), camera


def _model(*canes: np.ndarray) -> VineObstacles:
    pieces = []
    for k, cane in enumerate(canes):
        pieces += cane_pieces(cane, radius=CANE_RADIUS_M, cane_id=str(k), max_length=0.02)
    return VineObstacles(tuple(pieces))


def _distance_to(points: np.ndarray, cane: np.ndarray) -> np.ndarray:
    a, b = cane
    t = np.clip((points - a) @ (b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * (b - a)), axis=1)


def test_the_wood_the_model_lacks_is_unexplained_and_the_wood_it_has_is_not(ur5: Robot) -> None:
    image = _capture(ur5, [MODELLED, MISSED])
    cells = unexplained_points([image], _model(MODELLED), SETTINGS)
    assert len(cells) > 20
    # Every cell lies on the missed cane (its surface, within a cell's half diagonal).
    assert np.all(_distance_to(cells, MISSED) < CANE_RADIUS_M + 0.01)
    assert np.all(_distance_to(cells, MODELLED) > 0.1)
    # Both canes modelled: nothing is left.
    assert len(unexplained_points([image], _model(MODELLED, MISSED), SETTINGS)) == 0


def test_a_box_piece_explains_what_it_holds(ur5: Robot) -> None:
    image = _capture(ur5, [MISSED])
    post = box_piece(MISSED.mean(axis=0), np.array([0.05, 0.05, 0.35]), name="post")
    assert len(unexplained_points([image], VineObstacles((post,)), SETTINGS)) == 0


def test_a_lone_speckle_of_depth_is_noise(ur5: Robot) -> None:
    depth, camera = _capture(ur5, [])
    depth[90, 160] = 0.5  # one pixel with a return
    assert len(unexplained_points([(depth, camera)], VineObstacles(), SETTINGS)) == 0
    single = SETTINGS.model_copy(update={"min_points": 1})
    assert len(unexplained_points([(depth, camera)], VineObstacles(), single)) == 1


def test_the_cells_are_grouped_into_blocks_the_arm_may_not_touch(ur5: Robot) -> None:
    image = _capture(ur5, [MISSED])
    surface = unexplained_surface([image], VineObstacles(), SETTINGS)
    assert len(surface) >= 2  # the cane's 0.3 m seen span covers more than one 0.1 m block
    assert all(p.name.startswith("unexplained/") and not p.exemptible for p in surface.pieces)
    for piece in surface.pieces:
        assert np.all(piece.aabb_max - piece.aabb_min <= SETTINGS.block_m + 2 * SETTINGS.cell_m)
    # The shear held over the missed cane (its jaws about it) hits them; 0.3 m aside it does not.
    checker = CollisionChecker(ur5, surface)
    over = pin.SE3(np.eye(3), MISSED.mean(axis=0))
    aside = pin.SE3(np.eye(3), MISSED.mean(axis=0) + np.array([0.0, 0.3, 0.0]))
    assert checker.tool_collisions([over, aside]).tolist() == [True, False]


def test_off_it_adds_nothing(ur5: Robot) -> None:
    image = _capture(ur5, [MISSED])
    off = SETTINGS.model_copy(update={"enabled": False})
    assert len(unexplained_surface([image], VineObstacles(), off)) == 0


@pytest.mark.parametrize("key, value", [("stride_px", 0), ("cell_m", 0.0), ("min_points", 0)])
def test_a_setting_out_of_range_is_refused(key: str, value: float) -> None:
    with pytest.raises(ValueError, match=key):
        UnexplainedSurfaceSettings.model_validate({key: value})


def test_a_point_on_a_thick_piece_is_explained_though_a_thin_one_s_axis_is_nearer() -> None:
    from prunebot.planning.unexplained_surface import _explained

    along_y = np.array([[0.0, -0.2, 0.0], [0.0, 0.2, 0.0]])
    cordon = cane_pieces(along_y, radius=0.05, cane_id="cordon", max_length=0.02)
    above = along_y + np.array([0.0, 0.0, 0.085])
    wire = cane_pieces(above, radius=0.001, cane_id="w", max_length=0.02)
    # 5 mm off the cordon's surface; 30 mm from the wire's axis, 55 mm from the cordon's.
    point = np.array([[0.0, 0.01, 0.055]])
    assert _explained(point, VineObstacles(tuple(cordon + wire)), 0.02).tolist() == [True]
    assert _explained(point, VineObstacles(tuple(wire)), 0.02).tolist() == [False]

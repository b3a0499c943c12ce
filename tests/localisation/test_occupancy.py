import numpy as np
import pytest

from prunebot.camera import CameraModel, look_at
from prunebot.errors import DepthImageError, InvalidInputError
from prunebot.localisation.occupancy import (
    EmptySpace,
    Envelope,
    EnvelopeSettings,
    LookedAt,
    OccupancyLimitError,
    OccupancySettings,
    VoxelState,
    build_occupancy,
    envelope_from_points,
    envelope_from_row,
    refined_blocked,
    vine_envelope,
    voxels_near,
)
from prunebot.planning.planning_settings import PlanningSettings
from prunebot.settings import load_settings

FREE, OCCUPIED, UNKNOWN = VoxelState.FREE, VoxelState.OCCUPIED, VoxelState.UNKNOWN
PLANE_X_M = 1.01
"""The wall the test camera looks at: the plane x = 1.01 m of the base frame (mid-voxel)."""


def _camera(width: int = 160, height: int = 120) -> CameraModel:
    """A camera at the base origin looking along +x (60 x 45 deg), image up along +z."""
    T = look_at(eye=np.zeros(3), target=np.array([1.0, 0.0, 0.0]), up=np.array([0.0, 0.0, 1.0]))
    return CameraModel.from_fov(
        width=width, height=height, hfov_deg=60.0, vfov_deg=45.0, T_base_camera=T
    )


def _plane_depth(camera: CameraModel) -> np.ndarray:
    """Depth [m] of the wall x = PLANE_X_M: the optical axis is normal to it, so z is constant."""
    return np.full((camera.height, camera.width), PLANE_X_M)


def _envelope() -> Envelope:
    """A slab around the wall, much wider than the view: x 0.6-1.4 m, y and z within 2 m."""
    return Envelope(np.eye(4), np.array([0.6, -2.0, -2.0]), np.array([1.4, 2.0, 2.0]))


SETTINGS = OccupancySettings(voxel_m=0.05, pixel_stride=1)


def _map(depth_m: np.ndarray, camera: CameraModel | None = None) -> object:
    return build_occupancy([(depth_m, camera or _camera())], _envelope(), SETTINGS)


def test_a_wall_is_seen_free_in_front_occupied_on_it_unknown_behind_and_beside() -> None:
    camera = _camera()
    occupancy = _map(_plane_depth(camera), camera)
    points = np.array(
        [
            [0.8, 0.0, 0.0],  # in front of the wall, on the optical axis
            [0.8, 0.1, -0.1],  # in front, inside the view
            [PLANE_X_M, 0.0, 0.0],  # on the wall
            [1.2, 0.0, 0.0],  # behind the wall
            [0.8, 1.5, 0.0],  # in front of the wall but beside the view
            [0.8, 0.0, 1.5],  # above the view
        ]
    )
    assert occupancy.state_at(points).tolist() == [FREE, FREE, OCCUPIED, UNKNOWN, UNKNOWN, UNKNOWN]
    # Nothing is recorded outside the envelope: the camera's own side is left alone.
    assert occupancy.state_at(np.array([[0.3, 0.0, 0.0], [0.3, 1.5, 0.0]])).tolist() == [FREE] * 2
    counts = occupancy.counts()
    assert counts["free"] > 0 and counts["occupied"] > 0 and counts["unknown"] > counts["free"]


def test_a_voxel_partly_outside_the_image_is_unknown() -> None:
    camera = _camera()
    occupancy = _map(_plane_depth(camera), camera)
    half_width_m = 0.8 * np.tan(np.radians(30.0))  # the view's edge at x = 0.8 m
    inside = np.array([[0.825, half_width_m - 0.06, 0.0]])
    straddling = np.array([[0.825, half_width_m + 0.01, 0.0]])
    assert occupancy.state_at(inside).tolist() == [FREE]
    assert occupancy.state_at(straddling).tolist() == [UNKNOWN]


def test_holes_carve_nothing_and_scattered_holes_veto_nothing() -> None:
    camera = _camera()
    depth = _plane_depth(camera)
    depth[40:80, 60:100] = np.nan  # a hole in the middle of the view
    occupancy = _map(depth, camera)
    assert occupancy.state_at(np.array([[0.8, 0.0, 0.0]])).tolist() == [UNKNOWN]
    assert occupancy.state_at(np.array([[0.8, 0.2, 0.0]])).tolist() == [FREE]

    sprinkled = _plane_depth(camera)
    rng = np.random.default_rng(0)
    sprinkled[rng.random(sprinkled.shape) < 0.02] = np.nan
    assert _map(sprinkled, camera).state_at(np.array([[0.8, 0.0, 0.0]])).tolist() == [FREE]


def test_a_thin_occluder_hides_the_space_behind_it() -> None:
    camera = _camera()
    depth = _plane_depth(camera)
    # A vertical rod 1 cm wide at x = 0.71 m on the optical axis: a strip of nearer depth.
    xs = np.arange(camera.width)
    rod = np.abs((xs - camera.cx) / camera.fx * 0.71) <= 0.005
    depth[:, rod] = 0.71
    occupancy = _map(depth, camera)
    behind, beside = np.array([[0.85, 0.0, 0.0]]), np.array([[0.85, 0.2, 0.0]])
    assert occupancy.state_at(behind).tolist() == [UNKNOWN]
    assert occupancy.state_at(beside).tolist() == [FREE]
    assert occupancy.state_at(np.array([[0.71, 0.001, 0.0]])).tolist() == [OCCUPIED]


def test_a_second_view_sees_what_the_first_did_not() -> None:
    camera = _camera()
    depth = _plane_depth(camera)
    # The same camera moved 1.5 m along y sees the part of the wall beside the first view.
    T = camera.T_base_camera.copy()
    T[1, 3] = 1.5
    moved = camera.with_pose(T)
    point = np.array([[0.8, 1.5, 0.0]])
    assert _map(depth, camera).state_at(point).tolist() == [UNKNOWN]
    fused = build_occupancy([(depth, camera), (depth, moved)], _envelope(), SETTINGS)
    assert fused.state_at(point).tolist() == [FREE]
    assert fused.state_at(np.array([[0.8, 0.0, 0.0]])).tolist() == [FREE]


def test_cubes_are_seen_free_in_front_of_the_wall_not_across_a_rod_or_beyond_the_image() -> None:
    camera = _camera()
    depth = _plane_depth(camera)
    xs = np.arange(camera.width)
    depth[:, np.abs((xs - camera.cx) / camera.fx * 0.71) <= 0.005] = 0.71  # a rod 1 cm wide
    centres = np.array(
        [
            [0.8, 0.2, 0.0],  # in front of the wall, beside the rod
            [0.71, 0.0, 0.0],  # on the rod
            [0.71, 0.02, 0.0],  # beside the rod, but the cube reaches it
            [0.71, 0.04, 0.0],  # beside the rod, the cube clear of it
            [1.2, 0.0, 0.0],  # behind the wall
            [0.8, 1.0, 0.0],  # beside the image
        ]
    )
    free = EmptySpace([(depth, camera)], SETTINGS).cubes_seen_free(centres, 0.05)
    assert free.tolist() == [True, False, False, True, False, False]
    # A second view that sees the wall beside the first one.
    T = camera.T_base_camera.copy()
    T[1, 3] = 1.0
    beside = (_plane_depth(camera), camera.with_pose(T))
    both = EmptySpace([(depth, camera), beside], SETTINGS).cubes_seen_free(centres, 0.05)
    assert both.tolist() == [True, False, False, True, False, True]
    assert not EmptySpace([]).cubes_seen_free(centres, 0.05).any()


def test_points_are_looked_at_in_front_of_and_on_the_wall_not_behind_it_or_beside_the_image() -> (
    None
):
    camera = _camera()
    depth = _plane_depth(camera)
    depth[: camera.height // 2, : camera.width // 2] = np.nan  # a hole: upper left, from the camera
    points = np.array(
        [
            [0.8, 0.0, -0.1],  # in front of the wall: the rays went through it
            [PLANE_X_M + 0.004, 0.0, -0.1],  # on the wall, within its radius
            [PLANE_X_M + 0.05, 0.0, -0.1],  # behind the wall, beyond the margin
            [0.8, 1.0, 0.0],  # beside the image
            [0.8, 0.1, 0.1],  # in front of the hole
            [-0.5, 0.0, 0.0],  # behind the camera
        ]
    )
    looked = LookedAt([(depth, camera)], margin_m=0.01).points_looked_at(points, 0.005)
    assert looked.tolist() == [True, True, False, False, False, False]
    assert not LookedAt([], margin_m=0.01).points_looked_at(points, 0.005).any()


def test_the_voxel_count_is_bounded_with_a_typed_error() -> None:
    camera = _camera()
    small = OccupancySettings(voxel_m=0.01, max_voxels=1000)
    with pytest.raises(OccupancyLimitError, match="over the limit of 1000"):
        build_occupancy([(_plane_depth(camera), camera)], _envelope(), small)
    assert issubclass(OccupancyLimitError, InvalidInputError)


def test_a_depth_image_of_another_size_is_refused() -> None:
    camera = _camera()
    with pytest.raises(DepthImageError, match="160x120"):
        _map(np.full((10, 10), PLANE_X_M), camera)


def test_the_row_envelope_spans_the_row_about_the_base() -> None:
    T_base_row = np.eye(4)
    T_base_row[:3, 3] = [0.65, 0.3, -0.8]
    envelope = envelope_from_row(T_base_row, EnvelopeSettings())
    np.testing.assert_allclose(envelope.lo, [-0.25, -1.3, 0.0])
    np.testing.assert_allclose(envelope.hi, [0.25, 0.7, 2.0])
    np.testing.assert_allclose(envelope.to_base(np.zeros((1, 3)))[0], [0.65, 0.3, -0.8])


def test_without_a_row_frame_the_envelope_is_the_vine_box_with_a_margin() -> None:
    points = np.array([[0.6, -0.1, 0.2], [0.7, 0.1, 0.5], [np.nan, 0.0, 0.0]])
    envelope = envelope_from_points(points, EnvelopeSettings(margin_m=0.1))
    np.testing.assert_allclose(envelope.lo, [0.5, -0.2, 0.1])
    np.testing.assert_allclose(envelope.hi, [0.8, 0.2, 0.6])
    assert vine_envelope(EnvelopeSettings()) is None
    assert vine_envelope(EnvelopeSettings(), points_base=np.full((1, 3), np.nan)) is None


def test_voxels_near_points_are_the_blocked_ones_within_reach_by_nearest_group() -> None:
    camera = _camera()
    occupancy = _map(_plane_depth(camera), camera)
    points = np.array([[1.2, 0.0, 0.0], [1.2, 0.3, 0.0]])
    near = voxels_near(occupancy, points, 0.05, np.array([3, 7]))
    assert set(np.unique(near).tolist()) == {-1, 3, 7}
    assert np.all(occupancy.blocked[near >= 0])
    reach = 0.05 + 0.05 * np.sqrt(3.0) / 2.0
    for label, point in ((3, points[0]), (7, points[1])):
        centres = occupancy.centres_envelope(np.argwhere(near == label))
        assert 1 <= len(centres) <= 64
        assert np.all(np.linalg.norm(centres - point, axis=1) <= reach + 1e-9)


def test_refined_sub_voxels_resolve_free_space_a_voxel_cannot() -> None:
    camera = _camera()
    wall_x_m = 1.035  # inside the voxel x 1.0-1.05 m
    occupancy = _map(np.full((camera.height, camera.width), wall_x_m), camera)
    point = np.array([[wall_x_m, 0.0, 0.0]])
    assert occupancy.state_at(point)[0] == OCCUPIED
    blocked, parent = refined_blocked(occupancy, occupancy.index_of(point), 5)  # 1 cm cells
    assert np.all(parent == 0)
    x_lo_m = np.round(occupancy.envelope.lo[0] + blocked[:, 0] * 0.01, 6)
    # Sub-voxels 1.00-1.01 and 1.01-1.02 m lie in front of the wall (by the 5 mm margin).
    assert sorted(set(x_lo_m.tolist())) == [1.02, 1.03, 1.04]
    assert len(blocked) == 3 * 25


def test_the_map_is_off_by_default_and_in_the_shipped_planning_file() -> None:
    assert PlanningSettings().occupancy.enabled is False
    shipped = load_settings(PlanningSettings).occupancy
    assert shipped == OccupancySettings()

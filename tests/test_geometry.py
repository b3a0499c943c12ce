import math

import numpy as np
import pybullet as p
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pydantic import ValidationError

from prunebot.geometry import (
    Pose,
    arc_length_at,
    distance_to_polyline,
    matrix_from_quaternion,
    nearest_on_polyline,
    polyline_arc_lengths,
    quaternion_xyzw,
    rotation_z,
    transform_points,
    wrap_angle,
)

angles = st.floats(min_value=-math.pi, max_value=math.pi, allow_nan=False)


def _random_rotations(n: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    rotations = []
    for _ in range(n):
        R, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        rotations.append(R * np.sign(np.linalg.det(R)))
    return rotations


def test_quaternions_round_trip_through_pybullet() -> None:
    for R in _random_rotations(20, seed=1):
        q = quaternion_xyzw(R)
        R_pybullet = np.asarray(p.getMatrixFromQuaternion(q), dtype=float).reshape(3, 3)
        np.testing.assert_allclose(R_pybullet, R, atol=1e-9)
        np.testing.assert_allclose(matrix_from_quaternion([0.0, 0.0, 0.0], q)[:3, :3], R, atol=1e-9)


def test_quaternion_of_a_half_turn() -> None:
    R = np.diag([1.0, -1.0, -1.0])  # pi about x: the trace is -1
    np.testing.assert_allclose(np.abs(quaternion_xyzw(R)), [1.0, 0.0, 0.0, 0.0], atol=1e-12)


@given(angles, angles, angles)
def test_pose_rotation_is_fixed_axes_xyz(roll: float, pitch: float, yaw: float) -> None:
    pose = Pose(xyz=(0.1, -0.2, 0.3), rpy=(roll, pitch, yaw))
    expected = np.asarray(
        p.getMatrixFromQuaternion(p.getQuaternionFromEuler([roll, pitch, yaw])), dtype=float
    ).reshape(3, 3)
    T = pose.matrix()
    np.testing.assert_allclose(T[:3, :3], expected, atol=1e-9)
    np.testing.assert_allclose(T[:3, 3], [0.1, -0.2, 0.3])
    np.testing.assert_allclose(pose.se3().homogeneous, T, atol=1e-12)


def test_pose_rejects_unknown_keys() -> None:
    with pytest.raises(ValidationError, match="quat"):
        Pose.model_validate({"xyz": [0, 0, 0], "quat": [0, 0, 0, 1]})


def test_rotation_z_and_points() -> None:
    T = rotation_z(math.pi / 2)
    np.testing.assert_allclose(
        transform_points(T, np.array([[1.0, 0.0, 0.0]])), [[0, 1, 0]], atol=1e-12
    )


@given(st.floats(min_value=-100.0, max_value=100.0, allow_nan=False))
def test_wrap_angle_range(angle: float) -> None:
    wrapped = wrap_angle(angle)
    assert -math.pi <= wrapped < math.pi
    assert math.isclose(math.cos(wrapped), math.cos(angle), abs_tol=1e-9)


def test_distance_to_a_polyline_and_to_a_single_point() -> None:
    line = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    points = np.array([[0.5, 0.2, 0.0], [1.5, 0.5, 0.0], [-1.0, 0.0, 0.0], [1.0, 2.0, 0.0]])
    assert np.allclose(distance_to_polyline(points, line), [0.2, 0.5, 1.0, 1.0])
    assert np.allclose(distance_to_polyline(points[:1], line[:1]), [np.hypot(0.5, 0.2)])


def test_the_nearest_point_of_a_polyline_and_its_distance() -> None:
    line = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    points = np.array([[0.5, 0.2, 0.0], [2.0, 0.5, 0.0], [-1.0, 0.0, 0.0], [1.0, 0.5, 0.3]])
    nearest, gaps = nearest_on_polyline(points, line)
    expected = np.array([[0.5, 0.0, 0.0], [1.0, 0.5, 0.0], [0.0, 0.0, 0.0], [1.0, 0.5, 0.0]])
    assert np.allclose(nearest, expected)
    assert np.allclose(gaps, [0.2, 1.0, 1.0, 0.3])
    assert np.allclose(gaps, distance_to_polyline(points, line))
    one, gap = nearest_on_polyline(points[:1], line[:1])
    assert np.allclose(one, line[:1]) and np.isclose(gap[0], np.hypot(0.5, 0.2))


def test_a_pixel_is_carried_to_the_arc_length_of_the_nearest_point() -> None:
    line = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])  # an image of a line ...
    arcs = np.array([0.0, 0.1, 0.3])  # ... whose points lie these arc lengths along it
    assert arc_length_at(line, arcs, np.array([5.0, 1.0]))[0] == pytest.approx(0.05)
    assert arc_length_at(line, arcs, np.array([11.0, 5.0]))[0] == pytest.approx(0.2)
    assert arc_length_at(line, arcs, np.array([-3.0, 0.0]))[0] == pytest.approx(0.0)
    distances = [arc_length_at(line, arcs, np.array(q))[1] for q in ([5, 1], [11, 5], [-3, 0])]
    assert distances == pytest.approx([1.0, 1.0, 3.0])


def test_polyline_arc_lengths_count_from_the_first_vertex() -> None:
    line = np.array([[0.0, 0.0, 0.0], [0.0, 3.0, 4.0], [0.0, 3.0, 5.0]])
    np.testing.assert_allclose(polyline_arc_lengths(line), [0.0, 5.0, 6.0])
    np.testing.assert_allclose(polyline_arc_lengths(line[:1]), [0.0])

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st

from prunebot.errors import InvalidInputError
from prunebot.planning.tcp_targets import AdmissibleTcpPoses, tilt_within_cone

angles = st.floats(-np.pi, np.pi)
axes = st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 0.1)


def _rotation(angle: float, axis: list[float]) -> np.ndarray:
    return np.asarray(pin.AngleAxis(angle, np.array(axis) / np.linalg.norm(axis)).matrix())


def _z_angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arccos(np.clip(a[:, 2] @ b[:, 2], -1, 1)))


@given(angles, axes, angles, axes, st.floats(0.01, 1.4))
def test_tilted_target_lies_in_the_cone_and_as_close_as_it_can(
    a1: float, x1: list[float], a2: float, x2: list[float], half_angle: float
) -> None:
    R_target, R_current = _rotation(a1, x1), _rotation(a2, x2)
    R = tilt_within_cone(R_target, R_current, half_angle)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
    assert _z_angle(R, R_target) <= half_angle + 1e-9
    between = _z_angle(R_target, R_current)
    if between <= half_angle:
        np.testing.assert_allclose(R[:, 2], R_current[:, 2], atol=1e-7)
    else:
        assert _z_angle(R, R_current) == pytest.approx(between - half_angle, abs=1e-7)


def test_tilt_keeps_the_cane_axis_when_tilting_about_it() -> None:
    R_target = np.eye(3)
    R_current = _rotation(0.1, [0, 1, 0])
    R = tilt_within_cone(R_target, R_current, 0.2)
    np.testing.assert_allclose(R, R_current, atol=1e-12)


def test_closest_picks_the_flip_when_it_is_nearer() -> None:
    T = pin.SE3(np.eye(3), np.array([0.5, 0, 0.4]))
    poses = AdmissibleTcpPoses(T, allow_roll_flip=True)
    near_flip = _rotation(np.pi - 0.1, [0, 0, 1])
    chosen, flipped = poses.closest(near_flip)
    assert flipped
    np.testing.assert_allclose(chosen.rotation, np.diag([-1.0, -1.0, 1.0]), atol=1e-12)
    chosen, flipped = poses.closest(_rotation(0.1, [0, 0, 1]))
    assert not flipped and chosen.isApprox(T)
    np.testing.assert_allclose(chosen.translation, T.translation)


def test_exact_target_is_returned_unchanged() -> None:
    T = pin.SE3.Random()
    poses = AdmissibleTcpPoses(T)
    assert poses.is_exact
    assert poses.closest(np.eye(3))[0] is T


def test_cone_of_ninety_degrees_or_more_is_refused() -> None:
    with pytest.raises(InvalidInputError, match="pi/2"):
        AdmissibleTcpPoses(pin.SE3.Identity(), approach_cone=np.pi / 2)

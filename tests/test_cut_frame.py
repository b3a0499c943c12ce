from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from prunebot.cut_frame import cut_pose
from prunebot.errors import InvalidInputError

unit_ish = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(
    lambda v: np.linalg.norm(v) > 0.1
)


def test_vertical_cane_approached_along_x() -> None:
    T = cut_pose(np.array([0.5, 0.1, 0.4]), np.array([2.0, 0.0, 0.0]), np.array([0.0, 0.0, -1.0]))
    np.testing.assert_allclose(T.rotation[:, 2], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(T.rotation[:, 1], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(T.rotation[:, 0], [0, -1, 0], atol=1e-12)  # x = y cross z
    np.testing.assert_allclose(T.translation, [0.5, 0.1, 0.4])


@given(unit_ish, unit_ish)
def test_cut_frame_is_a_rotation_with_the_cane_in_the_blade_normal(
    approach: list[float], cane: list[float]
) -> None:
    a = np.array(approach) / np.linalg.norm(approach)
    c = np.array(cane) / np.linalg.norm(cane)
    if np.linalg.norm(np.cross(a, c)) < 0.1:
        return
    T = cut_pose(np.zeros(3), a, c)
    R = T.rotation
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R[:, 2], a, atol=1e-12)
    # y is the cane projected orthogonal to the approach: same sign, in the plane of a and c.
    assert R[:, 1] @ c > 0
    assert abs(np.cross(a, c) @ R[:, 1]) < 1e-9


def test_cane_along_the_approach_is_refused() -> None:
    with pytest.raises(InvalidInputError, match="within 5 deg"):
        cut_pose(np.zeros(3), np.array([1.0, 0, 0]), np.array([1.0, 0.01, 0]))


@pytest.mark.parametrize("bad", [np.zeros(3), np.array([1.0, np.nan, 0]), np.ones(2)])
def test_bad_vectors_are_refused(bad: np.ndarray) -> None:
    with pytest.raises(InvalidInputError):
        cut_pose(np.zeros(3), bad, np.array([0, 0, 1.0]))

"""Small rigid-transform helpers between 4x4 matrices and PyBullet's (position, quaternion)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pybullet as p


def matrix_from_pybullet(position: Sequence[float], quaternion_xyzw: Sequence[float]) -> np.ndarray:
    """A PyBullet pose as a 4x4 transform."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(p.getMatrixFromQuaternion(quaternion_xyzw), dtype=float).reshape(3, 3)
    T[:3, 3] = position
    return T


def quaternion_xyzw(R: np.ndarray) -> list[float]:
    """A rotation matrix as a unit quaternion (x, y, z, w) (Shepperd's method)."""
    trace = float(np.trace(R))
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, s / 4.0]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [s / 4.0, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 1] + R[1, 0]) / s, s / 4.0, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, s / 4.0, (R[1, 0] - R[0, 1]) / s]
    return [float(v) for v in q]


def rotation_z(angle_rad: float) -> np.ndarray:
    """A 4x4 rotation by `angle_rad` about z."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def transform_points(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 transform to points of shape (k, 3)."""
    moved: np.ndarray = points @ T[:3, :3].T + T[:3, 3]
    return moved


def wrap_angle(angle_rad: float, *, period_rad: float = 2.0 * math.pi) -> float:
    """`angle_rad` wrapped into [-period / 2, period / 2)."""
    return float((angle_rad + period_rad / 2.0) % period_rad - period_rad / 2.0)

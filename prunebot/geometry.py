"""Rigid transforms: the one `Pose` settings type, 4x4 matrices, quaternions and angle helpers.

A `Pose` is how a transform is written in a settings or description file (robot mounts, the row's
place in the base frame): translation `xyz` [m] and roll-pitch-yaw `rpy` [rad] about the fixed
axes x, then y, then z (the URDF convention, R = Rz(yaw) Ry(pitch) Rx(roll)). In code a transform
is a 4x4 homogeneous matrix (`T_a_b`, numpy) or, inside the planner's kinematics, a Pinocchio
`SE3`; `Pose.matrix()` and `Pose.se3()` give either. Quaternions are (x, y, z, w), as PyBullet
takes them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from prunebot.settings import Settings


class Pose(Settings):
    """A rigid transform as translation [m] and roll-pitch-yaw (fixed axes x, y, z) [rad]."""

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def rotation(self) -> np.ndarray:
        """The rotation matrix, shape (3, 3)."""
        return rpy_matrix(self.rpy)

    def matrix(self) -> np.ndarray:
        """The transform as a 4x4 homogeneous matrix."""
        T = np.eye(4)
        T[:3, :3] = self.rotation()
        T[:3, 3] = self.xyz
        return T

    def se3(self) -> pin.SE3:
        """The transform as a Pinocchio SE3."""
        return pin.SE3(self.rotation(), np.array(self.xyz, dtype=float))


def rpy_matrix(rpy: Sequence[float]) -> np.ndarray:
    """Roll-pitch-yaw [rad] (fixed axes x, y, z) as a rotation matrix, shape (3, 3)."""
    roll, pitch, yaw = (float(a) for a in rpy)
    R: np.ndarray = pin.rpy.rpyToMatrix(roll, pitch, yaw)
    return R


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


def matrix_from_quaternion(
    position: Sequence[float], quaternion_xyzw: Sequence[float]
) -> np.ndarray:
    """A position [m] and a unit quaternion (x, y, z, w) as a 4x4 transform."""
    x, y, z, w = (float(v) for v in quaternion_xyzw)
    T = np.eye(4)
    T[:3, :3] = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
    T[:3, 3] = position
    return T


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


def polyline_arc_lengths(line: np.ndarray) -> np.ndarray:
    """Arc length of every vertex of the polyline `line` (K, d) from the first, shape (K,)."""
    steps = np.linalg.norm(np.diff(np.asarray(line, dtype=float), axis=0), axis=1)
    return np.concatenate(([0.0], np.cumsum(steps)))


def distance_to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Distance [m] of each of `points` (N, 3) to the polyline `line` (M, 3; M = 1: a point)."""
    return nearest_on_polyline(points, line)[1]


def nearest_on_polyline(points: np.ndarray, line: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The point of the polyline `line` (M, 3; M = 1: a point) nearest each of `points` (N, 3).

    Returns those points (N, 3) and their distances (N,) [m].
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    line = np.asarray(line, dtype=float).reshape(-1, 3)
    if len(line) == 1:
        nearest_one = np.repeat(line, len(points), axis=0)
        return nearest_one, np.asarray(np.linalg.norm(points - line[0], axis=1))
    a, b = line[:-1], line[1:]
    ab = b - a
    length2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18)
    rel = points[:, None, :] - a[None, :, :]
    t = np.clip(np.einsum("nij,ij->ni", rel, ab) / length2, 0.0, 1.0)
    nearest = a[None, :, :] + t[..., None] * ab[None, :, :]
    gaps = np.linalg.norm(points[:, None, :] - nearest, axis=2)
    k = np.argmin(gaps, axis=1)
    rows = np.arange(len(points))
    return nearest[rows, k], np.asarray(gaps[rows, k])


def arc_length_at(line: np.ndarray, arcs: np.ndarray, q: np.ndarray) -> tuple[float, float]:
    """Where along the polyline `line` (K, d) the point nearest `q` (d,) lies, and how far.

    `arcs` (K,) are the arc lengths of the polyline's points (any unit: e.g. metres along a 3-D
    line whose image is `line`); returns the interpolated arc length of the nearest point and
    the distance from `q` to it (in `line`'s unit).
    """
    line = np.asarray(line, dtype=float)
    q = np.asarray(q, dtype=float)
    a, b = line[:-1], line[1:]
    ab = b - a
    length2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18)
    t = np.clip(np.einsum("ij,ij->i", q - a, ab) / length2, 0.0, 1.0)
    gaps = np.linalg.norm(a + t[:, None] * ab - q, axis=1)
    k = int(np.argmin(gaps))
    return float(arcs[k] + t[k] * (arcs[k + 1] - arcs[k])), float(gaps[k])

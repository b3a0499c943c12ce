"""The set of TCP poses that satisfy a cut: the exact pose, its roll flip, an approach cone.

A pruning cut fixes where the cane sits (the TCP origin) and wants the blade plane square to the
cane. A roll-symmetric shear cuts the same with roll + pi (x -> -x, y -> -y, z kept). A cone of
tolerance lets the approach axis z tilt up to a half-angle from the requested one. The IK asks this
set, at every iterate, for its member closest to the current TCP orientation and steers to it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from prunebot.errors import InvalidInputError

_FLIP = np.diag([-1.0, -1.0, 1.0])


@dataclass(frozen=True)
class AdmissibleTcpPoses:
    """Poses of one frame (in the world frame) that achieve a target.

    Attributes:
        T_world_target: the requested pose.
        allow_roll_flip: accept the pose turned by pi about its z axis.
        approach_cone: half-angle [rad] of the cone around the requested z axis that the achieved
            z axis may lie in (0: exact).

    """

    T_world_target: pin.SE3
    allow_roll_flip: bool = False
    approach_cone: float = 0.0
    _R_flipped: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not 0.0 <= self.approach_cone < np.pi / 2:
            raise InvalidInputError(
                f"approach cone half-angle must lie in [0, pi/2) rad, got {self.approach_cone}"
            )
        object.__setattr__(self, "_R_flipped", self.T_world_target.rotation @ _FLIP)

    @property
    def is_exact(self) -> bool:
        """True when the set holds the requested pose only."""
        return not self.allow_roll_flip and self.approach_cone == 0.0

    def closest(self, R_world_current: np.ndarray) -> tuple[pin.SE3, bool]:
        """The member closest in orientation to `R_world_current`, and whether it is flipped."""
        if self.is_exact:
            return self.T_world_target, False
        candidates = [(self.T_world_target.rotation, False)]
        if self.allow_roll_flip:
            candidates.append((self._R_flipped, True))
        best_rotation, best_flipped, best_trace = candidates[0][0], False, -np.inf
        for rotation, flipped in candidates:
            if self.approach_cone > 0.0:
                rotation = tilt_within_cone(rotation, R_world_current, self.approach_cone)
            # trace(R^T R_c) = 1 + 2 cos(angle): the largest trace is the smallest rotation.
            trace = float(np.einsum("ij,ij->", rotation, R_world_current))
            if trace > best_trace:
                best_rotation, best_flipped, best_trace = rotation, flipped, trace
        return pin.SE3(best_rotation, self.T_world_target.translation), best_flipped

    def approach_tilt(self, R_world_achieved: np.ndarray) -> float:
        """Angle [rad] between the achieved and the requested approach (z) axes."""
        cosine = float(R_world_achieved[:, 2] @ self.T_world_target.rotation[:, 2])
        return float(np.arccos(np.clip(cosine, -1.0, 1.0)))


def tilt_within_cone(R_target: np.ndarray, R_current: np.ndarray, half_angle: float) -> np.ndarray:
    """`R_target` tilted (about an axis normal to both z axes) towards `R_current`'s z axis.

    The tilt is the full angle between the z axes when that is within `half_angle`, else
    `half_angle`: the result is the member of the cone around the target z, with the target's roll
    carried along, closest to the current orientation.
    """
    z_target = R_target[:, 2]
    z_current = R_current[:, 2]
    axis = _cross(z_target, z_current)
    sine = float(np.linalg.norm(axis))
    cosine = float(z_target @ z_current)
    angle = float(np.arctan2(sine, cosine))
    if angle < 1e-12:
        return R_target
    if sine < 1e-9:
        # Opposite z axes: every normal axis is as good; take the target's x axis.
        axis, sine = R_target[:, 0], 1.0
    tilt = min(angle, half_angle)
    return np.asarray(pin.AngleAxis(tilt, axis / sine).matrix() @ R_target)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The cross product of two 3-vectors (np.cross costs ten times more; this runs per IK step)."""
    return np.array(
        (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    )

"""The cut pose convention: where the shear's TCP must be, and how turned, to make a cut.

The TCP origin is where the cane sits at the moment of the cut; +z is the approach direction (into
the vine); the cane axis lies along the blade-plane normal +-y; the blade closes along x. A cut
pose is therefore z = approach, y = cane tangent made orthogonal to z, x = y cross z.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from prunebot.errors import InvalidInputError

MIN_CANE_TO_APPROACH_ANGLE = np.deg2rad(5.0)
"""Below this angle between cane and approach the blade plane is undefined [rad]."""


def cut_pose(
    p_base_cut: np.ndarray, approach_base: np.ndarray, cane_tangent_base: np.ndarray
) -> pin.SE3:
    """T_base_tcp for a cut at `p_base_cut` [m], approaching along `approach_base`.

    Args:
        p_base_cut: cut point, shape (3,), base frame [m].
        approach_base: approach direction (TCP +z), shape (3,), any length.
        cane_tangent_base: cane direction at the cut, shape (3,), any length or sign.

    Raises:
        InvalidInputError: a vector of the wrong shape or zero length, or a cane (almost) parallel
            to the approach, for which no blade plane is square to the cane.

    """
    p = _vector(p_base_cut, "cut point", allow_zero=True)
    z = _unit(approach_base, "approach direction")
    tangent = _unit(cane_tangent_base, "cane tangent")
    y = tangent - (tangent @ z) * z
    norm = float(np.linalg.norm(y))
    if norm < np.sin(MIN_CANE_TO_APPROACH_ANGLE):
        raise InvalidInputError(
            "the cane tangent is within 5 deg of the approach direction: no blade plane is "
            "square to the cane; approach from another direction"
        )
    y /= norm
    x = np.cross(y, z)
    return pin.SE3(np.column_stack((x, y, z)), p)


def _vector(value: np.ndarray, what: str, *, allow_zero: bool = False) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise InvalidInputError(f"{what} must be 3 finite numbers, got {value!r}")
    if not allow_zero and not np.any(array):
        raise InvalidInputError(f"{what} must not be the zero vector")
    return array


def _unit(value: np.ndarray, what: str) -> np.ndarray:
    array = _vector(value, what)
    unit: np.ndarray = array / float(np.linalg.norm(array))
    return unit

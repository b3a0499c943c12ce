"""Per-cut figures at the shear-close event: the reference cut matched, roll, squareness, rays.

All angles are measured in the TCP frame (z = approach, y = blade-plane normal, x = blade
closing) of the shear as PyBullet poses it:
- roll error: the angle about z from TCP y to the cane tangent projected on the x-y plane,
  wrapped to [-pi/2, pi/2) for a roll-symmetric shear (y and -y cut alike), else [-pi, pi);
- squareness error: the full 3D angle between the blade-plane normal and the cane line;
- rays: ray tests across the opening against the cane's mesh (PyBullet), a cross-check of the
  geometric judgement of what lies between the jaws (`throat`, `cut_verdict`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from prunebot.formats.plan_folder import PlanCut
from prunebot.geometry import transform_points, wrap_angle
from prunebot.native_output import quiet_native_stderr
from prunebot.validation.scene_input import ReferenceCut
from prunebot.validation.settings import CutCheckSettings

with quiet_native_stderr():  # PyBullet prints its build time on stderr when imported
    import pybullet as p


@dataclass(frozen=True)
class CutMatch:
    """The reference cut a plan cut is compared with.

    Attributes:
        reference: the matched cut, None when none lies within the match distance.
        by: `id` (the reference of the plan cut's target id), `cane` (same cane, nearest),
            `distance` (nearest of any cane: the planner's cane id is wrong) or `none`.
        distance_m: from the planned target point to the reference point [m].

    """

    reference: ReferenceCut | None
    by: str
    distance_m: float


def match_cut(
    cut: PlanCut,
    references: Sequence[ReferenceCut],
    *,
    max_distance_m: float,
    by_cane: bool = True,
) -> CutMatch:
    """The nearest reference cut on the same cane within `max_distance_m`, else of any cane.

    With `by_cane` False (plan cane ids from another namespace, e.g. perception's instance ids)
    only the distance counts. A reference cut whose `target_id` is the plan cut's id (a perceived
    scene made from the plan's own targets) is taken first, whatever its distance.
    """
    p_target = cut.p_base_target
    for reference in references:
        if reference.target_id is not None and reference.target_id == cut.id:
            return CutMatch(reference, "id", float(np.linalg.norm(reference.p_base - p_target)))

    def nearest(pool: list[ReferenceCut]) -> tuple[ReferenceCut | None, float]:
        if not pool:
            return None, math.inf
        distances = [float(np.linalg.norm(r.p_base - p_target)) for r in pool]
        best = int(np.argmin(distances))
        return pool[best], distances[best]

    same, d_same = nearest([r for r in references if r.cane_id == cut.cane_id])
    if by_cane and same is not None and d_same <= max_distance_m:
        return CutMatch(same, "cane", d_same)
    other, d_other = nearest(list(references))
    if other is not None and d_other <= max_distance_m:
        return CutMatch(other, "distance", d_other)
    return CutMatch(None, "none", min(d_same, d_other))


def roll_error_rad(T_base_tcp: np.ndarray, tangent_base: np.ndarray, *, symmetric: bool) -> float:
    """Signed angle [rad] about TCP z from TCP y to the cane tangent (see the module docstring)."""
    t_tcp = T_base_tcp[:3, :3].T @ tangent_base
    angle = math.atan2(-float(t_tcp[0]), float(t_tcp[1]))
    return wrap_angle(angle, period_rad=math.pi if symmetric else 2.0 * math.pi)


def squareness_error_rad(T_base_tcp: np.ndarray, tangent_base: np.ndarray) -> float:
    """Angle [rad] between the blade-plane normal (TCP y) and the cane line, in [0, pi/2]."""
    y = T_base_tcp[:3, 1]
    cosine = abs(float(y @ tangent_base)) / float(np.linalg.norm(tangent_base))
    return math.acos(min(1.0, cosine))


def blade_plane_crossing(points_tcp: np.ndarray) -> np.ndarray | None:
    """The crossing of a polyline (TCP frame, shape (k, 3)) with y = 0 nearest the origin."""
    best: np.ndarray | None = None
    for a, b in itertools.pairwise(points_tcp):
        if a[1] == b[1]:
            if a[1] != 0.0:
                continue
            point = (a + b) / 2.0
        elif a[1] * b[1] <= 0.0:
            point = a + (b - a) * (a[1] / (a[1] - b[1]))
        else:
            continue
        if best is None or np.linalg.norm(point) < np.linalg.norm(best):
            best = point
    return best


def jaw_ray_hits(
    T_base_tcp: np.ndarray,
    target_bodies: set[int],
    settings: CutCheckSettings,
    *,
    client: int,
    crossing_z_m: float | None = None,
) -> tuple[int, int]:
    """Rays along TCP x across the opening (blade plane): (hits on `target_bodies`, rays cast).

    `jaw_rays` rays spread over the jaw depth, plus one at the centreline crossing's depth
    `crossing_z_m` when given (a cane thinner than the ray spacing is still found). Cast with the
    shear moved out of the way by the caller, so the jaws do not stop the rays.
    """
    half = settings.jaw_opening_m / 2.0
    depths = np.linspace(*settings.jaw_depth_m, settings.jaw_rays)
    if crossing_z_m is not None:
        depths = np.append(depths, crossing_z_m)
    starts = transform_points(T_base_tcp, np.array([[-half, 0.0, z] for z in depths]))
    ends = transform_points(T_base_tcp, np.array([[half, 0.0, z] for z in depths]))
    results = p.rayTestBatch(starts.tolist(), ends.tolist(), physicsClientId=client)
    return sum(1 for hit in results if hit[0] in target_bodies), len(depths)

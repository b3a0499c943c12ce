"""Unseen space as obstacles: an occupancy map's occupied and unknown voxels as collision pieces.

The map (`prunebot.localisation.occupancy`) becomes coal `OcTree` pieces the collision checker
handles like any other (a tree's frame sits at the envelope's lower corner, so its cells are the
map's voxels):
- `unseen/octree`: every blocked voxel farther from each target's cut region (its valid interval
  and its cut point) than the near radius (the exception radius plus `near_cut_margin_m`, plus
  half a voxel diagonal); never exempt;
- `unseen/near/<target id>`: the blocked voxels within that radius of the target's region (each
  voxel given to its nearest target), split `near_cut_subdivision` ways a side and tested again
  (5 mm cells by default): the shear body ends 4 cm in front of the cut, closer than two 2 cm
  voxels can resolve. The piece is exemptible and of no cane, so a cut's exception zone (whose
  radius reaches the piece's box) lets the shear's jaws into the unseen space around the
  target cane, as it lets them touch the cane; the rest of the robot is checked against it.
  The whole piece is exempted, so a cut within the exception radius of another target's piece
  (a neighbour a few centimetres away) frees the jaws of that piece too.

`depth_surface_obstacles` makes one such tree of the surface a single depth image saw (no map,
no unknown space): what the scan's moves are checked against before the vine is perceived.

One tree rather than one box per block of voxels: on a UR5 near the vine the checker is faster
with the tree (coal culls its cells), and the candidate search sees a few pieces, not thousands.
"""

from __future__ import annotations

from collections.abc import Sequence

import coal
import numpy as np
import pinocchio as pin

from prunebot.camera import CameraModel
from prunebot.formats.targets import CutTarget
from prunebot.localisation.occupancy import OccupancyMap, refined_blocked, voxels_near
from prunebot.planning.vine_obstacles import ObstaclePiece, VineObstacles

PREFIX = "unseen"
"""Name prefix of the pieces (`unseen/octree`, `unseen/near/pp4`)."""


def occupancy_obstacles(
    occupancy: OccupancyMap, targets: Sequence[CutTarget] = (), *, exception_radius_m: float
) -> VineObstacles:
    """The occupied and unknown voxels of `occupancy` as octree pieces in the base frame."""
    settings = occupancy.settings
    spacing_m = occupancy.voxel_m / 2.0
    points = [np.zeros((0, 3))] + [cut_region_points([t], spacing_m=spacing_m) for t in targets]
    groups = [np.full(len(p), n - 1, dtype=np.int64) for n, p in enumerate(points)]
    near = voxels_near(
        occupancy,
        np.vstack(points),
        exception_radius_m + settings.near_cut_margin_m,
        np.concatenate(groups),
    )
    pieces: list[ObstaclePiece] = []
    coarse = np.argwhere(occupancy.blocked & (near < 0))
    if len(coarse):
        pieces.append(octree_piece(occupancy, coarse, 1, name=f"{PREFIX}/octree", exemptible=False))
    factor = settings.near_cut_subdivision
    close = np.argwhere(near >= 0)
    fine, parent = refined_blocked(occupancy, close, factor)
    owner = near[tuple(close.T)][parent]
    for n, target in enumerate(targets):
        mine = fine[owner == n]
        if len(mine):
            name = f"{PREFIX}/near/{target.id}"
            pieces.append(octree_piece(occupancy, mine, factor, name=name, exemptible=True))
    return VineObstacles(tuple(pieces))


def octree_piece(
    occupancy: OccupancyMap, index: np.ndarray, factor: int, *, name: str, exemptible: bool
) -> ObstaclePiece:
    """Cells at `index` (n, 3) of the map's voxels split `factor` ways, as one OcTree piece."""
    side_m = occupancy.voxel_m / factor
    tree = coal.makeOctree(np.ascontiguousarray((index + 0.5) * side_m, dtype=float), side_m)
    envelope = occupancy.envelope
    lo = envelope.lo + index.min(axis=0) * side_m
    hi = envelope.lo + (index.max(axis=0) + 1) * side_m
    corners = envelope.to_base(np.array(np.meshgrid(*zip(lo, hi, strict=True))).reshape(3, -1).T)
    return ObstaclePiece(
        name=name,
        geometry=tree,
        T_base_piece=pin.SE3(
            envelope.T_base_envelope[:3, :3], envelope.to_base(envelope.lo[None, :])[0]
        ),
        aabb_min=corners.min(axis=0),
        aabb_max=corners.max(axis=0),
        exemptible=exemptible,
    )


def cut_region_points(targets: Sequence[CutTarget], *, spacing_m: float) -> np.ndarray:
    """Every target's cut point and points `spacing_m` apart along its region's valid interval."""
    points = [np.zeros((0, 3))]
    for target in targets:
        region = target.cut_region
        lo, hi = region.interval_m
        count = max(1, int(np.ceil((hi - lo) / spacing_m)))
        along = [region.point_at(float(s)) for s in np.linspace(lo, hi, count + 1)]
        points.append(np.vstack([target.p_base_cut, *along]))
    return np.vstack(points)


def depth_surface_obstacles(
    depth_m: np.ndarray,
    camera: CameraModel,
    *,
    stride_px: int = 4,
    resolution_m: float = 0.01,
    max_range_m: float = 1.5,
    name: str = "seen surface",
) -> VineObstacles:
    """The surface one depth image saw, as one OcTree piece in the base frame (never exempt).

    `depth_points` of the image; the cells of side `resolution_m` [m] holding them are
    occupied. What a move is checked against before the vine is perceived: anything the
    camera saw, vine or not.
    """
    points = depth_points(depth_m, camera, stride_px=stride_px, max_range_m=max_range_m)
    if len(points) == 0:
        return VineObstacles()
    return VineObstacles((points_octree_piece(points, resolution_m, name=name),))


def depth_points(
    depth_m: np.ndarray, camera: CameraModel, *, stride_px: int, max_range_m: float
) -> np.ndarray:
    """The image's points [m] in the base frame, shape (N, 3).

    Every `stride_px`-th pixel on both axes with a depth up to `max_range_m` [m]; holes (NaN
    or 0) give no point.
    """
    sampled = np.asarray(depth_m, dtype=float)[::stride_px, ::stride_px]
    with np.errstate(invalid="ignore"):
        rows, cols = np.nonzero((sampled > 0.0) & (sampled <= max_range_m))
    if len(rows) == 0:
        return np.zeros((0, 3))
    xy = np.column_stack((cols * stride_px, rows * stride_px)).astype(float)
    points: np.ndarray = camera.back_project(xy, sampled[rows, cols])
    return points


def points_octree_piece(
    points_base: np.ndarray, resolution_m: float, *, name: str
) -> ObstaclePiece:
    """One OcTree piece (never exempt) whose cells of side `resolution_m` [m] hold the points.

    `points_base`: at least one point [m] in the base frame, shape (N, 3).
    """
    points = np.ascontiguousarray(points_base, dtype=float)
    tree = coal.makeOctree(points, resolution_m)
    return ObstaclePiece(
        name=name,
        geometry=tree,
        T_base_piece=pin.SE3.Identity(),
        aabb_min=points.min(axis=0) - resolution_m,
        aabb_max=points.max(axis=0) + resolution_m,
        exemptible=False,
    )

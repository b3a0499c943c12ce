"""Seen but not modelled: the depth points no obstacle piece accounts for, as obstacles.

The perceived vine models what perception made of the images: the canes, cordons and nodes it
segmented and traced. A camera sees more than that: a cane perception missed or could not link
to the plant, one leaning out of the row past the capture's view that only the arrival view
caught, wood beyond the end of a traced line. The planner would drive the arm through it.

`unexplained_surface` takes every depth image of a station (the capture, its scan views, the
arrival view and the views of other stations, each with its camera in this base frame),
back-projects every `stride_px`-th pixel on both axes within `max_range_m`, and keeps the points
farther than `explained_m` from every obstacle piece already in the scene: from the surface of
a capsule (a perceived cane's piece, a node, a wire, a trunk), or from the bounding box of any
other piece (a post, the floor; an occupancy tree is not an explanation). Those points are
binned into cells of `cell_m`; a cell holding fewer than `min_points` of them is taken for
noise (a flying pixel at a cane's edge, a speckle of depth noise) and dropped. The rest are
coal `OcTree` pieces, one per block of `block_m` a side (`unexplained/<i>`), never exempt: the
jaws may no more touch them than the arm. A block the start configuration already touches can
be released as a whole (`prunebot.planning.start_release`).

The target cane itself is explained near its cut by its own perceived piece, so the search still
reaches it; where the perceived line lies more than `explained_m` off the wood the camera saw,
the wood blocks the jaws there, and that cut is better lost than made on a cane the model
misplaces.
"""

from __future__ import annotations

from collections.abc import Sequence

import coal
import numpy as np
from pydantic import Field
from scipy.spatial import cKDTree

from prunebot.camera import CameraModel
from prunebot.planning.occupancy_obstacles import depth_points, points_octree_piece
from prunebot.planning.vine_obstacles import VineObstacles
from prunebot.settings import Settings

PREFIX = "unexplained"
"""Name prefix of the pieces (`unexplained/0`, ...)."""

_NEAREST_SAMPLES = 16
"""Axis samples looked at per point: enough for a thick piece's beside a thin one's."""


class UnexplainedSurfaceSettings(Settings):
    """The seen surface the model does not explain, as obstacles (`unexplained_surface`)."""

    enabled: bool = Field(
        default=True, description="Add the depth points no obstacle piece explains."
    )
    stride_px: int = Field(default=4, ge=1, le=64, description="Every this many pixels [px].")
    max_range_m: float = Field(
        default=1.5, gt=0, le=20, description="Depths beyond this are left out [m]."
    )
    explained_m: float = Field(
        default=0.02,
        ge=0,
        le=0.5,
        description="A point this near a piece's surface is that piece [m].",
    )
    cell_m: float = Field(default=0.01, ge=0.001, le=0.2, description="Cell side [m].")
    min_points: int = Field(
        default=3, ge=1, description="Fewer unexplained points in a cell are noise."
    )
    block_m: float = Field(
        default=0.1, ge=0.01, le=5, description="Cells are grouped into pieces this size [m]."
    )


def unexplained_points(
    images: Sequence[tuple[np.ndarray, CameraModel]],
    obstacles: VineObstacles,
    settings: UnexplainedSurfaceSettings,
) -> np.ndarray:
    """The centres [m] of the cells of depth points no piece of `obstacles` explains, (N, 3)."""
    stride, max_range = settings.stride_px, settings.max_range_m
    seen = [
        depth_points(d, camera, stride_px=stride, max_range_m=max_range) for d, camera in images
    ]
    points = np.vstack([np.zeros((0, 3)), *seen])
    if len(points) == 0:
        return points
    points = points[~_explained(points, obstacles, settings.explained_m)]
    return _dense_cells(points, settings.cell_m, settings.min_points)


def unexplained_surface(
    images: Sequence[tuple[np.ndarray, CameraModel]],
    obstacles: VineObstacles,
    settings: UnexplainedSurfaceSettings,
) -> VineObstacles:
    """Octree pieces of the cells `unexplained_points` finds, one per block (none if off)."""
    if not settings.enabled:
        return VineObstacles()
    centres = unexplained_points(images, obstacles, settings)
    if len(centres) == 0:
        return VineObstacles()
    blocks = np.floor(centres / settings.block_m).astype(np.int64)
    _, block_of = np.unique(blocks, axis=0, return_inverse=True)
    block_of = block_of.reshape(-1)
    pieces = [
        points_octree_piece(centres[block_of == b], settings.cell_m, name=f"{PREFIX}/{b}")
        for b in range(int(block_of.max()) + 1)
    ]
    return VineObstacles(tuple(pieces))


def _explained(points: np.ndarray, obstacles: VineObstacles, within_m: float) -> np.ndarray:
    """Per point, whether it lies within `within_m` of a piece (capsule surface or box)."""
    explained = np.zeros(len(points), dtype=bool)
    spacing_m = max(within_m / 2.0, 1e-3)
    samples, radii = [], []
    for piece in obstacles.pieces:
        if piece.segment is not None:
            a, b = piece.segment
            count = max(2, int(np.ceil(np.linalg.norm(b - a) / spacing_m)) + 1)
            samples.append(a + np.linspace(0.0, 1.0, count)[:, None] * (b - a))
            radii.append(np.full(count, piece.radius))
        elif not isinstance(piece.geometry, coal.OcTree):
            inside = np.all(
                (points >= piece.aabb_min - within_m) & (points <= piece.aabb_max + within_m),
                axis=1,
            )
            explained |= inside
    if samples:
        axis_points, axis_radii = np.vstack(samples), np.concatenate(radii)
        # The nearest samples by axis distance, up to the thickest piece's reach: a wire's
        # sample may lie nearer a point than the cordon whose surface holds it. A sample lies
        # at most half the spacing farther than its axis: a point up to that much inside the
        # limit may count as unexplained, never the reverse.
        reach = within_m + float(axis_radii.max())
        count = min(_NEAREST_SAMPLES, len(axis_points))
        distance, nearest = cKDTree(axis_points).query(
            points, k=count, distance_upper_bound=reach + spacing_m
        )
        distance, nearest = distance.reshape(len(points), -1), nearest.reshape(len(points), -1)
        found = np.isfinite(distance)
        radius = np.where(found, axis_radii[np.minimum(nearest, len(axis_radii) - 1)], 0.0)
        explained |= np.any(found & (distance - radius <= within_m), axis=1)
    return explained


def _dense_cells(points: np.ndarray, cell_m: float, min_points: int) -> np.ndarray:
    """The centres of the cells of side `cell_m` holding at least `min_points` of `points`."""
    if len(points) == 0:
        return np.zeros((0, 3))
    cells, counts = np.unique(
        np.floor(points / cell_m).astype(np.int64), axis=0, return_counts=True
    )
    kept: np.ndarray = (cells[counts >= min_points] + 0.5) * cell_m
    return kept

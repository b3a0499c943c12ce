"""`ObstacleSet`: obstacle pieces packed for the collision checker's broad phase.

Each piece (`vine_obstacles.ObstaclePiece`, base frame) is placed in the world frame the robot's
geometry lives in and bounded by a sphere (the centre and half diagonal of its bounding box).
`near` finds the pieces whose sphere meets each query sphere (a robot geometry's), exactly per
piece radius:

- query spheres that miss the box around the whole set are dropped first (the arm's links far
  from the vine cost nothing more);
- few remaining pairs are tested all at once in numpy;
- many are found with kd-trees: pieces are grouped by radius (each group doubles the last one's
  largest radius), so a few large pieces (a trellis post's mesh chunk) do not widen the search
  around every small one, and each query radius searches each group with one
  `sparse_distance_matrix` call.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin
from scipy.spatial import cKDTree

from prunebot.planning.vine_obstacles import ObstaclePiece

_BRUTE_FORCE_PAIRS = 60_000
"""Query x piece pairs up to which `near` tests every pair directly."""


@dataclass(frozen=True)
class RadiusGroup:
    """Pieces of similar bounding radius: indices, a kd-tree of centres, the largest radius."""

    members: np.ndarray
    tree: cKDTree
    largest: float


class ObstacleSet:
    """Obstacle pieces in the world frame: bounding volumes as arrays, coal placements in a list.

    Attributes:
        pieces: the pieces.
        aabb_min, aabb_max: their world bounding boxes [m], (P, 3) each.
        centre, bounding_radius: their bounding spheres [m], (P, 3) and (P,).
        transforms: their coal placements in the world frame.
        groups: the pieces by radius, with kd-trees (`near`).

    """

    def __init__(
        self,
        pieces: tuple[ObstaclePiece, ...],
        centre: np.ndarray,
        half: np.ndarray,
        transforms: tuple[coal.Transform3s, ...],
        T_world_base: pin.SE3,
    ) -> None:
        """Pieces with their world box centres and half extents (P, 3) and coal placements."""
        self.pieces = pieces
        self.centre = centre
        self.aabb_min, self.aabb_max = centre - half, centre + half
        self.bounding_radius = np.linalg.norm(half, axis=1)
        self.transforms = transforms
        self.groups = _radius_groups(centre, self.bounding_radius)
        self._half = half
        self._lowest = self.aabb_min.min(axis=0, initial=np.inf)
        self._highest = self.aabb_max.max(axis=0, initial=-np.inf)
        self._centre_squared = np.einsum("pa,pa->p", centre, centre)
        self._T_world_base = T_world_base

    @classmethod
    def of(cls, pieces: tuple[ObstaclePiece, ...], T_world_base: pin.SE3) -> ObstacleSet:
        """Pack `pieces` (base frame) into the world frame the robot's geometry lives in."""
        return cls(pieces, *_placed(pieces, T_world_base), T_world_base)

    def subset(self, keep: np.ndarray, extra: tuple[ObstaclePiece, ...] = ()) -> ObstacleSet:
        """The pieces at indices `keep`, plus `extra` pieces (base frame, placed as in `of`)."""
        centre, half, transforms = _placed(extra, self._T_world_base)
        return ObstacleSet(
            tuple(self.pieces[int(i)] for i in keep) + extra,
            np.concatenate((self.centre[keep], centre)),
            np.concatenate((self._half[keep], half)),
            tuple(self.transforms[int(i)] for i in keep) + transforms,
            self._T_world_base,
        )

    def near(self, centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(query, piece) index pairs whose spheres meet: |c_q - c_p| <= r_q + r_p.

        `centres` (Q, 3) and `radii` (Q,) are the query spheres [m]. A query sphere that misses
        the box around every piece's bounding box meets no piece itself, and gets no pair (the
        sphere of a long piece reaches further than the piece).
        """
        empty = np.zeros(0, dtype=np.int64)
        if not self.pieces or len(centres) == 0:
            return empty, empty.copy()
        outside = np.maximum(np.maximum(self._lowest - centres, centres - self._highest), 0.0)
        inside = np.flatnonzero(np.einsum("qa,qa->q", outside, outside) <= radii**2)
        if len(inside) == 0:
            return empty, empty.copy()
        if len(inside) * len(self.pieces) <= _BRUTE_FORCE_PAIRS:
            query, piece = self._all_pairs(centres[inside], radii[inside])
        else:
            query, piece = self._grouped(centres[inside], radii[inside])
        return inside[query], piece

    def _all_pairs(self, centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        squared = (
            np.einsum("qa,qa->q", centres, centres)[:, None]
            + self._centre_squared[None, :]
            - 2.0 * centres @ self.centre.T
        )
        reach = radii[:, None] + self.bounding_radius[None, :]
        query, piece = np.nonzero(squared <= reach**2)
        return query, piece

    def _grouped(self, centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        queries, pieces = [], []
        for radius in np.unique(radii):
            rows = np.flatnonzero(radii == radius)
            query_tree = cKDTree(centres[rows])
            for group in self.groups:
                pairs = query_tree.sparse_distance_matrix(
                    group.tree, float(radius) + group.largest, output_type="ndarray"
                )
                members = group.members[pairs["j"]]
                keep = pairs["v"] <= radius + self.bounding_radius[members]
                queries.append(rows[pairs["i"][keep]])
                pieces.append(members[keep])
        return np.concatenate(queries).astype(np.int64), np.concatenate(pieces).astype(np.int64)


def _placed(
    pieces: tuple[ObstaclePiece, ...], T_world_base: pin.SE3
) -> tuple[np.ndarray, np.ndarray, tuple[coal.Transform3s, ...]]:
    """World bounding-box centres and half extents (P, 3) and coal placements of `pieces`."""
    if not pieces:
        return np.zeros((0, 3)), np.zeros((0, 3)), ()
    lo = np.array([p.aabb_min for p in pieces])
    hi = np.array([p.aabb_max for p in pieces])
    R, t = T_world_base.rotation, T_world_base.translation
    centre = ((lo + hi) / 2.0) @ R.T + t
    half = ((hi - lo) / 2.0) @ np.abs(R).T
    placements = [T_world_base * p.T_base_piece for p in pieces]
    transforms = tuple(coal.Transform3s(T.rotation, T.translation) for T in placements)
    return centre, half, transforms


def _radius_groups(centre: np.ndarray, radius: np.ndarray) -> tuple[RadiusGroup, ...]:
    """Pieces grouped by radius, each group's largest radius at most twice the next smaller's."""
    order = np.argsort(radius)
    groups = []
    start = 0
    while start < len(order):
        ceiling = max(2.0 * float(radius[order[start]]), 1e-3)
        stop = int(np.searchsorted(radius[order], ceiling, side="right"))
        members = order[start:stop]
        groups.append(RadiusGroup(members, cKDTree(centre[members]), float(radius[members].max())))
        start = stop
    return tuple(groups)

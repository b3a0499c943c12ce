"""Potential pruning points along each cane and their roll angle (the paper's Eq. 2)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np

from prunebot.perception.categories import Category
from prunebot.perception.plant_graph import PlantGraph, PlantItem
from prunebot.perception.segmentation import CroppedMask

XY = tuple[float, float]
#: (mask, point [px]) -> (point inside the mask [px], whether it moved).
Projector = Callable[[CroppedMask, XY], tuple[XY, bool]]


class PathPointKind(StrEnum):
    """What a point along a cane is."""

    CANE_BASE = "cane_base"  # the base of this cane or of a cane growing from it
    NODE = "node"


@dataclass(frozen=True)
class PathPoint:
    """A point along a cane: its base, one of its nodes, or the base of a child cane."""

    kind: PathPointKind
    item_id: int
    xy: XY

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"kind": self.kind.value, "item_id": self.item_id, "xy": list(self.xy)}


@dataclass(frozen=True)
class PruningPoint:
    """A potential cut between two consecutive points along a cane.

    Attributes:
        id: index among all the points of the graph.
        cane_id: the cane it cuts.
        xy: position [px] (the midpoint of `between`, moved into the cane's mask if needed).
        roll_rad: blade direction in the image, Eq. 2 [rad] (angle from +x towards +y).
        between: (p1, p2): the point nearer the cane base, then the farther one.
        midpoint_xy: (p1 + p2) / 2 before it was moved [px].
        moved_into_mask: whether the midpoint fell outside the mask and was moved.
        index_along_cane: 0 for the interval starting at the base, then 1, 2, ...
        selected: whether the pruning policy picked this point as a cut.
        reason: why it was (not) selected; `not_evaluated` before a policy ran.

    """

    id: int
    cane_id: int
    xy: XY
    roll_rad: float
    between: tuple[PathPoint, PathPoint]
    midpoint_xy: XY
    moved_into_mask: bool
    index_along_cane: int
    selected: bool = False
    reason: str = "not_evaluated"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "id": self.id,
            "cane_id": self.cane_id,
            "x_px": self.xy[0],
            "y_px": self.xy[1],
            "roll_rad": self.roll_rad,
            "between": [p.to_dict() for p in self.between],
            "midpoint_xy": list(self.midpoint_xy),
            "moved_into_mask": self.moved_into_mask,
            "index_along_cane": self.index_along_cane,
            "selected": self.selected,
            "reason": self.reason,
        }


def roll_angle_rad(p1: XY, p2: XY) -> float:
    """Eq. 2 of the paper: the blade direction for a cut between p1 and p2 [rad].

    With d = p1 - p2: 0 if dx = 0 (vertical cane, horizontal blade); pi/2 if dy = 0; otherwise
    atan(dy / dx) - sign(dy / dx) * pi / 2, which is perpendicular to d. The result lies in
    [-pi/2, pi/2] (both ends are the same blade line) and does not change when p1 and p2 are
    swapped. (p1 = p2 gives 0.)
    """
    dx, dy = p1[0] - p2[0], p1[1] - p2[1]
    if dx == 0.0:
        return 0.0
    if dy == 0.0:
        return math.pi / 2.0
    slope = dy / dx
    return math.atan(slope) - math.copysign(1.0, slope) * math.pi / 2.0


def cane_path(graph: PlantGraph, cane: PlantItem) -> list[PathPoint]:
    """List the points along a cane: its base, then its children's anchors by distance."""
    if cane.base_xy is None:
        return []
    path = [PathPoint(PathPointKind.CANE_BASE, cane.id, cane.base_xy)]
    for child in graph.children(cane.id):
        kind = PathPointKind.NODE if child.category is Category.NODE else PathPointKind.CANE_BASE
        path.append(PathPoint(kind, child.id, child.anchor_xy))
    return path


def nearest_in_mask(mask: CroppedMask, xy: XY) -> tuple[XY, bool]:
    """`xy` if its pixel is in the mask, else the centre of the nearest mask pixel.

    Distances are Euclidean to pixel centres; ties go to the first pixel in raster order.
    """
    col, row = math.floor(xy[0] + 0.5), math.floor(xy[1] + 0.5)
    r, c = row - mask.y0, col - mask.x0
    if 0 <= r < mask.height and 0 <= c < mask.width and mask.array[r, c]:
        return xy, False
    ys, xs = np.nonzero(mask.array)
    px = (xs + mask.x0).astype(np.float64)
    py = (ys + mask.y0).astype(np.float64)
    best = int(np.argmin((px - xy[0]) ** 2 + (py - xy[1]) ** 2))
    return (float(px[best]), float(py[best])), True


def find_pruning_points(
    graph: PlantGraph, *, project: Projector = nearest_in_mask
) -> tuple[PruningPoint, ...]:
    """All potential pruning points of the graph, cane by cane (by id), base upwards.

    Between each two consecutive points along a cane (base -> node -> node, and the bases of
    canes growing from it) the midpoint pp = (p1 + p2) / 2 is taken, moved into the cane's mask
    by `project` when it falls outside, with the roll of Eq. 2.
    """
    points: list[PruningPoint] = []
    for cane in graph.of_category(Category.CANE):
        path = cane_path(graph, cane)
        for index, (p1, p2) in enumerate(itertools.pairwise(path)):
            midpoint = ((p1.xy[0] + p2.xy[0]) / 2.0, (p1.xy[1] + p2.xy[1]) / 2.0)
            xy, moved = project(cane.mask, midpoint)
            points.append(
                PruningPoint(
                    id=len(points),
                    cane_id=cane.id,
                    xy=xy,
                    roll_rad=roll_angle_rad(p1.xy, p2.xy),
                    between=(p1, p2),
                    midpoint_xy=midpoint,
                    moved_into_mask=moved,
                    index_along_cane=index,
                )
            )
    return tuple(points)

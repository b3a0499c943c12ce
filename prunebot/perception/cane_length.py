"""Positions along a cane by length: its path (base, children's anchors) extended to its tip.

Used by policies that place a cut at a distance along a cane rather than at a potential pruning
point, e.g. from a nominal internode length when the cane has no detected nodes. Pixels: x
right, y down, (x, y).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from prunebot.perception.plant_graph import PlantGraph, PlantItem
from prunebot.perception.pruning_points import XY, PathPoint, cane_path


@dataclass(frozen=True)
class CaneLine:
    """A cane's path points and the polyline through them and on to its tip.

    Attributes:
        path: base, then the children's anchors by distance (as `cane_path` gives them).
        vertices: the path's positions, then the tip: the mask pixel farthest from the base
            (left out when it is the last path point) [px].
        cumulative_px: arc length at each vertex, from 0 at the base [px].

    """

    path: tuple[PathPoint, ...]
    vertices: tuple[XY, ...]
    cumulative_px: tuple[float, ...]

    @property
    def length_px(self) -> float:
        """Length from the base to the tip along the polyline [px]."""
        return self.cumulative_px[-1] if self.cumulative_px else 0.0

    def at(self, distance_px: float) -> tuple[XY, int, tuple[XY, XY]]:
        """The point `distance_px` from the base along the polyline (clamped to its ends).

        Returns the point, the index of the path interval it lies in (interval i runs from
        path point i to i + 1; the last path point's index beyond it) and the segment's ends.
        """
        last = len(self.vertices) - 1
        distance = min(max(distance_px, 0.0), self.length_px)
        segment = 0
        while segment < last - 1 and self.cumulative_px[segment + 1] < distance:
            segment += 1
        a, b = self.vertices[segment], self.vertices[min(segment + 1, last)]
        span = self.cumulative_px[min(segment + 1, last)] - self.cumulative_px[segment]
        t = (distance - self.cumulative_px[segment]) / span if span > 0 else 0.0
        xy = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
        return xy, min(segment, len(self.path) - 1), (a, b)

    def interval_midpoint_px(self, index: int) -> float:
        """Arc length of the middle of path interval `index` [px]."""
        return (self.cumulative_px[index] + self.cumulative_px[index + 1]) / 2.0


def cane_line(graph: PlantGraph, cane: PlantItem) -> CaneLine:
    """Build the polyline of a cane (see `CaneLine`); empty for a cane without a base."""
    path = tuple(cane_path(graph, cane))
    if not path:
        return CaneLine((), (), ())
    vertices = [p.xy for p in path]
    tip = _farthest_pixel(cane, path[0].xy)
    if math.dist(tip, vertices[-1]) > 0.5:
        vertices.append(tip)
    cumulative = [0.0]
    for a, b in itertools.pairwise(vertices):
        cumulative.append(cumulative[-1] + math.dist(a, b))
    return CaneLine(path, tuple(vertices), tuple(cumulative))


def _farthest_pixel(cane: PlantItem, base: XY) -> XY:
    mask = cane.mask
    ys, xs = np.nonzero(mask.array)
    if xs.size == 0:
        return base
    px = (xs + mask.x0).astype(np.float64)
    py = (ys + mask.y0).astype(np.float64)
    best = int(np.argmax((px - base[0]) ** 2 + (py - base[1]) ** 2))
    return float(px[best]), float(py[best])

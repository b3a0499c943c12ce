"""Canes whose mask an occluder splits in two, joined again into one cane.

Where another cane (or a node, or the cordon) passes in front of a cane, the cane's visible mask
can fall apart, and a segmentation network then often returns the pieces as separate instances.
The plant graph sees the lower piece as a short cane ending at the occluder (its count of nodes
stops there: "nothing above the kept nodes"), and the upper piece as a cane of its own, either
unconnected or grown from the occluding cane. Both lose their cut.

A piece `upper` continues a connected cane `lower` across an occluder when
- `upper` is unconnected or grows from another cane (never from the cordon);
- the tip of `lower` (its mask pixel farthest from its base) and the base of `upper` (its
  mask pixel nearest that tip) lie at most `max_gap_px` apart;
- the two pieces run on in one direction: the direction of `lower` at its tip and that of
  `upper` at its base differ by at most `max_bend_deg`, and so does the gap's direction when
  the gap is longer than `_STRAIGHT_GAP_PX`;
- what lies in the gap is hidden: at least `min_hidden_fraction` of the gap's pixels belong
  to another instance's mask;
- with a depth image, the two ends lie at depths at most `max_depth_step_m` apart.

Each connected cane takes at most one piece per round (the nearest), and joining repeats until
a round joins nothing, so a cane split twice is joined back whole. A join merges the masks
into the lower piece's instance (its id and score stay) and is reported as an issue.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from prunebot.perception.categories import Category
from prunebot.perception.issues import Issue, IssueCode
from prunebot.perception.mask_geometry import (
    mask_pixels_xy,
    median_depth_near,
    nearest_mask_pixel,
)
from prunebot.perception.plant_graph import PlantGraph, PlantItem
from prunebot.perception.segmentation import CroppedMask, Instance, Segmentation
from prunebot.perception.settings import CaneJoiningSettings

XY = tuple[float, float]

_END_WINDOW_PX = 25.0
"""Mask pixels this close to an end give the cane's direction there [px]."""

_STRAIGHT_GAP_PX = 6.0
"""A gap shorter than this has no direction of its own to check [px]."""


@dataclass(frozen=True)
class CaneJoin:
    """One join: `upper_id`'s mask merged into `lower_id` across a gap of `gap_px`."""

    lower_id: int
    upper_id: int
    gap_px: float

    def issue(self) -> Issue:
        """The join as a reported issue (on the lower piece, which keeps its id)."""
        return Issue(
            IssueCode.CANE_JOINED,
            self.lower_id,
            f"cane {self.upper_id} joined to cane {self.lower_id}: it continues it across "
            f"{self.gap_px:.0f} px hidden by another instance",
        )


def find_joins(
    graph: PlantGraph,
    settings: CaneJoiningSettings,
    depth_m: NDArray[np.floating] | None = None,
) -> list[CaneJoin]:
    """The joins of one round (see the module docstring), nearest gap first."""
    canes = graph.of_category(Category.CANE)
    lowers = [c for c in canes if c.parent_id is not None and c.base_xy is not None]
    tips = {c.id: _tip(c) for c in lowers}
    proposals: list[CaneJoin] = []
    for upper in canes:
        if not _may_continue(graph, upper):
            continue
        for lower in lowers:
            if lower.id == upper.id or _is_ancestor(graph, upper.id, lower.id):
                continue
            if _box_distance(upper, tips[lower.id][0]) > settings.max_gap_px:
                continue
            gap = _gap(lower, upper, tips[lower.id], graph, settings, depth_m)
            if gap is not None:
                proposals.append(CaneJoin(lower.id, upper.id, gap))
    joins: list[CaneJoin] = []
    used: set[int] = set()
    for join in sorted(proposals, key=lambda j: (j.gap_px, j.lower_id, j.upper_id)):
        if join.lower_id in used or join.upper_id in used:
            continue
        used.update((join.lower_id, join.upper_id))
        joins.append(join)
    return joins


def apply_joins(segmentation: Segmentation, joins: list[CaneJoin]) -> Segmentation:
    """The segmentation with each join's upper piece merged into its lower piece."""
    if not joins:
        return segmentation
    by_id = {inst.id: inst for inst in segmentation.instances}
    upper_of = {j.lower_id: j.upper_id for j in joins}
    dropped = set(upper_of.values())
    instances = []
    for inst in segmentation.instances:
        if inst.id in dropped:
            continue
        if inst.id in upper_of:
            inst = _merged(inst, by_id[upper_of[inst.id]])
        instances.append(inst)
    return replace(segmentation, instances=tuple(instances))


def _box_distance(cane: PlantItem, xy: XY) -> float:
    """How far `xy` lies from the cane's mask box [px] (0 inside): no pixel is nearer."""
    m = cane.mask
    dx = max(m.x0 - xy[0], 0.0, xy[0] - (m.x1 - 1))
    dy = max(m.y0 - xy[1], 0.0, xy[1] - (m.y1 - 1))
    return math.hypot(dx, dy)


def _may_continue(graph: PlantGraph, cane: PlantItem) -> bool:
    """Whether `cane` may be the upper piece of a split cane: not grown from the cordon."""
    if cane.parent_id is None:
        return True
    return graph.item(cane.parent_id).category is Category.CANE


def _is_ancestor(graph: PlantGraph, item_id: int, of_id: int) -> bool:
    """Whether `item_id` lies on the parent chain of `of_id` (a join would make a loop)."""
    current = graph.item(of_id).parent_id
    while current is not None:
        if current == item_id:
            return True
        current = graph.item(current).parent_id
    return False


def _gap(
    lower: PlantItem,
    upper: PlantItem,
    tip: tuple[XY, NDArray[np.float64]],
    graph: PlantGraph,
    settings: CaneJoiningSettings,
    depth_m: NDArray[np.floating] | None,
) -> float | None:
    """The gap [px] from the tip of `lower` to `upper`, None when they do not join."""
    tip_xy, tip_dir = tip
    base_xy = nearest_mask_pixel(upper.mask, tip_xy)
    gap_vec = np.subtract(base_xy, tip_xy)
    gap = float(np.hypot(*gap_vec))
    if gap > settings.max_gap_px:
        return None
    max_cos = math.cos(math.radians(settings.max_bend_deg))
    upper_dir = _direction_at(upper.mask, base_xy, away_from=None, towards_mass=True)
    if upper_dir is None or float(upper_dir @ tip_dir) < max_cos:
        return None
    if gap >= _STRAIGHT_GAP_PX and float(gap_vec @ tip_dir) / gap < max_cos:
        return None
    pieces = (lower.id, upper.id)
    if _hidden_fraction(graph, tip_xy, base_xy, pieces) < settings.min_hidden_fraction:
        return None
    ends = ((lower.mask, tip_xy), (upper.mask, base_xy))
    if depth_m is not None and not _depth_continues(depth_m, ends, settings):
        return None
    return gap


def _tip(cane: PlantItem) -> tuple[XY, NDArray[np.float64]]:
    """The cane's tip (mask pixel farthest from its base) and its unit direction there."""
    assert cane.base_xy is not None
    xs, ys = mask_pixels_xy(cane.mask)
    far = int(np.argmax((xs - cane.base_xy[0]) ** 2 + (ys - cane.base_xy[1]) ** 2))
    tip = (float(xs[far]), float(ys[far]))
    direction = _direction_at(cane.mask, tip, away_from=cane.base_xy, towards_mass=False)
    if direction is None:
        direction = np.subtract(tip, cane.base_xy) / max(math.dist(tip, cane.base_xy), 1e-9)
    return tip, np.asarray(direction, dtype=np.float64)


def _direction_at(
    mask: CroppedMask, end: XY, *, away_from: XY | None, towards_mass: bool
) -> NDArray[np.float64] | None:
    """The principal direction of the mask pixels near `end`, as a unit vector.

    Oriented away from `away_from` (a tip, pointing on past the tip), or from `end` into the
    mask (`towards_mass`: the way the cane runs on from its base). None with too few pixels.
    """
    xs, ys = mask_pixels_xy(mask)
    near = (xs - end[0]) ** 2 + (ys - end[1]) ** 2 <= _END_WINDOW_PX**2
    if np.count_nonzero(near) < 3:
        return None
    points = np.column_stack([xs[near], ys[near]])
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    axis = vt[0]
    reference = centre - np.asarray(end) if towards_mass else np.subtract(end, away_from or end)
    if float(axis @ reference) < 0:
        axis = -axis
    return np.asarray(axis, dtype=np.float64)


def _hidden_fraction(graph: PlantGraph, a: XY, b: XY, pieces: tuple[int, int]) -> float:
    """The share of the pixels strictly between `a` and `b` that another instance covers."""
    steps = max(math.ceil(math.dist(a, b)), 1)
    inner = [
        (round(a[0] + (b[0] - a[0]) * t), round(a[1] + (b[1] - a[1]) * t))
        for t in np.linspace(0.0, 1.0, steps + 1)[1:-1]
    ]
    if not inner:
        return 1.0
    others = [item.mask for item in graph.items if item.id not in pieces]
    covered = sum(1 for x, y in inner if any(_covers(mask, x, y) for mask in others))
    return covered / len(inner)


def _covers(mask: CroppedMask, x: int, y: int) -> bool:
    r, c = y - mask.y0, x - mask.x0
    return 0 <= r < mask.height and 0 <= c < mask.width and bool(mask.array[r, c])


def _depth_continues(
    depth_m: NDArray[np.floating],
    ends: tuple[tuple[CroppedMask, XY], tuple[CroppedMask, XY]],
    settings: CaneJoiningSettings,
) -> bool:
    """Whether the two pieces' depths near their ends agree (either unknown: assumed so)."""
    (mask_a, a), (mask_b, b) = ends
    da, db = (
        median_depth_near(depth_m, mask_a, a, _END_WINDOW_PX),
        median_depth_near(depth_m, mask_b, b, _END_WINDOW_PX),
    )
    if da is None or db is None:
        return True
    return abs(da - db) <= settings.max_depth_step_m


def _merged(lower: Instance, upper: Instance) -> Instance:
    """`lower` with `upper`'s pixels added (box grown to hold both)."""
    a, b = lower.mask, upper.mask
    x0, y0 = min(a.x0, b.x0), min(a.y0, b.y0)
    x1, y1 = max(a.x1, b.x1), max(a.y1, b.y1)
    canvas = np.zeros((y1 - y0, x1 - x0), dtype=bool)
    canvas[a.y0 - y0 : a.y1 - y0, a.x0 - x0 : a.x1 - x0] |= a.array
    canvas[b.y0 - y0 : b.y1 - y0, b.x0 - x0 : b.x1 - x0] |= b.array
    mask = CroppedMask(x0, y0, canvas)
    bbox = (float(x0), float(y0), float(x1 - x0), float(y1 - y0))
    return replace(lower, bbox_xywh=bbox, mask=mask)

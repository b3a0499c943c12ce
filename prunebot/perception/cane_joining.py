"""Canes whose mask an occluder splits in two, joined again into one cane.

Where another cane (or a node, or the cordon) passes in front of a cane, the cane's visible mask
can fall apart, and a segmentation network then often returns the pieces as separate instances.
The plant graph sees the lower piece as a short cane ending at the occluder (its count of nodes
stops there: "nothing above the kept nodes"), and the upper piece as a cane of its own, either
unconnected or grown from the occluding cane. Both lose their cut.

The gap is often the cane's own bud: its node's mask interrupts the cane's, or the segmentation
missed the bud and left a hole there.

Each piece's end is measured over a window of at least three cane widths (`_end`): its
direction is the principal axis of the mask pixels there, and the end is the centre of the end
cap (the pixels within half a width of the farthest along that axis), not a corner of it. A
piece shorter there than twice its width (the stub between the cordon and a first bud) has no
direction of its own. A piece `upper` continues a connected cane `lower` across an occluder when
- `upper` is unconnected or grows from another cane (never from the cordon);
- the end of `lower` at its tip (its mask pixel farthest from its base) and the mask pixel of
  `upper` nearest that end lie at most `max_gap_px` apart;
- the two pieces run on in one line: their directions at the gap differ by at most
  `max_bend_deg` (when both have one), and the gap from one end's centre to the other's goes
  forward along each direction and lies within one cane width of its axis;
- what lies in the gap is hidden: at least `min_hidden_fraction` of the gap's pixels belong
  to another instance's mask or, with a depth image, lie within `hidden_depth_m` of the
  pieces' depth (wood on the cane, such as a bud the segmentation missed);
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
"""Mask pixels this close to an end (at least) give the cane's direction there [px]."""

_END_WINDOW_WIDTHS = 3.0
"""... and at least this many cane widths: a thick cane's end is measured over its length."""

_STUB_LENGTH_WIDTHS = 2.0
"""A piece end shorter than this many of its widths (within the window) has no direction."""

_MIN_WIDTH_PX = 2.0
"""The smallest width [px] an end is measured with."""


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
            f"{self.gap_px:.0f} px hidden by another instance or by wood at its depth",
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
            if _box_distance(upper, tips[lower.id]) > settings.max_gap_px:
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
    tip_xy: XY,
    graph: PlantGraph,
    settings: CaneJoiningSettings,
    depth_m: NDArray[np.floating] | None,
) -> float | None:
    """The gap [px] from the tip of `lower` to `upper`, None when they do not join."""
    assert lower.base_xy is not None
    tip = _end(lower.mask, tip_xy, lower.thickness_px, outward_from=lower.base_xy)
    nearest = nearest_mask_pixel(upper.mask, tip.centre)
    if math.dist(nearest, tip.centre) > settings.max_gap_px:
        return None
    base = _end(upper.mask, nearest, upper.thickness_px, outward_from=None)
    width = max(lower.thickness_px, upper.thickness_px, _MIN_WIDTH_PX)
    if not _in_line(tip, base, width, settings.max_bend_deg):
        return None
    ends = ((lower.mask, tip.centre), (upper.mask, base.centre))
    depths = None if depth_m is None else _end_depths(depth_m, ends)
    if depths is not None and abs(depths[0] - depths[1]) > settings.max_depth_step_m:
        return None
    at_depth = None if depth_m is None or depths is None else (depth_m, float(np.mean(depths)))
    pieces = (lower.id, upper.id)
    hidden = _hidden_fraction(graph, tip.centre, base.centre, pieces, at_depth, settings)
    if hidden < settings.min_hidden_fraction:
        return None
    return math.dist(tip.centre, base.centre)


def _in_line(tip: _End, base: _End, width_px: float, max_bend_deg: float) -> bool:
    """Whether the lower piece's `tip` and the upper piece's `base` run on in one line.

    Their directions (those they have) differ by at most `max_bend_deg`, and the gap from the
    tip's centre to the base's goes forward along each and lies within `width_px` of its axis.
    """
    into_upper = None if base.direction is None else -base.direction
    directions = [d for d in (tip.direction, into_upper) if d is not None]
    if not directions:
        return False
    max_cos = math.cos(math.radians(max_bend_deg))
    if len(directions) == 2 and float(directions[0] @ directions[1]) < max_cos:
        return False
    gap = np.subtract(base.centre, tip.centre)
    return all(
        float(gap @ d) >= 0 and abs(float(d[0] * gap[1] - d[1] * gap[0])) <= width_px
        for d in directions
    )


@dataclass(frozen=True)
class _End:
    """One end of a piece: the centre of its end cap, and its direction past that end.

    `direction` (unit, pointing out of the piece across the end) is None for a stub: a piece
    that, within the window, is less than `_STUB_LENGTH_WIDTHS` times as long as it is wide has
    no direction of its own (the stretch of cane between the cordon and a first bud).
    """

    centre: XY
    direction: NDArray[np.float64] | None


def _end(mask: CroppedMask, anchor: XY, width_px: float, *, outward_from: XY | None) -> _End:
    """The end of `mask` at its pixel `anchor`, measured over a window of a few cane widths.

    The window holds the mask pixels within `_END_WINDOW_PX`, or `_END_WINDOW_WIDTHS` widths,
    of `anchor`; their principal axis is the piece's direction, oriented from `outward_from`
    towards `anchor` (a tip: from the base), else from the window's centre towards `anchor`.
    The end cap is the pixels within half a width of the farthest one along that axis.
    """
    xs, ys = mask_pixels_xy(mask)
    radius = max(_END_WINDOW_PX, _END_WINDOW_WIDTHS * width_px)
    near = (xs - anchor[0]) ** 2 + (ys - anchor[1]) ** 2 <= radius**2
    points = np.column_stack([xs[near], ys[near]]).astype(np.float64)
    if len(points) < 3:
        return _End(anchor, None)
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    axis = np.asarray(vt[0], dtype=np.float64)
    reference = np.subtract(anchor, centre if outward_from is None else outward_from)
    if float(axis @ reference) < 0:
        axis = -axis
    along = (points - centre) @ axis
    across = (points - centre) @ np.array([-axis[1], axis[0]])
    cap = points[along >= along.max() - max(width_px / 2.0, _MIN_WIDTH_PX)]
    cap_x, cap_y = cap.mean(axis=0)
    elongated = np.ptp(along) >= _STUB_LENGTH_WIDTHS * np.ptp(across)
    return _End((float(cap_x), float(cap_y)), axis if elongated else None)


def _tip(cane: PlantItem) -> XY:
    """The cane's tip: its mask pixel farthest from its base."""
    assert cane.base_xy is not None
    xs, ys = mask_pixels_xy(cane.mask)
    far = int(np.argmax((xs - cane.base_xy[0]) ** 2 + (ys - cane.base_xy[1]) ** 2))
    return (float(xs[far]), float(ys[far]))


def _hidden_fraction(
    graph: PlantGraph,
    a: XY,
    b: XY,
    pieces: tuple[int, int],
    at_depth: tuple[NDArray[np.floating], float] | None,
    settings: CaneJoiningSettings,
) -> float:
    """The share of the pixels strictly between `a` and `b` that are hidden.

    A pixel is hidden when another instance's mask covers it, or (`at_depth`: the depth image
    and the pieces' depth [m]) when its depth lies within `hidden_depth_m` of the pieces': wood
    on the cane itself, such as a bud the segmentation missed.
    """
    steps = max(math.ceil(math.dist(a, b)), 1)
    inner = [
        (round(a[0] + (b[0] - a[0]) * t), round(a[1] + (b[1] - a[1]) * t))
        for t in np.linspace(0.0, 1.0, steps + 1)[1:-1]
    ]
    if not inner:
        return 1.0
    others = [item.mask for item in graph.items if item.id not in pieces]
    covered = sum(
        1
        for x, y in inner
        if any(_covers(mask, x, y) for mask in others) or _at_depth(at_depth, x, y, settings)
    )
    return covered / len(inner)


def _at_depth(
    at_depth: tuple[NDArray[np.floating], float] | None,
    x: int,
    y: int,
    settings: CaneJoiningSettings,
) -> bool:
    """Whether pixel (x, y) has a depth within `hidden_depth_m` of the pieces' depth."""
    if at_depth is None:
        return False
    depth_m, pieces_m = at_depth
    if not (0 <= y < depth_m.shape[0] and 0 <= x < depth_m.shape[1]):
        return False
    value = float(depth_m[y, x])
    return math.isfinite(value) and value > 0 and abs(value - pieces_m) <= settings.hidden_depth_m


def _covers(mask: CroppedMask, x: int, y: int) -> bool:
    r, c = y - mask.y0, x - mask.x0
    return 0 <= r < mask.height and 0 <= c < mask.width and bool(mask.array[r, c])


def _end_depths(
    depth_m: NDArray[np.floating], ends: tuple[tuple[CroppedMask, XY], tuple[CroppedMask, XY]]
) -> tuple[float, float] | None:
    """The median depths [m] of the two pieces near their ends, None when either is unknown."""
    (mask_a, a), (mask_b, b) = ends
    da = median_depth_near(depth_m, mask_a, a, _END_WINDOW_PX)
    db = median_depth_near(depth_m, mask_b, b, _END_WINDOW_PX)
    return None if da is None or db is None else (da, db)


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

"""Vine obstacles from perception: 3-D centre lines of the canes and cordons, with radii.

For each cane and cordon of the plant graph (its mask joined with the masks of its nodes, which
hide the cane where they swell, and closed by a few pixels), an approximate medial axis is
traced in the image: the geodesic distance inside the mask from the start (a cane's base; for a
cordon, one end, found as the pixel farthest from any other) is cut into bands `step_m` wide
(converted to pixels at the object's depth), and the centroid of each band is a centre-line
point. A mask split in several pieces (occlusion) is traced piece by piece, each piece from its
pixel nearest the end of the line so far. Each point is back-projected with the robust mask depth
(`mask_depth`) and moved behind the surface by the radius along the camera ray; points without
depth are left out. The radius of an object is the median half width (distance-transform peak per
band, minus half a pixel) scaled by depth / focal length.

A cane or cordon whose traced end lies at the image border goes on where the camera does not
see it: the line is continued straight past that end for `border_extension_m` (0.3 m), so the
planner does not drive the arm through the unseen part (a cane leaving the image at its corner
would otherwise be a stub of a few centimetres).

A cane grows from its parent, but its first traced point often lies centimetres away from the
parent's centre line: on a cordon the canes grow from spurs (stubs of last year's wood, 2-6 cm
long, swollen into knobs), and the cane's own base hides behind the knob or the other canes of
its spur, or has no depth. Neither is among the traced lines, so the shear's jaws could close on
a spur's other cane at its base, or its body run into the knob. So each cane whose first point
lies at most `base_gap_m` (10 cm) from its parent's centre line gets a base piece: a straight
line from the nearest point of the parent's line to the cane's first point, with the cane's
radius, or `spur_radius_fraction` (0.5) of the cordon's when the parent is a cordon (spurs are
about half as thick as their cordon). It is an obstacle of its own, `<cane id>-base`
(`PerceivedVine.bases`), so the cane's exception zone at a cut does not exempt it.

A node swells the cane to about one and a half times its radius, and its bud stands out further,
but a cane's line has one radius, its median half width. So each detected node of a traced cane
(with `node_pieces`) is a piece of its own (`PerceivedVine.nodes`): a capsule on the cane's
local direction, centred on the node's mask centre lifted with the node's mask depth and moved
behind the surface by its radius, as thick as the node's mask (the radius of the disc of its
area) but at least `node_radius_ratio` (1.5) times the cane's radius (a node partly hidden
behind other wood shows a smaller mask than it is), `node_length_fraction` of that radius long
on each side. It carries its cane's id, so the exception zone of a cut on that cane exempts it
near the cut and nowhere else; near the cut of another cane it is a neighbour's swelling, in the
way.

The result is an obstacle description (`prunebot.formats.obstacles`: `version: 1`, `vine.canes`:
id, radius, points; `vine.capsules`: the node pieces), so real images get a collision scene; the
trellis is not perceived.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from pydantic import Field
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from prunebot.camera import CameraModel
from prunebot.formats.obstacles import OBSTACLES_VERSION
from prunebot.geometry import nearest_on_polyline
from prunebot.localisation.depth_image import DepthImage, check_depth_fits
from prunebot.localisation.mask_depth import DepthSamplingSettings, mask_depth
from prunebot.perception.categories import Category
from prunebot.perception.plant_graph import PlantGraph, PlantItem
from prunebot.perception.segmentation import CroppedMask
from prunebot.settings import Settings, SpacingM

logger = logging.getLogger(__name__)

_END_POINTS = 3
"""Centre-line points whose direction a line cut off by the image border is continued along."""


class PerceivedVineSettings(Settings):
    """How centre lines are traced and lifted to 3-D (see the module docstring)."""

    depth: DepthSamplingSettings = DepthSamplingSettings()
    step_m: SpacingM = Field(default=0.02, description="Centre-line point spacing [m].")
    min_step_px: float = Field(default=3.0, ge=0.5, description="Smallest band width [px].")
    closing_px: int = Field(default=3, ge=0, description="Mask closing kernel side [px].")
    min_piece_px: int = Field(default=6, ge=1, description="Smaller mask pieces are ignored.")
    radius_margin_m: float = Field(
        default=0.0, ge=0, description="Added to every radius (a safety margin) [m]."
    )
    min_radius_m: float = Field(default=0.002, gt=0, description="Smallest radius [m].")
    max_radius_m: float = Field(default=0.06, gt=0, description="Largest radius [m].")
    border_extension_m: float = Field(
        default=0.3,
        ge=0,
        le=2.0,
        description="A cane or cordon leaving the image is continued this far beyond it, "
        "straight (0: not continued) [m].",
    )
    base_gap_m: float = Field(
        default=0.1,
        ge=0,
        le=0.5,
        description="A cane whose first point lies this near its parent's centre line gets a "
        "base piece from there (0: none) [m].",
    )
    spur_radius_fraction: float = Field(
        default=0.5,
        ge=0,
        le=1.0,
        description="A base piece on a cordon is at least this share of the cordon's radius "
        "thick (a spur).",
    )
    node_pieces: bool = Field(
        default=True,
        description="Each detected node of a traced cane is a piece of its own, as thick as "
        "its mask (a node swells past the cane's radius).",
    )
    node_radius_ratio: float = Field(
        default=1.5,
        ge=1.0,
        le=4.0,
        description="A node piece is at least this many times its cane's radius (grapevine "
        "nodes swell to about one and a half times the cane).",
    )
    node_length_fraction: float = Field(
        default=0.5,
        ge=0,
        le=2.0,
        description="A node piece reaches this share of its radius along the cane on each "
        "side of its centre.",
    )


@dataclass(frozen=True)
class CentreLine:
    """One cane or cordon as a 3-D polyline.

    Attributes:
        item_id: the plant-graph item.
        category: cane or cordon.
        points_base: centre-line points in the base frame [m], shape (n, 3), base first.
        radius_m: radius [m].
        pixels: the image points they came from [px], shape (n, 2); NaN for the points that
            continue the line beyond the image border.

    """

    item_id: int
    category: Category
    points_base: np.ndarray
    radius_m: float
    pixels: np.ndarray

    @property
    def seen(self) -> np.ndarray:
        """Which points the image saw (not continued beyond its border), shape (n,) bool."""
        seen: np.ndarray = np.isfinite(self.pixels[:, 0])
        return seen

    @property
    def seen_points_base(self) -> np.ndarray:
        """The points the image saw [m], base frame, shape (k, 3)."""
        points: np.ndarray = self.points_base[self.seen]
        return points


@dataclass(frozen=True)
class BasePiece:
    """The stretch from a cane's parent's centre line to the cane's first traced point.

    Attributes:
        cane_id: the cane.
        points_base: from the parent's centre line to the cane's first point [m], shape (n, 3).
        radius_m: radius [m].

    """

    cane_id: int
    points_base: np.ndarray
    radius_m: float


@dataclass(frozen=True)
class NodePiece:
    """A detected node's swelling on its cane: a short capsule along the cane.

    Attributes:
        node_id: the node's plant-graph item.
        cane_id: the cane it is on.
        a_base, b_base: the capsule's axis ends [m], base frame, shape (3,) each.
        radius_m: radius [m].

    """

    node_id: int
    cane_id: int
    a_base: np.ndarray
    b_base: np.ndarray
    radius_m: float


@dataclass(frozen=True)
class PerceivedVine:
    """The centre lines found, the canes' base pieces and nodes, and the items without a line."""

    lines: tuple[CentreLine, ...]
    skipped: dict[int, str]
    bases: tuple[BasePiece, ...] = ()
    nodes: tuple[NodePiece, ...] = ()

    def description(self) -> dict[str, Any]:
        """The obstacle description (`prunebot.formats.obstacles`, version 1).

        Lines and base pieces are `vine.canes`; node pieces are `vine.capsules` with their
        cane's id (listed only when there are any).
        """
        canes = [
            obstacle_entry(str(line.item_id), line.radius_m, line.points_base)
            for line in self.lines
        ]
        canes += [
            obstacle_entry(f"{b.cane_id}-base", b.radius_m, b.points_base) for b in self.bases
        ]
        vine: dict[str, Any] = {"canes": canes}
        if self.nodes:
            vine["capsules"] = [
                {
                    "a": [float(v) for v in n.a_base],
                    "b": [float(v) for v in n.b_base],
                    "radius": n.radius_m,
                    "cane_id": str(n.cane_id),
                }
                for n in self.nodes
            ]
        return {"version": OBSTACLES_VERSION, "vine": vine}


def obstacle_entry(name: str, radius_m: float, points: np.ndarray) -> dict[str, Any]:
    """One `vine.canes` entry of an obstacle description: id, radius [m], points (K, 3) [m]."""
    return {"id": name, "radius": radius_m, "points": [[float(v) for v in p] for p in points]}


def perceive_vine(
    graph: PlantGraph,
    depth_m: DepthImage,
    camera: CameraModel,
    settings: PerceivedVineSettings | None = None,
) -> PerceivedVine:
    """3-D centre lines of every cane and cordon of `graph` (see the module docstring)."""
    settings = settings or PerceivedVineSettings()
    check_depth_fits(depth_m, camera)
    lines, skipped = [], {}
    for item in graph.items:
        if item.category is Category.NODE:
            continue
        line = _centre_line(graph, item, depth_m, camera, settings)
        if isinstance(line, str):
            skipped[item.id] = line
            logger.debug("no centre line for %s %d: %s", item.category.value, item.id, line)
        else:
            lines.append(line)
    bases = _base_pieces(lines, graph, settings) if settings.base_gap_m > 0.0 else ()
    nodes = _node_pieces(lines, graph, depth_m, camera, settings) if settings.node_pieces else ()
    return PerceivedVine(tuple(lines), skipped, bases, nodes)


def _base_pieces(
    lines: Sequence[CentreLine], graph: PlantGraph, settings: PerceivedVineSettings
) -> tuple[BasePiece, ...]:
    """Each cane's piece from its parent's centre line to its first point (module docstring)."""
    by_id = {line.item_id: line for line in lines}
    pieces = []
    for line in lines:
        parent_id = graph.item(line.item_id).parent_id
        parent = by_id.get(parent_id) if parent_id is not None else None
        if line.category is not Category.CANE or parent is None:
            continue
        start = line.points_base[0]
        foot, gap = nearest_on_polyline(start[None], parent.points_base)
        if not 1e-6 < float(gap[0]) <= settings.base_gap_m:
            continue
        radius = line.radius_m
        if parent.category is Category.CORDON:
            radius = max(radius, settings.spur_radius_fraction * parent.radius_m)
        pieces.append(BasePiece(line.item_id, np.vstack((foot[0], start)), radius))
    return tuple(pieces)


def _node_pieces(
    lines: Sequence[CentreLine],
    graph: PlantGraph,
    depth_m: DepthImage,
    camera: CameraModel,
    settings: PerceivedVineSettings,
) -> tuple[NodePiece, ...]:
    """Each detected node of a traced cane as a capsule of its own (module docstring)."""
    focal = math.sqrt(camera.fx * camera.fy)
    pieces = []
    for line in lines:
        if line.category is not Category.CANE:
            continue
        for node in graph.children(line.item_id):
            if node.category is not Category.NODE or node.area_px <= 0:
                continue
            sample = mask_depth(depth_m, [node.mask], node.center_xy, settings.depth)
            if sample.depth_m is None:
                continue
            half_px = math.sqrt(node.area_px / math.pi)
            radius = float(
                np.clip(
                    half_px * sample.depth_m / focal + settings.radius_margin_m,
                    settings.node_radius_ratio * line.radius_m,
                    settings.max_radius_m,
                )
            )
            xy = np.array([node.center_xy], dtype=float)
            p = camera.back_project_camera(xy, np.array([sample.depth_m]))[0]
            centre = camera.camera_to_base((p + radius * p / float(np.linalg.norm(p)))[None])[0]
            half = settings.node_length_fraction * radius * _direction_at(line, centre)
            pieces.append(NodePiece(node.id, line.item_id, centre - half, centre + half, radius))
    return tuple(pieces)


def _direction_at(line: CentreLine, p_base: np.ndarray) -> np.ndarray:
    """The unit direction of `line` at its point nearest `p_base`."""
    points = line.points_base
    nearest = int(np.argmin(np.linalg.norm(points - p_base, axis=1)))
    lo, hi = max(nearest - 1, 0), min(nearest + 1, len(points) - 1)
    direction = points[hi] - points[lo]
    norm = float(np.linalg.norm(direction))
    return direction / norm if norm > 0.0 else np.zeros(3)


def _centre_line(
    graph: PlantGraph,
    item: PlantItem,
    depth_m: DepthImage,
    camera: CameraModel,
    settings: PerceivedVineSettings,
) -> CentreLine | str:
    mask = _traced_mask(graph, item, settings.closing_px)
    whole = mask_depth(depth_m, [item.mask], item.center_xy, _wide(settings.depth, mask))
    if whole.depth_m is None:
        return f"no depth: {whole.reason}"
    focal = math.sqrt(camera.fx * camera.fy)
    step_px = max(settings.min_step_px, settings.step_m * focal / whole.depth_m)
    bands = trace_centre_line_px(
        graph,
        item,
        step_px=step_px,
        closing_px=settings.closing_px,
        min_piece_px=settings.min_piece_px,
    )
    if len(bands) < 2:
        return "the mask is too small to trace"
    pixels = np.array([b[0] for b in bands])
    half_px = float(np.median([b[1] for b in bands]))
    radius = float(
        np.clip(
            max(half_px, 0.5) * whole.depth_m / focal + settings.radius_margin_m,
            settings.min_radius_m,
            settings.max_radius_m,
        )
    )
    points, kept = [], []
    for xy in pixels:
        sample = mask_depth(depth_m, [item.mask], (float(xy[0]), float(xy[1])), settings.depth)
        if sample.depth_m is None:
            continue
        p = camera.back_project_camera(xy[None], np.array([sample.depth_m]))[0]
        points.append(p + radius * p / float(np.linalg.norm(p)))
        kept.append(xy)
    if len(points) < 2:
        return "fewer than two centre-line points have depth"
    points_base, pixels = _continued_beyond_the_border(
        camera.camera_to_base(np.array(points)),
        np.array(kept),
        camera,
        margin_px=step_px / 2.0 + settings.closing_px + 1.0,
        length_m=settings.border_extension_m,
        step_m=settings.step_m,
    )
    return CentreLine(item.id, item.category, points_base, radius, pixels)


def _continued_beyond_the_border(
    points_base: np.ndarray,
    pixels: np.ndarray,
    camera: CameraModel,
    *,
    margin_px: float,
    length_m: float,
    step_m: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The centre line continued straight past each end that the image border cuts off.

    A cane whose traced end lies within `margin_px` of the border goes on where the camera does
    not see it; the unseen part is taken straight on for `length_m` along the direction of its
    last `_END_POINTS` points, `step_m` apart, so the planner does not drive the arm through
    it. Continued points have NaN pixels.
    """
    if length_m <= 0.0 or len(points_base) < 2:
        return points_base, pixels
    steps = np.arange(1, int(np.ceil(length_m / step_m)) + 1) * min(step_m, length_m)
    before, after = [], []
    for end, inward in ((0, 1), (len(pixels) - 1, -1)):
        x, y = pixels[end]
        if min(x, y, camera.width - 1 - x, camera.height - 1 - y) > margin_px:
            continue
        other = end + inward * min(_END_POINTS, len(points_base) - 1)
        direction = points_base[end] - points_base[other]
        norm = float(np.linalg.norm(direction))
        if norm == 0.0:
            continue
        extension = points_base[end] + np.outer(steps, direction / norm)
        if end == 0:
            before = list(extension[::-1])
        else:
            after = list(extension)
    if not before and not after:
        return points_base, pixels
    nan = np.full(2, np.nan)
    all_points = np.array(before + list(points_base) + after)
    all_pixels = np.array([nan] * len(before) + list(pixels) + [nan] * len(after))
    return all_points, all_pixels


def trace_centre_line_px(
    graph: PlantGraph, item: PlantItem, *, step_px: float, closing_px: int, min_piece_px: int
) -> list[tuple[np.ndarray, float]]:
    """The image centre line of `item`: (band centroid xy [px], half width [px]), base first.

    The item's mask is joined with its nodes' masks and closed (`closing_px`), then cut into
    bands `step_px` wide of geodesic distance from the item's base (a cordon: from one end),
    piece by piece, pieces under `min_piece_px` pixels ignored (see the module docstring).
    """
    mask = _traced_mask(graph, item, closing_px)
    return _trace(mask, item.base_xy, step_px=step_px, min_piece_px=min_piece_px)


def _wide(settings: DepthSamplingSettings, mask: CroppedMask) -> DepthSamplingSettings:
    """The same sampling with a window that covers the whole mask (the object's depth)."""
    half = max(mask.width, mask.height)
    return settings.model_copy(update={"window_px": half, "max_window_px": half})


def _traced_mask(graph: PlantGraph, item: PlantItem, closing_px: int) -> CroppedMask:
    """The item's mask joined with its child nodes' masks and closed, in a padded box."""
    masks = [item.mask] + [c.mask for c in graph.children(item.id) if c.category is Category.NODE]
    masks = [m for m in masks if m.area_px > 0]
    pad = closing_px + 1
    x0 = min(m.x0 for m in masks) - pad
    y0 = min(m.y0 for m in masks) - pad
    x1 = max(m.x1 for m in masks) + pad
    y1 = max(m.y1 for m in masks) + pad
    canvas = np.zeros((y1 - y0, x1 - x0), dtype=np.uint8)
    for m in masks:
        canvas[m.y0 - y0 : m.y1 - y0, m.x0 - x0 : m.x1 - x0] |= m.array.astype(np.uint8)
    if closing_px > 1:
        kernel = np.ones((closing_px, closing_px), dtype=np.uint8)
        closed: np.ndarray = cv2.morphologyEx(canvas, cv2.MORPH_CLOSE, kernel)
        return CroppedMask(x0, y0, closed.astype(bool))
    return CroppedMask(x0, y0, canvas.astype(bool))


def _trace(
    mask: CroppedMask,
    start_xy: tuple[float, float] | None,
    *,
    step_px: float,
    min_piece_px: int,
) -> list[tuple[np.ndarray, float]]:
    """Centre-line bands (centroid xy [px], half width [px]) along the mask, piece by piece."""
    count, labels = cv2.connectedComponents(mask.array.astype(np.uint8), connectivity=8)
    distance = cv2.distanceTransform(np.pad(mask.array.astype(np.uint8), 1), cv2.DIST_L2, 5)
    distance = distance[1:-1, 1:-1]
    pieces = []
    for label in range(1, count):
        rows, cols = np.nonzero(labels == label)
        if rows.size >= min_piece_px:
            pieces.append(np.column_stack((cols + mask.x0, rows + mask.y0)).astype(float))
    if not pieces:
        return []
    end = np.array(start_xy, dtype=float) if start_xy is not None else None
    bands: list[tuple[np.ndarray, float]] = []
    while pieces:
        if end is None:
            index, first = 0, _far_end(pieces[0])
        else:
            gaps = [float(np.min(np.hypot(*(p - end).T))) for p in pieces]
            index = int(np.argmin(gaps))
            first = int(np.argmin(np.hypot(*(pieces[index] - end).T)))
        piece = pieces.pop(index)
        geodesic = _geodesic(piece, first)
        for band in range(int(geodesic.max() // step_px) + 1):
            inside = (geodesic >= band * step_px) & (geodesic < (band + 1) * step_px)
            if not np.any(inside):
                continue
            xy = piece[inside]
            cols, rows = (xy[:, 0] - mask.x0).astype(int), (xy[:, 1] - mask.y0).astype(int)
            bands.append((xy.mean(axis=0), float(distance[rows, cols].max()) - 0.5))
        end = bands[-1][0]
    return bands


def _geodesic(pixels: np.ndarray, source: int) -> np.ndarray:
    """Geodesic distance [px] inside a set of pixels (8-connected) from pixel `source`."""
    xy = pixels.astype(np.int64)
    origin = xy.min(axis=0) - 1
    local = xy - origin
    index = np.full(tuple(local.max(axis=0)[::-1] + 2), -1, dtype=np.int64)
    index[local[:, 1], local[:, 0]] = np.arange(len(xy))
    rows, cols, weights = [], [], []
    for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
        j = index[local[:, 1] + dy, local[:, 0] + dx]
        linked = j >= 0
        rows.append(np.flatnonzero(linked))
        cols.append(j[linked])
        weights.append(np.full(int(linked.sum()), math.hypot(dx, dy)))
    n = len(xy)
    graph = coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    ).tocsr()
    found = dijkstra(graph, directed=False, indices=source)
    return np.where(np.isfinite(found), found, 0.0)


def _far_end(pixels: np.ndarray) -> int:
    """A pixel at one end of the piece: the farthest (geodesically) from the farthest of 0."""
    return int(np.argmax(_geodesic(pixels, int(np.argmax(_geodesic(pixels, 0))))))

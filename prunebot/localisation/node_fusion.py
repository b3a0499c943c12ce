"""Nodes seen from further views join the capture's plant graph before the cuts are chosen.

Spur pruning counts nodes from the cane's base: a node the capture's segmentation missed, or one
hidden there behind another cane, moves the cut an internode up. The scan views
(`prunebot.planning.scan_views`) see the same canes from elsewhere. Each view is perceived as the
capture is (its own plant graph); `fuse_view_nodes` then gives its nodes to the capture's canes
in 3-D:

- each cane of the capture is its 3-D centre line (`perceived_vine`, the part the capture sees,
  not continued past the image border), with its radius;
- each node of a view is lifted with that view's depth and camera: its mask's robust depth at
  its centre, moved behind the surface by its half width along the ray;
- it lies on a cane when it is within the cane's radius plus `tolerance_m` of the line, and on
  none when a second cane's line is within `ambiguity_m` of the nearest one's distance (two
  canes of a spur side by side: the node could be either's);
- along the cane (arc length from the cane's base) it is a node the capture has when it lies
  within `same_node_m` of one (the capture's nodes are placed on the line at their image
  position); else it is a node the capture missed. Missed nodes of several views within
  `same_node_m` of each other are one node, at their mean position.

A missed node seen from at least `min_views` views joins the graph: a node item on its cane
(score 1), a disc of the cane's radius at the capture pixel of its centre-line point, among the
cane's children in the order the graph builder gives them (distance from the cane's base in the
image), with an issue saying which views saw it. The pruning points and the policy then run on
the fused graph, so the count of kept nodes uses every view, and localisation lifts the cut
between the fused nodes as it lifts any other.

Two views are the default: a single view's false detection on a cane would shift a count as
surely as a missed node does, and a wrong cut is worse than a missed one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from pydantic import Field

from prunebot.camera import CameraModel
from prunebot.geometry import arc_length_at
from prunebot.localisation.depth_image import DepthImage
from prunebot.localisation.mask_depth import DepthSamplingSettings, mask_depth
from prunebot.localisation.perceived_vine import (
    CentreLine,
    PerceivedVine,
    PerceivedVineSettings,
    perceive_vine,
)
from prunebot.perception.categories import CLASS_COLOURS_RGB, Category, item_colour_rgb
from prunebot.perception.issues import Issue, IssueCode
from prunebot.perception.plant_graph import EdgeKind, PlantEdge, PlantGraph, PlantItem
from prunebot.perception.pruning_points import PruningPoint
from prunebot.perception.segmentation import CroppedMask
from prunebot.settings import Settings

XY = tuple[float, float]


class NodeFusionSettings(Settings):
    """How the further views' nodes join the capture's canes (`planning.view_fusion.nodes`)."""

    enabled: bool = Field(default=True, description="Count nodes over every view.")
    tolerance_m: float = Field(
        default=0.012,
        ge=0.0,
        le=0.1,
        description="A view's node within the cane's radius plus this of its centre line lies "
        "on it [m].",
    )
    ambiguity_m: float = Field(
        default=0.01,
        ge=0.0,
        le=0.1,
        description="A node whose second nearest cane is at most this farther than the nearest "
        "lies on neither [m].",
    )
    same_node_m: float = Field(
        default=0.02,
        gt=0.0,
        le=0.1,
        description="Nodes closer than this along a cane are one node [m] (internodes are "
        "5-12 cm).",
    )
    min_views: int = Field(
        default=2, ge=1, description="Views that must see a node the capture missed."
    )


@dataclass(frozen=True, eq=False)
class ViewGraph:
    """A further view, perceived: its plant graph with the depth and camera it was seen with.

    `points`: the pruning points its own policy found on `graph` (for `view_cuts`); `vine`: its
    canes' traced centre lines (`perceive_vine`), once something has traced them (the view cuts),
    so the obstacles reuse them.
    """

    name: str
    graph: PlantGraph
    depth_m: DepthImage
    camera: CameraModel
    points: tuple[PruningPoint, ...] = ()
    vine: PerceivedVine | None = None

    def traced(self, settings: PerceivedVineSettings | None) -> PerceivedVine:
        """`vine` when set (traced with the observation's settings), else traced now."""
        if self.vine is not None:
            return self.vine
        return perceive_vine(self.graph, self.depth_m, self.camera, settings)


@dataclass(frozen=True)
class FusedNode:
    """A node the capture missed, added from further views.

    Attributes:
        item_id: the node item added to the graph.
        cane_id: the capture cane it lies on.
        arc_m: its position along the cane's centre line, from the cane's base [m].
        xy: its pixel in the capture image [px].
        views: the views that saw it, in view order.

    """

    item_id: int
    cane_id: int
    arc_m: float
    xy: XY
    views: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class NodeFusion:
    """The capture's graph with the missed nodes added, and the nodes added."""

    graph: PlantGraph
    added: tuple[FusedNode, ...]


@dataclass(frozen=True, eq=False)
class _CaneLine:
    """A capture cane's seen centre line: 3-D points, their pixels and arc lengths."""

    cane_id: int
    points_base: np.ndarray
    pixels: np.ndarray
    arcs_m: np.ndarray
    radius_m: float


@dataclass(frozen=True)
class _Sighting:
    """A view's node on a capture cane, at `arc_m` along it."""

    view: str
    cane_id: int
    arc_m: float


def fuse_view_nodes(
    graph: PlantGraph,
    depth_m: DepthImage,
    camera: CameraModel,
    views: Sequence[ViewGraph],
    settings: NodeFusionSettings,
    lines: PerceivedVineSettings | None = None,
) -> NodeFusion:
    """The capture's `graph` with the nodes it missed that `views` see (module docstring).

    `depth_m` and `camera` are the capture's; `lines` traces the capture canes' centre lines.
    """
    if not settings.enabled or not views:
        return NodeFusion(graph, ())
    canes = _cane_lines(graph, depth_m, camera, lines or PerceivedVineSettings())
    if not canes:
        return NodeFusion(graph, ())
    known = {c.cane_id: _capture_node_arcs(graph, c) for c in canes}
    sightings = [
        s
        for view in views
        for p_base in view_node_centres(view, (lines or PerceivedVineSettings()).depth)
        if (s := _sighting(view.name, p_base, canes, settings)) is not None
    ]
    by_cane = {c.cane_id: c for c in canes}
    focal = math.sqrt(camera.fx * camera.fy)
    next_id = max((item.id for item in graph.items), default=0) + 1
    added: list[FusedNode] = []
    radii_px: dict[int, float] = {}
    for cane_id in sorted({s.cane_id for s in sightings}):
        on_cane = [s for s in sightings if s.cane_id == cane_id]
        for arc, seen_by in _missed_nodes(
            on_cane, known[cane_id], [v.name for v in views], settings
        ):
            seen = _pixel_at(by_cane[cane_id], arc, camera)
            if seen is None:
                continue
            xy, z = seen
            added.append(FusedNode(next_id, cane_id, arc, xy, seen_by))
            radii_px[next_id] = max(2.0, by_cane[cane_id].radius_m * focal / z)
            next_id += 1
    if not added:
        return NodeFusion(graph, ())
    return NodeFusion(_with_nodes(graph, added, radii_px), tuple(added))


def _cane_lines(
    graph: PlantGraph, depth_m: DepthImage, camera: CameraModel, settings: PerceivedVineSettings
) -> list[_CaneLine]:
    """Every capture cane's centre line as far as the capture sees it."""
    seen_only = settings.model_copy(update={"border_extension_m": 0.0, "base_gap_m": 0.0})
    lines = []
    for line in perceive_vine(graph, depth_m, camera, seen_only).lines:
        if line.category is Category.CANE:
            lines.append(_cane_line(line))
    return lines


def _cane_line(line: CentreLine) -> _CaneLine:
    points = np.asarray(line.points_base, dtype=float)
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    arcs = np.concatenate(([0.0], np.cumsum(steps)))
    return _CaneLine(line.item_id, points, np.asarray(line.pixels, float), arcs, line.radius_m)


def _capture_node_arcs(graph: PlantGraph, cane: _CaneLine) -> list[float]:
    """Arc lengths [m] of the capture's nodes on `cane`: each node's image position on its line."""
    arcs = []
    for child in graph.children(cane.cane_id):
        if child.category is Category.NODE:
            arcs.append(arc_length_at(cane.pixels, cane.arcs_m, np.asarray(child.anchor_xy))[0])
    return arcs


def view_node_centres(view: ViewGraph, depth: DepthSamplingSettings) -> list[np.ndarray]:
    """The 3-D centres of a view's nodes in the base frame [m] (nodes without depth left out)."""
    focal = math.sqrt(view.camera.fx * view.camera.fy)
    centres = []
    for node in view.graph.of_category(Category.NODE):
        sample = mask_depth(view.depth_m, [node.mask], node.center_xy, depth)
        if sample.depth_m is None:
            continue
        xy = np.array([node.center_xy], dtype=float)
        p = view.camera.back_project_camera(xy, np.array([sample.depth_m]))[0]
        half_width_m = 0.5 * node.thickness_px * sample.depth_m / focal
        p = p + half_width_m * p / float(np.linalg.norm(p))
        centres.append(view.camera.camera_to_base(p[None])[0])
    return centres


def _sighting(
    view: str, p_base: np.ndarray, canes: Sequence[_CaneLine], settings: NodeFusionSettings
) -> _Sighting | None:
    """The cane a view's node lies on and where along it, or None (on none, or ambiguous)."""
    feet = [(*arc_length_at(cane.points_base, cane.arcs_m, p_base), cane) for cane in canes]
    feet.sort(key=lambda f: f[1])
    arc, distance, cane = feet[0]
    if distance > cane.radius_m + settings.tolerance_m:
        return None
    if len(feet) > 1 and feet[1][1] - distance <= settings.ambiguity_m:
        return None
    return _Sighting(view, cane.cane_id, arc)


def _missed_nodes(
    sightings: Sequence[_Sighting],
    known_m: Sequence[float],
    view_names: Sequence[str],
    settings: NodeFusionSettings,
) -> list[tuple[float, tuple[str, ...]]]:
    """The nodes on one cane the capture missed: (arc length [m], the views that saw it).

    The views are named in the order of `view_names`.
    """
    near = settings.same_node_m
    missed = sorted(
        (s for s in sightings if all(abs(s.arc_m - k) >= near for k in known_m)),
        key=lambda s: s.arc_m,
    )
    groups: list[list[_Sighting]] = []
    for s in missed:
        if groups and s.arc_m - groups[-1][-1].arc_m < near:
            groups[-1].append(s)
        else:
            groups.append([s])
    found = []
    for group in groups:
        views = tuple(v for v in view_names if any(s.view == v for s in group))
        arc = float(np.mean([s.arc_m for s in group]))
        if len(views) >= settings.min_views and all(abs(arc - k) >= near for k in known_m):
            found.append((arc, views))
    return found


def _pixel_at(cane: _CaneLine, arc_m: float, camera: CameraModel) -> tuple[XY, float] | None:
    """The capture pixel of the cane's centre-line point at `arc_m` and its depth [m].

    None when it lies off the image or behind the camera.
    """
    p = np.array([np.interp(arc_m, cane.arcs_m, cane.points_base[:, k]) for k in range(3)])
    xy, z = camera.project(p[None])
    if z[0] <= 0 or not bool(camera.in_image(xy)[0]):
        return None
    return (float(xy[0, 0]), float(xy[0, 1])), float(z[0])


def _with_nodes(
    graph: PlantGraph, added: Sequence[FusedNode], radii_px: dict[int, float]
) -> PlantGraph:
    """`graph` with `added` as node items on their canes, each cane's children re-ordered."""
    new_items = {
        n.item_id: _node_item(n, graph.item(n.cane_id), radii_px[n.item_id], graph.image_size_wh)
        for n in added
    }
    children: dict[int, list[int]] = {}
    for node in added:
        children.setdefault(node.cane_id, list(graph.item(node.cane_id).children_ids))
        children[node.cane_id].append(node.item_id)

    def order(item_id: int) -> tuple[float, int]:
        item = new_items.get(item_id) or graph.item(item_id)
        return item.distance_from_parent_px or 0.0, item_id

    items = [
        replace(item, children_ids=tuple(sorted(children[item.id], key=order)))
        if item.id in children
        else item
        for item in graph.items
    ]
    items += [new_items[n.item_id] for n in added]
    edges = graph.edges + tuple(PlantEdge(n.cane_id, n.item_id, EdgeKind.CANE_NODE) for n in added)
    issues = graph.issues + tuple(
        Issue(
            IssueCode.NODE_FROM_VIEW,
            n.item_id,
            f"node {n.item_id}: on cane {n.cane_id}, {n.arc_m * 1000:.0f} mm from its base, "
            f"missed in the capture and seen from {', '.join(n.views)}",
        )
        for n in added
    )
    return replace(graph, items=tuple(items), edges=edges, issues=issues)


def _node_item(
    node: FusedNode, cane: PlantItem, radius_px: float, image_size_wh: tuple[int, int]
) -> PlantItem:
    """A node item: a disc of `radius_px` at the node's pixel, clipped to the image."""
    width, height = image_size_wh
    x, y = node.xy
    r = math.ceil(radius_px)
    x0, y0 = max(0, round(x) - r), max(0, round(y) - r)
    x1, y1 = min(width, round(x) + r + 1), min(height, round(y) + r + 1)
    cols, rows = np.meshgrid(np.arange(x0, x1), np.arange(y0, y1))
    disc = (cols - x) ** 2 + (rows - y) ** 2 <= radius_px**2
    mask = CroppedMask(x0, y0, disc).tight()
    origin = cane.base_xy if cane.base_xy is not None else cane.center_xy
    return PlantItem(
        id=node.item_id,
        category=Category.NODE,
        bbox_xywh=(float(mask.x0), float(mask.y0), float(mask.width), float(mask.height)),
        score=1.0,
        mask=mask,
        class_colour_rgb=CLASS_COLOURS_RGB[Category.NODE],
        item_colour_rgb=item_colour_rgb(node.item_id),
        center_xy=node.xy,
        thickness_px=2.0 * radius_px,
        area_px=int(np.count_nonzero(mask.array)),
        base_xy=None,
        parent_id=cane.id,
        depth=None if cane.depth is None else cane.depth + 1,
        distance_from_parent_px=math.hypot(x - origin[0], y - origin[1]),
    )

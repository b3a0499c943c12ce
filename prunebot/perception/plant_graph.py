"""The 2D plant graph (a tree rooted at the cordon) and its fast builder.

`build_plant_graph` follows the paper's Algorithm 1 on cropped masks: each mask is dilated only
inside a window large enough for `max_iter` dilations, and the other group is looked up in a
label image. `plant_graph_literal.build_plant_graph_literal` is the step-by-step reference on
full-frame masks; both return the same graph (tests check this on random scenes).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from prunebot.errors import InvalidInputError, NotFoundError
from prunebot.perception.categories import (
    CLASS_COLOURS_RGB,
    CLASS_IDS,
    RGB,
    Category,
    item_colour_rgb,
)
from prunebot.perception.depth_attachment import depth_contact
from prunebot.perception.instance_checks import PreparedInstances, prepare_instances
from prunebot.perception.issues import Issue, IssueCode
from prunebot.perception.mask_geometry import MaskGeometry, measure_mask, pixel_sums
from prunebot.perception.node_depth import depth_checked_node_parents
from prunebot.perception.segmentation import CroppedMask, Instance, Segmentation
from prunebot.perception.settings import ConnectionSettings, PerceptionSettings


class Outcome(StrEnum):
    """How the search for a mask's parent ended (Algorithm 1)."""

    CONNECTED = "connected"
    #: An overlap was found but never in the bottom slot (e.g. a cane growing downwards).
    CONTACT_NOT_AT_BOTTOM = "contact_not_at_bottom"
    #: No mask of the other group was reached within `max_iter` tries.
    NO_CONTACT = "no_contact"


_OUTCOME_RANK = {Outcome.NO_CONTACT: 0, Outcome.CONTACT_NOT_AT_BOTTOM: 1, Outcome.CONNECTED: 2}


@dataclass(frozen=True)
class ConnectionAttempt:
    """Result of Algorithm 1 for one mask.

    Attributes:
        outcome: connected or why not.
        parent_id: id of the item connected to (None unless connected).
        attach_xy: centroid of the accepted overlap [px] (None unless connected).
        iteration: the try that connected, 0 = undilated (None unless connected).

    """

    outcome: Outcome
    parent_id: int | None = None
    attach_xy: tuple[float, float] | None = None
    iteration: int | None = None

    @property
    def connected(self) -> bool:
        """Whether a parent was found."""
        return self.outcome is Outcome.CONNECTED

    def merged(self, later: ConnectionAttempt) -> ConnectionAttempt:
        """Combine with a later attempt on the same mask: the more informative outcome wins."""
        return later if _OUTCOME_RANK[later.outcome] >= _OUTCOME_RANK[self.outcome] else self


NOT_TRIED = ConnectionAttempt(Outcome.NO_CONTACT)


def bottom_slot_accepts(sum_y: int, count: int, y_min: int, height: int, n: int) -> bool:
    """Whether an overlap lies in the bottom slot of a mask's vertical extent.

    The mask spans rows y_min .. y_min + height - 1, i.e. [y_min - 0.5, y_min + height - 0.5)
    with pixel centres at integers. Split into `n` equal slots, the bottom one starts at
    y_min - 0.5 + height (n - 1) / n. The overlap (of `count` pixels whose rows sum to `sum_y`)
    is accepted when its centroid lies at or below that line; the test is done in integers.
    """
    # sum_y / count >= y_min - 1/2 + height (n - 1) / n, multiplied by 2 n count.
    return 2 * n * sum_y + n * count >= 2 * count * (n * y_min + height * (n - 1))


@dataclass(frozen=True, eq=False)
class PlantItem:
    """One vertex of the plant graph, with the fields the paper lists.

    Attributes:
        id: the instance id.
        category: cordon, cane or node; `class_id` and `class_name` are its number and name.
        bbox_xywh: box (x, y, width, height) [px].
        score: detector confidence.
        mask: the pixels (inside the image), cropped to their box.
        class_colour_rgb: colour of the class (cordon blue, cane orange, node green).
        item_colour_rgb: a colour of its own, to tell items apart.
        center_xy: centroid of the mask [px].
        thickness_px: mean width, 2 * area / perimeter [px].
        area_px: mask pixels.
        base_xy: canes: where the cane starts: the centroid of the overlap with its parent, or
            the centroid of its lowest row when unconnected [px]; None for cordons and nodes.
        parent_id: the parent's id (None for cordons and unconnected items).
        depth: 0 for cordons, parent's + 1 below (None when not connected to a cordon).
        distance_from_parent_px: distance from the parent's origin (a cane's base, a cordon's
            centre) to this item's anchor (a node's centre, a cane's base) [px].
        children_ids: canes: nodes and canes growing from it, by distance from its base.
        connection: canes: the outcome of Algorithm 1.

    """

    id: int
    category: Category
    bbox_xywh: tuple[float, float, float, float]
    score: float
    mask: CroppedMask
    class_colour_rgb: RGB
    item_colour_rgb: RGB
    center_xy: tuple[float, float]
    thickness_px: float
    area_px: int
    base_xy: tuple[float, float] | None
    parent_id: int | None
    depth: int | None
    distance_from_parent_px: float | None
    children_ids: tuple[int, ...] = ()
    connection: ConnectionAttempt | None = None

    @property
    def class_id(self) -> int:
        """The class number (cordon 1, cane 2, node 3)."""
        return CLASS_IDS[self.category]

    @property
    def class_name(self) -> str:
        """The class name."""
        return self.category.value

    @property
    def anchor_xy(self) -> tuple[float, float]:
        """Where the item sits on its parent: a cane's base, otherwise its centre [px]."""
        return self.base_xy if self.base_xy is not None else self.center_xy

    def to_dict(
        self, *, image_size_wh: tuple[int, int], include_mask: bool = True
    ) -> dict[str, Any]:
        """JSON-ready form; the mask as COCO compressed RLE in image coordinates."""
        out: dict[str, Any] = {
            "id": self.id,
            "class_id": self.class_id,
            "class_name": self.class_name,
            "class_colour_rgb": list(self.class_colour_rgb),
            "item_colour_rgb": list(self.item_colour_rgb),
            "bbox_xywh": list(self.bbox_xywh),
            "score": self.score,
            "center_xy": list(self.center_xy),
            "thickness_px": self.thickness_px,
            "area_px": self.area_px,
            "base_xy": None if self.base_xy is None else list(self.base_xy),
            "parent_id": self.parent_id,
            "depth": self.depth,
            "distance_from_parent_px": self.distance_from_parent_px,
            "children_ids": list(self.children_ids),
            "connection": None if self.connection is None else _attempt_dict(self.connection),
        }
        if include_mask:
            out["mask_rle"] = self.mask.to_rle(*image_size_wh)
        return out


def _attempt_dict(attempt: ConnectionAttempt) -> dict[str, Any]:
    return {
        "outcome": attempt.outcome.value,
        "parent_id": attempt.parent_id,
        "attach_xy": None if attempt.attach_xy is None else list(attempt.attach_xy),
        "iteration": attempt.iteration,
    }


class EdgeKind(StrEnum):
    """Which pass made an edge."""

    CORDON_CANE = "cordon_cane"
    CANE_CANE = "cane_cane"
    CANE_NODE = "cane_node"


@dataclass(frozen=True)
class PlantEdge:
    """A parent -> child connection."""

    parent_id: int
    child_id: int
    kind: EdgeKind

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"parent_id": self.parent_id, "child_id": self.child_id, "kind": self.kind.value}


@dataclass(frozen=True, eq=False)
class PlantGraph:
    """The plant as a tree (a forest when there are several cordons) plus what did not fit.

    Attributes:
        image_size_wh: (width, height) [px].
        items: every kept instance as an item, by class (cordons, canes, nodes) and id.
        edges: parent -> child connections.
        unconnected_cane_ids: canes that connect to no cordon or cane (kept as items).
        unconnected_node_ids: nodes whose box overlaps no cane.
        issues: problems found in the input and while connecting.

    """

    image_size_wh: tuple[int, int]
    items: tuple[PlantItem, ...]
    edges: tuple[PlantEdge, ...]
    unconnected_cane_ids: tuple[int, ...]
    unconnected_node_ids: tuple[int, ...]
    issues: tuple[Issue, ...]
    _by_id: dict[int, PlantItem] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_by_id", {item.id: item for item in self.items})

    def item(self, item_id: int) -> PlantItem:
        """Return the item with this id."""
        try:
            return self._by_id[item_id]
        except KeyError:
            names = (str(i) for i in self._by_id)
            raise NotFoundError("item", str(item_id), names, where="the plant graph") from None

    def of_category(self, category: Category) -> tuple[PlantItem, ...]:
        """Return the items of one class, by id."""
        return tuple(item for item in self.items if item.category == category)

    def children(self, item_id: int) -> tuple[PlantItem, ...]:
        """Return the children of an item, in the stored order (by distance for canes)."""
        return tuple(self._by_id[i] for i in self.item(item_id).children_ids)

    def to_dict(self, *, include_masks: bool = True) -> dict[str, Any]:
        """JSON-ready form."""
        size = self.image_size_wh
        return {
            "image_size_wh": list(size),
            "items": [
                i.to_dict(image_size_wh=size, include_mask=include_masks) for i in self.items
            ],
            "edges": [edge.to_dict() for edge in self.edges],
            "unconnected_cane_ids": list(self.unconnected_cane_ids),
            "unconnected_node_ids": list(self.unconnected_node_ids),
            "issues": [issue.to_dict() for issue in self.issues],
        }


@dataclass(frozen=True)
class GraphConnections:
    """What an implementation found, before the tree is assembled.

    Attributes:
        canes: cane id -> its attempt (cordon pass merged with the cane-to-cane rounds).
        cane_pass: cane id -> the pass that connected it (cordon_cane or cane_cane).
        node_parents: node id -> the cane with the largest overlap with its box (None: no cane);
            with `node_depth_checked`, the largest among the canes at the node's depth.
        geometry: item id -> shape measures.
        node_depth_checked: whether `node_parents` were checked against a depth image.
        notes: issues of the steps that used depth (canes attached by depth).

    """

    canes: dict[int, ConnectionAttempt]
    cane_pass: dict[int, EdgeKind]
    node_parents: dict[int, int | None]
    geometry: dict[int, MaskGeometry]
    node_depth_checked: bool = False
    notes: tuple[Issue, ...] = ()


def with_depth_checked_nodes(
    found: GraphConnections,
    prepared: PreparedInstances,
    depth_m: NDArray[np.floating] | None,
    settings: PerceptionSettings,
) -> GraphConnections:
    """`found` with each node's cane chosen among the canes at its depth (`node_depth`).

    Unchanged without a depth image or with the check disabled.

    Raises:
        InvalidInputError: `depth_m` is not an image of the segmentation's size.

    """
    if depth_m is None or not settings.node_depth.enabled:
        return found
    _check_depth_size(depth_m, prepared)
    parents = depth_checked_node_parents(prepared, depth_m, settings.node_depth)
    return replace(found, node_parents=parents, node_depth_checked=True)


def with_depth_attached_canes(
    found: GraphConnections,
    prepared: PreparedInstances,
    depth_m: NDArray[np.floating] | None,
    settings: PerceptionSettings,
) -> GraphConnections:
    """`found` with downward canes attached where depth confirms their contact.

    Canes Algorithm 1 left with `contact_not_at_bottom` (`depth_attachment`); unchanged
    without a depth image or with the step disabled.

    Raises:
        InvalidInputError: `depth_m` is not an image of the segmentation's size.

    """
    if depth_m is None or not settings.depth_attachment.enabled:
        return found
    _check_depth_size(depth_m, prepared)
    attempts, passes, notes = dict(found.canes), dict(found.cane_pass), list(found.notes)
    cordons = list(prepared.cordons)
    for cane in prepared.canes:
        if attempts[cane.id].outcome is not Outcome.CONTACT_NOT_AT_BOTTOM:
            continue
        contact = depth_contact(
            cane, cordons, depth_m, settings.connections, settings.depth_attachment
        )
        if contact is None:
            continue
        attempts[cane.id] = ConnectionAttempt(
            Outcome.CONNECTED, contact.parent_id, contact.attach_xy, contact.iteration
        )
        passes[cane.id] = EdgeKind.CORDON_CANE
        notes.append(contact.issue(cane.id))
    return replace(found, canes=attempts, cane_pass=passes, notes=tuple(notes))


def with_depth_steps(
    found: GraphConnections,
    prepared: PreparedInstances,
    depth_m: NDArray[np.floating] | None,
    settings: PerceptionSettings,
) -> GraphConnections:
    """Both depth steps on what Algorithm 1 found: downward canes attached, nodes checked."""
    attached = with_depth_attached_canes(found, prepared, depth_m, settings)
    return with_depth_checked_nodes(attached, prepared, depth_m, settings)


def _check_depth_size(depth_m: NDArray[np.floating], prepared: PreparedInstances) -> None:
    width, height = prepared.image_size_wh
    if depth_m.shape != (height, width):
        raise InvalidInputError(
            f"the depth image is {depth_m.shape[1]}x{depth_m.shape[0]} px but the "
            f"segmentation is {width}x{height} px"
        )


def assemble_graph(prepared: PreparedInstances, found: GraphConnections) -> PlantGraph:
    """Build the tree from the connections: depths, distances, children sorted by distance."""
    issues = list(prepared.issues) + list(found.notes)
    parents: dict[int, int | None] = {c.id: None for c in prepared.cordons}
    for cane in prepared.canes:
        parents[cane.id] = found.canes[cane.id].parent_id
    for node in prepared.nodes:
        parents[node.id] = found.node_parents[node.id]
    base = {
        cane.id: _cane_base(found.canes[cane.id], found.geometry[cane.id])
        for cane in prepared.canes
    }
    categories = {inst.id: inst.category for inst in prepared.all}

    def origin(item_id: int) -> tuple[float, float]:
        return base.get(item_id, found.geometry[item_id].center_xy)

    def anchor(item_id: int) -> tuple[float, float]:
        return base.get(item_id, found.geometry[item_id].center_xy)

    depth: dict[int, int | None] = {c.id: 0 for c in prepared.cordons}

    def depth_of(item_id: int) -> int | None:
        if item_id not in depth:
            parent = parents[item_id]
            parent_depth = None if parent is None else depth_of(parent)
            depth[item_id] = None if parent_depth is None else parent_depth + 1
        return depth[item_id]

    distance: dict[int, float | None] = {}
    children: dict[int, list[int]] = {inst.id: [] for inst in prepared.all}
    for item_id, parent in parents.items():
        if parent is None:
            distance[item_id] = None
            continue
        p, q = origin(parent), anchor(item_id)
        distance[item_id] = math.hypot(q[0] - p[0], q[1] - p[1])
        children[parent].append(item_id)
    for kids in children.values():
        kids.sort(key=lambda i: (distance[i], i))

    edges = [
        PlantEdge(parent, child, _edge_kind(categories[child], found.cane_pass.get(child)))
        for parent, kids in children.items()
        for child in kids
    ]
    unconnected_canes = tuple(c.id for c in prepared.canes if not found.canes[c.id].connected)
    unconnected_nodes = tuple(n.id for n in prepared.nodes if found.node_parents[n.id] is None)
    issues += [_unconnected_cane_issue(i, found.canes[i]) for i in unconnected_canes]
    where = "at its depth" if found.node_depth_checked else "mask"
    issues += [
        Issue(IssueCode.NODE_UNCONNECTED, i, f"node {i}: its box overlaps no cane {where}")
        for i in unconnected_nodes
    ]
    items = tuple(
        _make_item(
            inst,
            found.geometry[inst.id],
            base=base.get(inst.id),
            parent=parents[inst.id],
            depth=depth_of(inst.id),
            distance=distance[inst.id],
            children=tuple(children[inst.id]),
            connection=found.canes.get(inst.id),
        )
        for inst in prepared.all
    )
    return PlantGraph(
        image_size_wh=prepared.image_size_wh,
        items=items,
        edges=tuple(edges),
        unconnected_cane_ids=unconnected_canes,
        unconnected_node_ids=unconnected_nodes,
        issues=tuple(issues),
    )


def _cane_base(attempt: ConnectionAttempt, geometry: MaskGeometry) -> tuple[float, float]:
    return attempt.attach_xy if attempt.attach_xy is not None else geometry.bottom_xy


def _edge_kind(child: Category, cane_pass: EdgeKind | None) -> EdgeKind:
    if child is Category.NODE:
        return EdgeKind.CANE_NODE
    return cane_pass if cane_pass is not None else EdgeKind.CANE_CANE


def _unconnected_cane_issue(cane_id: int, attempt: ConnectionAttempt) -> Issue:
    if attempt.outcome is Outcome.CONTACT_NOT_AT_BOTTOM:
        why = "it touches the plant but never at its bottom (a cane growing downwards?)"
    else:
        why = "no cordon or connected cane lies within reach of its dilated mask"
    return Issue(IssueCode.CANE_UNCONNECTED, cane_id, f"cane {cane_id}: unconnected: {why}")


def _make_item(
    inst: Instance,
    geometry: MaskGeometry,
    *,
    base: tuple[float, float] | None,
    parent: int | None,
    depth: int | None,
    distance: float | None,
    children: tuple[int, ...],
    connection: ConnectionAttempt | None,
) -> PlantItem:
    return PlantItem(
        id=inst.id,
        category=inst.category,
        bbox_xywh=inst.bbox_xywh,
        score=inst.score,
        mask=inst.mask,
        class_colour_rgb=CLASS_COLOURS_RGB[inst.category],
        item_colour_rgb=item_colour_rgb(inst.id),
        center_xy=geometry.center_xy,
        thickness_px=geometry.thickness_px,
        area_px=geometry.area_px,
        base_xy=base,
        parent_id=parent,
        depth=depth,
        distance_from_parent_px=distance,
        children_ids=children,
        connection=connection,
    )


# --- the fast builder -------------------------------------------------------------------------


class _LabelCanvas:
    """A full-frame label image of one group: pixel = 1 + the item's position in `members`.

    Positions follow ascending id, and where masks overlap the larger label stays, which is
    what painting the group in id order gives; so members can be added in any order, round by
    round, without repainting.
    """

    def __init__(self, width: int, height: int, members: Sequence[Instance]) -> None:
        self.members = tuple(members)
        dtype = np.uint8 if len(self.members) < 255 else np.int32
        self.labels: NDArray[np.integer[Any]] = np.zeros((height, width), dtype=dtype)
        self._label_of = {inst.id: index + 1 for index, inst in enumerate(self.members)}

    def add(self, inst: Instance) -> None:
        """Paint one member."""
        label = self._label_of[inst.id]
        m = inst.mask
        window = self.labels[m.y0 : m.y1, m.x0 : m.x1]
        np.putmask(window, m.array & (window < label), label)

    def member(self, label: int) -> Instance:
        """Return the member painted with `label`."""
        return self.members[label - 1]


class _Connector:
    """Algorithm 1 for one mask against a painted group, inside a window around the mask."""

    def __init__(self, width: int, height: int, params: ConnectionSettings) -> None:
        self.width, self.height = width, height
        self.params = params
        self.kernel = np.ones((params.dilation_px, params.dilation_px), dtype=np.uint8)
        self.pad = (params.max_iter - 1) * (params.dilation_px // 2)

    def connect(self, mask: CroppedMask, canvas: _LabelCanvas) -> ConnectionAttempt:
        """Try to connect `mask` (tight, inside the image) to an item painted on `canvas`.

        "The lowest correspondence" of the paper is read as the group item whose overlap with
        the (dilated) mask reaches lowest in the image (largest y), since canes grow upwards
        from their parent; ties go to the item painted first (smallest id).
        """
        wx0, wy0 = max(mask.x0 - self.pad, 0), max(mask.y0 - self.pad, 0)
        wx1, wy1 = min(mask.x1 + self.pad, self.width), min(mask.y1 + self.pad, self.height)
        labels = canvas.labels[wy0:wy1, wx0:wx1]
        # Overlaps can only lie where group A has pixels: work inside their box.
        rx0, ry0, rw, rh = cv2.boundingRect((labels != 0).view(np.uint8))
        if rw == 0:
            return ConnectionAttempt(Outcome.NO_CONTACT)
        sub_labels = labels[ry0 : ry0 + rh, rx0 : rx0 + rw]
        in_group = (sub_labels != 0).view(np.uint8)
        grown = np.zeros(labels.shape, dtype=np.uint8)
        grown[mask.y0 - wy0 : mask.y1 - wy0, mask.x0 - wx0 : mask.x1 - wx0] = mask.array
        touched = False
        for iteration in range(self.params.max_iter):
            if iteration:
                grown = np.asarray(cv2.dilate(grown, self.kernel), dtype=np.uint8)
            hit = cv2.bitwise_and(grown[ry0 : ry0 + rh, rx0 : rx0 + rw], in_group)
            _, hy, hw, hh = cv2.boundingRect(hit)
            if hw == 0:
                continue
            touched = True
            lowest_row = hy + hh - 1
            label = int(sub_labels[lowest_row][hit[lowest_row] != 0].min())
            chosen = np.asarray(
                cv2.bitwise_and(hit, (sub_labels == label).view(np.uint8)), dtype=np.uint8
            )
            count, sum_x, sum_y = pixel_sums(chosen, x0=wx0 + rx0, y0=wy0 + ry0)
            if bottom_slot_accepts(sum_y, count, mask.y0, mask.height, self.params.n):
                return ConnectionAttempt(
                    Outcome.CONNECTED,
                    parent_id=canvas.member(label).id,
                    attach_xy=(sum_x / count, sum_y / count),
                    iteration=iteration,
                )
        return ConnectionAttempt(Outcome.CONTACT_NOT_AT_BOTTOM if touched else Outcome.NO_CONTACT)


def build_plant_graph(
    segmentation: Segmentation,
    settings: PerceptionSettings | None = None,
    *,
    depth_m: NDArray[np.floating] | None = None,
) -> PlantGraph:
    """Build the plant graph from a segmentation (the fast implementation).

    Steps: input checks; cordon -> cane connections (Algorithm 1, A = cordons, B = canes);
    cane -> cane rounds (A = canes connected so far, B = the rest) until a round connects
    nothing; each node to the cane with the largest overlap with the node's box. With
    `depth_m` (the capture's depth image [m]), downward canes are attached where depth confirms
    their contact with the cordon, and nodes go only to canes at their depth.
    """
    settings = settings or PerceptionSettings()
    prepared = prepare_instances(segmentation, settings)
    found = find_connections(prepared, settings.connections)
    return assemble_graph(prepared, with_depth_steps(found, prepared, depth_m, settings))


def find_connections(prepared: PreparedInstances, params: ConnectionSettings) -> GraphConnections:
    """All connections and shape measures of the prepared instances, on cropped masks."""
    width, height = prepared.image_size_wh
    connector = _Connector(width, height, params)
    cordons = _LabelCanvas(width, height, prepared.cordons)
    for cordon in prepared.cordons:
        cordons.add(cordon)
    attempts = {c.id: connector.connect(c.mask, cordons) for c in prepared.canes}
    cane_pass = {i: EdgeKind.CORDON_CANE for i, a in attempts.items() if a.connected}
    canes = _LabelCanvas(width, height, prepared.canes)
    newly = [c for c in prepared.canes if attempts[c.id].connected]
    remaining = [c for c in prepared.canes if not attempts[c.id].connected]
    # Cane -> cane rounds: A = canes connected so far (painted), B = the others.
    while newly and remaining:
        for cane in newly:
            canes.add(cane)
        for cane in remaining:
            attempts[cane.id] = attempts[cane.id].merged(connector.connect(cane.mask, canes))
        newly = [c for c in remaining if attempts[c.id].connected]
        cane_pass.update({c.id: EdgeKind.CANE_CANE for c in newly})
        remaining = [c for c in remaining if not attempts[c.id].connected]
    return GraphConnections(
        canes=attempts,
        cane_pass=cane_pass,
        node_parents=_node_parents(prepared),
        geometry={
            i.id: measure_mask(i.mask.array, x0=i.mask.x0, y0=i.mask.y0) for i in prepared.all
        },
    )


def _node_parents(prepared: PreparedInstances) -> dict[int, int | None]:
    """Each node's cane: the largest count of cane pixels inside the node's box (ties: lower id)."""
    width, height = prepared.image_size_wh
    canes = prepared.canes
    if not canes:
        return {node.id: None for node in prepared.nodes}
    boxes = np.array([[c.mask.x0, c.mask.y0, c.mask.x1, c.mask.y1] for c in canes], dtype=np.int64)
    parents: dict[int, int | None] = {}
    for node in prepared.nodes:
        bx0, by0, bx1, by1 = node.bbox_pixels(width, height)
        ix0, iy0 = np.maximum(boxes[:, 0], bx0), np.maximum(boxes[:, 1], by0)
        ix1, iy1 = np.minimum(boxes[:, 2], bx1), np.minimum(boxes[:, 3], by1)
        best_id, best_count = None, 0
        for j in np.flatnonzero((ix1 > ix0) & (iy1 > iy0)):
            m = canes[j].mask
            window = m.array[iy0[j] - m.y0 : iy1[j] - m.y0, ix0[j] - m.x0 : ix1[j] - m.x0]
            count = int(np.count_nonzero(window))
            if count > best_count:
                best_id, best_count = canes[j].id, count
        parents[node.id] = best_id
    return parents

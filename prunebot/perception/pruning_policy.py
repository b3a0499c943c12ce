"""Pruning policies: which potential pruning points become cuts, and why a cane gets none.

A policy is an object so that the simulator can apply the same one to its ground-truth vines.
Policies are looked up by name in `POLICIES` (the `pruning.policy` setting).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Any, ClassVar, Protocol

from prunebot.errors import InvalidInputError, NotFoundError
from prunebot.perception.cane_length import CaneLine, cane_line
from prunebot.perception.categories import Category
from prunebot.perception.plant_graph import PlantGraph, PlantItem
from prunebot.perception.pruning_points import (
    PathPointKind,
    PruningPoint,
    nearest_in_mask,
    roll_angle_rad,
)
from prunebot.perception.settings import GuyotSettings, PruningSettings


class PointReason(StrEnum):
    """Why a potential pruning point was (not) selected."""

    ABOVE_KEPT_NODES = "above_kept_nodes"  # selected: just above the last kept node
    BELOW_KEPT_NODES = "below_kept_nodes"  # would remove buds that are kept
    BEYOND_CUT = "beyond_cut"  # farther up: removed with the selected cut
    CANE_UNCONNECTED = "cane_unconnected"
    CANE_TOO_FEW_NODES = "cane_too_few_nodes"
    # Guyot pruning:
    ABOVE_KEPT_SHOOT = "above_kept_shoot"  # selected: last year's wood cut above its kept shoot
    NOMINAL_INTERNODE = "nominal_internode"  # selected: placed from the nominal internode
    BASE_CUT = "base_cut"  # selected: a shoot or old branch removed at its base
    BELOW_CUT = "below_cut"  # below the cane's cut: kept
    REMOVED_WITH_PARENT = "removed_with_parent"  # its cane goes with a cut lower down
    KEPT_WHOLE = "kept_whole"  # the cane is kept uncut
    NOT_ON_HEAD = "not_on_head"  # the cane is not part of the head the policy renews


class CaneReason(StrEnum):
    """Why a cane got a cut or none."""

    CUT_SELECTED = "cut_selected"
    UNCONNECTED = "unconnected"  # not attached to the plant: its base is a guess
    TOO_FEW_NODES = "too_few_nodes"  # fewer nodes than the policy keeps
    NOTHING_ABOVE_KEPT_NODES = "nothing_above_kept_nodes"  # already as short as the policy wants
    # Guyot pruning:
    KEPT_AS_CANE = "kept_as_cane"  # next year's cane, cut above its kept nodes
    KEPT_AS_SPUR = "kept_as_spur"  # the renewal spur, cut above its kept nodes
    KEPT_WHOLE_AS_CANE = "kept_whole_as_cane"  # next year's cane, too short (or no count) to cut
    KEPT_WHOLE_AS_SPUR = "kept_whole_as_spur"  # the renewal spur, too short (or no count) to cut
    CUT_ABOVE_KEPT_SHOOT = "cut_above_kept_shoot"  # last year's wood, cut above a kept shoot
    NOTHING_ABOVE_KEPT_SHOOT = "nothing_above_kept_shoot"  # last year's wood ending at it
    REMOVED_AT_BASE = "removed_at_base"
    REMOVED_WITH_PARENT = "removed_with_parent"  # goes with a cut lower on the plant
    NOT_ON_HEAD = "not_on_head"  # deeper than the shoots and not on a kept shoot


@dataclass(frozen=True)
class CaneDecision:
    """The policy's verdict on one cane."""

    cane_id: int
    selected_point_id: int | None
    reason: CaneReason
    node_count: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "cane_id": self.cane_id,
            "selected_point_id": self.selected_point_id,
            "reason": self.reason.value,
            "node_count": self.node_count,
        }


@dataclass(frozen=True)
class PruningSelection:
    """The points with `selected` and `reason` filled in, and one decision per cane."""

    points: tuple[PruningPoint, ...]
    canes: tuple[CaneDecision, ...]

    @property
    def selected(self) -> tuple[PruningPoint, ...]:
        """The cuts."""
        return tuple(p for p in self.points if p.selected)


class PruningPolicy(Protocol):
    """Chooses the cuts among the potential pruning points of a graph."""

    name: ClassVar[str]

    def select(self, graph: PlantGraph, points: tuple[PruningPoint, ...]) -> PruningSelection:
        """Mark the selected points and say why each cane got a cut or none."""
        ...


@dataclass(frozen=True)
class SpurPruningPolicy:
    """Spur pruning: keep `nodes_to_keep` nodes on each cane and cut just above the last one.

    The cut is the potential pruning point whose lower end (`between[0]`) is the
    `nodes_to_keep`-th node from the base, i.e. the midpoint of the internode above it.
    """

    name: ClassVar[str] = "spur"
    nodes_to_keep: int = 2

    def __post_init__(self) -> None:
        if isinstance(self.nodes_to_keep, bool) or self.nodes_to_keep < 1:
            raise InvalidInputError(f"nodes_to_keep must be >= 1, got {self.nodes_to_keep!r}")

    def select(self, graph: PlantGraph, points: tuple[PruningPoint, ...]) -> PruningSelection:
        """Mark the cut of each cane (see the class docstring)."""
        by_cane: dict[int, list[PruningPoint]] = {}
        for point in points:
            by_cane.setdefault(point.cane_id, []).append(point)
        decided: dict[int, PruningPoint] = {}
        decisions = []
        for cane in graph.of_category(Category.CANE):
            cane_points = sorted(by_cane.get(cane.id, []), key=lambda p: p.index_along_cane)
            marked, decision = self._decide(graph, cane.id, cane_points)
            decided.update({p.id: p for p in marked})
            decisions.append(decision)
        return PruningSelection(tuple(decided.get(p.id, p) for p in points), tuple(decisions))

    def _decide(
        self, graph: PlantGraph, cane_id: int, points: list[PruningPoint]
    ) -> tuple[list[PruningPoint], CaneDecision]:
        nodes = [c for c in graph.children(cane_id) if c.category is Category.NODE]
        if cane_id in graph.unconnected_cane_ids:
            marked = [replace(p, reason=PointReason.CANE_UNCONNECTED.value) for p in points]
            return marked, CaneDecision(cane_id, None, CaneReason.UNCONNECTED, len(nodes))
        if len(nodes) < self.nodes_to_keep:
            marked = [replace(p, reason=PointReason.CANE_TOO_FEW_NODES.value) for p in points]
            return marked, CaneDecision(cane_id, None, CaneReason.TOO_FEW_NODES, len(nodes))
        last_kept = nodes[self.nodes_to_keep - 1].id
        cut = next(
            (
                p
                for p in points
                if p.between[0].kind is PathPointKind.NODE and p.between[0].item_id == last_kept
            ),
            None,
        )
        if cut is None:
            marked = [replace(p, reason=PointReason.BELOW_KEPT_NODES.value) for p in points]
            decision = CaneDecision(cane_id, None, CaneReason.NOTHING_ABOVE_KEPT_NODES, len(nodes))
            return marked, decision
        marked = [self._mark(p, cut) for p in points]
        return marked, CaneDecision(cane_id, cut.id, CaneReason.CUT_SELECTED, len(nodes))

    @staticmethod
    def _mark(point: PruningPoint, cut: PruningPoint) -> PruningPoint:
        if point.id == cut.id:
            return replace(point, selected=True, reason=PointReason.ABOVE_KEPT_NODES.value)
        below = point.index_along_cane < cut.index_along_cane
        reason = PointReason.BELOW_KEPT_NODES if below else PointReason.BEYOND_CUT
        return replace(point, reason=reason.value)

    @classmethod
    def from_settings(cls, settings: PruningSettings) -> SpurPruningPolicy:
        """Build the policy from the `pruning` settings."""
        return cls(nodes_to_keep=settings.nodes_to_keep)


@dataclass(frozen=True)
class GuyotPruningPolicy:
    """Guyot (cane) pruning of a vine's head: keep one shoot as next year's cane, one as a spur.

    The shoots are the canes at depth `shoot_depth` (cordon 0; in a Guyot head they grow on
    last year's spur and cane, depth 1). Their distance from the head is the length along the
    plant from the wood at depth 1 (the sum of `distance_from_parent_px` of the shoot and of its
    ancestors deeper than 1; for shoots at depth 1, their distance from the cordon's centre).

    1. The spur is the shoot nearest the head (ties: the smaller id): a low renewal spur keeps
       the head from climbing. It keeps `spur_nodes` nodes.
    2. The cane is, among the other shoots, the one nearest the head among those whose
       thickness is within `thickness_tolerance` of the thickest. It keeps `cane_nodes` nodes.
    3. A kept shoot is cut just above its last kept node (the potential pruning point whose
       lower end is that node). With fewer detected nodes, `without_nodes` decides: the cut is
       placed (nodes + 1/2) `nominal_internode_px` along it (no cut if it is shorter), or it is
       left uncut. Canes growing on a kept shoot below its cut are removed at their base.
    4. Last year's wood (depth 1 to `shoot_depth` - 1) that carries a kept shoot is cut just
       above the farthest kept shoot's base; wood that carries none is removed at its base.
       Other shoots are removed at their base, unless a cut lower down removes them already.

    Cuts not at a potential pruning point (base cuts, cuts placed from the nominal internode)
    are added after the potential points; `between` holds the path points around them (both the
    last path point when the cut lies beyond it).
    """

    name: ClassVar[str] = "guyot"
    settings: GuyotSettings = field(default_factory=GuyotSettings)

    @classmethod
    def from_settings(cls, settings: PruningSettings) -> GuyotPruningPolicy:
        """Build the policy from the `pruning` settings."""
        return cls(settings=settings.guyot)

    def select(self, graph: PlantGraph, points: tuple[PruningPoint, ...]) -> PruningSelection:
        """Choose the cuts (see the class docstring)."""
        return _GuyotRun(graph, points, self.settings).run()


class _GuyotRun:
    """One application of the Guyot rules to a graph."""

    def __init__(
        self, graph: PlantGraph, points: tuple[PruningPoint, ...], settings: GuyotSettings
    ) -> None:
        self.graph, self.settings = graph, settings
        self.points = list(points)
        self.by_cane: dict[int, list[int]] = {}
        for index, point in enumerate(points):
            self.by_cane.setdefault(point.cane_id, []).append(index)
        self.decisions: dict[int, CaneDecision] = {}
        self.canes = graph.of_category(Category.CANE)

    def run(self) -> PruningSelection:
        shoots = [c for c in self.canes if c.depth == self.settings.shoot_depth]
        spur, cane = self._choose(shoots)
        kept = {k.id: role for k, role in ((spur, "spur"), (cane, "cane")) if k is not None}
        for item in sorted(self.canes, key=lambda c: (c.depth is None, c.depth or 0, c.id)):
            if item.id not in self.decisions:
                self._decide(item, kept)
        ordered = tuple(self.decisions[c.id] for c in self.canes)
        return PruningSelection(tuple(self.points), ordered)

    def _choose(self, shoots: list[PlantItem]) -> tuple[PlantItem | None, PlantItem | None]:
        if not shoots:
            return None, None
        distance = {s.id: self._head_distance(s) for s in shoots}
        spur = min(shoots, key=lambda s: (distance[s.id], s.id))
        rest = [s for s in shoots if s.id != spur.id]
        if not rest:
            return spur, None
        thickest = max(s.thickness_px for s in rest)
        floor = (1.0 - self.settings.thickness_tolerance) * thickest
        cane = min(
            (s for s in rest if s.thickness_px >= floor), key=lambda s: (distance[s.id], s.id)
        )
        return spur, cane

    def _head_distance(self, shoot: PlantItem) -> float:
        if shoot.depth == 1:
            return shoot.distance_from_parent_px or 0.0
        total, item = 0.0, shoot
        while item.depth is not None and item.depth >= 2 and item.parent_id is not None:
            total += item.distance_from_parent_px or 0.0
            item = self.graph.item(item.parent_id)
        return total

    def _decide(self, item: PlantItem, kept: dict[int, str]) -> None:
        depth = item.depth
        if depth is None:
            self._set(item, None, CaneReason.UNCONNECTED, PointReason.CANE_UNCONNECTED)
        elif item.id in kept:
            self._keep(item, kept[item.id])
        elif depth < self.settings.shoot_depth:
            self._renew_old_wood(item, kept)
        elif depth == self.settings.shoot_depth or item.parent_id in kept:
            self._remove_at_base(item)
        else:
            self._set(item, None, CaneReason.NOT_ON_HEAD, PointReason.NOT_ON_HEAD)

    def _keep(self, item: PlantItem, role: str) -> None:
        keep = self.settings.cane_nodes if role == "cane" else self.settings.spur_nodes
        done, whole = (
            (CaneReason.KEPT_AS_CANE, CaneReason.KEPT_WHOLE_AS_CANE)
            if role == "cane"
            else (CaneReason.KEPT_AS_SPUR, CaneReason.KEPT_WHOLE_AS_SPUR)
        )
        nodes = [c for c in self.graph.children(item.id) if c.category is Category.NODE]
        line = cane_line(self.graph, item)
        cut_at: float | None = None
        cut_index: int | None = None
        if len(nodes) >= keep:
            last = nodes[keep - 1].id
            cut_index = next(
                (
                    i
                    for i in self.by_cane.get(item.id, [])
                    if self.points[i].between[0].kind is PathPointKind.NODE
                    and self.points[i].between[0].item_id == last
                ),
                None,
            )
            if cut_index is not None:
                cut_at = line.interval_midpoint_px(self.points[cut_index].index_along_cane)
                self.points[cut_index] = replace(
                    self.points[cut_index], selected=True, reason=PointReason.ABOVE_KEPT_NODES.value
                )
        elif self.settings.without_nodes == "nominal_internode":
            wanted = (keep + 0.5) * self.settings.nominal_internode_px
            if wanted < line.length_px:
                cut_index = self._add_point(item, line, wanted, PointReason.NOMINAL_INTERNODE)
                cut_at = wanted
        if cut_at is None or cut_index is None:
            self._set(item, None, whole, PointReason.KEPT_WHOLE)
        else:
            self._mark_around(item, line, cut_at, cut_index)
            self.decisions[item.id] = CaneDecision(
                item.id, self.points[cut_index].id, done, len(nodes)
            )
        self._children_of_kept(item, line, cut_at)

    def _children_of_kept(self, item: PlantItem, line: CaneLine, cut_at: float | None) -> None:
        """Canes on a kept shoot: removed at their base below its cut, with it above."""
        position = {p.item_id: line.cumulative_px[i] for i, p in enumerate(line.path)}
        for child in self.graph.children(item.id):
            if child.category is not Category.CANE:
                continue
            if cut_at is not None and position.get(child.id, 0.0) > cut_at:
                self._remove_with_parent(child)
            else:
                self._remove_at_base(child)

    def _renew_old_wood(self, item: PlantItem, kept: dict[int, str]) -> None:
        kept_below = [
            c for c in self.graph.children(item.id) if c.id in kept or self._holds(c, kept)
        ]
        if not kept_below:
            self._remove_at_base(item)
            return
        line = cane_line(self.graph, item)
        position = {p.item_id: (i, line.cumulative_px[i]) for i, p in enumerate(line.path)}
        top_index = max(position[c.id][0] for c in kept_below)
        cut_index = next(
            (
                i
                for i in self.by_cane.get(item.id, [])
                if self.points[i].index_along_cane == top_index
            ),
            None,
        )
        nodes = sum(1 for c in self.graph.children(item.id) if c.category is Category.NODE)
        if cut_index is None:
            self._set(item, None, CaneReason.NOTHING_ABOVE_KEPT_SHOOT, PointReason.BELOW_CUT)
            cut_at = math.inf
        else:
            self.points[cut_index] = replace(
                self.points[cut_index], selected=True, reason=PointReason.ABOVE_KEPT_SHOOT.value
            )
            cut_at = line.interval_midpoint_px(top_index)
            self._mark_around(item, line, cut_at, cut_index)
            self.decisions[item.id] = CaneDecision(
                item.id, self.points[cut_index].id, CaneReason.CUT_ABOVE_KEPT_SHOOT, nodes
            )
        for child in self.graph.children(item.id):
            if child.category is Category.CANE and position[child.id][1] > cut_at:
                self._remove_with_parent(child)

    def _holds(self, item: PlantItem, kept: dict[int, str]) -> bool:
        return any(
            c.id in kept or self._holds(c, kept)
            for c in self.graph.children(item.id)
            if c.category is Category.CANE
        )

    def _remove_at_base(self, item: PlantItem) -> None:
        if item.id in self.decisions:
            return
        line = cane_line(self.graph, item)
        if not line.path:
            self._set(item, None, CaneReason.UNCONNECTED, PointReason.CANE_UNCONNECTED)
            return
        at = min(self.settings.base_cut_offset_px, line.length_px / 2.0)
        cut_index = self._add_point(item, line, at, PointReason.BASE_CUT)
        self._mark_around(item, line, at, cut_index)
        nodes = sum(1 for c in self.graph.children(item.id) if c.category is Category.NODE)
        self.decisions[item.id] = CaneDecision(
            item.id, self.points[cut_index].id, CaneReason.REMOVED_AT_BASE, nodes
        )
        for child in self.graph.children(item.id):
            if child.category is Category.CANE:
                self._remove_with_parent(child)

    def _remove_with_parent(self, item: PlantItem) -> None:
        if item.id in self.decisions:
            return
        self._set(item, None, CaneReason.REMOVED_WITH_PARENT, PointReason.REMOVED_WITH_PARENT)
        for child in self.graph.children(item.id):
            if child.category is Category.CANE:
                self._remove_with_parent(child)

    def _set(
        self, item: PlantItem, point_id: int | None, cane: CaneReason, point: PointReason
    ) -> None:
        for i in self.by_cane.get(item.id, []):
            if not self.points[i].selected:
                self.points[i] = replace(self.points[i], reason=point.value)
        nodes = sum(1 for c in self.graph.children(item.id) if c.category is Category.NODE)
        self.decisions[item.id] = CaneDecision(item.id, point_id, cane, nodes)

    def _mark_around(self, item: PlantItem, line: CaneLine, cut_at: float, cut_index: int) -> None:
        """Points of the cane other than its cut: below it (kept) or beyond it (removed)."""
        for i in self.by_cane.get(item.id, []):
            if i == cut_index:
                continue
            point = self.points[i]
            below = line.interval_midpoint_px(point.index_along_cane) < cut_at
            reason = PointReason.BELOW_CUT if below else PointReason.BEYOND_CUT
            self.points[i] = replace(point, reason=reason.value)

    def _add_point(
        self, item: PlantItem, line: CaneLine, distance_px: float, reason: PointReason
    ) -> int:
        """Add a selected cut `distance_px` along the cane; return its index in the points."""
        xy, index, (a, b) = line.at(distance_px)
        inside, moved = nearest_in_mask(item.mask, xy)
        upper = line.path[index + 1] if index + 1 < len(line.path) else line.path[index]
        point = PruningPoint(
            id=len(self.points),
            cane_id=item.id,
            xy=inside,
            roll_rad=roll_angle_rad(a, b),
            between=(line.path[index], upper),
            midpoint_xy=xy,
            moved_into_mask=moved,
            index_along_cane=index,
            selected=True,
            reason=reason.value,
        )
        self.points.append(point)
        self.by_cane.setdefault(item.id, []).append(len(self.points) - 1)
        return len(self.points) - 1


PolicyClass = type[SpurPruningPolicy] | type[GuyotPruningPolicy]

#: Policy name (the `pruning.policy` setting) -> class.
POLICIES: dict[str, PolicyClass] = {
    SpurPruningPolicy.name: SpurPruningPolicy,
    GuyotPruningPolicy.name: GuyotPruningPolicy,
}


def policy_from_settings(settings: PruningSettings) -> PruningPolicy:
    """Build the policy the settings name."""
    try:
        cls = POLICIES[settings.policy]
    except KeyError:
        raise NotFoundError("pruning policy", settings.policy, POLICIES) from None
    return cls.from_settings(settings)

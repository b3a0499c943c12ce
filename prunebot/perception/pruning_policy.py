"""Pruning policies: which potential pruning points become cuts, and why a cane gets none.

A policy is an object so that the simulator can apply the same one to its ground-truth vines.
Policies are looked up by name in `POLICIES` (the `pruning.policy` setting).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from enum import StrEnum
from typing import Any, ClassVar, Protocol

from prunebot.errors import InvalidInputError, NotFoundError
from prunebot.perception.categories import Category
from prunebot.perception.plant_graph import PlantGraph
from prunebot.perception.pruning_points import PathPointKind, PruningPoint
from prunebot.perception.settings import PruningSettings


class PointReason(StrEnum):
    """Why a potential pruning point was (not) selected."""

    ABOVE_KEPT_NODES = "above_kept_nodes"  # selected: just above the last kept node
    BELOW_KEPT_NODES = "below_kept_nodes"  # would remove buds that are kept
    BEYOND_CUT = "beyond_cut"  # farther up: removed with the selected cut
    CANE_UNCONNECTED = "cane_unconnected"
    CANE_TOO_FEW_NODES = "cane_too_few_nodes"


class CaneReason(StrEnum):
    """Why a cane got a cut or none."""

    CUT_SELECTED = "cut_selected"
    UNCONNECTED = "unconnected"  # not attached to the plant: its base is a guess
    TOO_FEW_NODES = "too_few_nodes"  # fewer nodes than the policy keeps
    NOTHING_ABOVE_KEPT_NODES = "nothing_above_kept_nodes"  # already as short as the policy wants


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


#: Policy name (the `pruning.policy` setting) -> class.
POLICIES: dict[str, type[SpurPruningPolicy]] = {SpurPruningPolicy.name: SpurPruningPolicy}


def policy_from_settings(settings: PruningSettings) -> PruningPolicy:
    """Build the policy the settings name."""
    try:
        cls = POLICIES[settings.policy]
    except KeyError:
        raise NotFoundError("pruning policy", settings.policy, POLICIES) from None
    return cls(nodes_to_keep=settings.nodes_to_keep)

"""Segmentation -> plant graph -> pruning points -> selected cuts, as one named result."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from prunebot.errors import NotFoundError
from prunebot.perception.cane_joining import CaneJoin, apply_joins, find_joins
from prunebot.perception.plant_graph import PlantGraph, build_plant_graph
from prunebot.perception.plant_graph_literal import (
    build_plant_graph_literal,
    find_pruning_points_literal,
)
from prunebot.perception.pruning_points import PruningPoint, find_pruning_points
from prunebot.perception.pruning_policy import PruningSelection, policy_from_settings
from prunebot.perception.segmentation import Segmentation
from prunebot.perception.settings import PerceptionSettings

SCHEMA = "prunebot.perception.points/1"


class GraphBuilder(Protocol):
    """Builds the plant graph of a segmentation (with the capture's depth [m] when given)."""

    def __call__(
        self,
        segmentation: Segmentation,
        settings: PerceptionSettings | None = None,
        *,
        depth_m: NDArray[np.floating] | None = None,
    ) -> PlantGraph: ...


@dataclass(frozen=True)
class Implementation:
    """A way to build the graph and its potential pruning points."""

    build_graph: GraphBuilder
    find_points: Callable[[PlantGraph], tuple[PruningPoint, ...]]


def _find_points_fast(graph: PlantGraph) -> tuple[PruningPoint, ...]:
    return find_pruning_points(graph)


#: `fast` (crops, used by default) and `literal` (the paper step by step on full frames).
IMPLEMENTATIONS: dict[str, Implementation] = {
    "fast": Implementation(build_plant_graph, _find_points_fast),
    "literal": Implementation(build_plant_graph_literal, find_pruning_points_literal),
}


@dataclass(frozen=True)
class PerceptionResult:
    """The output of perception for one image.

    Attributes:
        segmentation: the input.
        graph: the plant graph.
        selection: every potential pruning point, marked selected or not with a reason, and
            one decision per cane.
        settings: the settings used.

    """

    segmentation: Segmentation
    graph: PlantGraph
    selection: PruningSelection
    settings: PerceptionSettings

    def to_dict(self, *, include_masks: bool = True) -> dict[str, Any]:
        """Return the points.json document (schema in docs/perception.md)."""
        width, height = self.segmentation.image_size_wh
        return {
            "schema": SCHEMA,
            "image": {
                "width": width,
                "height": height,
                "image_id": self.segmentation.image_id,
                "file_name": self.segmentation.file_name,
            },
            "settings": self.settings.model_dump(mode="json"),
            "graph": self.graph.to_dict(include_masks=include_masks),
            "pruning_points": [p.to_dict() for p in self.selection.points],
            "canes": [c.to_dict() for c in self.selection.canes],
        }


def perceive(
    segmentation: Segmentation,
    settings: PerceptionSettings | None = None,
    *,
    implementation: str = "fast",
    depth_m: NDArray[np.floating] | None = None,
) -> PerceptionResult:
    """Build the plant graph, find the potential pruning points and let the policy select.

    Canes an occluder split into pieces are joined again (`perception.cane_joining`). With the
    capture's depth image `depth_m` [m] (NaN: no depth), canes growing downwards are attached
    where depth confirms their contact with the cordon (`perception.depth_attachment`), each
    node goes only to a cane at its depth (`perception.node_depth`) and joined pieces must lie
    at one depth; without it, perception is 2-D alone.
    """
    settings = settings or PerceptionSettings()
    if implementation not in IMPLEMENTATIONS:
        raise NotFoundError("implementation", implementation, IMPLEMENTATIONS)
    chosen = IMPLEMENTATIONS[implementation]
    graph = chosen.build_graph(segmentation, settings, depth_m=depth_m)
    if settings.cane_joining.enabled:
        graph = _with_split_canes_joined(segmentation, graph, chosen.build_graph, settings, depth_m)
    points = chosen.find_points(graph)
    selection = policy_from_settings(settings.pruning).select(graph, points)
    return PerceptionResult(segmentation, graph, selection, settings)


def reselect(
    result: PerceptionResult, graph: PlantGraph, *, implementation: str = "fast"
) -> PerceptionResult:
    """`result` with its pruning points found again and the policy run again on `graph`.

    For a graph amended after perception (e.g. nodes other views saw joined to it).
    """
    if implementation not in IMPLEMENTATIONS:
        raise NotFoundError("implementation", implementation, IMPLEMENTATIONS)
    points = IMPLEMENTATIONS[implementation].find_points(graph)
    selection = policy_from_settings(result.settings.pruning).select(graph, points)
    return replace(result, graph=graph, selection=selection)


def _with_split_canes_joined(
    segmentation: Segmentation,
    graph: PlantGraph,
    build: GraphBuilder,
    settings: PerceptionSettings,
    depth_m: NDArray[np.floating] | None,
) -> PlantGraph:
    """The graph rebuilt with split canes joined (`cane_joining`), each join an issue."""
    joined: list[CaneJoin] = []
    for _ in range(settings.cane_joining.max_rounds):
        joins = find_joins(graph, settings.cane_joining, depth_m)
        if not joins:
            break
        segmentation = apply_joins(segmentation, joins)
        graph = build(segmentation, settings, depth_m=depth_m)
        joined += joins
    if not joined:
        return graph
    return replace(graph, issues=graph.issues + tuple(j.issue() for j in joined))

"""Nodes further views see join the capture's plant graph (`localisation.node_fusion`)."""

from __future__ import annotations

import dataclasses

import numpy as np

from prunebot.formats.scene_folder import SimScene
from prunebot.localisation.node_fusion import NodeFusionSettings, ViewGraph, fuse_view_nodes
from prunebot.localisation.observation import Observation, observe_cuts, perceive_views
from prunebot.perception.categories import Category
from prunebot.perception.issues import IssueCode
from prunebot.perception.perceive import PerceptionResult, perceive
from prunebot.perception.plant_graph import PlantGraph
from prunebot.perception.pruning_policy import CaneReason
from prunebot.perception.segmentation import Segmentation
from prunebot.sim.vine_model import VineModel
from tests.localisation.conftest import observation_of


def _without(segmentation: Segmentation, instance_id: int) -> Segmentation:
    kept = tuple(i for i in segmentation.instances if i.id != instance_id)
    return dataclasses.replace(segmentation, instances=kept)


def _kept_node(perceived: PerceptionResult) -> tuple[int, int]:
    """A cane with a selected cut and the last node it keeps (the cut's lower point)."""
    for point in perceived.selection.points:
        low = point.between[0]
        if point.selected and low.kind.value == "node":
            return point.cane_id, low.item_id
    raise AssertionError("no selected cut above a node in this capture")


def _selected_on(perceived: PerceptionResult, cane_id: int) -> list[tuple[float, float]]:
    return [p.xy for p in perceived.selection.points if p.selected and p.cane_id == cane_id]


def _as_views(observation: Observation, *names: str) -> list[ViewGraph]:
    graph = perceive(observation.segmentation, depth_m=observation.depth_m).graph
    return [ViewGraph(n, graph, observation.depth_m, observation.camera) for n in names]


def test_a_node_the_capture_missed_comes_back_from_the_views_and_the_cut_with_it(
    scene: SimScene,
) -> None:
    full = observation_of(scene)
    whole = perceive(full.segmentation, depth_m=full.depth_m)
    cane_id, node_id = _kept_node(whole)
    missed = dataclasses.replace(full, segmentation=_without(full.segmentation, node_id))
    blind = perceive(missed.segmentation, depth_m=missed.depth_m)
    assert _selected_on(blind, cane_id) != _selected_on(whole, cane_id)  # one node short

    # Two "views" that see exactly what the capture saw before the node went missing.
    views = _as_views(full, "a", "b")
    fusion = fuse_view_nodes(
        blind.graph, missed.depth_m, missed.camera, views, NodeFusionSettings()
    )
    (added,) = fusion.added  # every other node is matched to the capture's own
    assert added.cane_id == cane_id and added.views == ("a", "b")
    true_xy = np.array(whole.graph.item(node_id).center_xy)
    assert np.linalg.norm(np.array(added.xy) - true_xy) < 4.0  # [px]
    item = fusion.graph.item(added.item_id)
    assert item.category is Category.NODE and item.parent_id == cane_id
    assert added.item_id in fusion.graph.item(cane_id).children_ids
    issue = [i for i in fusion.graph.issues if i.code is IssueCode.NODE_FROM_VIEW]
    assert [i.instance_id for i in issue] == [added.item_id]

    observed = observe_cuts(missed, views=[("a", full), ("b", full)])
    assert [n.item_id for n in observed.fused_nodes] == [added.item_id]
    restored = _selected_on(observed.perception, cane_id)
    original = _selected_on(whole, cane_id)
    assert len(restored) == len(original) == 1
    assert np.linalg.norm(np.subtract(restored[0], original[0])) < 4.0
    assert {"views", "node fusion"} <= set(observed.stage_times)


def test_a_node_seen_from_fewer_views_than_required_is_not_added(scene: SimScene) -> None:
    full = observation_of(scene)
    whole = perceive(full.segmentation, depth_m=full.depth_m)
    _, node_id = _kept_node(whole)
    missed = dataclasses.replace(full, segmentation=_without(full.segmentation, node_id))
    graph = perceive(missed.segmentation, depth_m=missed.depth_m).graph
    one = _as_views(full, "a")
    assert not fuse_view_nodes(
        graph, missed.depth_m, missed.camera, one, NodeFusionSettings()
    ).added
    single = NodeFusionSettings(min_views=1)
    assert len(fuse_view_nodes(graph, missed.depth_m, missed.camera, one, single).added) == 1
    off = NodeFusionSettings(enabled=False)
    two = _as_views(full, "a", "b")
    unchanged = fuse_view_nodes(graph, missed.depth_m, missed.camera, two, off)
    assert unchanged.graph is graph and not unchanged.added


def test_nodes_the_views_add_are_true_nodes_of_the_capture_s_canes(scene: SimScene) -> None:
    capture = observation_of(scene)
    graph = perceive(capture.segmentation, depth_m=capture.depth_m).graph
    views = perceive_views([(v.name, observation_of(v)) for v in scene.views])
    fusion = fuse_view_nodes(
        graph, capture.depth_m, capture.camera, views, NodeFusionSettings(min_views=1)
    )
    vine = VineModel.from_dict(scene.vine_document, source="scene.json")
    R, t = scene.T_base_row[:3, :3], scene.T_base_row[:3, 3]
    nodes = np.array([vine.cane(n.cane_id).tube.point_at(n.s_m) for n in vine.nodes]) @ R.T + t
    for node in fusion.added:
        # The added node's point on the capture's centre line is a true node.
        p = _point_on(_cane_points(graph, node.cane_id, capture), node.arc_m)
        assert np.linalg.norm(nodes - p, axis=1).min() < 0.02, node


def _cane_points(graph: PlantGraph, cane_id: int, capture: Observation) -> np.ndarray:
    from prunebot.localisation.perceived_vine import PerceivedVineSettings, perceive_vine

    settings = PerceivedVineSettings(border_extension_m=0.0)
    lines = perceive_vine(graph, capture.depth_m, capture.camera, settings).lines
    (line,) = [line for line in lines if line.item_id == cane_id]
    return line.points_base


def _point_on(points: np.ndarray, arc_m: float) -> np.ndarray:
    arcs = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))))
    return np.array([np.interp(arc_m, arcs, points[:, k]) for k in range(3)])


def test_a_cane_the_capture_does_not_trace_gets_no_nodes(scene: SimScene) -> None:
    capture = observation_of(scene)
    graph = perceive(capture.segmentation, depth_m=capture.depth_m).graph
    holes = np.full_like(capture.depth_m, np.nan)  # no depth: no centre lines at all
    views = _as_views(capture, "a", "b")
    fusion = fuse_view_nodes(graph, holes, capture.camera, views, NodeFusionSettings())
    assert fusion.graph is graph and not fusion.added


def test_canes_and_reasons_are_unchanged_when_nothing_is_missed(scene: SimScene) -> None:
    capture = observation_of(scene)
    observed = observe_cuts(capture, views=[("a", capture), ("b", capture)])
    alone = observe_cuts(capture)
    assert not observed.fused_nodes
    assert [c.reason for c in observed.perception.selection.canes] == [
        c.reason for c in alone.perception.selection.canes
    ]
    assert any(c.reason is CaneReason.CUT_SELECTED for c in alone.perception.selection.canes)
    assert [t.id for t in observed.localisation.targets] == [
        t.id for t in alone.localisation.targets
    ]

"""Node parents checked against depth: a node goes to a cane at its own depth."""

from __future__ import annotations

import numpy as np
import pytest

from prunebot.errors import InvalidInputError
from prunebot.perception.issues import IssueCode
from prunebot.perception.perceive import perceive
from prunebot.perception.plant_graph import PlantGraph, build_plant_graph
from prunebot.perception.plant_graph_literal import build_plant_graph_literal
from prunebot.perception.segmentation import CroppedMask, Segmentation
from prunebot.perception.settings import PerceptionSettings
from tests.perception.builders import (
    CORDON,
    CROSSING_CANE,
    NODE,
    OWN_CANE,
    crossing_plant,
    inst,
    rect,
    scene,
)


def parent_of(graph: PlantGraph, item_id: int) -> int | None:
    return graph.item(item_id).parent_id


def test_the_overlap_rule_alone_gives_the_node_to_the_cane_in_front():
    segmentation, _ = crossing_plant()
    assert parent_of(build_plant_graph(segmentation), NODE) == CROSSING_CANE


def test_with_depth_the_node_goes_to_the_cane_at_its_depth():
    segmentation, depth = crossing_plant()
    graph = build_plant_graph(segmentation, depth_m=depth)
    assert parent_of(graph, NODE) == OWN_CANE
    assert NODE in graph.item(OWN_CANE).children_ids
    assert NODE not in graph.item(CROSSING_CANE).children_ids


def test_a_node_with_no_cane_at_its_depth_is_unconnected_and_reported():
    segmentation, depth = crossing_plant()
    depth[96:100, 46:62] = 0.60  # most of the node lies 10 cm behind both canes ...
    depth[96:100, 50:56] = 0.50  # ... where cane 1 shows under its box
    graph = build_plant_graph(segmentation, depth_m=depth)
    assert parent_of(graph, NODE) is None
    issues = [i for i in graph.issues if i.code is IssueCode.NODE_UNCONNECTED]
    assert [i.instance_id for i in issues] == [NODE]
    assert "at its depth" in issues[0].message


def test_the_tolerance_decides_which_canes_are_at_the_nodes_depth():
    segmentation, depth = crossing_plant()
    depth[40:160, 50:56] = 0.51  # the own cane 13 mm behind the node's surface
    tight = PerceptionSettings.model_validate({"node_depth": {"tolerance_m": 0.006}})
    loose = PerceptionSettings.model_validate({"node_depth": {"tolerance_m": 0.02}})
    assert parent_of(build_plant_graph(segmentation, tight, depth_m=depth), NODE) is None
    assert parent_of(build_plant_graph(segmentation, loose, depth_m=depth), NODE) == OWN_CANE


def test_without_valid_depth_the_axis_or_the_overlap_decides():
    segmentation, depth = crossing_plant()
    overlap = PerceptionSettings.model_validate({"node_depth": {"by": "overlap"}})
    holes = np.full_like(depth, np.nan)
    # The node's centre lies on its own cane's axis; the crossing cane fills more of its box.
    assert parent_of(build_plant_graph(segmentation, depth_m=holes), NODE) == OWN_CANE
    assert parent_of(build_plant_graph(segmentation, overlap, depth_m=holes), NODE) == CROSSING_CANE
    depth[96:100, 46:62] = 0.0  # the node has no valid depth
    assert parent_of(build_plant_graph(segmentation, overlap, depth_m=depth), NODE) == CROSSING_CANE


def _spur_siblings() -> tuple[Segmentation, np.ndarray]:
    """Two canes side by side at one depth; node 12 swells on the left one (cols 50-55).

    The node's mask (cols 44-61, rows 96-103) covers its own cane but for the top two rows,
    while the right cane (cols 58-63) shows 32 pixels in the node's box against 12.
    """
    own = np.ones((120, 6), dtype=bool)
    own[98 - 40 : 104 - 40] = False
    segmentation = scene(
        inst(0, "cordon", CORDON),
        inst(OWN_CANE, "cane", CroppedMask(50, 40, own)),
        inst(CROSSING_CANE, "cane", rect(58, 40, 64, 160)),
        inst(NODE, "node", rect(44, 96, 62, 104)),
    )
    depth = np.full((200, 200), 2.0)
    depth[40:160, 50:64] = 0.50
    depth[96:104, 44:62] = 0.497
    return segmentation, depth


def test_a_node_goes_to_the_cane_whose_axis_it_sits_on_not_the_sibling_beside_it():
    segmentation, depth = _spur_siblings()
    overlap = PerceptionSettings.model_validate({"node_depth": {"by": "overlap"}})
    assert parent_of(build_plant_graph(segmentation, depth_m=depth), NODE) == OWN_CANE
    assert parent_of(build_plant_graph(segmentation, overlap, depth_m=depth), NODE) == CROSSING_CANE
    literal = build_plant_graph_literal(segmentation, depth_m=depth)
    assert parent_of(literal, NODE) == OWN_CANE


def test_disabled_check_ignores_the_depth_image():
    segmentation, depth = crossing_plant()
    off = PerceptionSettings.model_validate({"node_depth": {"enabled": False}})
    assert parent_of(build_plant_graph(segmentation, off, depth_m=depth), NODE) == CROSSING_CANE


def test_a_depth_image_of_another_size_is_refused():
    segmentation, _ = crossing_plant()
    with pytest.raises(InvalidInputError, match="depth image is 100x50 px"):
        build_plant_graph(segmentation, depth_m=np.ones((50, 100)))


def test_the_literal_implementation_checks_depth_the_same_way():
    segmentation, depth = crossing_plant()
    fast = build_plant_graph(segmentation, depth_m=depth)
    literal = build_plant_graph_literal(segmentation, depth_m=depth)
    assert fast.to_dict(include_masks=False) == literal.to_dict(include_masks=False)


def test_perceive_counts_the_nodes_of_the_cane_at_their_depth():
    segmentation, depth = crossing_plant()
    with_depth = perceive(segmentation, depth_m=depth)
    assert NODE in with_depth.graph.item(OWN_CANE).children_ids
    assert NODE in perceive(segmentation).graph.item(CROSSING_CANE).children_ids

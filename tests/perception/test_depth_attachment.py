"""Canes growing downwards, attached to the cordon where depth shows the contact."""

from __future__ import annotations

from prunebot.perception.issues import IssueCode
from prunebot.perception.perceive import perceive
from prunebot.perception.plant_graph import Outcome, build_plant_graph
from prunebot.perception.plant_graph_literal import build_plant_graph_literal
from prunebot.perception.settings import PerceptionSettings
from tests.perception.builders import DOWNWARD_CANE, downward_cane_depth, downward_cane_plant


def test_without_depth_a_downward_cane_stays_unconnected():
    graph = build_plant_graph(downward_cane_plant())
    cane = graph.item(DOWNWARD_CANE)
    assert cane.parent_id is None
    assert cane.connection is not None
    assert cane.connection.outcome is Outcome.CONTACT_NOT_AT_BOTTOM


def test_depth_attaches_it_at_its_contact_with_the_cordon():
    graph = build_plant_graph(downward_cane_plant(), depth_m=downward_cane_depth(0.49))
    cane = graph.item(DOWNWARD_CANE)
    assert cane.parent_id == 0
    assert cane.base_xy is not None
    assert 149 <= cane.base_xy[0] <= 156 and 148 <= cane.base_xy[1] <= 152
    (issue,) = [i for i in graph.issues if i.code is IssueCode.CANE_ATTACHED_BY_DEPTH]
    assert issue.instance_id == DOWNWARD_CANE
    assert list(cane.children_ids) == [21, 22, 23]


def test_its_nodes_are_counted_from_the_cordon():
    result = perceive(downward_cane_plant(), depth_m=downward_cane_depth(0.49))
    assert [[b.item_id for b in p.between] for p in result.selection.selected] == [[22, 23]]


def test_a_cane_passing_in_front_of_the_cordon_is_not_attached():
    graph = build_plant_graph(downward_cane_plant(), depth_m=downward_cane_depth(0.40))
    assert graph.item(DOWNWARD_CANE).parent_id is None


def test_the_tolerance_and_the_switch_are_settings():
    depth = downward_cane_depth(0.46)  # a 4 cm step
    loose = PerceptionSettings.model_validate({"depth_attachment": {"tolerance_m": 0.05}})
    off = PerceptionSettings.model_validate({"depth_attachment": {"enabled": False}})
    plant = downward_cane_plant()
    assert build_plant_graph(plant, depth_m=depth).item(DOWNWARD_CANE).parent_id is None
    assert build_plant_graph(plant, loose, depth_m=depth).item(DOWNWARD_CANE).parent_id == 0
    depth = downward_cane_depth(0.49)
    assert build_plant_graph(plant, off, depth_m=depth).item(DOWNWARD_CANE).parent_id is None


def test_the_literal_implementation_attaches_the_same_way():
    plant, depth = downward_cane_plant(), downward_cane_depth(0.49)
    fast = build_plant_graph(plant, depth_m=depth).to_dict(include_masks=False)
    literal = build_plant_graph_literal(plant, depth_m=depth).to_dict(include_masks=False)
    assert fast == literal

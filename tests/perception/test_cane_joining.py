"""Canes an occluder splits into pieces, joined again before their nodes are counted."""

from __future__ import annotations

import numpy as np

from prunebot.perception.issues import IssueCode
from prunebot.perception.perceive import perceive
from prunebot.perception.settings import PerceptionSettings
from tests.perception.builders import (
    SPLIT_LOWER,
    SPLIT_OCCLUDER,
    SPLIT_UPPER,
    split_cane_plant,
)


def cut_between(result) -> list[list[int]]:
    return [[b.item_id for b in p.between] for p in result.selection.selected]


def cane_ids(result) -> set[int]:
    return {i.id for i in result.graph.items if i.category.value == "cane"}


def test_a_split_cane_is_joined_and_cut_above_its_second_node():
    result = perceive(split_cane_plant())
    assert cane_ids(result) == {SPLIT_LOWER, SPLIT_OCCLUDER}
    nodes = result.graph.item(SPLIT_LOWER).children_ids
    assert list(nodes) == [11, 12, 13]
    assert cut_between(result) == [[12, 13]]
    (joined,) = [i for i in result.graph.issues if i.code is IssueCode.CANE_JOINED]
    assert joined.instance_id == SPLIT_LOWER
    assert f"cane {SPLIT_UPPER} joined to cane {SPLIT_LOWER}" in joined.message


def test_without_joining_the_pieces_lose_the_cut():
    off = PerceptionSettings.model_validate({"cane_joining": {"enabled": False}})
    result = perceive(split_cane_plant(), off)
    assert SPLIT_UPPER in cane_ids(result)
    assert cut_between(result) == []


def test_pieces_out_of_line_are_not_joined():
    result = perceive(split_cane_plant(upper_shift_px=30))
    assert SPLIT_UPPER in cane_ids(result)
    assert not [i for i in result.graph.issues if i.code is IssueCode.CANE_JOINED]


def test_a_gap_nothing_hides_is_not_joined():
    result = perceive(split_cane_plant(occluder=False))
    assert cane_ids(result) == {SPLIT_LOWER, SPLIT_UPPER}


def test_with_depth_the_pieces_must_lie_at_one_depth():
    depth = np.full((200, 200), 3.0)
    depth[110:160, 50:56] = 0.50
    depth[95:110, 20:140] = 0.40
    depth[20:95, 50:56] = 0.50
    assert SPLIT_UPPER not in cane_ids(perceive(split_cane_plant(), depth_m=depth))
    depth[20:95, 50:56] = 0.60  # the upper piece is another cane 10 cm further back
    assert SPLIT_UPPER in cane_ids(perceive(split_cane_plant(), depth_m=depth))


def test_the_literal_implementation_joins_the_same_way():
    fast = perceive(split_cane_plant())
    literal = perceive(split_cane_plant(), implementation="literal")
    assert fast.graph.to_dict(include_masks=False) == literal.graph.to_dict(include_masks=False)

"""Canes an occluder splits into pieces, joined again before their nodes are counted."""

from __future__ import annotations

import numpy as np

from prunebot.perception.issues import IssueCode
from prunebot.perception.perceive import perceive
from prunebot.perception.settings import PerceptionSettings
from tests.perception.builders import (
    CORDON,
    SPLIT_LOWER,
    SPLIT_OCCLUDER,
    SPLIT_UPPER,
    inst,
    rect,
    scene,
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


def _split_cane_depth(gap_m: float) -> np.ndarray:
    """Depth of the split cane with no occluder: both pieces at 0.50 m, the gap at `gap_m`."""
    depth = np.full((200, 200), 3.0)
    depth[150:170, 10:190] = 0.50
    depth[20:160, 50:56] = 0.50
    depth[95:110, 50:56] = gap_m
    return depth


def test_a_gap_at_the_cane_s_own_depth_is_hidden_wood_a_missed_bud():
    # No instance covers the gap, but depth shows wood there at the pieces' depth.
    joined = perceive(split_cane_plant(occluder=False), depth_m=_split_cane_depth(0.505))
    assert cane_ids(joined) == {SPLIT_LOWER}
    assert cut_between(joined) == [[12, 13]]
    # Background seen through the gap: a true gap between two canes, not joined.
    apart = perceive(split_cane_plant(occluder=False), depth_m=_split_cane_depth(3.0))
    assert cane_ids(apart) == {SPLIT_LOWER, SPLIT_UPPER}


def test_a_stub_below_the_first_bud_is_joined_by_the_direction_of_the_cane_above():
    # The lower piece is a knob 12 px wide and 9 px tall on the cordon, below a bud 18 px tall:
    # its pixels run across the cane, not along it, and its farthest pixel from its base is a
    # corner. It has no direction of its own; the cane above the bud decides.
    stub = scene(
        inst(0, "cordon", CORDON),
        inst(SPLIT_LOWER, "cane", rect(47, 146, 59, 155)),
        inst(11, "node", rect(46, 128, 60, 146)),
        inst(SPLIT_UPPER, "cane", rect(51, 40, 57, 128)),
        inst(12, "node", rect(49, 108, 59, 112)),
        inst(13, "node", rect(49, 78, 59, 82)),
    )
    result = perceive(stub)
    assert cane_ids(result) == {SPLIT_LOWER}
    assert [i for i in result.graph.issues if i.code is IssueCode.CANE_JOINED]
    # Moved a cane width and more to the side, the cane above is not in line with the stub.
    aside = scene(
        *(i for i in stub.instances if i.id not in (SPLIT_UPPER, 12, 13)),
        inst(SPLIT_UPPER, "cane", rect(66, 40, 72, 128)),
    )
    assert SPLIT_UPPER in cane_ids(perceive(aside))

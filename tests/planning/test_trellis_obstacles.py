"""The row description's wires and posts as obstacle pieces in the base frame."""

from __future__ import annotations

import numpy as np
import pytest

from prunebot.errors import InvalidInputError
from prunebot.formats.row_description import RowDescription, load_row_description
from prunebot.geometry import Pose
from prunebot.planning.collision_world import CollisionChecker
from prunebot.planning.planner import plan_cuts
from prunebot.planning.planning_settings import PlanningSettings
from prunebot.planning.trellis_obstacles import TrellisObstacles, trellis_obstacles
from prunebot.planning.vine_obstacles import ObstaclePiece, VineObstacles, capsule_pieces
from prunebot.robot.model import Robot
from prunebot.sim.capsule_vine import SyntheticVine
from prunebot.sim.vine_settings import SimSettings

ROW = RowDescription.model_validate(
    {
        "row": {"start_m": -50.0, "end_m": 50.0},
        "wires": [
            {"name": "cordon", "height_m": 0.9, "lateral_m": 0.0, "diameter_m": 0.0025},
            {"name": "catch", "height_m": 1.2, "lateral_m": -0.1, "diameter_m": 0.004},
            {"name": "high", "height_m": 9.0, "lateral_m": 0.0, "diameter_m": 0.0025},
        ],
        "posts": {"spacing_m": 5.0, "first_m": -50.0, "width_m": 0.08, "height_m": 1.8},
    }
)
"""A 100 m row: its middle post stands at y = 0 (k = 10)."""

T_BASE_ROW = Pose(xyz=(0.7, 0.4, -0.8), rpy=(0.0, 0.0, np.pi / 2)).matrix()
"""The row 0.7 m ahead along base x, 0.4 m to the left, turned so its line runs along -base x."""


def _pieces(prefix: str, found: TrellisObstacles) -> list[ObstaclePiece]:
    return [p for p in found.obstacles.pieces if p.name.startswith(prefix)]


def _segment(piece: ObstaclePiece) -> np.ndarray:
    assert piece.segment is not None, piece.name
    return piece.segment


def test_a_wire_lies_at_its_height_and_offset_in_the_base_frame() -> None:
    found = trellis_obstacles(ROW, T_BASE_ROW)
    assert found.wires == ("cordon", "catch")  # 9 m up: beyond the crop
    catch = _pieces("wire/catch/", found)
    assert catch and all(not p.exemptible for p in catch)
    # Row x (lateral) is base +y once the row is turned by 90 degrees about z; row y is base -x.
    for piece in catch:
        a, b = _segment(piece)
        assert a[2] == pytest.approx(1.2 - 0.8) and b[2] == pytest.approx(0.4)
        assert a[1] == pytest.approx(0.4 - 0.1) and b[1] == pytest.approx(0.3)
        assert piece.radius == pytest.approx(0.002)
        assert np.linalg.norm(b - a) <= 0.1 + 1e-9
    ends = np.array([_segment(p) for p in catch]).reshape(-1, 3)
    assert np.linalg.norm(ends, axis=1).max() == pytest.approx(3.0, abs=1e-6)  # cropped at 3 m
    assert ends[:, 0].min() < -2.0 and ends[:, 0].max() > 2.0


def test_posts_stand_where_the_spacing_puts_them() -> None:
    # The base lies 0.7 m along the row from its origin: posts at -5, 0 and 5 m are within 6 m.
    assert trellis_obstacles(ROW, T_BASE_ROW).posts == (10,)
    found = trellis_obstacles(ROW, T_BASE_ROW, crop_radius_m=6.0)
    posts = _pieces("post/", found)
    assert [p.name for p in posts] == [f"post/{k}" for k in found.posts]
    assert found.posts == (9, 10, 11)
    by_name = {p.name: p for p in posts}
    middle = by_name["post/10"]
    centre = (middle.aabb_min + middle.aabb_max) / 2.0
    assert centre == pytest.approx([0.7, 0.4, -0.8 + 0.9])
    assert middle.aabb_max - middle.aabb_min == pytest.approx([0.08, 0.08, 1.8])
    # Post 11 stands 5 m along the row line, base -x.
    assert (by_name["post/11"].aabb_min + by_name["post/11"].aabb_max)[0] / 2 == pytest.approx(
        0.7 - 5.0
    )
    assert not middle.exemptible


def test_a_trunk_is_a_vertical_capsule_between_the_ground_and_its_top() -> None:
    trunks = [
        {"along_m": 0.0, "lateral_m": 0.02, "diameter_m": 0.12, "height_m": 0.9},
        {"along_m": 30.0, "diameter_m": 0.12, "height_m": 0.9},  # far beyond the crop
    ]
    row = RowDescription.model_validate({**ROW.model_dump(), "trunks": trunks})
    found = trellis_obstacles(row, T_BASE_ROW)
    assert found.trunks == (0,)
    pieces = _pieces("trunk/", found)
    assert pieces and all(p.name.startswith("trunk/0/") and not p.exemptible for p in pieces)
    ends = np.array([_segment(p) for p in pieces]).reshape(-1, 3)
    # Row (x, y) = (0.02, 0) is base (0.7, 0.42): the capsule's caps touch the ground and the top.
    assert ends[:, :2] == pytest.approx(np.tile([0.7, 0.42], (len(ends), 1)))
    assert ends[:, 2].min() - 0.06 == pytest.approx(-0.8)
    assert ends[:, 2].max() + 0.06 == pytest.approx(-0.8 + 0.9)
    assert all(p.radius == pytest.approx(0.06) for p in pieces)
    assert all(np.linalg.norm(b - a) <= 0.1 + 1e-9 for a, b in (_segment(p) for p in pieces))


def test_the_crop_keeps_the_piece_count_small_for_a_long_row() -> None:
    long_row = ROW.model_copy(update={"row": ROW.row.model_copy(update={"end_m": 4000.0})})
    found = trellis_obstacles(long_row, T_BASE_ROW)
    assert len(found.obstacles) == len(trellis_obstacles(ROW, T_BASE_ROW).obstacles) < 200
    small = trellis_obstacles(ROW, T_BASE_ROW, crop_radius_m=1.0)
    assert small.posts == (10,) and len(small.obstacles) < len(found.obstacles) / 2


def test_a_row_out_of_reach_gives_no_pieces() -> None:
    far = Pose(xyz=(10.0, 0.0, -0.8)).matrix()
    found = trellis_obstacles(ROW, far)
    assert len(found.obstacles) == 0 and found.wires == () and found.posts == ()


def test_the_simulators_row_around_its_base() -> None:
    T = SimSettings().scene.T_base_row.matrix()
    found = trellis_obstacles(load_row_description(), T)
    assert len(found.wires) == 5 and found.posts == (1,)  # the post at 1.8 m; -3.7 m is too far
    cordon = _pieces("wire/cordon/", found)
    heights = {round(float(_segment(p)[0][2]), 6) for p in cordon}
    assert heights == {round(0.95 + T[2, 3], 6)}


def test_a_transform_that_is_not_rigid_is_refused() -> None:
    bad = T_BASE_ROW.copy()
    bad[0, 0] = 2.0
    with pytest.raises(InvalidInputError, match="rotation"):
        trellis_obstacles(ROW, bad)
    with pytest.raises(InvalidInputError, match="crop_radius_m"):
        trellis_obstacles(ROW, T_BASE_ROW, crop_radius_m=0.0)


# -- the planner among the trellis --------------------------------------------------------------


def _wire_across(p_base: np.ndarray, *, ahead_m: float, ground_z_m: float = -0.8) -> VineObstacles:
    """One wire along base y at the height of `p_base`, `ahead_m` before it along base -x."""
    row = RowDescription.model_validate(
        {
            "row": {"start_m": -5.0, "end_m": 5.0},
            "wires": [{"name": "catch", "height_m": p_base[2] - ground_z_m, "diameter_m": 0.0025}],
        }
    )
    T_base_row = Pose(xyz=(p_base[0] - ahead_m, 0.0, ground_z_m)).matrix()
    return trellis_obstacles(row, T_base_row).obstacles


def test_a_precut_through_a_wire_is_refused_when_the_trellis_is_known(
    ur5: Robot, small_vine: SyntheticVine, small_obstacles: VineObstacles
) -> None:
    targets = small_vine.targets[:2]
    blind = plan_cuts(targets, ur5, small_obstacles, PlanningSettings())
    cut = next(c for c in blind.cuts if c.target.id == targets[0].id)
    # A catch wire 6 cm in front of the first cut, across its approach (from base -x, standoff
    # 12 cm): the plan made without it drives the shear through it.
    wire = _wire_across(cut.target.T_base_cut.translation, ahead_m=0.06)
    wire_only = CollisionChecker(ur5, wire)
    hits = [wire_only.contact(q) for q in blind.trajectory.q]
    assert any(h is not None and h.obstacle_label == "wire" for h in hits)
    # The way round the wire may need a long RRTConnect search: give it room.
    settings = PlanningSettings()
    roomy = settings.model_copy(
        update={"transit": settings.transit.model_copy(update={"rrt_max_checks": 20_000})}
    )
    known = plan_cuts(targets, ur5, small_obstacles.merged(wire), roomy)
    assert known.gate.passed
    assert all(wire_only.contact(q) is None for q in known.trajectory.q)  # every sample clear
    replanned = {c.target.id: c for c in known.cuts}
    if targets[0].id in replanned:  # reached another way round the wire
        search = replanned[targets[0].id].search
        assert search is not None and search["blocked_by"].get("wire", 0) > 0
    else:
        assert "wire" in {s.target_id: s.reason for s in known.skipped}[targets[0].id]


def test_the_jaws_get_no_exception_zone_on_a_wire(
    ur5: Robot, small_vine: SyntheticVine, small_obstacles: VineObstacles
) -> None:
    target = small_vine.targets[0]
    p_cut = target.T_base_cut.translation
    wire = _wire_across(p_cut, ahead_m=0.004)  # 4 mm from the cut point: between the jaws
    plan = plan_cuts([target], ur5, small_obstacles.merged(wire), PlanningSettings())
    assert plan.cuts == []
    assert "wire" in plan.skipped[0].reason
    # The same line as exemptible vine wood is cut through: only the trellis is never exempt.
    line = [np.array([p_cut[0] - 0.004, y, p_cut[2]]) for y in (-5.0, 5.0)]
    wood = capsule_pieces(*line, radius=0.00125, max_length=0.1, name="vine/x", exemptible=True)
    exempt = plan_cuts([target], ur5, small_obstacles.merged(VineObstacles(tuple(wood))))
    assert [c.target.id for c in exempt.cuts] == [target.id]

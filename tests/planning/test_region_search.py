"""The search over a cut's region: its samples, and cuts that only the search finds."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from prunebot.cut_frame import cut_pose
from prunebot.formats.cut_region import CutRegion
from prunebot.formats.plan_folder import load_plan
from prunebot.formats.targets import CutTarget
from prunebot.planning.collision_world import CollisionChecker
from prunebot.planning.cut_candidates import CandidateGenerator
from prunebot.planning.exports import write_exports
from prunebot.planning.planner import plan_cuts
from prunebot.planning.planning_settings import CandidateSettings
from prunebot.planning.region_search import SearchGrid, symmetric_steps
from prunebot.planning.vine_obstacles import ObstaclePiece, VineObstacles, capsule_pieces
from prunebot.robot.model import Robot
from prunebot.sim.capsule_vine import SyntheticVine

CUT_POINT = np.array([0.65, 0.0, 0.4])
APPROACH = np.array([1.0, 0.0, 0.0])
CANE_AXIS = np.array([0.0, 0.0, 1.0])


def _generator(ur5: Robot, pieces: list[ObstaclePiece], **settings: float) -> CandidateGenerator:
    checker = CollisionChecker(ur5, VineObstacles(tuple(pieces)))
    return CandidateGenerator(
        ur5,
        checker,
        CandidateSettings(**settings),
        exception_radius=0.04,
        check_step=np.radians(1.0),
    )


def _cane(a: np.ndarray, b: np.ndarray, cane_id: str) -> list[ObstaclePiece]:
    return capsule_pieces(
        a,
        b,
        radius=0.005,
        max_length=0.02,
        name=f"vine/{cane_id}",
        exemptible=True,
        cane_id=cane_id,
    )


def _target_cane() -> list[ObstaclePiece]:
    return _cane(CUT_POINT - 0.1 * CANE_AXIS, CUT_POINT + 0.1 * CANE_AXIS, "target")


def _point_target() -> CutTarget:
    return CutTarget("cut", cut_pose(CUT_POINT, APPROACH, CANE_AXIS), cane_id="target")


# -- the grid -------------------------------------------------------------------------------------


def test_symmetric_steps_go_outwards_and_end_at_the_limit() -> None:
    assert symmetric_steps(10.0, 20.0, wrap=False) == [0.0, 10.0, -10.0, 20.0, -20.0]
    assert symmetric_steps(10.0, 25.0, wrap=False) == [0.0, 10.0, -10.0, 20.0, -20.0, 25.0, -25.0]
    circle = symmetric_steps(np.pi / 2, np.pi, wrap=True)
    assert circle == pytest.approx([0.0, np.pi / 2, -np.pi / 2, np.pi])
    assert symmetric_steps(0.1, 0.0, wrap=False) == [0.0]


_curved_lines = st.lists(
    st.tuples(*(st.floats(-0.03, 0.03) for _ in range(3))), min_size=3, max_size=5
).map(lambda offsets: np.array(offsets) + np.outer(np.arange(len(offsets)), [0.0, 0.0, 0.04]))


@settings(max_examples=25, deadline=None)
@given(
    points=_curved_lines,
    fractions=st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0)),
    spacing=st.floats(0.008, 0.03),
    tilt_deg=st.floats(0.0, 30.0),
    azimuth_step_deg=st.floats(15.0, 180.0),
)
def test_every_sample_lies_in_the_interval_with_its_tilt_in_bounds(
    points: np.ndarray,
    fractions: tuple[float, float, float],
    spacing: float,
    tilt_deg: float,
    azimuth_step_deg: float,
) -> None:
    region = CutRegion(points, (0.0, 0.0), 0.0, np.full(len(points), 0.004))
    lo, mid, hi = sorted(f * region.length_m for f in fractions)
    region = CutRegion(points, (lo, hi), mid, region.radius_m)
    tangent = region.tangent_at(mid)
    assert tangent is not None
    target = CutTarget(
        "cut",
        cut_pose(region.point_at(mid), APPROACH, tangent),
        cane_id="c",
        cane_tangent_base=tangent,
        region=region,
    )
    options = CandidateSettings(
        region_spacing_m=spacing, max_blade_tilt_deg=tilt_deg, azimuth_step_deg=azimuth_step_deg
    )
    grid = SearchGrid(target, options, roll_flip=True)
    costs = [sample.cost for sample in grid.samples]
    assert costs == sorted(costs)
    assert grid.samples[0].offset_m == 0.0 and grid.samples[0].blade_tilt == 0.0
    for sample in grid.samples[:: max(1, len(grid.samples) // 200)]:
        assert lo - 1e-9 <= sample.position_m <= hi + 1e-9
        if sample.offset_m != 0.0:  # off the nominal point: kept off the interval's ends
            margin = options.region_end_margin_m
            assert lo + margin - 1e-9 <= sample.position_m <= hi - margin + 1e-9
        T = grid.pose(sample)
        assert np.allclose(T.translation, region.point_at(sample.position_m))
        axis = region.tangent_at(sample.position_m)
        assert axis is not None
        R = T.rotation
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-9)
        # The blade-plane normal (y) leaves the cane by the tilt, turning about x only.
        off_square = np.degrees(
            np.arctan2(np.linalg.norm(np.cross(R[:, 1], axis)), abs(R[:, 1] @ axis))
        )
        assert off_square <= tilt_deg + 1e-6
        assert off_square == pytest.approx(np.degrees(abs(sample.blade_tilt)), abs=1e-6)
        assert abs(R[:, 0] @ axis) < 1e-9
        assert abs(sample.azimuth) <= np.pi + 1e-9


def test_a_target_without_a_region_is_searched_at_its_point_only() -> None:
    target = _point_target()
    grid = SearchGrid(target, CandidateSettings(), roll_flip=True)
    # 24 azimuths (every 15 deg) x 5 tilts (0, +-9, +-18) x 2 rolls, all at the pose itself.
    assert len(grid.samples) == 24 * 5 * 2
    assert {s.position_m for s in grid.samples} == {0.0}
    for sample in grid.samples:
        assert np.allclose(grid.pose(sample).translation, CUT_POINT)
    # The first sample is the requested pose, square to the cane.
    assert np.allclose(grid.pose(grid.samples[0]).homogeneous, target.T_base_cut.homogeneous)
    with_point_region = dataclasses.replace(
        target, region=CutRegion.at_point(CUT_POINT, radius_m=0.004)
    )
    same = SearchGrid(with_point_region, CandidateSettings(), roll_flip=True)
    assert same.samples == grid.samples


def test_the_azimuth_turns_the_approach_about_the_cane() -> None:
    grid = SearchGrid(_point_target(), CandidateSettings(tilt_step_deg=20.0), roll_flip=False)
    by_azimuth = {round(float(np.degrees(s.azimuth))): s for s in grid.samples if not s.blade_tilt}
    side = grid.pose(by_azimuth[90]).rotation
    behind = grid.pose(by_azimuth[180]).rotation
    assert np.allclose(side[:, 2], np.cross(CANE_AXIS, APPROACH))  # +90 deg about +z: from +y
    assert np.allclose(behind[:, 2], -APPROACH)  # from behind the cane, away from the robot
    assert np.allclose(side[:, 1], CANE_AXIS) and np.allclose(behind[:, 1], CANE_AXIS)


# -- the search -----------------------------------------------------------------------------------


def test_a_cut_blocked_at_the_nominal_point_is_planned_higher_in_its_region(ur5: Robot) -> None:
    # Another cane crosses the target cane at the nominal point: the jaws meet it there from
    # every side and at every tilt, and 1 cm higher still; 2 cm higher they clear it.
    crossing = _cane(
        CUT_POINT - 0.1 * np.array([0.0, 1.0, 0.0]),
        CUT_POINT + 0.1 * np.array([0.0, 1.0, 0.0]),
        "other",
    )
    pieces = _target_cane() + crossing
    region = CutRegion(
        np.array([CUT_POINT - 0.03 * CANE_AXIS, CUT_POINT + 0.05 * CANE_AXIS]),
        (0.02, 0.06),
        0.03,
        np.array([0.004, 0.004]),
    )
    target = dataclasses.replace(_point_target(), region=region)
    generator = _generator(ur5, pieces)
    as_point = generator.for_target(dataclasses.replace(target, region=None), ur5.q_home)
    assert not as_point.candidates
    assert as_point.reason is not None and "shear collision at the cut" in as_point.reason
    found = generator.for_target(target, ur5.q_home)
    assert found.candidates
    best = found.search.best
    assert best is not None and best.offset_m == pytest.approx(0.02)
    # Every sample tried before (nominal, +-1 cm, any side and tilt) met the crossing cane.
    report = found.search
    assert report.rejections == {"shear collision at the cut": report.tried - report.ik_samples}
    assert report.tried > 100
    for candidate in found.candidates:
        assert candidate.sample.offset_m == pytest.approx(0.02)
        assert np.allclose(
            candidate.T_base_cut.translation, CUT_POINT + 0.02 * CANE_AXIS, atol=1e-4
        )
        # The exception zone follows the cut point.
        assert np.allclose(candidate.zone.p_base_cut, CUT_POINT + 0.02 * CANE_AXIS)


def _ring_open_at_the_sides() -> list[ObstaclePiece]:
    """Upright canes 10 cm around the cut every 15 deg, except within 30 deg of the +-y sides."""
    pieces = []
    for degrees in range(0, 360, 15):
        if min(abs(degrees - 90), abs(degrees - 270)) < 30:
            continue
        angle = np.radians(degrees)
        foot = CUT_POINT + 0.1 * np.array([np.cos(angle), np.sin(angle), 0.0])
        pieces += _cane(foot - 0.1 * CANE_AXIS, foot + 0.1 * CANE_AXIS, f"ring{degrees}")
    return pieces


def test_a_cut_blocked_along_the_camera_ray_is_approached_from_the_side(ur5: Robot) -> None:
    pieces = _target_cane() + _ring_open_at_the_sides()
    target = _point_target()
    front_only = _generator(ur5, pieces, max_azimuth_deg=45.0).for_target(target, ur5.q_home)
    assert not front_only.candidates
    found = _generator(ur5, pieces).for_target(target, ur5.q_home)
    assert found.candidates
    for candidate in found.candidates:
        assert 70.0 <= abs(np.degrees(candidate.sample.azimuth)) <= 110.0
        z = candidate.T_base_cut.rotation[:, 2]
        assert abs(z @ APPROACH) < np.cos(np.radians(60.0))  # from the side, not along the ray
        assert abs(candidate.T_base_cut.rotation[:, 1] @ CANE_AXIS) > np.cos(np.radians(20.0))


def test_the_search_reports_what_it_tried_and_why_it_failed(ur5: Robot) -> None:
    far = CutTarget("far", cut_pose(np.array([2.0, 0.0, 0.3]), APPROACH, CANE_AXIS), cane_id="t")
    found = _generator(ur5, []).for_target(far, ur5.q_home)
    report = found.search
    assert not found.candidates and report.best is None
    assert report.rejections == {"out of reach": report.samples}  # no IK spent
    assert report.tried == report.samples and report.ik_samples == 0
    assert found.reason == (
        "no valid candidate; deciding rejection: out of reach "
        f"({report.samples} of {report.samples} rejections got this far)"
    )
    free = _generator(ur5, []).for_target(_point_target(), ur5.q_home)
    assert free.search.best is not None and free.search.best.cost == 0.0
    assert free.search.stopped == "enough candidates"
    assert free.search.to_dict()["best"] == free.search.best.to_dict()


def test_plan_json_shows_each_cut_s_search_and_still_loads(
    ur5: Robot, small_vine: SyntheticVine, small_obstacles: VineObstacles, tmp_path: Path
) -> None:
    far = CutTarget("far", cut_pose(np.array([3.0, 0.0, 0.4]), APPROACH, CANE_AXIS), cane_id="x")
    plan = plan_cuts([small_vine.targets[0], far], ur5, small_obstacles)
    write_exports(plan, tmp_path, ["json", "npz"])
    data = json.loads((tmp_path / "plan.json").read_text())
    (cut,) = data["cuts"]
    assert cut["search"]["best"] == cut["candidate"]["sample"]
    assert cut["search"]["tried"] >= 1 and cut["search"]["ik_samples"] >= 1
    assert set(cut["candidate"]["sample"]) >= {"position_m", "azimuth_deg", "blade_tilt_deg"}
    (skipped,) = data["skipped"]
    assert skipped["target_id"] == "far" and skipped["search"]["best"] is None
    assert skipped["search"]["rejections"] == {"out of reach": skipped["search"]["samples"]}
    loaded = load_plan(tmp_path)
    assert [c.id for c in loaded.cuts] == [small_vine.targets[0].id]
    assert loaded.skipped == {"far": skipped["reason"]}

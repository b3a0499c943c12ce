from pathlib import Path

import numpy as np
import pytest

from prunebot.cut_frame import cut_pose
from prunebot.errors import ConfigError
from prunebot.formats.cut_region import CutRegion
from prunebot.formats.targets import CutTarget
from prunebot.planning.collision_world import CollisionChecker
from prunebot.planning.cut_candidates import CandidateGenerator, deciding_rejection
from prunebot.planning.planning_settings import CandidateSettings, PlanningSettings
from prunebot.planning.vine_obstacles import VineObstacles, capsule_pieces
from prunebot.robot.model import Robot
from prunebot.settings import load_settings

CUT_POINT = np.array([0.65, 0.0, 0.4])
APPROACH = np.array([1.0, 0.0, 0.0])
CANE_AXIS = np.array([0.0, 0.0, 1.0])


def _generator(ur5: Robot, obstacles: VineObstacles, max_azimuth_deg: float) -> CandidateGenerator:
    checker = CollisionChecker(ur5, obstacles)
    settings = CandidateSettings(max_azimuth_deg=max_azimuth_deg)
    return CandidateGenerator(
        ur5, checker, settings, exception_radius=0.04, check_step=np.radians(1.0)
    )


def _neighbour_behind_the_cut() -> VineObstacles:
    """A cane parallel to the target, 10 cm behind the cut along the approach: the shear's body
    meets it when the shear comes straight along the approach."""
    behind = CUT_POINT - 0.10 * APPROACH
    pieces = capsule_pieces(
        behind - 0.05 * CANE_AXIS,
        behind + 0.05 * CANE_AXIS,
        radius=0.01,
        max_length=0.02,
        name="vine/neighbour",
        exemptible=True,
        cane_id="neighbour",
    )
    return VineObstacles(tuple(pieces))


def test_a_blocked_approach_is_turned_about_the_cane_axis(ur5: Robot) -> None:
    target = CutTarget("cut", cut_pose(CUT_POINT, APPROACH, CANE_AXIS), cane_id="target")
    obstacles = _neighbour_behind_the_cut()
    blocked = _generator(ur5, obstacles, 0.0).for_target(target, ur5.q_home)
    assert not blocked.candidates
    assert blocked.reason is not None and "collision at the cut" in blocked.reason
    found = _generator(ur5, obstacles, 180.0).for_target(target, ur5.q_home)
    assert found.candidates
    azimuths = {round(abs(float(np.degrees(c.sample.azimuth)))) for c in found.candidates}
    # The smallest azimuth that clears the neighbour (the search goes outwards in 15 deg steps).
    assert len(azimuths) == 1 and 15 <= azimuths.pop() <= 45
    for candidate in found.candidates:
        T = candidate.T_base_cut
        assert np.allclose(T.translation, CUT_POINT, atol=1e-4)
        # The blade within the tilt bound of square: the cane near the blade-plane normal (+-y).
        assert abs(T.rotation[:, 1] @ CANE_AXIS) > np.cos(np.radians(20.0)) - 1e-9
        turned = np.degrees(np.arccos(np.clip(T.rotation[:, 2] @ APPROACH, -1.0, 1.0)))
        assert 10.0 <= turned <= 50.0


def test_a_free_approach_is_not_turned(ur5: Robot) -> None:
    target = CutTarget("cut", cut_pose(CUT_POINT, APPROACH, CANE_AXIS), cane_id="target")
    found = _generator(ur5, VineObstacles(()), 180.0).for_target(target, ur5.q_home)
    assert found.candidates
    assert all(c.sample.cost == 0.0 for c in found.candidates)
    assert found.search.ik_samples == 2  # the requested pose and its roll flip
    assert {c.roll_flipped for c in found.candidates} == {False, True}


def test_a_lost_cut_is_lost_to_the_rejection_of_the_samples_that_got_furthest() -> None:
    shear = {"shear collision at the cut": 1900, "out of reach": 50}
    assert deciding_rejection(shear) == "shear collision at the cut"
    fits = shear | {"out of reach where the shear fits": 100, "outside the joint limits": 8}
    assert deciding_rejection(fits) == "out of reach where the shear fits"
    arm = fits | {"approach line: differential IK lost the line": 2, "arm collision at the cut": 1}
    assert deciding_rejection(arm) == "approach line: differential IK lost the line"
    assert deciding_rejection({"something new": 1, "IK failed": 5}) == "something new"
    with pytest.raises(ValueError):
        deciding_rejection({})


def test_an_out_of_reach_cut_costs_no_inverse_kinematics(ur5: Robot) -> None:
    far = cut_pose(np.array([2.0, 0.0, 0.3]), APPROACH, CANE_AXIS)
    found = _generator(ur5, VineObstacles(()), 180.0).for_target(
        CutTarget("far", far, cane_id="target"), ur5.q_home
    )
    assert not found.candidates and set(found.rejections) == {"out of reach"}
    assert found.search.ik_samples == 0


def test_the_blade_stays_near_square_to_a_leaning_cane(ur5: Robot) -> None:
    # A cane leaning 20 deg towards the robot: the requested pose's y is only its part normal to
    # the approach (20 deg off square). The search's poses are built on the cane itself.
    leaning = np.array([-np.sin(np.radians(20.0)), 0.0, np.cos(np.radians(20.0))])
    target = CutTarget(
        "cut",
        cut_pose(CUT_POINT, APPROACH, leaning),
        cane_id="target",
        cane_tangent_base=leaning,
    )
    found = _generator(ur5, _neighbour_behind_the_cut(), 180.0).for_target(target, ur5.q_home)
    assert found.candidates
    for candidate in found.candidates:
        R = candidate.T_base_cut.rotation
        off_square = np.degrees(np.arccos(min(1.0, abs(leaning @ R[:, 1]))))
        assert off_square == pytest.approx(np.degrees(abs(candidate.sample.blade_tilt)), abs=0.01)
        assert abs(leaning @ R[:, 0]) < 1e-3  # tilted about x only: no roll error


def test_a_shear_that_fits_nowhere_costs_no_inverse_kinematics(
    ur5: Robot, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A thick post through the cut point, not exemptible: the shear hits it at every sample.
    post = capsule_pieces(
        CUT_POINT - 0.2 * CANE_AXIS,
        CUT_POINT + 0.2 * CANE_AXIS,
        radius=0.03,
        max_length=0.05,
        name="trellis/post",
        exemptible=False,
    )
    generator = _generator(ur5, VineObstacles(tuple(post)), 180.0)

    def no_ik(*args: object, **kwargs: object) -> object:
        raise AssertionError("inverse kinematics was run")

    monkeypatch.setattr(generator._ik, "solve_branches", no_ik)
    target = CutTarget("cut", cut_pose(CUT_POINT, APPROACH, CANE_AXIS), cane_id="target")
    found = generator.for_target(target, ur5.q_home)
    assert not found.candidates
    assert found.reason is not None and "shear collision at the cut" in found.reason
    # 24 azimuths x 5 tilts x 2 roll variants, every one tried and rejected.
    assert found.rejections == {"shear collision at the cut": 240}
    assert found.search.tried == found.search.samples == 240
    # What blocked it is named, in the report and the reason.
    assert found.search.blocked_by == {"trellis": 240}
    assert "shear collision at the cut (mostly with trellis; 240 of 240" in found.reason


def _spur_of_two(beside: np.ndarray) -> tuple[VineObstacles, np.ndarray]:
    """The target cane and cane 4 side by side, `beside` [m] apart (one spur's canes)."""
    pieces = []
    for name, offset in (("target", np.zeros(3)), ("4", beside)):
        pieces += capsule_pieces(
            CUT_POINT + offset - 0.2 * CANE_AXIS,
            CUT_POINT + offset + 0.2 * CANE_AXIS,
            radius=0.005,
            max_length=0.02,
            name=f"vine/{name}",
            exemptible=True,
            cane_id=name,
        )
    return VineObstacles(tuple(pieces)), CUT_POINT + beside


def test_a_shear_blocked_by_a_second_cane_names_that_cane(ur5: Robot) -> None:
    # A second cane 6 mm beside the target (canes of one spur growing together).
    obstacles, _ = _spur_of_two(np.array([0.0, 0.006, 0.0]))
    generator = _generator(ur5, obstacles, 180.0)
    target = CutTarget("cut", cut_pose(CUT_POINT, APPROACH, CANE_AXIS), cane_id="target")
    found = generator.for_target(target, ur5.q_home)
    assert not found.candidates
    assert next(iter(found.search.blocked_by)) == "cane 4"
    assert found.reason is not None and "(mostly with cane 4; 104 of 240 " in found.reason
    assert found.search.to_dict()["blocked_by"] == found.search.blocked_by


def test_the_old_swing_key_names_what_replaced_it(tmp_path: Path) -> None:
    path = tmp_path / "planning.yaml"
    path.write_text("version: 1\nplanning:\n  candidates:\n    approach_swing_deg: [25.0]\n")
    with pytest.raises(ConfigError, match="approach_swing_deg was renamed azimuth_step_deg"):
        load_settings(PlanningSettings, path)


def test_a_neighbour_in_the_throat_blocks_unless_its_own_cut_is_there(ur5: Robot) -> None:
    # Cane 4 runs 14 mm from the target, deeper in the jaws' mouth: the jaws do not touch it,
    # but a closing would cut it too.
    obstacles, p4 = _spur_of_two(np.array([0.012, 0.008, 0.0]))
    checker = CollisionChecker(ur5, obstacles)
    target = CutTarget("cut", cut_pose(CUT_POINT, APPROACH, CANE_AXIS), cane_id="target")
    settings = CandidateSettings(max_azimuth_deg=0.0, max_blade_tilt_deg=0.0, roll_flip=False)

    def search(others: list[CutTarget]) -> object:
        generator = CandidateGenerator(
            ur5,
            checker,
            settings,
            exception_radius=0.04,
            check_step=np.radians(1.0),
            targets=[target, *others],
        )
        return generator.for_target(target, ur5.q_home)

    alone = search([])
    assert not alone.candidates
    assert alone.rejections == {"something else between the jaws": 1}
    assert alone.search.blocked_by == {"cane 4": 1}
    # Cane 4's own cut region spans the same height: one closing cuts both canes correctly.
    line = np.array([p4 - 0.03 * CANE_AXIS, p4 + 0.03 * CANE_AXIS])
    region = CutRegion(line, (0.01, 0.05), 0.03, np.array([0.005]))
    own = CutTarget("cut4", cut_pose(p4, APPROACH, CANE_AXIS), cane_id="4", region=region)
    assert search([own]).candidates
    # A cut region of cane 4 higher up does not make this closing a correct cut of cane 4.
    high = CutRegion(line + 0.1 * CANE_AXIS, (0.01, 0.05), 0.03, np.array([0.005]))
    elsewhere = CutTarget("cut4", cut_pose(p4, APPROACH, CANE_AXIS), cane_id="4", region=high)
    assert not search([elsewhere]).candidates
    # Nor does a region of cane 4 that ends 2 mm above the blade plane: the closing would cross
    # it within the margin the search keeps from a region's ends.
    short = CutRegion(line, (0.01, 0.032), 0.02, np.array([0.005]))
    at_end = CutTarget("cut4", cut_pose(p4, APPROACH, CANE_AXIS), cane_id="4", region=short)
    assert not search([at_end]).candidates

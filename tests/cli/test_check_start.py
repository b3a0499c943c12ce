"""`prunebot check-start`: exit 0 at the plan's start, 2 (worst joint named) elsewhere."""

from __future__ import annotations

from pathlib import Path

import pytest

from prunebot.cli import run
from prunebot.planning.cut_plan import CutPlan
from prunebot.planning.exports import write_exports


@pytest.fixture(scope="module")
def plan_dir(small_plan: CutPlan, tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("plan")
    write_exports(small_plan, folder, ["npz", "json"])
    return folder


def _joints(plan: CutPlan, change_rad: float = 0.0) -> str:
    q = plan.trajectory.q[0].copy()
    q[2] += change_rad
    return ",".join(repr(float(v)) for v in q)


def test_an_arm_at_the_start_matches(
    plan_dir: Path, small_plan: CutPlan, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run(["check-start", str(plan_dir), f"--joints={_joints(small_plan, 0.005)}"]) == 0
    assert capsys.readouterr().out.startswith("start matches: every joint within 0.01 rad")


def test_an_arm_off_the_start_is_refused_naming_the_joint(
    plan_dir: Path, small_plan: CutPlan, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run(["check-start", str(plan_dir), f"--joints={_joints(small_plan, -0.3)}"]) == 2
    err = capsys.readouterr().err.strip()
    joint = small_plan.trajectory.joint_names[2]
    assert err.startswith(f"error: start does not match: {joint} is 0.3000 rad") and "\n" not in err


def test_a_recorded_joint_state_is_checked(
    plan_dir: Path, small_plan: CutPlan, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    names = list(small_plan.trajectory.joint_names)[::-1]
    positions = small_plan.trajectory.q[0][::-1].tolist()
    state = tmp_path / "joint_states.yaml"
    state.write_text(f"name: {names}\nposition: {positions}\nvelocity: []\n---\n")
    assert run(["check-start", str(plan_dir), "--joint-state", str(state)]) == 0
    assert "start matches" in capsys.readouterr().out


def test_positions_are_given_one_way(plan_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["check-start", str(plan_dir)]) == 2
    assert "either --joints" in capsys.readouterr().err

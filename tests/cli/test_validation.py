"""`prunebot validate`, `roll-tune` and `validate-batch` end to end, and bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from prunebot.cli import run
from prunebot.errors import PlanFolderError, RobotMismatchError, SceneFolderError
from prunebot.validation.report import ValidationReport
from prunebot.validation.validator import load_inputs
from tests.validation.helpers import folder_digest


def test_validate_command_passes_a_clean_plan_with_media(
    clean_plan_dir: Path, scene_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = folder_digest(clean_plan_dir), folder_digest(scene_dir)
    out = tmp_path / "out"
    status = run(
        [
            "validate",
            str(clean_plan_dir),
            "--scene",
            str(scene_dir),
            "--out",
            str(out),
            "--fps",
            "1",
        ]
    )
    assert status == 0
    assert "plan PASS" in capsys.readouterr().out
    report = ValidationReport.load(out / "report.json")
    assert report.passed
    for cut in report.cuts:
        assert Path(report.media[f"cut_{cut.cut_id}"]).is_file()
    assert Path(report.media["joints"]).is_file()
    animation = Path(report.media["animation"])
    assert animation.suffix == ".gif" and animation.stat().st_size > 0
    assert (folder_digest(clean_plan_dir), folder_digest(scene_dir)) == before


def test_a_cut_id_with_a_slash_names_a_file_not_a_folder(
    clean_plan_dir: Path, scene_dir: Path, tmp_path: Path
) -> None:
    """A further view's cut (`left/pp3`) gets its picture as cuts/cut_left_pp3.png."""
    plan_dir = tmp_path / "plan"
    shutil.copytree(clean_plan_dir, plan_dir)
    plan = json.loads((plan_dir / "plan.json").read_text())
    first = plan["cuts"][0]["target"]["id"]
    plan["cuts"][0]["target"]["id"] = f"left/{first}"
    (plan_dir / "plan.json").write_text(json.dumps(plan))
    out = tmp_path / "out"
    assert run(["validate", str(plan_dir), "--scene", str(scene_dir), "--out", str(out)]) in (0, 1)
    report = ValidationReport.load(out / "report.json")
    picture = Path(report.media[f"cut_left/{first}"])
    assert picture == out / "cuts" / f"cut_left_{first}.png" and picture.is_file()


def test_validate_command_fails_the_blind_plan_with_status_1(
    blind_plan_dir: Path, scene_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    args = ["validate", str(blind_plan_dir), "--scene", str(scene_dir), "--out", str(out)]
    assert run([*args, "--no-media"]) == 1
    assert "plan FAIL" in capsys.readouterr().out
    report = json.loads((out / "report.json").read_text())
    assert not report["passed"] and report["media"] == {}


def test_bad_input_is_a_clear_error_with_status_2(
    clean_plan_dir: Path, scene_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(PlanFolderError, match="no plan.json"):
        load_inputs(empty, scene_dir)
    with pytest.raises(SceneFolderError, match="scene.json"):
        load_inputs(clean_plan_dir, empty)
    other = tmp_path / "panda_plan"
    shutil.copytree(clean_plan_dir, other)
    plan = json.loads((other / "plan.json").read_text())
    plan["robot"] = "panda_shear"
    (other / "plan.json").write_text(json.dumps(plan))
    with pytest.raises(RobotMismatchError, match="panda_shear"):
        load_inputs(other, scene_dir)
    with pytest.raises(RobotMismatchError, match="ur5_shear"):
        load_inputs(clean_plan_dir, scene_dir, robot="panda")
    (other / "plan.json").write_text("{not json")
    with pytest.raises(PlanFolderError, match="not valid JSON"):
        load_inputs(other, scene_dir)
    capsys.readouterr()
    assert run(["validate", str(empty), "--scene", str(scene_dir), "--no-media"]) == 2
    assert "no plan.json" in capsys.readouterr().err
    assert run(["validate", str(clean_plan_dir), "--no-media"]) == 2
    same = ["validate", str(clean_plan_dir), "--scene", str(scene_dir), "--out", str(scene_dir)]
    assert run(same) == 2
    assert "is the input" in capsys.readouterr().err


def test_roll_tune_sweep_and_fit(
    clean_plan_dir: Path, scene_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sweep"
    args = ["roll-tune", str(clean_plan_dir), "--scene", str(scene_dir), "--out", str(out)]
    # Turned 40 deg either way the blades are too far off square: every cut is wrong.
    assert run([*args, "--range", "-40", "40", "--step", "40", "--stride", "10"]) == 0
    sweep = json.loads((out / "roll_sweep.json").read_text())
    offsets = [round(r["offset_rad"], 6) for r in sweep["rows"]]
    assert len(offsets) == 3 and offsets[1] == 0.0
    passed = [r["cuts_passed"] for r in sweep["rows"]]
    assert passed[1] == len(sweep["cut_ids"]) and passed[0] == passed[2] == 0
    assert (out / "roll_sweep.png").is_file()
    assert "tool_roll_offset_rad: 0.0" in (out / "roll_offset.yaml").read_text()
    csv = tmp_path / "measured.csv"
    csv.write_text("commanded_deg,measured_deg\n10,22\n-170,-158\n85,-83\n0,60\n40,52\n")
    capsys.readouterr()
    assert run(["roll-tune", "--fit", str(csv)]) == 0
    printed = capsys.readouterr().out
    assert "fitted roll offset +12.00 deg from 4/5" in printed
    assert "tool_roll_offset_deg: 12.0" in printed


def test_validate_batch_runs_cases_in_parallel(
    clean_plan_dir: Path,
    blind_plan_dir: Path,
    scene_dir: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    cases = []
    for name, plan in (("clean", clean_plan_dir), ("blind", blind_plan_dir), ("broken", None)):
        case = tmp_path / "cases" / name
        case.mkdir(parents=True)
        (case / "scene").symlink_to(scene_dir)
        if plan is not None:
            (case / "plan").symlink_to(plan)
        cases.append(str(case))
    out = tmp_path / "batch"
    assert run(["validate-batch", *cases, "--out", str(out), "--workers", "2"]) == 1
    printed = capsys.readouterr().out
    assert "pass rate 33%" in printed
    summary = json.loads((out / "batch_summary.json").read_text())
    assert [c["status"] for c in summary["cases"]] == ["passed", "failed", "error"]
    assert summary["summary"]["reason_counts"]["contact"] == 1
    assert (out / "clean" / "report.json").is_file()

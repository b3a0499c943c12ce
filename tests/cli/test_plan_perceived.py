"""`prunebot plan --scene` and `--rgb --depth --camera --segmentation`, end to end."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path
from typing import Any

import pytest
import yaml

from prunebot.cli import run
from prunebot.formats.row_description import load_row_description
from prunebot.formats.scene_folder import SimScene
from prunebot.planning.trellis_obstacles import trellis_obstacles

EXPORTS = ("plan.json", "trajectory.csv", "trajectory.npz", "trajectory_ros2.yaml")


def _check_outputs(out: Path) -> dict[str, object]:
    for name in (*EXPORTS, "program.urscript", "targets.json", "localisation.json"):
        assert (out / name).is_file(), name
    plan: dict[str, object] = json.loads((out / "plan.json").read_text())
    assert plan["gate"]["passed"]  # type: ignore[index]
    stages = plan["statistics"]["stage_times"]  # type: ignore[index]
    for stage in ("perception", "localisation", "candidates", "ordering", "gate"):
        assert stage in stages
    return plan


def test_plan_a_simulated_scene_with_its_meshes(
    sim_scene: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert run(["plan", "--scene", str(sim_scene), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "obstacles: scene" in printed and "cuts planned" in printed
    plan = _check_outputs(out)
    targets = json.loads((out / "targets.json").read_text())
    cuts, skipped = plan["cuts"], plan["skipped"]
    assert len(cuts) + len(skipped) == len(targets) >= 5  # type: ignore[arg-type]
    assert len(cuts) >= 3  # type: ignore[arg-type]
    assert plan["robot"] == "ur5_shear"
    intervals = [t["region"]["interval_m"] for t in targets]  # every target has a region
    assert sum(hi - lo > 0.02 for lo, hi in intervals) >= len(targets) / 2
    regions = json.loads((out / "localisation.json").read_text())["regions"]
    assert set(regions) == {t["id"] for t in targets}


def test_plan_from_images_with_a_png_depth(
    sim_scene: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    inputs = tmp_path / "capture"
    inputs.mkdir()
    for name in ("rgb.png", "depth.png", "camera.yaml", "instances.json"):
        shutil.copy(sim_scene / name, inputs / name)
    out = tmp_path / "out"
    argv = [
        "plan",
        "--rgb",
        str(inputs / "rgb.png"),
        "--depth",
        str(inputs / "depth.png"),
        "--camera",
        str(inputs / "camera.yaml"),
        "--segmentation",
        str(inputs / "instances.json"),
        "--robot",
        "ur5",
        "--out",
        str(out),
    ]
    assert run(argv) == 0
    assert "obstacles: perceived" in capsys.readouterr().out
    plan = _check_outputs(out)
    assert len(plan["cuts"]) >= 3  # type: ignore[arg-type]
    obstacles = json.loads((out / "obstacles.json").read_text())
    assert obstacles["version"] == 1 and len(obstacles["vine"]["canes"]) >= 5


def test_plan_input_modes_are_exclusive_and_complete(sim_scene: Path, tmp_path: Path) -> None:
    out = str(tmp_path / "out")
    both = ["plan", "--scene", str(sim_scene), "--targets", "t.json", "--out", out]
    assert run(both) == 2
    partial = ["plan", "--rgb", str(sim_scene / "rgb.png"), "--out", out]
    assert run(partial) == 2
    bad = ["plan", "--scene", str(sim_scene), "--obstacles", "nope", "--out", out]
    assert run(bad) == 2
    assert run(["plan", "--scene", str(tmp_path), "--out", out]) == 2


def _perceived_plan(
    sim_scene: Path, out: Path, capsys: pytest.CaptureFixture[str], *extra: str
) -> tuple[dict[str, Any], str]:
    argv = ["plan", "--scene", str(sim_scene), "--obstacles", "perceived", "--out", str(out)]
    assert run([*argv, *extra]) == 0
    plan: dict[str, Any] = json.loads((out / "plan.json").read_text())
    return plan, capsys.readouterr().out


def _pieces(printed: str) -> int:
    found = re.search(r"obstacles: perceived \((\d+) pieces\)", printed)
    assert found is not None, printed
    return int(found.group(1))


def _unexplained_blocks(plan: dict[str, Any]) -> int:
    notes = [n for n in plan["notes"] if n.startswith("the seen surface no perceived piece")]
    found = re.search(r"in (\d+) blocks?,", notes[0]) if notes else None
    return int(found.group(1)) if found else 0


def test_the_trellis_joins_perceived_obstacles_unless_left_out(
    sim_scene: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    known, printed = _perceived_plan(sim_scene, tmp_path / "known", capsys)
    blind, printed_blind = _perceived_plan(sim_scene, tmp_path / "blind", capsys, "--no-trellis")
    trellis = load_row_description()
    T_base_row = SimScene.load(sim_scene).T_base_row
    expected = len(trellis_obstacles(trellis, T_base_row).obstacles)
    # Without the row description the wires the camera saw are unexplained surface instead.
    surface, surface_blind = _unexplained_blocks(known), _unexplained_blocks(blind)
    assert surface_blind >= surface
    assert (_pieces(printed) - surface) - (_pieces(printed_blind) - surface_blind) == expected > 0
    notes = known["notes"]
    assert any(f"({expected} pieces)" in n for n in notes)
    assert any("--no-trellis" in n for n in blind["notes"])
    assert known["gate"]["passed"] and blind["gate"]["passed"]


def test_plan_with_a_row_file_and_a_row_pose(
    sim_scene: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    row = load_row_description().model_dump(mode="json")
    row["wires"] = row["wires"][:1]
    row["posts"] = None
    (tmp_path / "row.yaml").write_text(yaml.safe_dump(row), encoding="utf-8")
    # The row pose moves the cordon wire 5 m away: nothing of the trellis is kept.
    pose = {"version": 1, "T_base_row": {"xyz": [5.0, 0.0, -0.8], "rpy": [0.0, 0.0, 0.0]}}
    (tmp_path / "pose.yaml").write_text(yaml.safe_dump(pose), encoding="utf-8")
    extra = ("--row", str(tmp_path / "row.yaml"), "--row-pose", str(tmp_path / "pose.yaml"))
    plan, _ = _perceived_plan(sim_scene, tmp_path / "out", capsys, *extra)
    assert any("0 wires and 0 posts" in n for n in plan["notes"])
    row["wires"][0]["diameter_m"] = float("nan")
    (tmp_path / "row.yaml").write_text(yaml.safe_dump(row), encoding="utf-8")
    argv = ["plan", "--scene", str(sim_scene), "--out", str(tmp_path / "bad"), *extra]
    assert run(argv) == 2
    (line,) = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert line.startswith("error:")
    assert "wires.0.diameter_m" in line and "row.yaml" in line


def test_further_views_join_the_perceived_obstacles(
    sim_scene: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # The capture itself given again as a further view: every cane it sees is explained by the
    # capture's own, so the view adds nothing, and the plan says so.
    view = tmp_path / "again"
    shutil.copytree(sim_scene, view, ignore=shutil.ignore_patterns("meshes"))
    plan, printed = _perceived_plan(sim_scene, tmp_path / "out", capsys, "--view", str(view))
    assert "obstacles from 1 further view: 0 cane pieces from again" in plan["notes"]
    alone, printed_alone = _perceived_plan(sim_scene, tmp_path / "alone", capsys)
    assert _pieces(printed) == _pieces(printed_alone)
    assert not any("further view" in n for n in alone["notes"])

    missing = ["plan", "--scene", str(sim_scene), "--obstacles", "perceived"]
    assert run([*missing, "--view", str(tmp_path / "none"), "--out", str(tmp_path / "x")]) == 2
    assert "view folder" in capsys.readouterr().err


def test_further_views_feed_the_node_count_whatever_the_obstacles(
    sim_scene: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    view = tmp_path / "again"
    shutil.copytree(sim_scene, view, ignore=shutil.ignore_patterns("meshes"))
    out = tmp_path / "out"
    argv = ["plan", "--scene", str(sim_scene), "--view", str(view), "--out", str(out)]
    assert run(argv) == 0  # --obstacles scene, the scene mode's default
    notes = json.loads((out / "plan.json").read_text())["notes"]
    assert not any(n.startswith("--view left unused") for n in notes)
    config = tmp_path / "planning.yaml"
    config.write_text(
        "version: 1\nplanning:\n  view_fusion:\n    nodes: {enabled: false}\n"
        "    cuts: {enabled: false}\n"
    )
    again = tmp_path / "again-out"
    argv = ["plan", "--scene", str(sim_scene), "--view", str(view), "--out", str(again)]
    assert run([*argv, "--config", str(config)]) == 0
    notes = json.loads((again / "plan.json").read_text())["notes"]
    unused = (
        "--view left unused: further views join the node count, make their own cuts and join "
        "perceived obstacles only"
    )
    assert unused in notes

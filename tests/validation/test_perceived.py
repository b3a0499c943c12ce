"""`prunebot validate PLAN --perceived`: a plan made from images, judged against what was seen."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from prunebot.cli import run
from prunebot.errors import PlanFolderError
from prunebot.resources import resolve_robot_file
from prunebot.robot.model import Robot
from prunebot.validation.perceived_scene import perceived_scene
from prunebot.validation.replay import ReplayWorld
from prunebot.validation.report import ValidationReport
from prunebot.validation.validator import load_perceived_inputs
from tests.validation.helpers import folder_digest

EXTRA_CANE = "9999"


@pytest.fixture(scope="session")
def perceived_plan_dir(scene_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`prunebot plan` from the scene's images alone (perceived obstacles, the default)."""
    out = tmp_path_factory.mktemp("perceived") / "plan"
    argv = ["plan", "--robot", "ur5", "--out", str(out)]
    for option, name in (
        ("--rgb", "rgb.png"),
        ("--depth", "depth.npy"),
        ("--camera", "camera.yaml"),
        ("--segmentation", "instances.json"),
    ):
        argv += [option, str(scene_dir / name)]
    if run(argv) != 0:
        raise RuntimeError("planning from the scene's images failed")
    return out


def _copy(plan_dir: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "plan"
    shutil.copytree(plan_dir, copy)
    return copy


def test_a_plan_from_images_validates_against_its_perceived_vine(
    perceived_plan_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = folder_digest(perceived_plan_dir)
    out = tmp_path / "out"
    argv = ["validate", str(perceived_plan_dir), "--perceived", "--out", str(out), "--fps", "1"]
    assert run(argv) == 0
    printed = capsys.readouterr().out
    assert "plan PASS" in printed and "errors relative to perception" in printed
    report = ValidationReport.load(out / "report.json")
    assert report.passed and report.scene_source == "perceived"
    targets = {t["id"]: t for t in json.loads((perceived_plan_dir / "targets.json").read_text())}
    assert len(report.cuts) >= 1
    for cut in report.cuts:
        # The plan cuts at the targets: matched by id, their cane between the jaws inside the
        # target's region (the TCP anywhere in it: the position error is a figure).
        assert cut.matched_by == "id" and cut.reference_cane_id == targets[cut.cut_id]["cane_id"]
        assert cut.verdict == "correct" and cut.position_error_m is not None
        assert [s.label for s in cut.severed] == [f"cane {cut.reference_cane_id}"]
        assert cut.between_jaws and cut.jaw_ray_hits > 0
        assert Path(report.media[f"cut_{cut.cut_id}"]).is_file()
    assert folder_digest(perceived_plan_dir) == before


def test_a_cane_across_an_approach_fails_the_plan(
    perceived_plan_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan_dir = _copy(perceived_plan_dir, tmp_path)
    first = json.loads((plan_dir / "plan.json").read_text())["cuts"][0]
    T = np.asarray(first["candidate"]["T_base_cut"])
    # 6 cm back along the approach (inside the 12 cm standoff), across it along the blade x axis.
    centre = T[:3, 3] - 0.06 * T[:3, 2]
    ends = [centre - 0.08 * T[:3, 0], centre + 0.08 * T[:3, 0]]
    description = json.loads((plan_dir / "obstacles.json").read_text())
    description["vine"]["canes"].append(
        {"id": EXTRA_CANE, "radius": 0.005, "points": [[float(v) for v in p] for p in ends]}
    )
    (plan_dir / "obstacles.json").write_text(json.dumps(description))
    out = tmp_path / "out"
    assert run(["validate", str(plan_dir), "--perceived", "--no-media", "--out", str(out)]) == 1
    assert "plan FAIL" in capsys.readouterr().out
    report = ValidationReport.load(out / "report.json")
    hit = [c for c in report.clearance.contacts if c.body == f"cane {EXTRA_CANE}"]
    assert hit and not any(c.allowed for c in hit)
    assert str(first["target"]["id"]) in {c.cut_id for c in hit}  # (transit too, maybe)
    failed = next(c for c in report.cuts if c.cut_id == first["target"]["id"])
    assert not failed.passed and any(f"cane {EXTRA_CANE}" in r for r in failed.reasons)


def test_bad_input_of_the_perceived_mode_is_a_clear_error(
    perceived_plan_dir: Path, scene_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan_dir = _copy(perceived_plan_dir, tmp_path)
    out = str(tmp_path / "out")
    both = ["validate", str(plan_dir), "--perceived", "--scene", str(scene_dir), "--out", out]
    assert run(both) == 2
    assert "not both" in capsys.readouterr().err
    assert run(["validate", str(plan_dir), "--out", out]) == 2
    assert "--perceived" in capsys.readouterr().err
    (plan_dir / "obstacles.json").unlink()
    assert run(["validate", str(plan_dir), "--perceived", "--out", out]) == 2
    error = capsys.readouterr().err
    assert "obstacles.json" in error and "--scene" in error
    with pytest.raises(PlanFolderError, match="not made from images with perceived obstacles"):
        load_perceived_inputs(plan_dir)


def test_the_perceived_world_has_what_the_description_holds(
    perceived_plan_dir: Path, ur5: Robot, tmp_path: Path
) -> None:
    """Canes as tubes in the base frame, a trellis entry as a static mesh, and no ground."""
    plan_dir = _copy(perceived_plan_dir, tmp_path)
    description = json.loads((plan_dir / "obstacles.json").read_text())
    wire = {"a": [0.6, -0.5, -0.2], "b": [0.6, 0.5, -0.2], "radius": 0.00125}
    description["trellis"] = {
        "capsules": [wire],
        "boxes": [{"center": [0.6, 0.6, -0.3], "size": [0.07, 0.07, 0.6]}],
    }
    (plan_dir / "obstacles.json").write_text(json.dumps(description))
    scene = perceived_scene(plan_dir)
    assert scene.source == "perceived" and scene.robot_name == "ur5_shear" and not scene.ground
    assert np.array_equal(scene.T_base_row, np.eye(4))
    canes = [c for c in description["vine"]["canes"] if not c["id"].endswith("-base")]
    bases = [c["id"] for c in description["vine"]["canes"] if c["id"].endswith("-base")]
    assert bases  # each cane's piece down to its parent: wood of no known cane
    assert [str(c.id) for c in scene.vine.canes] == [c["id"] for c in canes]
    assert {f"vine line {b}" for b in bases} <= {o.label for o in scene.obstacles}
    line = scene.centreline(canes[0]["id"])
    assert line is not None
    assert np.allclose(line.points_base, canes[0]["points"], atol=1e-6)
    targets = json.loads((plan_dir / "targets.json").read_text())
    assert [r.target_id for r in scene.reference_cuts] == [t["id"] for t in targets]
    for reference, target in zip(scene.reference_cuts, targets, strict=True):
        tangent = np.asarray(target["cane_tangent"])
        assert np.allclose(reference.tangent_base, tangent / np.linalg.norm(tangent))
        assert np.allclose(reference.p_base, np.asarray(target["T_base_cut"])[:3, 3])
    with ReplayWorld(scene, ur5, robot_dir=resolve_robot_file("ur5").parent) as world:
        kinds = sorted(info.kind for info in world.bodies.values())
        labels = {info.label for info in world.bodies.values()}
    assert "ground" not in kinds and kinds.count("trellis") == 2
    assert {"trellis capsule 0", "trellis box 0"} <= labels
    # Each cane, and each node piece (a vine capsule with its cane's id), is wood of that cane.
    nodes = description["vine"].get("capsules", [])
    assert nodes and {n["cane_id"] for n in nodes} <= {c["id"] for c in canes}
    assert kinds.count("cane") == len(canes) + len(nodes)


def test_a_line_with_a_non_integer_id_is_wood_of_no_known_cane(
    perceived_plan_dir: Path, tmp_path: Path
) -> None:
    plan_dir = _copy(perceived_plan_dir, tmp_path)
    description = json.loads((plan_dir / "obstacles.json").read_text())
    first = description["vine"]["canes"][0]
    before = perceived_scene(plan_dir)
    first["id"] = "left/3.0"  # as a further view's piece is named
    (plan_dir / "obstacles.json").write_text(json.dumps(description))
    scene = perceived_scene(plan_dir)
    assert len(scene.vine.canes) == len(before.vine.canes) - 1
    (line,) = [o for o in scene.obstacles if o.label == "vine line left/3.0"]
    assert line.kind == "vine" and line.cane_id is None

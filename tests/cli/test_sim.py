from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from prunebot.camera import CameraModel
from prunebot.cli import run
from prunebot.perception.coco import load_coco
from prunebot.planning.scan_views import ARRIVAL_VIEW


def test_generate_end_to_end(
    tmp_path: Path, small_config: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "scene"
    args = ["sim", "generate", "--seed", "4", "--out", str(out), "--robot", "panda"]
    assert run([*args, "--config", str(small_config)]) == 0
    for name in (
        "scene.json",
        "rgb.png",
        "depth.png",
        "depth.npy",
        "camera.yaml",
        "instances.json",
        "ground_truth.json",
        "meshes/trellis.obj",
    ):
        assert (out / name).is_file(), name
    scene = json.loads((out / "scene.json").read_text())
    assert len(list((out / "meshes").glob("*.obj"))) == len(scene["meshes"]["instances"]) + 1
    camera = CameraModel.load_yaml(out / "camera.yaml")
    assert (camera.width, camera.height) == (320, 180)
    rgb = cv2.imread(str(out / "rgb.png"))
    assert rgb.shape == (180, 320, 3)
    depth = np.load(out / "depth.npy")
    png = cv2.imread(str(out / "depth.png"), cv2.IMREAD_UNCHANGED)
    assert png.dtype == np.uint16
    assert np.allclose(png / 1000.0, depth, atol=6e-4)
    segmentation = load_coco(out / "instances.json")
    truth = json.loads((out / "ground_truth.json").read_text())
    assert truth["cuts"] and {"x_px", "p_base", "tangent_base"} <= set(truth["cuts"][0])
    assert len(segmentation.instances) > 10
    # perception reads it
    points = tmp_path / "points.json"
    assert run(["perceive", "--coco", str(out / "instances.json"), "--out", str(points)]) == 0
    assert json.loads(points.read_text())["pruning_points"]
    # refuses to overwrite, unless --force
    assert run([*args, "--config", str(small_config)]) == 2
    assert "not empty" in capsys.readouterr().err
    assert run([*args, "--config", str(small_config), "--force"]) == 0


def test_same_seed_same_files(tmp_path: Path, small_config: Path) -> None:
    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        assert (
            run(
                [
                    "sim",
                    "generate",
                    "--seed",
                    "9",
                    "--out",
                    str(out),
                    "--robot",
                    "panda",
                    "--config",
                    str(small_config),
                ]
            )
            == 0
        )
    for name in ("scene.json", "ground_truth.json", "instances.json", "rgb.png", "depth.npy"):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name
    for mesh in (outs[0] / "meshes").glob("*.obj"):
        assert mesh.read_bytes() == (outs[1] / "meshes" / mesh.name).read_bytes()


@pytest.mark.parametrize("seed", ["abc", "-1", "1.5", str(2**63)])
def test_bad_seed(tmp_path: Path, seed: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["sim", "generate", "--seed", seed, "--out", str(tmp_path / "x")]) == 2
    assert "seed" in capsys.readouterr().err


def test_bad_config_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = tmp_path / "bad.yaml"
    config.write_text("camera:\n  widht: 320\n", encoding="utf-8")
    args = ["sim", "generate", "--seed", "1", "--out", str(tmp_path / "x"), "--config", str(config)]
    assert run(args) == 2
    assert "unknown key 'camera.widht'" in capsys.readouterr().err


def test_generate_with_a_preset(tmp_path: Path, small_config: Path) -> None:
    out = tmp_path / "potted"
    args = ["sim", "generate", "--seed", "2", "--out", str(out), "--preset", "potted"]
    assert run([*args, "--config", str(small_config)]) == 0
    settings = json.loads((out / "scene.json").read_text())["settings"]
    assert settings["scene"]["backdrop"] == "plain" and settings["scene"]["pot"] is not None
    assert settings["camera"]["mount"] == "fixed" and not settings["vine"]["trellis"]["wires"]
    # The preset is merged over --config: its image size stays.
    assert CameraModel.load_yaml(out / "camera.yaml").width == 320
    assert json.loads((out / "ground_truth.json").read_text())["cuts"]
    assert (out / "meshes" / "trellis.obj").is_file()  # the stake and the pot


@pytest.mark.parametrize("command", ["generate", "dataset"])
def test_unknown_preset(tmp_path: Path, command: str, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["sim", command, "--out", str(tmp_path / "x"), "--preset", "nope"]
    args += ["--seed", "1"] if command == "generate" else ["--n", "1"]
    assert run(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:"), err
    assert "scene preset 'nope' does not exist" in err and "potted, vsp_cordon" in err
    assert not (tmp_path / "x").exists()


def test_output_holding_the_input_is_refused(
    tmp_path: Path, small_config: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["sim", "generate", "--seed", "1", "--out", str(small_config.parent), "--force"]
    assert run([*args, "--config", str(small_config)]) == 2
    assert "holds the input" in capsys.readouterr().err


def test_dataset(tmp_path: Path, small_config: Path) -> None:
    out = tmp_path / "set"
    args = ["sim", "dataset", "--n", "3", "--out", str(out), "--split", "0.67", "--robot", "panda"]
    assert run([*args, "--config", str(small_config)]) == 0
    train = json.loads((out / "train.json").read_text())
    val = json.loads((out / "val.json").read_text())
    assert (len(train["images"]), len(val["images"])) == (2, 1)
    ids = [a["id"] for a in train["annotations"] + val["annotations"]]
    assert len(ids) == len(set(ids))
    for image in train["images"] + val["images"]:
        assert (out / image["file_name"]).is_file()
        assert load_coco(
            out / ("train.json" if image in train["images"] else "val.json"), image_id=image["id"]
        ).instances


def test_view_without_a_display(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert run(["sim", "view", "--seed", "1", "--robot", "panda"]) == 2
    assert "display" in capsys.readouterr().err


def test_generate_with_the_scan_views_then_plan_with_them(
    tmp_path: Path, small_config: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "scene"
    args = ["sim", "generate", "--seed", "4", "--out", str(out), "--config", str(small_config)]
    assert run([*args, "--scan"]) == 0
    printed = capsys.readouterr().out
    scan = json.loads((out / "scan.json").read_text())
    taken = [v["name"] for v in scan["views"]]
    assert taken and f"{len(taken)} scan views" in " ".join(printed.split())
    scene = json.loads((out / "scene.json").read_text())
    # The arm came to the capture from its travel pose and looked there first.
    assert scan["arrival"]["route"] is not None
    assert (out / ARRIVAL_VIEW / "rgb.png").is_file()
    assert [v["name"] for v in scene["views"]] == taken
    for name in taken:
        camera = CameraModel.load_yaml(out / "views" / name / "camera.yaml")
        assert np.allclose(camera.T_base_camera, scan["views"][taken.index(name)]["T_base_camera"])
    # The plan perceives every view; without --scan no views and no scan.json.
    plan_dir = tmp_path / "plan"
    argv = ["plan", "--scene", str(out), "--obstacles", "perceived", "--out", str(plan_dir)]
    assert run(argv) == 0
    notes = json.loads((plan_dir / "plan.json").read_text())["notes"]
    assert any(f"obstacles from {len(taken)} further view" in n for n in notes)
    plain = tmp_path / "plain"
    assert (
        run(["sim", "generate", "--seed", "4", "--out", str(plain), "--config", str(small_config)])
        == 0
    )
    assert not (plain / "scan.json").exists() and not (plain / "views").exists()
    assert json.loads((plain / "scene.json").read_text())["views"] == []

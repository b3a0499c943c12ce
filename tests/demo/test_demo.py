from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from prunebot.cli import run
from prunebot.demo.pipeline import demo_sim_settings, load_demo_options
from prunebot.sim.vine_settings import load_sim_settings

SMALL_DEMO = {
    "version": 1,
    "demo": {
        "sim": {
            "camera": {"width": 480, "height": 270},
            "scene": {"other_rows": 0},
            "render": {"texture_size_px": 64},
            "degrade": {"miss_probability": {"node": 0.1}, "false_positives_per_image": 1.0},
        },
        "media": False,
    },
}


def test_shipped_options_degrade_the_simulation() -> None:
    options = load_demo_options()
    settings = demo_sim_settings(options)
    assert settings.degrade.miss_probability["node"] > 0
    assert settings.depth_noise.subpixel_px > 0
    # What the demo does not override stays as config/sim.yaml has it.
    assert settings.camera == load_sim_settings().camera
    assert settings.degrade.min_area_px == load_sim_settings().degrade.min_area_px


def test_demo_runs_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = tmp_path / "demo.yaml"
    config.write_text(yaml.safe_dump(SMALL_DEMO), encoding="utf-8")
    out = tmp_path / "demo"
    assert run(["demo", "--seed", "2", "--out", str(out), "--config", str(config)]) == 0
    assert "prunebot demo" in capsys.readouterr().out
    summary = json.loads((out / "demo.json").read_text())
    assert summary["true_cuts"] >= summary["true_cuts_visible"] > 0
    assert summary["selected"] >= summary["localised"] >= summary["planned"] >= summary["validated"]
    assert (out / "scene" / "detections.json").is_file()  # the degraded segmentation was used
    for name in ("plan.json", "trajectory.csv", "program.urscript", "targets.json"):
        assert (out / "plan" / name).is_file(), name
    report = json.loads((out / "validation" / "report.json").read_text())
    assert report["passed"] == summary["plan_passed"]
    assert sum(c["passed"] for c in report["cuts"]) == summary["validated"]


def test_demo_refuses_a_non_empty_folder_and_bad_seeds(tmp_path: Path) -> None:
    (tmp_path / "keep.txt").write_text("mine")
    assert run(["demo", "--out", str(tmp_path)]) == 2
    assert (tmp_path / "keep.txt").read_text() == "mine"
    assert run(["demo", "--seed", "-1", "--out", str(tmp_path / "new")]) == 2

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from prunebot.cli import run
from prunebot.formats.row_description import load_row_description
from prunebot.pipeline.demo import (
    DemoOptions,
    _plan,
    _segment,
    _simulate,
    _validate,
    demo_settings,
    demo_sim_settings,
    sim_row_description,
)
from prunebot.planning.planning_settings import PlanningSettings
from prunebot.planning.scan_views import ARRIVAL_VIEW
from prunebot.progress import no_progress
from prunebot.resources import config_dir
from prunebot.robot.model import Robot
from prunebot.settings import load_settings
from prunebot.sim.growth import build_trellis
from prunebot.sim.presets import load_preset
from prunebot.sim.vine_settings import SimSettings

from .conftest import SEED, DemoRun, run_demo_cli


def test_shipped_options_degrade_the_simulation() -> None:
    options = load_settings(DemoOptions)
    settings = demo_sim_settings(options)
    assert settings.degrade.miss_probability["node"] > 0
    assert settings.depth_noise.subpixel_px > 0
    # What the demo does not override stays as config/sim.yaml has it.
    assert settings.camera == load_settings(SimSettings).camera
    assert settings.degrade.min_area_px == load_settings(SimSettings).degrade.min_area_px
    # The robot works the vine from several stations along the row, one of them in front of it.
    assert len(options.stations_m) > 1 and 0.0 in options.stations_m


def test_demo_settings_over_a_preset_keep_the_preset_scene() -> None:
    options = load_settings(DemoOptions)
    potted = load_preset("potted")
    settings = demo_sim_settings(options, base=potted)
    assert settings.scene == potted.scene and settings.camera == potted.camera
    assert settings.vine == potted.vine
    assert settings.degrade == demo_sim_settings(options).degrade  # the demo's own noise
    assert demo_sim_settings(options, base=load_preset("vsp_cordon")) == demo_sim_settings(options)


def test_demo_runs_on_the_potted_preset(small_config: Path, tmp_path: Path) -> None:
    demo = run_demo_cli(tmp_path / "demo", small_config, "--preset", "potted")
    assert demo.status == 0, demo.printed
    scene = json.loads((demo.out / "scene" / "scene.json").read_text())["settings"]["scene"]
    assert scene["backdrop"] == "plain" and scene["pot"] is not None
    summary = json.loads((demo.out / "demo.json").read_text())
    assert summary["true_cuts_visible"] > 0 and summary["selected"] > 0
    assert summary["selected"] >= summary["localised"] >= summary["planned"] >= summary["validated"]


def test_demo_refuses_an_unknown_preset(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["demo", "--preset", "nope", "--out", str(tmp_path / "demo")]) == 2
    err = capsys.readouterr().err
    assert "scene preset 'nope' does not exist" in err and "potted, vsp_cordon" in err


def test_demo_runs_end_to_end(single_view: DemoRun) -> None:
    out = single_view.out
    assert single_view.status == 0
    assert "prunebot demo" in single_view.printed
    summary = json.loads((out / "demo.json").read_text())
    assert summary["true_cuts"] >= summary["true_cuts_visible"] > 0
    assert summary["selected"] >= summary["localised"] >= summary["planned"] >= summary["validated"]
    assert (out / "scene" / "detections.json").is_file()  # the degraded segmentation was used
    for name in ("plan.json", "trajectory.csv", "program.urscript", "targets.json"):
        assert (out / "plan" / name).is_file(), name
    report = json.loads((out / "validation" / "report.json").read_text())
    assert report["passed"] == summary["plan_passed"]
    assert sum(c["passed"] for c in report["cuts"]) == summary["validated"]
    # One station: today's layout, and the one station's figures are the summary's.
    assert not (out / "stations").exists()
    (station,) = summary["stations"]
    assert station["offset_m"] == 0.0 and station["planned_earlier"] == 0
    for key in ("true_cuts", "true_cuts_visible", "selected", "localised", "planned"):
        assert station[key] == summary[key], key
    assert station["errors"] == summary["errors"]


def test_the_demo_scans_each_station_and_plans_with_the_views(single_view: DemoRun) -> None:
    out = single_view.out
    scan = json.loads((out / "scene" / "scan.json").read_text())
    shipped = [v["name"] for v in load_settings(PlanningSettings).scan.model_dump()["views"]]
    taken = [v["name"] for v in scan["views"]]
    assert taken and set(taken) | set(scan["skipped"]) == set(shipped)
    assert scan["scan_time_s"] > 0.0
    for name in taken:
        assert (out / "scene" / "views" / name / "depth.npy").is_file()
        assert (out / "scene" / "views" / name / "detections.json").is_file()
    summary = json.loads((out / "demo.json").read_text())
    (station,) = summary["stations"]
    assert station["scan_views"] == len(taken)
    assert summary["scan_time_s"] == pytest.approx(scan["scan_time_s"])
    assert f"({len(taken)} views)" in single_view.printed
    # The arm came from its travel pose to the capture, looking there first.
    assert scan["arrival"]["route"] is not None
    assert (out / "scene" / ARRIVAL_VIEW / "depth.npy").is_file()
    plan = json.loads((out / "plan" / "plan.json").read_text())
    assert any(f"from {len(taken)} further view" in note for note in plan["notes"])
    # The scan's moves were replayed against the true scene; a contact would fail the station.
    checked = json.loads((out / "validation" / "scan_report.json").read_text())
    assert checked["moves"][: len(taken) + 1] == ["arrival", *taken]
    contact_lines = [e for e in summary["errors"] if e.startswith("scan: contact")]
    assert len(contact_lines) == len(checked["contacts"])
    assert checked["passed"] == (not contact_lines)


def test_one_station_reproduces_the_single_view(single_view: DemoRun, tmp_path: Path) -> None:
    """The steps of the single-view demo, run one after the other, give the same results.

    The scene, the segmentation, perception, localisation and the obstacles are compared byte
    for byte. The planner's IK and ordering run under wall-clock budgets, so which IK branch and
    order it finds can change with the machine's load: of the plan, the counts are compared.
    """
    options = load_settings(DemoOptions, single_view.config)
    assert options.stations_m == [0.0]
    settings = demo_settings(options)
    robot = Robot.load("ur5")
    scene = _simulate(SEED, robot, settings, tmp_path, no_progress)
    segmentation = _segment(scene, None, tmp_path)
    planned = _plan(scene, segmentation, robot, settings, tmp_path / "plan")
    report = _validate(tmp_path / "plan", scene, settings, tmp_path / "validation", no_progress)
    out = single_view.out
    for name in ("rgb.png", "depth.npy", "detections.json", "ground_truth.json", "scene.json"):
        assert (out / "scene" / name).read_bytes() == (scene / name).read_bytes(), name
    assert (out / "scene" / "scan.json").read_bytes() == (scene / "scan.json").read_bytes()
    for view in (out / "scene" / "views").iterdir():
        for name in ("depth.npy", "detections.json", "camera.yaml"):
            assert (view / name).read_bytes() == (scene / "views" / view.name / name).read_bytes()
    for name in ("targets.json", "localisation.json", "obstacles.json"):
        assert (out / "plan" / name).read_bytes() == (tmp_path / "plan" / name).read_bytes(), name
    summary = json.loads((out / "demo.json").read_text())
    observed = planned.inputs.observed
    assert observed is not None
    assert summary["selected"] == len(observed.perception.selection.selected)
    assert summary["localised"] == len(observed.localisation.targets)
    truth = json.loads((scene / "ground_truth.json").read_text())["cuts"]
    assert summary["true_cuts"] == len(truth)
    assert summary["true_cuts_visible"] == sum(c["visible"] for c in truth)
    plan = json.loads((out / "plan" / "plan.json").read_text())
    assert summary["planned"] == len(plan["cuts"]) and summary["planned_earlier"] == 0
    assert not any(s["reason"].startswith("planned at") for s in plan["skipped"])
    assert len(plan["cuts"]) + len(plan["skipped"]) == len(planned.plan.cuts) + len(
        planned.plan.skipped
    )
    assert report.cuts_passed <= len(planned.plan.cuts)


def test_demo_refuses_a_non_empty_folder_and_bad_seeds(tmp_path: Path) -> None:
    (tmp_path / "keep.txt").write_text("mine")
    assert run(["demo", "--out", str(tmp_path)]) == 2
    assert (tmp_path / "keep.txt").read_text() == "mine"
    assert run(["demo", "--seed", "-1", "--out", str(tmp_path / "new")]) == 2


@pytest.mark.parametrize("text", ["", "0,,0.4", "0;0.4", "a", "nan", "0,inf", "0.4,0,0.4"])
def test_bad_stations_are_refused(
    text: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "demo"
    assert run(["demo", "--stations", text, "--out", str(out)]) == 2
    assert "--stations" in capsys.readouterr().err
    assert not out.exists()


def test_a_planning_config_given_to_the_demo_takes_effect(
    single_view: DemoRun, tmp_path: Path
) -> None:
    planning = yaml.safe_load((config_dir() / "planning.yaml").read_text(encoding="utf-8"))
    planning["planning"]["ordering"]["policy"] = "bottom-up"
    config = tmp_path / "planning.yaml"
    config.write_text(yaml.safe_dump(planning), encoding="utf-8")
    demo = run_demo_cli(tmp_path / "demo", single_view.config, "--planning-config", str(config))
    assert demo.status == 0
    plan = json.loads((demo.out / "plan" / "plan.json").read_text())
    shipped = json.loads((single_view.out / "plan" / "plan.json").read_text())
    assert plan["statistics"]["ordering_method"] == "bottom-up"
    assert shipped["statistics"]["ordering_method"] != "bottom-up"
    heights = [c["target"]["T_base_cut"][2][3] for c in plan["cuts"]]
    assert heights == sorted(heights)


@pytest.mark.parametrize("option", ["--planning-config", "--validation-config"])
def test_a_bad_settings_file_for_the_demo_is_refused(
    option: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 1\nnot_a_section: {}\n", encoding="utf-8")
    out = tmp_path / "demo"
    assert run(["demo", "--out", str(out), option, str(bad)]) == 2
    assert "error:" in capsys.readouterr().err
    assert not out.exists()


def _rounded(data: object) -> object:
    if isinstance(data, float):
        return round(data, 9)
    if isinstance(data, dict):
        return {k: _rounded(v) for k, v in data.items()}
    if isinstance(data, list | tuple):
        return [_rounded(v) for v in data]
    return data


@pytest.mark.parametrize("preset", ["vsp_cordon", "potted"])
def test_the_demo_plans_with_the_row_description_of_its_simulated_trellis(preset: str) -> None:
    trellis = load_preset(preset).vine.trellis
    row = sim_row_description(trellis)
    true = build_trellis(trellis)
    assert [(w.name, w.height_m, w.lateral_m) for w in row.wires] == [
        (w.name, w.z_m, w.x_m) for w in true.wires
    ]
    posts = row.post_indices(row.row.start_m, row.row.end_m)
    assert [row.post_position_m(k) for k in posts] == pytest.approx([p.y_m for p in true.posts])
    if preset == "vsp_cordon":  # the shipped row description is this trellis
        assert _rounded(row.model_dump()) == _rounded(load_row_description().model_dump())
    else:  # a potted vine: its stake, no wires
        assert row.wires == () and len(posts) == 1

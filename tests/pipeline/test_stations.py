from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from prunebot.errors import ConfigError, InvalidInputError
from prunebot.formats.targets import CutTarget
from prunebot.geometry import Pose
from prunebot.pipeline.demo import (
    DemoOptions,
    StationError,
    _EarlierCut,
    _planned_earlier,
    _StationViews,
    parse_stations,
    station_sim_settings,
    with_stations,
)
from prunebot.pipeline.plan import MovedView
from prunebot.settings import load_settings
from prunebot.sim.vine_settings import SimSettings

from .conftest import SMALL_DEMO, DemoRun, run_demo_cli


def test_a_station_moves_the_base_along_the_row() -> None:
    settings = load_settings(SimSettings)
    assert station_sim_settings(settings, 0.0) is settings
    turned = settings.scene.model_copy(
        update={"T_base_row": Pose(xyz=(0.6, 0.1, -0.8), rpy=(0.0, 0.05, 0.3))}
    )
    settings = settings.model_copy(update={"scene": turned})
    moved = station_sim_settings(settings, 0.4)
    T_row_base = np.linalg.inv(settings.scene.T_base_row.matrix())
    T_row_moved = np.linalg.inv(moved.scene.T_base_row.matrix())
    # The base moves 0.4 m along the row's +y, turned as before; nothing else changes.
    np.testing.assert_allclose(T_row_moved[:3, 3] - T_row_base[:3, 3], [0.0, 0.4, 0.0], atol=1e-12)
    np.testing.assert_allclose(T_row_moved[:3, :3], T_row_base[:3, :3], atol=1e-12)
    assert moved.model_copy(update={"scene": turned}) == settings


def test_stations_are_parsed_and_checked(tmp_path: Path) -> None:
    assert parse_stations("-0.5, 0,0.5") == [-0.5, 0.0, 0.5]
    assert with_stations(load_settings(DemoOptions), [0.2]).stations_m == [0.2]
    for text, problem in (("0,x", "'x'"), ("0,0", "more than once"), ("nan", "finite")):
        with pytest.raises(StationError, match=problem):
            parse_stations(text)
    assert issubclass(StationError, InvalidInputError)
    with pytest.raises(StationError, match="at least one"):
        with_stations(load_settings(DemoOptions), [])
    config = tmp_path / "demo.yaml"
    for bad in ([], [0.0, 0.0], "front"):
        data = {"version": 1, "demo": {**SMALL_DEMO["demo"], "stations_m": bad}}
        config.write_text(yaml.safe_dump(data), encoding="utf-8")
        with pytest.raises(ConfigError, match="stations"):
            load_settings(DemoOptions, config)


def test_a_cut_planned_at_an_earlier_station_is_left_out() -> None:
    T_base_row = Pose(xyz=(0.65, -0.4, -0.8)).matrix()  # the base 0.4 m along the row
    earlier = [_EarlierCut(0, "pp7", np.array([0.0, 0.5, 1.0]))]
    exclude = _planned_earlier(earlier, T_base_row, 0.03)
    assert exclude is not None and _planned_earlier([], T_base_row, 0.03) is None

    def target(p_row: list[float]) -> CutTarget:
        p_base = T_base_row[:3, :3] @ np.array(p_row) + T_base_row[:3, 3]
        return CutTarget(id="pp1", T_base_cut=pin.SE3(np.eye(3), p_base), cane_id="3")

    assert (
        exclude(target([0.0, 0.52, 1.0]))
        == "planned at station 0 as pp7 (20 mm away in the row frame)"
    )
    assert exclude(target([0.0, 0.54, 1.0])) is None


def _scene(run: DemoRun, k: int) -> dict:  # type: ignore[type-arg]
    return json.loads((run.out / "stations" / str(k) / "scene" / "scene.json").read_text())


def _true_cuts(run: DemoRun, k: int) -> list[dict]:  # type: ignore[type-arg]
    path = run.out / "stations" / str(k) / "scene" / "ground_truth.json"
    cuts: list[dict] = json.loads(path.read_text())["cuts"]  # type: ignore[type-arg]
    return cuts


def test_two_stations_run_end_to_end(two_stations: DemoRun) -> None:
    run = two_stations
    assert run.status == 0
    assert "2 stations" in run.printed and "planned at station 0" in run.printed
    assert sorted(p.name for p in run.out.iterdir()) == ["demo.json", "stations"]
    for k in (0, 1):
        folder = run.out / "stations" / str(k)
        for name in ("scene/scene.json", "plan/plan.json", "plan/trajectory.csv"):
            assert (folder / name).is_file(), (k, name)
        assert (folder / "validation" / "report.json").is_file()
    # The same vine at both stations; only the base moved, 0.4 m along the row.
    assert _scene(run, 0)["vine"] == _scene(run, 1)["vine"]
    T0, T1 = (np.array(_scene(run, k)["T_base_row"]) for k in (0, 1))
    np.testing.assert_allclose(np.linalg.inv(T1)[:3, 3] - np.linalg.inv(T0)[:3, 3], [0, 0.4, 0])
    truth0, truth1 = _true_cuts(run, 0), _true_cuts(run, 1)
    assert [c["point_id"] for c in truth0] == [c["point_id"] for c in truth1]
    np.testing.assert_allclose([c["p_row"] for c in truth0], [c["p_row"] for c in truth1])
    # Each station's plan starts and ends at its capture configuration.
    for k in (0, 1):
        with (run.out / "stations" / str(k) / "plan" / "trajectory.csv").open() as f:
            rows = [[float(v) for v in row[1:7]] for row in list(csv.reader(f))[1:]]
        q_capture = _scene(run, k)["robot"]["q_capture"]
        np.testing.assert_allclose(rows[0], q_capture, atol=1e-9)
        np.testing.assert_allclose(rows[-1], q_capture, atol=1e-9)


def test_the_second_station_joins_the_first_station_s_views(two_stations: DemoRun) -> None:
    plan = json.loads((two_stations.out / "stations" / "1" / "plan" / "plan.json").read_text())
    (note,) = [n for n in plan["notes"] if n.startswith("obstacles from")]
    views = sorted(
        p.name for p in (two_stations.out / "stations" / "0" / "scene" / "views").iterdir()
    )
    assert f"from {2 * len(views) + 1} further views" in note  # `earlier_views` is on by default
    assert "from station 0/capture" in note
    assert all(f"from station 0/{name}" in note for name in views)
    # Station 1 gets station 0's views, carried by the base's move along the row.
    views = _StationViews(
        0,
        (MovedView("capture", Path("s0/scene"), np.eye(4)),),
        T_base_row=np.eye(4),
    )
    T1 = np.eye(4)
    T1[1, 3] = -0.4  # the row frame seen from a base 0.4 m further along it
    (moved,) = views.moved_to(T1)
    assert moved.name == "station 0/capture" and moved.folder == Path("s0/scene")
    np.testing.assert_allclose(moved.T_base_from, T1)


def test_two_stations_never_plan_a_cut_twice(two_stations: DemoRun) -> None:
    summary = json.loads((two_stations.out / "demo.json").read_text())
    first, second = summary["stations"]
    assert second["planned_earlier"] > 0  # the views overlap
    plan = json.loads((two_stations.out / "stations" / "1" / "plan" / "plan.json").read_text())
    reasons = [s["reason"] for s in plan["skipped"] if s["reason"].startswith("planned at")]
    assert len(reasons) == second["planned_earlier"]
    assert all(r.startswith("planned at station 0 as ") for r in reasons)
    # No cut of station 1 lies near one of station 0, and no true cut is planned twice.
    p0 = np.array([c["p_row"] for c in first["cuts"]]).reshape(-1, 3)
    for cut in second["cuts"]:
        assert np.min(np.linalg.norm(p0 - cut["p_row"], axis=1), initial=np.inf) > 0.03
    matched = [
        c["true_cut"] for s in summary["stations"] for c in s["cuts"] if c["true_cut"] is not None
    ]
    assert len(matched) == len(set(matched))


def test_two_station_counts_add_up(two_stations: DemoRun, single_view: DemoRun) -> None:
    summary = json.loads((two_stations.out / "demo.json").read_text())
    stations = summary["stations"]
    assert [s["offset_m"] for s in stations] == [0.0, 0.4]
    for key in ("selected", "localised", "planned", "validated", "planned_earlier"):
        assert summary[key] == sum(s[key] for s in stations), key
    for key in ("planning_time_s", "execution_time_s"):
        assert summary[key] == pytest.approx(sum(s[key] for s in stations)), key
    assert summary["plan_passed"] == all(s["plan_passed"] for s in stations)
    # True cuts once; visible: in the image of either station.
    assert all(s["true_cuts"] == summary["true_cuts"] for s in stations)
    visible = {c["point_id"] for k in (0, 1) for c in _true_cuts(two_stations, k) if c["visible"]}
    assert summary["true_cuts_visible"] == len(visible)
    assert max(s["true_cuts_visible"] for s in stations) <= len(visible) <= summary["true_cuts"]
    assert len(summary["errors"]) == sum(len(s["errors"]) for s in stations)
    for k, station in enumerate(stations):
        report = json.loads(
            (two_stations.out / "stations" / str(k) / "validation" / "report.json").read_text()
        )
        assert sum(c["passed"] for c in report["cuts"]) == station["validated"]
        assert sum(c["passed"] for c in station["cuts"]) == station["validated"]
    # Station 0 is the single view: what it perceives does not depend on what comes after.
    for name in ("scene/ground_truth.json", "scene/rgb.png", "plan/targets.json"):
        first = (two_stations.out / "stations" / "0" / name).read_bytes()
        assert first == (single_view.out / name).read_bytes(), name


def test_without_earlier_views_each_station_perceives_its_own_views_only(
    tmp_path: Path, two_stations: DemoRun
) -> None:
    data = yaml.safe_load(two_stations.config.read_text())
    data["demo"]["earlier_views"] = False
    config = tmp_path / "demo.yaml"
    config.write_text(yaml.safe_dump(data), encoding="utf-8")
    run = run_demo_cli(tmp_path / "demo", config, "--stations", "0,0.4")
    assert run.status == 0, run.printed
    plan = json.loads((run.out / "stations" / "1" / "plan" / "plan.json").read_text())
    (note,) = [n for n in plan["notes"] if n.startswith("obstacles from")]
    views = sorted(p.name for p in (run.out / "stations" / "1" / "scene" / "views").iterdir())
    assert "station 0" not in note and f"from {len(views)} further views" in note

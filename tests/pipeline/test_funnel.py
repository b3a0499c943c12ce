"""The funnel: every true cut in exactly one stage, on a demo run and on hand-made station files."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from prunebot.formats.cut_region import CutRegion
from prunebot.formats.ground_truth import load_ground_truth
from prunebot.formats.targets import CutTarget, save_targets
from prunebot.pipeline.demo import funnel_settings
from prunebot.pipeline.funnel import (
    STAGES,
    CutFate,
    Funnel,
    FunnelSettings,
    StationFiles,
    _short,
    _Skipped,
    _skipped_stage,
    _StationView,
    funnel_line,
    merge_funnels,
    station_funnel,
)
from prunebot.pipeline.oracle import oracle_target_id, oracle_targets
from prunebot.settings import load_settings
from prunebot.validation.report import CutResult, SeveredPart, ValidationReport
from prunebot.validation.settings import ValidationSettings

from .conftest import DemoRun


def _files(out: Path) -> StationFiles:
    return StationFiles(out / "scene", out / "plan", out / "validation" / "report.json")


def _check_partition(funnel: dict[str, Any], point_ids: list[int]) -> None:
    """Each true cut in exactly one stage; the stages in order, summing to the true cuts."""
    assert list(funnel["stages"]) == list(STAGES)
    assert sum(funnel["stages"].values()) == funnel["true_cuts"] == len(point_ids)
    assert sorted(f["point_id"] for f in funnel["fates"]) == sorted(point_ids)
    for stage in STAGES:
        assert funnel["stages"][stage] == sum(f["stage"] == stage for f in funnel["fates"])
    assert sum(funnel["reasons"].values()) == funnel["true_cuts"]


def test_the_demo_writes_each_true_cut_in_one_stage(single_view: DemoRun) -> None:
    summary = json.loads((single_view.out / "demo.json").read_text())
    truth = load_ground_truth(single_view.out / "scene").cuts
    ids = [c.point_id for c in truth]
    (station,) = summary["stations"]
    _check_partition(station["funnel"], ids)
    _check_partition(summary["funnel"], ids)
    assert summary["funnel"]["stages"] == station["funnel"]["stages"]
    assert "funnel:" in single_view.printed and " true cuts: " in single_view.printed
    # A cut the camera does not see is lost first; one it sees is never "not in any image".
    visible = {c.point_id for c in truth if c.visible}
    for fate in summary["funnel"]["fates"]:
        if fate["point_id"] in visible:
            assert fate["stage"] != "not in any image"
    # Every done cut was severed by a correct closing of the report; the closings add up.
    report = json.loads((single_view.out / "validation" / "report.json").read_text())
    verdicts = {c["cut_id"]: c["verdict"] for c in report["cuts"]}
    for fate in summary["funnel"]["fates"]:
        assert (fate["stage"] == "done") == bool(fate["cut_by"])
        assert all(verdicts[c.split(":", 1)[1]] == "correct" for c in fate["cut_by"])
    assert summary["funnel"]["closings"] == {
        v: report["verdicts"][v] for v in ("correct", "wrong", "missed", "redundant")
    }
    assert sum(summary["funnel"]["wrong_cuts"].values()) == report["verdicts"]["wrong"]
    # The funnel read again from the files is the one the demo wrote.
    settings = funnel_settings(load_settings(ValidationSettings))
    again = station_funnel(_files(single_view.out), settings)
    assert again.stages == station["funnel"]["stages"]


def _report(base: ValidationReport, cuts: list[CutResult]) -> ValidationReport:
    return base.model_copy(update={"cuts": cuts})


def _closing(cut_id: str, verdict: str, severed: list[SeveredPart]) -> CutResult:
    return CutResult(
        cut_id=cut_id,
        cane_id="0",
        t_shear_close=1.0,
        matched_by="distance",
        reference_cane_id=None,
        match_distance_m=0.0,
        position_error_m=0.0,
        centreline_offset_m=0.0,
        roll_error_rad=0.0,
        squareness_error_rad=0.0,
        jaw_crossing_tcp_m=None,
        between_jaws=verdict == "correct",
        jaw_ray_hits=0,
        jaw_rays=0,
        forbidden_contacts=[],
        verdict=verdict,
        severed=severed,
        passed=verdict == "correct",
        reasons=[] if verdict == "correct" else ["made up"],
    )


def _moved(target: CutTarget, offset_base: np.ndarray) -> CutTarget:
    region = target.cut_region
    moved = CutRegion(
        region.centre_line_base + offset_base, region.interval_m, region.nominal_m, region.radius_m
    )
    return CutTarget(
        id=target.id,
        T_base_cut=target.T_base_cut,
        cane_id=target.cane_id,
        pixel=target.pixel,
        region=moved,
    )


def _below_kept_node(target: CutTarget, view: _StationView, cut_id: int) -> CutTarget:
    """The target with its region on the internode below the true cut's kept node."""
    region = view.regions[cut_id]
    points, arcs = view.cane_base(region.cane_id)
    s = np.linspace(0.0, max(0.5 * region.kept_s_m, 1e-3), 5)
    line = np.column_stack([np.interp(s, arcs, points[:, k]) for k in range(3)])
    length = float(np.linalg.norm(np.diff(line, axis=0), axis=1).sum())
    wrong = CutRegion(line, (0.0, length), 0.5 * length, np.full(5, target.cane_radius))
    return CutTarget(
        id=target.id,
        T_base_cut=target.T_base_cut,
        cane_id=target.cane_id,
        pixel=target.pixel,
        region=wrong,
    )


def test_hand_made_station_files_land_in_their_stages(single_view: DemoRun, tmp_path: Path) -> None:
    """True cuts sent on purpose to each stage, read back from the files."""
    out = tmp_path / "station"
    shutil.copytree(single_view.out / "scene", out / "scene")
    (out / "plan").mkdir()
    (out / "validation").mkdir()
    files = _files(out)
    settings = FunnelSettings()
    oracle = {t.id: t for t in oracle_targets(files.scene)}
    truth = load_ground_truth(files.scene).cuts
    # Cuts whose pixel lies on their own cane only, on canes with one true cut each.
    per_cane = {c.cane_id: sum(d.cane_id == c.cane_id for d in truth) for c in truth}
    view = _StationView.load(files, settings)  # no targets.json yet: the truth alone
    clean = [
        c
        for c in truth
        if c.visible and per_cane[c.cane_id] == 1 and view.canes_at((c.x_px, c.y_px)) == {c.cane_id}
    ]
    assert len(clean) >= 8, "the small scene should show eight clean true cuts"
    a, b, c, d, e, f, g, h = clean[:8]
    t = {k: oracle[oracle_target_id(k.point_id)] for k in (a, b, e, f, g, h)}
    ray = view.camera.T_base_camera[:3, 3] - t[b].p_base_cut
    targets = [
        t[a],
        _moved(t[b], 0.05 * ray / np.linalg.norm(ray)),  # 5 cm along the ray: the same pixel
        _below_kept_node(oracle[oracle_target_id(d.point_id)], view, d.point_id),
        t[e],
        t[f],
        t[g],
        t[h],
    ]
    save_targets(targets, out / "plan" / "targets.json")
    failure = {
        "point_id": c.point_id,
        "cane_id": 1,
        "pixel": [c.x_px, c.y_px],
        "reason": "no depth: hole",
    }
    (out / "plan" / "localisation.json").write_text(json.dumps({"failures": [failure]}))
    plan = {
        "schema": "prunebot.plan/1",
        "cuts": [
            {"target": {"id": t[k].id, "T_base_cut": t[k].T_base_cut.homogeneous.tolist()}}
            for k in (e, f)
        ],
        "skipped": [
            {
                "target_id": t[a].id,
                "reason": "no valid candidate; deciding rejection: out of reach where the shear "
                "fits (2 of 12 rejections got this far); most common rejection: out of reach",
                "search": {
                    "rejections": {
                        "out of reach": 7,
                        "shear collision at the cut": 3,
                        "out of reach where the shear fits": 2,
                    }
                },
            },
            {"target_id": t[g].id, "reason": "planned at station 0 as pp4 (3 mm away)"},
            {"target_id": t[h].id, "reason": "safety gate: collision at t = 1.250 s: link"},
        ],
    }
    (out / "plan" / "plan.json").write_text(json.dumps(plan))
    base = ValidationReport.load(single_view.out / "validation" / "report.json")
    right = SeveredPart(
        label=f"cane {f.cane_id}",
        cane_id=str(f.cane_id),
        judged="correct",
        text="inside its cut region",
    )
    cordon = SeveredPart(label="cordon 1", cane_id=None, judged="wrong", text="cordon 1")
    closings = [
        _closing(t[e].id, "missed", []),
        _closing(t[f].id, "correct", [right]),
        _closing("stray", "wrong", [cordon]),
    ]
    _report(base, closings).save(files.report)

    funnel = station_funnel(files, settings, station=3)
    fates = {fate.point_id: fate for fate in funnel.fates}
    expected = {
        a: "no candidate: out of reach where the shear fits",
        b: "localisation missed the cane",
        c: "not localised: no depth",
        d: "wrong internode",
        e: "failed validation: missed",
        f: "done",
        g: "left out: planned earlier",
        h: "gate: safety gate: collision",
    }
    for cut, label in expected.items():
        assert fates[cut.point_id].label == label, cut.point_id
        assert fates[cut.point_id].station == 3
    assert fates[f.point_id].cut_by == (f"3:{t[f].id}",)
    for cut in truth:
        if cut not in expected:
            assert fates[cut.point_id].stage in ("perception missed it", "not in any image")
            assert (fates[cut.point_id].stage == "not in any image") == (not cut.visible)
    assert sum(funnel.stages.values()) == funnel.true_cuts == len(truth)
    assert funnel.closings == {"correct": 1, "wrong": 1, "missed": 1, "redundant": 0}
    assert funnel.wrong_cuts == {"the cordon": 1}
    line = funnel_line(funnel)
    assert f"{len(truth)} true cuts:" in line and "1 done" in line and "1 wrong cuts" in line


def _fate(point_id: int, stage: str, reason: str = "", cut_by: tuple[str, ...] = ()) -> CutFate:
    return CutFate(point_id, 1, stage, reason, 0, None, cut_by)


def _funnel(fates: list[CutFate], wrong: int = 0) -> Funnel:
    stages = {s: sum(f.stage == s for f in fates) for s in STAGES}
    closings = {"correct": 0, "wrong": wrong, "missed": 0, "redundant": 0}
    return Funnel(
        len(fates), stages, {}, closings, {"the cordon": wrong} if wrong else {}, 0, fates
    )


def test_stations_merge_to_each_cut_s_furthest_stage() -> None:
    first = _funnel(
        [
            _fate(1, "done", cut_by=("0:pp1",)),
            _fate(2, "no candidate", "out of reach"),
            _fate(3, "not in any image"),
        ],
        wrong=1,
    )
    second = _funnel(
        [
            _fate(1, "done", cut_by=("1:pp9",)),
            _fate(2, "perception missed it"),
            _fate(3, "gate", "no transit"),
        ],
        wrong=2,
    )
    merged = merge_funnels([first, second])
    fates = {f.point_id: f for f in merged.fates}
    assert fates[1].stage == "done" and fates[1].cut_by == ("0:pp1", "1:pp9")
    assert fates[2].label == "no candidate: out of reach"
    assert fates[3].label == "gate: no transit"
    assert merged.true_cuts == 3 and sum(merged.stages.values()) == 3
    assert merged.repeats == 1  # cut 1 cut again at the second station
    assert merged.closings["wrong"] == 3 and merged.wrong_cuts == {"the cordon": 3}
    with pytest.raises(ValueError, match="at least one"):
        merge_funnels([])


def test_reasons_lose_their_figures() -> None:
    assert _short("approach line: differential IK lost the line at 35 mm") == (
        "approach line: differential IK lost the line"
    )
    assert _short("shear collision at the cut (cane 7)") == "shear collision at the cut"
    search = {"rejections": {"out of reach": 1, "arm collision at the cut": 4}}
    assert _skipped_stage(_Skipped("no valid candidate", search)) == (
        "no candidate",
        "arm collision at the cut",
    )
    assert _skipped_stage(_Skipped("unreachable: no IK solution", {"rejections": {}})) == (
        "no candidate",
        "no IK solution",
    )
    dominated = _Skipped("dominated: cut 'pp3' on cane '4' removes this wood", None)
    assert _skipped_stage(dominated) == ("no candidate", "dominated")
    transit = _Skipped("no transit to the pre-cut pose: RRTConnect found no path in 0.50 s", None)
    assert _skipped_stage(transit) == ("gate", "no transit to the pre-cut pose")


def test_a_search_stopped_on_its_budget_says_so() -> None:
    rejections = {"shear collision at the cut": 9, "arm collision at the cut": 4}
    searched = _Skipped(
        "no valid candidate", {"rejections": rejections, "stopped": "all samples tried"}
    )
    assert _skipped_stage(searched) == ("no candidate", "arm collision at the cut")
    stopped = _Skipped("no valid candidate", {"rejections": rejections, "stopped": "IK budget"})
    assert _skipped_stage(stopped) == ("no candidate", "arm collision at the cut, IK budget spent")

"""The view's content for a small plan: robot links, vine pieces, cut frames, the timeline."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from prunebot.errors import PlanFolderError, RobotMismatchError
from prunebot.formats.plan_folder import load_plan
from prunebot.formats.scene_folder import SimScene
from prunebot.robot.model import Robot
from prunebot.validation.report import ContactRecord, ValidationReport
from prunebot.viewer.scene_content import (
    VERDICT_COLOURS,
    ContactMark,
    MeshPiece,
    contact_marks,
    geometry_poses,
    load_view_content,
    pieces_touched,
    planned_vine,
)
from tests.viewer.conftest import write_perceived_files


def test_the_content_of_a_small_plan_with_its_scene_and_report(
    blind_plan_dir: Path,
    scene_dir: Path,
    blind_report_path: Path,
    blind_report: ValidationReport,
    ur5: Robot,
) -> None:
    content = load_view_content(blind_plan_dir, scene_dir=scene_dir, report_path=blind_report_path)
    plan = load_plan(blind_plan_dir)
    # Robot links: every visual geometry of the arm and the shear, named by its link.
    geometries = [str(g.name) for g in ur5.visual_model.geometryObjects]
    assert [link.name for link in content.links] == geometries
    assert {"shoulder_link", "wrist_3_link", "shear_body"} <= {link.link for link in content.links}
    assert all(len(link.faces) > 0 for link in content.links)
    # Vine pieces: one per scene mesh, and the trellis, labelled as the report names bodies.
    scene = SimScene.load(scene_dir)
    true = content.vine_of("true")
    assert len(true) == len(scene.vine_meshes) + 1
    assert sum(p.label == "trellis" for p in true) == 1
    assert {f"cane {c['id']}" for c in scene.vine_document["canes"]} <= {p.label for p in true}
    assert content.vine_of("planned") == ()
    assert any("no perceived vine" in note for note in content.notes)
    # One frame per cut, at the pose the planner realised, with its verdict.
    assert len(plan.cuts) >= 2
    assert [c.cut_id for c in content.planned_cuts] == [c.id for c in plan.cuts]
    for mark, cut in zip(content.planned_cuts, plan.cuts, strict=True):
        np.testing.assert_allclose(mark.T_base_cut, cut.T_base_planned)
        assert mark.approach_m is not None and len(mark.approach_m) >= 2
        assert mark.retreat_m is not None and len(mark.retreat_m) >= 2
        assert mark.t_shear_close_s == cut.t_shear_close
    verdicts = {c.cut_id: c.verdict for c in blind_report.cuts}
    assert {m.cut_id: m.verdict for m in content.planned_cuts} == verdicts
    assert all(m.colour == VERDICT_COLOURS[m.verdict] for m in content.cuts)
    # The report's contacts, with the bodies of the true vine they name.
    assert [(c.robot_link, c.body) for c in content.contacts] == [
        (c.robot_link, c.body)
        for c in sorted(blind_report.clearance.contacts, key=lambda c: c.t_start)
    ]
    assert all(pieces_touched(content.vine, c.body) for c in content.contacts)
    # The timeline spans the trajectory; the poses are those of the robot at each sample.
    timeline = content.timeline
    assert timeline.duration_s == pytest.approx(plan.duration)
    assert len(timeline.t_s) == len(plan.t)
    assert [t for t, _ in timeline.events] == [e.t for e in plan.events]
    i = len(plan.t) // 2
    expected = geometry_poses(ur5, plan.q[i])
    for name, poses in timeline.link_poses.items():
        assert poses.shape == (len(plan.t), 4, 4)
        np.testing.assert_allclose(poses[i], expected[name], atol=1e-9)


def test_the_approach_path_ends_at_the_cut_pose(blind_plan_dir: Path, ur5: Robot) -> None:
    content = load_view_content(blind_plan_dir)
    for mark in content.planned_cuts:
        assert mark.approach_m is not None and mark.retreat_m is not None
        np.testing.assert_allclose(mark.approach_m[-1], mark.T_base_cut[:3, 3], atol=2e-3)
        np.testing.assert_allclose(mark.retreat_m[0], mark.T_base_cut[:3, 3], atol=2e-3)


def test_without_a_report_the_cuts_are_unvalidated(blind_plan_dir: Path) -> None:
    content = load_view_content(blind_plan_dir)
    assert content.cuts and all(c.verdict == "unvalidated" for c in content.cuts)
    assert content.contacts == ()
    assert any("no validation report" in note for note in content.notes)


def test_the_perceived_vine_of_a_plan_folder(blind_plan_dir: Path, tmp_path: Path) -> None:
    plan_dir = tmp_path / "plan"
    shutil.copytree(blind_plan_dir, plan_dir)
    write_perceived_files(plan_dir)
    pieces = planned_vine(plan_dir, required=True)
    labels = [p.label for p in pieces]
    assert labels[:2] == ["cane 3", "cane 4"]
    assert len(pieces) == 4  # two canes, the box, the trellis capsule
    assert all(p.source == "planned" and len(p.faces) > 0 for p in pieces)
    content = load_view_content(plan_dir, perceived=True)
    assert len(content.vine_of("planned")) == 4


def test_a_skipped_target_is_shown_with_the_planners_reason(
    blind_plan_dir: Path, tmp_path: Path
) -> None:
    plan_dir = tmp_path / "plan"
    shutil.copytree(blind_plan_dir, plan_dir)
    write_perceived_files(plan_dir)
    data = json.loads((plan_dir / "plan.json").read_text())
    data["skipped"] = [{"target_id": "t0", "reason": "no collision-free approach"}]
    (plan_dir / "plan.json").write_text(json.dumps(data))
    content = load_view_content(plan_dir)
    skipped = [c for c in content.cuts if c.verdict == "skipped"]
    assert [c.cut_id for c in skipped] == ["t0"]
    assert "no collision-free approach" in skipped[0].reasons[0]
    assert skipped[0].interval_m is not None and len(skipped[0].interval_m) == 2
    np.testing.assert_allclose(skipped[0].interval_m[0], [0.5, 0.0, 0.37])
    assert len(content.planned_cuts) == len(content.cuts) - 1


def test_perceived_needs_the_perceived_vine(blind_plan_dir: Path) -> None:
    with pytest.raises(PlanFolderError, match="obstacles.json"):
        load_view_content(blind_plan_dir, perceived=True)


def test_a_report_of_another_robot_is_refused(
    blind_plan_dir: Path, blind_report: ValidationReport, tmp_path: Path
) -> None:
    path = tmp_path / "report.json"
    blind_report.model_copy(update={"robot": "panda_shear"}).save(path)
    with pytest.raises(RobotMismatchError, match="panda_shear"):
        load_view_content(blind_plan_dir, report_path=path)


def test_contacts_and_the_closest_approach_from_the_report(
    blind_report: ValidationReport,
) -> None:
    contact = {
        "robot_link": "shear_body",
        "body": "cordon 2",
        "t_start": 1.0,
        "t_end": 1.5,
        "min_distance_m": -0.002,
        "allowed": False,
        "cut_id": None,
    }
    clearance = blind_report.clearance.model_copy(
        update={
            "contacts": [ContactRecord(**contact)],
            "min_clearance_m": 0.004,
            "min_clearance_t": 2.0,
            "min_clearance_body": "cane 7",
            "min_clearance_link": "wrist_3_link",
        }
    )
    marks = contact_marks(blind_report.model_copy(update={"clearance": clearance}))
    assert [(m.kind, m.body) for m in marks] == [("contact", "cordon 2"), ("near miss", "cane 7")]
    assert marks[0].active_at(1.2) and not marks[0].active_at(1.6)
    assert marks[0].active_at(1.6, margin_s=0.2)
    assert "forbidden" in marks[0].text and "-2.0 mm" in marks[0].text


def test_a_report_body_names_the_pieces_it_touches() -> None:
    def piece(label: str) -> MeshPiece:
        return MeshPiece(label, "true", np.zeros((3, 3)), np.array([[0, 1, 2]]), (0, 0, 0))

    vine = [piece("cane 3"), piece("node 31"), piece("trellis")]
    assert [p.label for p in pieces_touched(vine, "cane 3")] == ["cane 3"]
    assert [p.label for p in pieces_touched(vine, "post 1")] == ["trellis"]
    assert [p.label for p in pieces_touched(vine, "wires")] == ["trellis"]
    assert pieces_touched(vine, "cane 9") == ()


def test_a_contact_mark_reads_as_one_line() -> None:
    mark = ContactMark("ee_link", "cane 4", 0.5, 0.75, 0.003, "near miss", False)
    assert mark.text == "near miss: ee_link with cane 4 at 0.50-0.75 s (+3.0 mm)"

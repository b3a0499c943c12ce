"""A station's scan moves replayed against the scene (`prunebot.validation.scan_check`)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from prunebot.errors import PlanFolderError
from prunebot.formats.scene_folder import SimScene
from prunebot.validation.scan_check import check_scan
from prunebot.validation.settings import ValidationSettings


def _scan_file(path: Path, routes: dict[str, list[np.ndarray]], back: list[np.ndarray]) -> Path:
    views = [
        {"name": name, "q": route[-1].tolist(), "route": np.asarray(route).tolist()}
        for name, route in routes.items()
    ]
    data = {"views": views, "return_route": np.asarray(back).tolist(), "skipped": {}}
    path.write_text(json.dumps(data))
    return path


def test_a_scan_that_stays_clear_of_the_vine_passes(
    scene_dir: Path, settings: ValidationSettings, tmp_path: Path
) -> None:
    q = SimScene.load(scene_dir).q_capture
    nudged = q + np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.0])
    scan = _scan_file(tmp_path / "scan.json", {"left": [q, nudged]}, [nudged, q])
    checked = check_scan(scan, scene_dir, settings)
    assert checked.passed and checked.moves == ["left", "back"] and checked.reasons() == []
    assert checked.to_dict()["passed"] is True


def test_a_move_through_the_vine_is_a_contact_named_by_its_view(
    scene_dir: Path, clean_plan_dir: Path, settings: ValidationSettings, tmp_path: Path
) -> None:
    q = SimScene.load(scene_dir).q_capture
    plan = json.loads((clean_plan_dir / "plan.json").read_text())
    # At a cut the jaws hold the cane: during a scan no contact is allowed.
    q_cut = np.asarray(plan["cuts"][0]["candidate"]["q_cut"])
    scan = _scan_file(tmp_path / "scan.json", {"into": [q, q_cut]}, [q_cut, q])
    checked = check_scan(scan, scene_dir, settings)
    assert not checked.passed
    assert {c.cut_id for c in checked.contacts} == {"scan:into", "scan:back"}
    assert all(not c.allowed for c in checked.contacts)
    assert any(r.startswith("scan: contact on the move to into: ") for r in checked.reasons())
    assert any("back to the capture" in r for r in checked.reasons())


def test_a_malformed_scan_plan_is_refused(
    scene_dir: Path, settings: ValidationSettings, tmp_path: Path
) -> None:
    bad = tmp_path / "scan.json"
    bad.write_text(json.dumps({"views": [{"name": "left", "route": [[0.0, 1.0]]}]}))
    with pytest.raises(PlanFolderError, match="route to left"):
        check_scan(bad, scene_dir, settings)
    bad.write_text(json.dumps({"views": [{"name": "left"}]}))
    with pytest.raises(PlanFolderError, match="malformed scan plan"):
        check_scan(bad, scene_dir, settings)


def test_the_arrival_is_replayed_first(
    scene_dir: Path, clean_plan_dir: Path, settings: ValidationSettings, tmp_path: Path
) -> None:
    q = SimScene.load(scene_dir).q_capture
    plan = json.loads((clean_plan_dir / "plan.json").read_text())
    q_cut = np.asarray(plan["cuts"][0]["candidate"]["q_cut"])
    nudged = q + np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.0])
    scan = _scan_file(tmp_path / "scan.json", {"left": [q, nudged]}, [nudged, q])
    data = json.loads(scan.read_text())
    # An arm that came to the capture through the cut's cane.
    data["arrival"] = {"q_travel": q_cut.tolist(), "route": [q_cut.tolist(), q.tolist()]}
    scan.write_text(json.dumps(data))
    checked = check_scan(scan, scene_dir, settings)
    assert checked.moves == ["arrival", "left", "back"]
    assert {c.cut_id for c in checked.contacts} == {"scan:arrival"}
    assert all("from the travel pose to the capture" in r for r in checked.reasons())
    # A blocked arrival took no move: nothing to replay.
    data["arrival"]["route"] = None
    scan.write_text(json.dumps(data))
    assert check_scan(scan, scene_dir, settings).moves == ["left", "back"]

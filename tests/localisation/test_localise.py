"""Localisation: pruning points + depth + camera -> cut targets, against the simulator's truth."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from prunebot.camera import CameraModel
from prunebot.errors import DepthImageError
from prunebot.formats.targets import CutTarget
from prunebot.localisation.depth_image import load_depth
from prunebot.localisation.internode_region import CutRegionSettings
from prunebot.localisation.localise import Localisation, LocalisationSettings, localise
from prunebot.localisation.mask_depth import DepthSamplingSettings, mask_depth
from prunebot.perception.coco import load_coco
from prunebot.perception.perceive import PerceptionResult, perceive
from prunebot.perception.pruning_points import PathPointKind, PruningPoint
from prunebot.perception.segmentation import CroppedMask


@pytest.fixture(scope="module")
def perceived(sim_scene: Path) -> tuple[PerceptionResult, CameraModel, np.ndarray]:
    camera = CameraModel.load_yaml(sim_scene / "camera.yaml")
    result = perceive(load_coco(sim_scene / "instances.json"))
    return result, camera, load_depth(sim_scene / "depth.npy")


def _matches(localised: Localisation, truth_dir: Path) -> list[tuple[CutTarget, dict[str, Any]]]:
    """Pairs (target, true cut) on the same cane whose pixels agree (the same interval)."""
    truth = json.loads((truth_dir / "ground_truth.json").read_text())
    by_cane = {str(c["cane_id"]): c for c in truth["cuts"]}
    pairs = []
    for target in localised.targets:
        cut = by_cane.get(target.cane_id)
        if cut is None or target.pixel is None:
            continue
        if np.hypot(target.pixel[0] - cut["x_px"], target.pixel[1] - cut["y_px"]) < 3.0:
            pairs.append((target, cut))
    return pairs


def test_localised_cuts_match_the_true_cuts(
    perceived: tuple[PerceptionResult, CameraModel, np.ndarray], sim_scene: Path
) -> None:
    result, camera, depth = perceived
    localised = localise(result.selection.points, result.graph, depth, camera)
    # Only doubted cuts fail here (tests/localisation/test_node_spacing.py).
    assert all(f.reason.startswith("uncertain: ") for f in localised.failures)
    assert len(localised.targets) + len(localised.failures) == len(result.selection.selected)
    pairs = _matches(localised, sim_scene)
    assert len(pairs) >= 5
    for target, cut in pairs:
        p_true = np.array(cut["p_base"])
        assert np.linalg.norm(target.p_base_cut - p_true) < 0.004
        R = target.T_base_cut.rotation
        tangent = np.array(cut["tangent_base"])
        in_plane = tangent - (tangent @ R[:, 2]) * R[:, 2]
        cosine = abs(R[:, 1] @ in_plane) / np.linalg.norm(in_plane)
        assert np.degrees(np.arccos(min(1.0, cosine))) < 6.0
        assert abs(target.cane_radius - cut["radius_m"]) < 0.0015
        ray = target.p_base_cut - camera.T_base_camera[:3, 3]
        assert np.allclose(R[:, 2], ray / np.linalg.norm(ray))
        assert localised.tangent_sources[target.id] == "3d"


def _on_polyline(p: np.ndarray, polyline: np.ndarray) -> tuple[float, float]:
    """(arc length [m] along `polyline` of the point nearest `p`, distance [m] to it)."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    t = np.clip(((p - a) * ab).sum(axis=1) / (ab * ab).sum(axis=1), 0.0, 1.0)
    gaps = np.linalg.norm(a + t[:, None] * ab - p, axis=1)
    k = int(np.argmin(gaps))
    steps = np.linalg.norm(ab, axis=1)
    return float(steps[:k].sum() + t[k] * steps[k]), float(gaps[k])


def _true_canes(scene_dir: Path) -> tuple[dict[int, np.ndarray], dict[int, float]]:
    """Each true cane's centre line in the base frame, and each true node's arc length [m]."""
    scene = json.loads((scene_dir / "scene.json").read_text())
    T = np.array(scene["T_base_row"])
    tubes = {
        int(c["id"]): np.array(c["tube"]["points"]) @ T[:3, :3].T + T[:3, 3]
        for c in scene["vine"]["canes"]
    }
    return tubes, {int(n["id"]): float(n["s_m"]) for n in scene["vine"]["nodes"]}


def test_regions_hold_the_true_cut_and_lie_between_the_true_nodes(
    perceived: tuple[PerceptionResult, CameraModel, np.ndarray], sim_scene: Path
) -> None:
    result, camera, depth = perceived
    settings = LocalisationSettings()
    localised = localise(result.selection.points, result.graph, depth, camera, settings)
    tubes, node_s = _true_canes(sim_scene)
    pairs = _matches(localised, sim_scene)
    assert len(pairs) >= 5
    for target, cut in pairs:
        region = target.region
        assert region is not None and target.id not in localised.region_notes
        assert region.interval_length_m > 0.03
        assert np.allclose(region.point_at(region.nominal_m), target.p_base_cut)
        s_cut, gap = _on_polyline(np.array(cut["p_base"]), region.centre_line_base)
        assert gap < 0.003 and region.interval_m[0] < s_cut < region.interval_m[1]
        tube = tubes[int(cut["cane_id"])]
        assert all(_on_polyline(p, tube)[1] < 0.004 for p in region.centre_line_base)
        below, above = node_s[int(cut["below_id"])], node_s[int(cut["above_id"])]
        s_lo = _on_polyline(region.point_at(region.interval_m[0]), tube)[0]
        s_hi = _on_polyline(region.point_at(region.interval_m[1]), tube)[0]
        assert below + 0.5 * settings.region.bud_clearance_m < s_lo < s_hi
        assert s_hi < above - 0.5 * settings.region.upper_clearance_m
    first = pairs[0][0].cut_region
    record = localised.to_dict()["regions"][pairs[0][0].id]
    assert record["interval_m"] == pytest.approx(list(first.interval_m))
    assert record["length_m"] == pytest.approx(first.length_m)


def test_without_the_next_node_the_region_ends_a_nominal_internode_above_the_kept_node(
    perceived: tuple[PerceptionResult, CameraModel, np.ndarray], sim_scene: Path
) -> None:
    result, camera, depth = perceived
    settings = LocalisationSettings()
    unseen = [replace(p, between=(p.between[0], p.between[0])) for p in result.selection.points]
    localised = localise(unseen, result.graph, depth, camera, settings)
    tubes, node_s = _true_canes(sim_scene)
    pairs = _matches(localised, sim_scene)
    assert len(pairs) >= 5
    for target, cut in pairs:
        region = target.region
        assert region is not None and target.id not in localised.region_notes
        assert region.interval_m[1] == pytest.approx(settings.region.nominal_internode_m)
        assert region.length_m == pytest.approx(settings.region.nominal_internode_m)
        tube = tubes[int(cut["cane_id"])]
        s_hi = _on_polyline(region.point_at(region.interval_m[1]), tube)[0]
        below, above = node_s[int(cut["below_id"])], node_s[int(cut["above_id"])]
        assert below + 0.04 < s_hi < above


def test_clearances_longer_than_the_internode_leave_the_cut_uncertain(
    perceived: tuple[PerceptionResult, CameraModel, np.ndarray],
) -> None:
    result, camera, depth = perceived
    region = CutRegionSettings(bud_clearance_m=0.1, upper_clearance_m=0.1)
    localised = localise(
        result.selection.points, result.graph, depth, camera, LocalisationSettings(region=region)
    )
    assert not localised.targets and localised.failures
    assert all(f.reason.startswith("uncertain: ") for f in localised.failures)
    without = [f for f in localised.failures if f.reason.startswith("uncertain: no cut region: ")]
    assert without and all("no valid interval after the clearances" in f.reason for f in without)
    assert not localised.region_notes


def test_with_without_region_point_such_a_cut_stays_at_its_pose_with_a_note(
    perceived: tuple[PerceptionResult, CameraModel, np.ndarray],
) -> None:
    result, camera, depth = perceived
    region = CutRegionSettings(bud_clearance_m=0.1, upper_clearance_m=0.1)
    settings = LocalisationSettings(region=region, without_region="point")
    localised = localise(result.selection.points, result.graph, depth, camera, settings)
    assert localised.targets
    assert all(f.reason.startswith("uncertain: ") for f in localised.failures)
    for target in localised.targets:
        assert target.region is not None and target.region.length_m == 0.0
        assert np.allclose(target.region.point_at(0.0), target.p_base_cut)
        assert "no valid interval after the clearances" in localised.region_notes[target.id]
    assert localised.to_dict()["region_notes"] == localised.region_notes


def test_ancestry_and_positions_come_from_the_graph(
    perceived: tuple[PerceptionResult, CameraModel, np.ndarray],
) -> None:
    result, camera, depth = perceived
    localised = localise(result.selection.points, result.graph, depth, camera)
    for target in localised.targets:
        cane = result.graph.item(int(target.cane_id))
        assert target.ancestor_ids[0] == str(cane.parent_id)
        assert target.position_on_cane is not None and 0.0 < target.position_on_cane < 1.5


def test_a_fixed_approach_is_used_as_given(
    perceived: tuple[PerceptionResult, CameraModel, np.ndarray],
) -> None:
    result, camera, depth = perceived
    settings = LocalisationSettings(approach="fixed", fixed_approach_base=(0.0, 0.0, 2.0))
    localised = localise(result.selection.points, result.graph, depth, camera, settings)
    assert localised.targets
    for target in localised.targets:
        assert np.allclose(target.approach_base, [0.0, 0.0, 1.0])


def test_holes_and_background_behind_a_thin_cane_are_ignored(
    perceived: tuple[PerceptionResult, CameraModel, np.ndarray],
) -> None:
    result, camera, depth = perceived
    clean = localise(result.selection.points, result.graph, depth, camera)
    damaged = depth.copy()
    rng = np.random.default_rng(0)
    holes = rng.random(depth.shape) < 0.3
    damaged[holes] = np.nan
    background = rng.random(depth.shape) < 0.15
    damaged[background] = depth[background] + 2.0
    noisy = localise(result.selection.points, result.graph, damaged, camera)
    assert len(noisy.targets) == len(clean.targets)
    for a, b in zip(clean.targets, noisy.targets, strict=True):
        assert np.linalg.norm(a.p_base_cut - b.p_base_cut) < 0.003


@pytest.mark.parametrize("value", [np.nan, 0.0, 50.0])
def test_a_point_without_usable_depth_is_reported_not_guessed(
    perceived: tuple[PerceptionResult, CameraModel, np.ndarray], value: float
) -> None:
    result, camera, depth = perceived
    broken = np.full_like(depth, value)
    localised = localise(result.selection.points, result.graph, broken, camera)
    assert localised.targets == ()
    assert len(localised.failures) == len(result.selection.selected)
    assert all("no usable depth" in f.reason for f in localised.failures)
    assert localised.reason is not None and "could be localised" in localised.reason


def test_a_point_off_the_image_is_reported(
    perceived: tuple[PerceptionResult, CameraModel, np.ndarray],
) -> None:
    result, camera, depth = perceived
    point = result.selection.selected[0]
    moved = type(point)(**{**point.__dict__, "xy": (camera.width + 10.0, 5.0)})
    localised = localise([moved], result.graph, depth, camera)
    assert localised.targets == ()
    assert "off the" in localised.failures[0].reason


def test_an_empty_list_gives_a_reason(
    perceived: tuple[PerceptionResult, CameraModel, np.ndarray],
) -> None:
    result, camera, depth = perceived
    localised = localise([], result.graph, depth, camera)
    assert localised.targets == () and localised.failures == ()
    assert localised.reason == "no pruning points to localise"


def test_a_depth_image_of_the_wrong_size_is_an_error(
    perceived: tuple[PerceptionResult, CameraModel, np.ndarray],
) -> None:
    result, camera, depth = perceived
    with pytest.raises(DepthImageError, match="camera is"):
        localise(result.selection.points, result.graph, depth[:10], camera)


def test_mask_depth_drops_the_background_and_needs_mask_pixels() -> None:
    depth = np.full((20, 20), 3.0)
    depth[:, 9:11] = 1.0
    depth[5, 9] = np.nan
    mask = CroppedMask(8, 0, np.ones((20, 4), dtype=bool))  # wider than the cane
    sample = mask_depth(depth, [mask], (9.5, 5.0), DepthSamplingSettings())
    assert sample.depth_m == pytest.approx(1.0)
    none = mask_depth(depth, [CroppedMask.empty()], (9.5, 5.0), DepthSamplingSettings())
    assert none.depth_m is None and none.reason is not None and "no mask pixels" in none.reason


def test_depth_files_in_metres_and_millimetres_agree(tmp_path: Path) -> None:
    depth = np.array([[0.5, 0.0], [1.234, np.nan]], dtype=np.float32)
    np.save(tmp_path / "d.npy", depth)
    cv2.imwrite(str(tmp_path / "d.png"), np.nan_to_num(depth * 1000).astype(np.uint16))
    a, b = load_depth(tmp_path / "d.npy"), load_depth(tmp_path / "d.png")
    assert np.allclose(a, b, equal_nan=True) and np.isnan(a[0, 1]) and np.isnan(b[1, 1])
    cv2.imwrite(str(tmp_path / "rgb.png"), np.zeros((2, 2, 3), dtype=np.uint8))
    with pytest.raises(DepthImageError, match="16-bit"):
        load_depth(tmp_path / "rgb.png")


def test_a_cut_whose_internode_holds_another_node_of_its_cane_is_uncertain(
    perceived: tuple[PerceptionResult, CameraModel, np.ndarray],
) -> None:
    result, camera, depth = perceived
    points = list(result.selection.points)
    plain = localise(points, result.graph, depth, camera)
    localised = {t.id for t in plain.targets}

    def nodes_between(p: PruningPoint) -> bool:
        return all(end.kind is PathPointKind.NODE for end in p.between)

    # A localised cut whose next node is followed by another: let it run past that node, as a
    # count out of order would.
    pairs = [
        (p, q)
        for p in points
        if p.selected and f"pp{p.id}" in localised and nodes_between(p)
        for q in points
        if q.cane_id == p.cane_id
        and q.index_along_cane == p.index_along_cane + 1
        and nodes_between(q)
    ]
    cut, above = pairs[0]
    skipped = cut.between[1]
    longer = [
        replace(p, between=(cut.between[0], above.between[1])) if p is cut else p for p in points
    ]
    doubted = localise(longer, result.graph, depth, camera)
    reasons = {f.point_id: f.reason for f in doubted.failures}
    assert reasons[cut.id].startswith(
        f"uncertain: node {skipped.item_id} of the cane lies inside the cut's internode"
    )
    ignored = localise(
        longer, result.graph, depth, camera, LocalisationSettings(nodes_inside_internode="ignore")
    )
    assert cut.id not in {f.point_id for f in ignored.failures}
    # The vine as perceived has no such cut.
    assert not any("inside the cut's internode" in f.reason for f in plain.failures)

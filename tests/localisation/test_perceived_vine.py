"""Vine obstacles from perception: reconstructed centre lines against the simulator's tubes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from prunebot.camera import CameraModel
from prunebot.geometry import distance_to_polyline
from prunebot.localisation.depth_image import load_depth
from prunebot.localisation.perceived_vine import PerceivedVineSettings, perceive_vine
from prunebot.perception.categories import Category
from prunebot.perception.coco import load_coco
from prunebot.perception.perceive import perceive
from prunebot.planning.vine_obstacles import obstacles_from_description


def _segment_distance(p: np.ndarray, polyline: np.ndarray) -> float:
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    t = np.clip(((p - a) * ab).sum(axis=1) / (ab * ab).sum(axis=1), 0.0, 1.0)
    return float(np.min(np.linalg.norm(a + t[:, None] * ab - p, axis=1)))


def test_centre_lines_follow_the_true_canes_and_cordons(sim_scene: Path) -> None:
    camera = CameraModel.load_yaml(sim_scene / "camera.yaml")
    graph = perceive(load_coco(sim_scene / "instances.json")).graph
    vine = perceive_vine(graph, load_depth(sim_scene / "depth.npy"), camera)
    scene = json.loads((sim_scene / "scene.json").read_text())
    T = np.array(scene["T_base_row"])
    truth = {}
    for organ in scene["vine"]["canes"] + scene["vine"]["cordons"]:
        points = np.array(organ["tube"]["points"]) @ T[:3, :3].T + T[:3, 3]
        truth[organ["id"]] = (points, float(np.median(organ["tube"]["radii"])))
    canes = [line for line in vine.lines if line.category is Category.CANE]
    assert len(canes) >= 0.8 * len(graph.of_category(Category.CANE))
    assert any(line.category is Category.CORDON for line in vine.lines)
    for line in vine.lines:
        points, radius = truth[line.item_id]
        seen = np.all(np.isfinite(line.pixels), axis=1)  # not continued past the border
        gaps = np.array([_segment_distance(p, points) for p in line.points_base[seen]])
        if line.category is Category.CANE:
            assert np.median(gaps) < 0.003 and np.quantile(gaps, 0.9) < 0.008
            assert abs(line.radius_m - radius) < 0.003
        else:  # thick, tortuous cordons: within their own radius
            assert np.median(gaps) < 0.01 and np.quantile(gaps, 0.9) < radius + 0.005
        steps = np.linalg.norm(np.diff(line.points_base, axis=0), axis=1)
        assert np.median(steps) < 0.04


def test_lines_cut_off_by_the_image_border_go_on_beyond_it(sim_scene: Path) -> None:
    camera = CameraModel.load_yaml(sim_scene / "camera.yaml")
    graph = perceive(load_coco(sim_scene / "instances.json")).graph
    depth = load_depth(sim_scene / "depth.npy")
    vine = perceive_vine(graph, depth, camera)
    plain = perceive_vine(graph, depth, camera, PerceivedVineSettings(border_extension_m=0.0))
    continued = [line for line in vine.lines if np.isnan(line.pixels).any()]
    assert continued  # the row runs out of this view on both sides
    lengths = {line.item_id: len(line.points_base) for line in plain.lines}
    for line in vine.lines:
        unseen = np.isnan(line.pixels).any(axis=1)
        assert len(line.points_base) - unseen.sum() == lengths[line.item_id]
        if not unseen.any():
            continue
        # The continuation leaves the camera's view and runs on 0.3 m.
        xy, _ = camera.project(line.points_base[unseen])
        outside = (xy[:, 0] < 0) | (xy[:, 0] >= camera.width)
        outside |= (xy[:, 1] < 0) | (xy[:, 1] >= camera.height)
        assert outside.any()
        ends = [line.points_base[unseen][0], line.points_base[unseen][-1]]
        seen_points = line.points_base[~unseen]
        reach = max(float(np.min(np.linalg.norm(seen_points - e, axis=1))) for e in ends)
        assert reach == pytest.approx(0.3, abs=0.01)


def test_each_cane_gets_a_base_piece_down_to_its_parent_s_line(sim_scene: Path) -> None:
    """The spur between the cordon's centre line and a cane's first traced point is an obstacle."""
    camera = CameraModel.load_yaml(sim_scene / "camera.yaml")
    graph = perceive(load_coco(sim_scene / "instances.json")).graph
    depth = load_depth(sim_scene / "depth.npy")
    vine = perceive_vine(graph, depth, camera)
    lines = {line.item_id: line for line in vine.lines}
    scene = json.loads((sim_scene / "scene.json").read_text())
    T = np.array(scene["T_base_row"])
    spurs = {}  # cane id -> the spur it grows from, base frame
    for cordon in scene["vine"]["cordons"]:
        for spur in cordon["spurs"]:
            spurs[tuple(spur["points"][-1])] = np.array(spur["points"]) @ T[:3, :3].T + T[:3, 3]
    assert len(vine.bases) >= 5
    for base in vine.bases:
        cane, parent = lines[base.cane_id], lines[graph.item(base.cane_id).parent_id or -1]
        assert np.array_equal(base.points_base[-1], cane.points_base[0])
        assert distance_to_polyline(base.points_base[:1], parent.points_base)[0] < 1e-9
        assert np.linalg.norm(base.points_base[-1] - base.points_base[0]) <= 0.1
        if parent.category is Category.CORDON:
            assert base.radius_m == max(cane.radius_m, 0.5 * parent.radius_m)
    # Most of the spurs' stubs now lie inside some base piece.
    pieces = [(b.points_base, b.radius_m) for b in vine.bases]
    covered = [
        any(distance_to_polyline(points[-1:], line)[0] <= r + 0.01 for line, r in pieces)
        for points in spurs.values()
    ]
    assert np.mean(covered) >= 0.7
    ids = [c["id"] for c in vine.description()["vine"]["canes"]]
    assert {f"{b.cane_id}-base" for b in vine.bases} <= set(ids)
    none = perceive_vine(graph, depth, camera, PerceivedVineSettings(base_gap_m=0.0))
    assert not none.bases and len(none.description()["vine"]["canes"]) == len(vine.lines)


def test_each_detected_node_is_a_piece_as_thick_as_its_swelling(sim_scene: Path) -> None:
    """A node's piece sits on the true node, thicker than its cane's line, with its cane's id."""
    camera = CameraModel.load_yaml(sim_scene / "camera.yaml")
    graph = perceive(load_coco(sim_scene / "instances.json")).graph
    depth = load_depth(sim_scene / "depth.npy")
    vine = perceive_vine(graph, depth, camera)
    scene = json.loads((sim_scene / "scene.json").read_text())
    T = np.array(scene["T_base_row"])
    true_nodes = [
        (np.array(n["position"]) @ T[:3, :3].T + T[:3, 3], float(n["radius_m"]))
        for n in scene["vine"]["nodes"]
    ]
    lines = {line.item_id: line for line in vine.lines}
    on_lines = [
        c.id
        for line in vine.lines
        for c in graph.children(line.item_id)
        if line.category is Category.CANE and c.category is Category.NODE
    ]
    assert len(vine.nodes) >= 0.9 * len(on_lines) > 0
    thicker = 0
    for node in vine.nodes:
        assert node.cane_id in lines and node.node_id in on_lines
        assert node.radius_m >= 1.5 * lines[node.cane_id].radius_m - 1e-12
        thicker += node.radius_m > 1.5 * lines[node.cane_id].radius_m + 0.0005
        centre = (node.a_base + node.b_base) / 2.0
        gap, radius = min((float(np.linalg.norm(p - centre)), r) for p, r in true_nodes)
        assert gap < 0.01
        assert abs(node.radius_m - radius) < 0.004  # the true swelling, without its bud
        assert np.linalg.norm(node.b_base - node.a_base) == pytest.approx(node.radius_m, rel=0.01)
    assert thicker >= 0.3 * len(vine.nodes)  # most masks show the node's own size
    capsules = vine.description()["vine"]["capsules"]
    assert [c["cane_id"] for c in capsules] == [str(n.cane_id) for n in vine.nodes]
    plain = perceive_vine(graph, depth, camera, PerceivedVineSettings(node_pieces=False))
    assert plain.nodes == () and "capsules" not in plain.description()["vine"]


def test_the_description_loads_as_labelled_obstacles(sim_scene: Path) -> None:
    camera = CameraModel.load_yaml(sim_scene / "camera.yaml")
    graph = perceive(load_coco(sim_scene / "instances.json")).graph
    vine = perceive_vine(graph, load_depth(sim_scene / "depth.npy"), camera)
    obstacles = obstacles_from_description(vine.description(), folder=sim_scene)
    ids = {piece.cane_id for piece in obstacles.pieces}
    assert ids == {str(line.item_id) for line in vine.lines} | {
        f"{b.cane_id}-base" for b in vine.bases
    }
    assert all(piece.exemptible for piece in obstacles.pieces)


def test_no_depth_gives_no_lines_with_reasons(sim_scene: Path) -> None:
    camera = CameraModel.load_yaml(sim_scene / "camera.yaml")
    graph = perceive(load_coco(sim_scene / "instances.json")).graph
    vine = perceive_vine(graph, np.full((camera.height, camera.width), np.nan), camera)
    assert vine.lines == ()
    assert vine.skipped and all("no depth" in r for r in vine.skipped.values())

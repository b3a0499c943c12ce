"""Doubting a cut whose counted nodes lie closer together than nodes grow."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from prunebot.camera import CameraModel
from prunebot.localisation.depth_image import load_depth
from prunebot.localisation.localise import LocalisationSettings, localise
from prunebot.localisation.node_spacing import (
    MAX_MERGED_NODES,
    Internode,
    doubtful_internode,
    recounted_index,
)
from prunebot.perception.coco import load_coco
from prunebot.perception.perceive import perceive
from prunebot.perception.pruning_points import PathPoint, PathPointKind


def test_a_short_kept_internode_above_the_basal_one_is_doubted() -> None:
    internodes = [Internode(0, 0.012), Internode(1, 0.015), Internode(2, 0.07)]
    reason = doubtful_internode(internodes, 2, 0.025)
    assert reason is not None and "a kept internode (number 2 from the base)" in reason
    assert "1.5 cm" in reason


def test_the_basal_internode_may_be_short() -> None:
    internodes = [Internode(0, 0.012), Internode(1, 0.06), Internode(2, 0.07)]
    assert doubtful_internode(internodes, 2, 0.025) is None


def test_a_short_internode_of_the_cut_itself_is_doubted() -> None:
    reason = doubtful_internode([Internode(1, 0.06), Internode(2, 0.01)], 2, 0.025)
    assert reason is not None and reason.startswith("its own internode")


def test_internodes_above_the_cut_and_a_zero_minimum_are_not_judged() -> None:
    assert doubtful_internode([Internode(3, 0.005)], 2, 0.025) is None
    assert doubtful_internode([Internode(1, 0.005)], 2, 0.0) is None


def test_a_recount_moves_the_cut_up_one_internode_per_node_counted_twice() -> None:
    spacing = [Internode(0, 0.02), Internode(1, 0.015), Internode(2, 0.06), Internode(3, 0.07)]
    assert recounted_index(spacing, 2, 0.025) == 3
    # The moved cut counts its own too-close node as well.
    twice = [Internode(1, 0.01), Internode(2, 0.06), Internode(3, 0.012), Internode(4, 0.08)]
    assert recounted_index(twice, 2, 0.025) == 4
    assert recounted_index([Internode(1, 0.06), Internode(2, 0.07)], 2, 0.025) == 2
    crowded = [Internode(i, 0.01) for i in range(1, MAX_MERGED_NODES + 3)]
    assert recounted_index(crowded, 2, 0.025) is None


def test_localisation_reports_a_cut_with_a_node_counted_twice_as_uncertain(
    sim_scene: Path,
) -> None:
    camera = CameraModel.load_yaml(sim_scene / "camera.yaml")
    depth = load_depth(sim_scene / "depth.npy")
    result = perceive(load_coco(sim_scene / "instances.json"))
    points = list(result.selection.points)
    plain = localise(points, result.graph, depth, camera)
    doubted = {f.cane_id for f in plain.failures}
    # On one cane with a selected cut, put the node ending its kept internode 1 (node to node)
    # a few pixels above the node below it: the same node seen twice.
    selected = {
        p.cane_id
        for p in points
        if p.selected and p.index_along_cane >= 2 and p.cane_id not in doubted
    }
    victim = next(
        p
        for p in points
        if p.cane_id in selected
        and p.index_along_cane == 1
        and all(end.kind is PathPointKind.NODE for end in p.between)
    )
    low = victim.between[0]
    direction = np.subtract(victim.between[1].xy, low.xy)
    near_xy = tuple(np.add(low.xy, 2.0 * direction / np.linalg.norm(direction)))
    twin = PathPoint(PathPointKind.NODE, victim.between[1].item_id, near_xy)
    doubled = [replace(p, between=(low, twin)) if p is victim else p for p in points]
    localised = localise(doubled, result.graph, depth, camera)
    failed = {f.cane_id: f.reason for f in localised.failures}
    assert failed.keys() == doubted | {victim.cane_id}
    assert failed[victim.cane_id].startswith("uncertain: a kept internode (number 2")
    # Counted again, the twin is merged into the node below and the cut moves up the cane.
    recount = LocalisationSettings(short_internodes="recount")
    moved = localise(doubled, result.graph, depth, camera, recount)
    cut = next(p for p in points if p.selected and p.cane_id == victim.cane_id)
    above = next(
        p
        for p in points
        if p.cane_id == victim.cane_id and p.index_along_cane == cut.index_along_cane + 1
    )
    assert f"pp{above.id}" in {t.id for t in moved.targets}
    assert moved.recounts[f"pp{above.id}"].startswith(f"counted again from pp{cut.id}")
    assert moved.to_dict()["recounts"] == moved.recounts
    # Switched off (and cuts without a region kept at their point), every selected cut is
    # localised.
    off_settings = LocalisationSettings(min_internode_m=0, without_region="point")
    off = localise(doubled, result.graph, depth, camera, off_settings)
    assert off.failures == ()
    assert len(off.targets) == len(plain.targets) + len(plain.failures)


def test_every_doubted_cut_of_the_simulated_vine_is_a_wrong_one(sim_scene: Path) -> None:
    camera = CameraModel.load_yaml(sim_scene / "camera.yaml")
    result = perceive(load_coco(sim_scene / "instances.json"))
    localised = localise(
        result.selection.points, result.graph, load_depth(sim_scene / "depth.npy"), camera
    )
    truth = json.loads((sim_scene / "ground_truth.json").read_text())
    nodes_of = {}
    for node in truth["tree"]["nodes"]:
        nodes_of.setdefault(node["cane_id"], set()).add(node["id"])
    points = {p.id: p for p in result.selection.points}
    assert localised.failures  # this vine has a cane whose count takes another cane's node
    for failure in localised.failures:
        counted = {
            end.item_id
            for p in result.selection.points
            if p.cane_id == failure.cane_id
            and p.index_along_cane <= points[failure.point_id].index_along_cane
            for end in p.between
            if end.kind is PathPointKind.NODE
        }
        # The count below the doubted cut holds a node that is not this cane's.
        assert not counted <= nodes_of.get(failure.cane_id, set())

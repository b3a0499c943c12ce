"""Cuts on canes only a further view saw (`localisation.view_cuts`)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin

from prunebot.formats.scene_folder import SimScene
from prunebot.formats.targets import CutTarget
from prunebot.localisation.observation import Observation, observe_cuts
from prunebot.localisation.view_cuts import ViewCut, ViewCutSettings, on_obstacle_canes
from prunebot.perception.perceive import perceive
from tests.localisation.conftest import observation_of

_ON = ViewCutSettings(enabled=True)


def _capture_without_cane(capture: Observation) -> tuple[Observation, CutTarget]:
    """The capture with one cut cane (and its nodes) left out of its segmentation; that cut."""
    whole = observe_cuts(capture)
    graph = whole.perception.graph
    for target in whole.localisation.targets:
        cane = graph.item(int(target.cane_id))
        gone = {cane.id, *cane.children_ids}
        kept = tuple(i for i in capture.segmentation.instances if i.id not in gone)
        blind = dataclasses.replace(
            capture, segmentation=dataclasses.replace(capture.segmentation, instances=kept)
        )
        left = perceive(blind.segmentation, depth_m=blind.depth_m)
        if not any(p.selected and p.cane_id == cane.id for p in left.selection.points):
            return blind, target
    raise AssertionError("no cut cane of this capture can be left out")


def test_a_cane_the_capture_missed_is_cut_from_the_view_that_saw_it(scene: SimScene) -> None:
    capture = observation_of(scene)
    views = [(v.name, observation_of(v)) for v in scene.views]
    blind, missed = _capture_without_cane(capture)
    observed = observe_cuts(blind, views=views, cuts_from_views=_ON)
    near = [
        c
        for c in observed.view_cuts
        if np.linalg.norm(c.target.p_base_cut - missed.p_base_cut) < 0.02
    ]
    assert len(near) == 1, [c.target.id for c in observed.view_cuts]
    (cut,) = near
    assert cut.target.id.startswith(f"{cut.view}/pp") and cut.seen_by[0] == cut.view
    assert cut.target.pixel is None and cut.target.ancestor_ids == ()
    assert cut.target.cane_id.startswith(f"{cut.view}/")
    assert "view cuts" in observed.stage_times
    assert observe_cuts(blind, views=views).view_cuts == ()  # off by default


def test_no_view_cut_where_the_capture_saw_the_cane(scene: SimScene) -> None:
    capture = observation_of(scene)
    # The capture itself as two views: every cut of theirs lies on the capture's own canes.
    observed = observe_cuts(capture, views=[("a", capture), ("b", capture)], cuts_from_views=_ON)
    assert observed.localisation.targets and observed.view_cuts == ()


def test_two_views_that_see_one_cut_give_it_once(scene: SimScene) -> None:
    capture = observation_of(scene)
    blind, missed = _capture_without_cane(capture)
    observed = observe_cuts(blind, views=[("a", capture), ("b", capture)], cuts_from_views=_ON)
    near = [
        c
        for c in observed.view_cuts
        if np.linalg.norm(c.target.p_base_cut - missed.p_base_cut) < 0.005
    ]
    assert [(c.target.id, c.seen_by) for c in near] == [(f"a/{missed.id}", ("a", "b"))]


def _cut_at(point: list[float], cane_id: str) -> ViewCut:
    target = CutTarget("v/pp1", pin.SE3(np.eye(3), np.array(point)), cane_id, cane_radius=0.004)
    return ViewCut(target, "v", ("v",))


def test_a_view_cut_takes_the_id_of_the_obstacle_cane_it_lies_on() -> None:
    canes = [
        {"id": "3", "radius": 0.005, "points": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.3]]},
        {"id": "v/7.0", "radius": 0.005, "points": [[0.1, 0.0, 0.0], [0.1, 0.0, 0.3]]},
    ]
    on_view_piece = _cut_at([0.102, 0.0, 0.1], "v/7")
    on_nothing = _cut_at([0.05, 0.0, 0.1], "v/8")
    targets = on_obstacle_canes([on_view_piece, on_nothing], canes, tolerance_m=0.015)
    assert [t.cane_id for t in targets] == ["v/7.0", "v/8"]

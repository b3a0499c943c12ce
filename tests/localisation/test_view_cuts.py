"""Cuts on canes only a further view saw (`localisation.view_cuts`)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin

from prunebot.formats.cut_region import CutRegion
from prunebot.formats.scene_folder import SimScene
from prunebot.formats.targets import CutTarget
from prunebot.localisation.observation import Observation, observe_cuts
from prunebot.localisation.perceived_vine import CentreLine, PerceivedVine
from prunebot.localisation.view_cuts import (
    ViewCut,
    ViewCuts,
    ViewCutSettings,
    _missed_node,
    _own_line,
    _uncertainty,
    on_obstacle_canes,
)
from prunebot.perception.categories import Category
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
        for c in observed.view_cuts.kept
        if np.linalg.norm(c.target.p_base_cut - missed.p_base_cut) < 0.02
    ]
    assert len(near) == 1, [c.target.id for c in observed.view_cuts.kept]
    (cut,) = near
    assert cut.target.id.startswith(f"{cut.view}/pp") and cut.seen_by[0] == cut.view
    assert cut.target.pixel is None and cut.target.ancestor_ids == ()
    assert cut.target.cane_id.startswith(f"{cut.view}/")
    assert len(cut.corroborated_by) >= 2 and cut.corroborated_by[0] == cut.view
    assert "view cuts" in observed.stage_times
    off = ViewCutSettings(enabled=False)
    assert observe_cuts(blind, views=views, cuts_from_views=off).view_cuts == ViewCuts()


def test_no_view_cut_where_the_capture_saw_the_cane(scene: SimScene) -> None:
    capture = observation_of(scene)
    # The capture itself as two views: every cut of theirs lies on the capture's own canes.
    observed = observe_cuts(capture, views=[("a", capture), ("b", capture)], cuts_from_views=_ON)
    assert observed.localisation.targets and observed.view_cuts == ViewCuts()


def _without_nodes_of(capture: Observation, target: CutTarget) -> Observation:
    """The capture with the nodes of the target's cane left out of its segmentation."""
    graph = observe_cuts(capture).perception.graph
    cane = graph.item(int(target.cane_id))
    nodes = {c.id for c in graph.children(cane.id) if c.category is Category.NODE}
    kept = tuple(i for i in capture.segmentation.instances if i.id not in nodes)
    return dataclasses.replace(
        capture, segmentation=dataclasses.replace(capture.segmentation, instances=kept)
    )


def test_a_cut_whose_wood_one_view_alone_saw_is_uncertain(scene: SimScene) -> None:
    capture = observation_of(scene)
    blind, missed = _capture_without_cane(capture)
    observed = observe_cuts(blind, views=[("a", capture)], cuts_from_views=_ON)
    uncertain = {
        c.target.id: reason
        for c, reason in observed.view_cuts.uncertain
        if np.linalg.norm(c.target.p_base_cut - missed.p_base_cut) < 0.005
    }
    assert uncertain == {
        f"a/{missed.id}": "uncertain: only a saw the wood of its cut region (2 views needed)"
    }
    assert all(
        np.linalg.norm(c.target.p_base_cut - missed.p_base_cut) > 0.005
        for c in observed.view_cuts.kept
    )
    # A second view that sees the cane but none of its nodes (so makes no cut of its own there)
    # corroborates the wood.
    lines_only = _without_nodes_of(capture, missed)
    again = observe_cuts(blind, views=[("a", capture), ("b", lines_only)], cuts_from_views=_ON)
    near = [
        c
        for c in again.view_cuts.kept
        if np.linalg.norm(c.target.p_base_cut - missed.p_base_cut) < 0.005
    ]
    assert [(c.seen_by, c.corroborated_by) for c in near] == [(("a",), ("a", "b"))]
    one = ViewCutSettings(enabled=True, min_views=1)
    alone = observe_cuts(blind, views=[("a", capture)], cuts_from_views=one)
    assert any(
        np.linalg.norm(c.target.p_base_cut - missed.p_base_cut) < 0.005
        for c in alone.view_cuts.kept
    )
    assert alone.view_cuts.uncertain == ()


def test_two_views_that_see_one_cut_give_it_once(scene: SimScene) -> None:
    capture = observation_of(scene)
    blind, missed = _capture_without_cane(capture)
    observed = observe_cuts(blind, views=[("a", capture), ("b", capture)], cuts_from_views=_ON)
    near = [
        c
        for c in observed.view_cuts.kept
        if np.linalg.norm(c.target.p_base_cut - missed.p_base_cut) < 0.005
    ]
    assert [(c.target.id, c.seen_by) for c in near] == [(f"a/{missed.id}", ("a", "b"))]
    # A view from another base pose makes no cut of its own, but corroborates the other's.
    moved = observe_cuts(
        blind,
        views=[("a", capture), ("station 0/b", capture)],
        cuts_from_views=_ON,
        elsewhere=frozenset({"station 0/b"}),
    )
    near = [
        c
        for c in moved.view_cuts.kept
        if np.linalg.norm(c.target.p_base_cut - missed.p_base_cut) < 0.005
    ]
    assert [(c.target.id, c.seen_by, c.corroborated_by) for c in near] == [
        (f"a/{missed.id}", ("a",), ("a", "station 0/b"))
    ]
    alone = observe_cuts(
        blind,
        views=[("station 0/b", capture)],
        cuts_from_views=_ON,
        elsewhere=frozenset({"station 0/b"}),
    )
    assert alone.view_cuts == ViewCuts()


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


def _region_cut(view: str, seen_by: tuple[str, ...]) -> ViewCut:
    """A view's cut on a straight vertical cane at x = 0.5 m, valid from 0.10 to 0.16 m up."""
    line = np.array([[0.5, 0.0, 0.0], [0.5, 0.0, 0.3]])
    region = CutRegion(line, (0.10, 0.16), 0.13, np.full(2, 0.004))
    target = CutTarget(
        f"{view}/pp1",
        pin.SE3(np.eye(3), region.point_at(0.13)),
        f"{view}/3",
        cane_radius=0.004,
        region=region,
    )
    return ViewCut(target, view, seen_by, corroborated_by=seen_by)


def test_a_node_another_view_sees_inside_the_interval_makes_the_cut_uncertain() -> None:
    cut = _region_cut("a", ("a", "b"))
    on_cane = {"a": [np.array([0.5, 0.0, 0.13])], "b": [np.array([0.505, 0.0, 0.125])]}
    reason = _uncertainty(cut, on_cane, ViewCutSettings(enabled=True))
    assert (
        reason
        == "uncertain: a node seen from b lies inside its valid interval (25 mm above its start)"
    )
    # Its own view's nodes were counted by that view; nodes at the interval's ends, or off the
    # cane, say nothing.
    settings = ViewCutSettings(enabled=True)
    assert _uncertainty(cut, {"a": on_cane["a"]}, settings) is None
    ends = {"b": [np.array([0.5, 0.0, 0.097]), np.array([0.5, 0.0, 0.158])]}
    assert _uncertainty(cut, ends, settings) is None
    beside = {"b": [np.array([0.53, 0.0, 0.13])]}
    assert _uncertainty(cut, beside, settings) is None
    alone = _region_cut("a", ("a",))
    assert _uncertainty(alone, {}, settings) == (
        "uncertain: only a saw the wood of its cut region (2 views needed)"
    )


def _counted_cut() -> tuple[ViewCut, CentreLine]:
    """View a's cut above its kept node 0.14 m up a straight vertical cane based at z = 0."""
    region = CutRegion(
        np.array([[0.5, 0.0, 0.14], [0.5, 0.0, 0.22]]), (0.01, 0.075), 0.04, np.full(2, 0.004)
    )
    target = CutTarget(
        "a/pp1", pin.SE3(np.eye(3), region.point_at(0.04)), "a/3", cane_radius=0.004, region=region
    )
    line = CentreLine(
        3, Category.CANE, np.array([[0.5, 0.0, 0.0], [0.5, 0.0, 0.3]]), 0.004, np.zeros((2, 2))
    )
    return ViewCut(target, "a", ("a", "b"), corroborated_by=("a", "b")), line


def test_a_node_below_the_kept_node_its_view_did_not_see_makes_the_cut_uncertain() -> None:
    cut, line = _counted_cut()
    settings = ViewCutSettings(enabled=True)
    counted = [np.array([0.5, 0.0, 0.03]), np.array([0.5, 0.0, 0.14])]  # view a's nodes 1 and 2
    missed = [np.array([0.505, 0.0, 0.032]), np.array([0.5, 0.0, 0.085])]
    assert _missed_node(cut, line, {"a": counted, "b": missed}, settings) == (
        "uncertain: a node seen from b lies 55 mm below its kept node, where a saw none: "
        "a node it missed"
    )
    # The nodes view a saw, seen again a little off; a node beside the cane; one above the kept
    # node; the own view's nodes: nothing missed. Nor without the cane's traced line.
    for others in (
        [np.array([0.51, 0.0, 0.045]), np.array([0.5, 0.0, 0.137])],
        [np.array([0.53, 0.0, 0.085])],
        [np.array([0.5, 0.0, 0.2])],
        [],
    ):
        assert _missed_node(cut, line, {"a": counted, "b": others}, settings) is None
    assert _missed_node(cut, line, {"a": counted + missed}, settings) is None
    assert _missed_node(cut, None, {"a": counted, "b": missed}, settings) is None
    # The line is the own view's trace of the cane the cut is on (the cut's id `a/3`: cane 3).
    other = dataclasses.replace(line, item_id=4)
    assert _own_line(cut, PerceivedVine((other, line), {})) is line
    assert _own_line(cut, PerceivedVine((other,), {})) is None

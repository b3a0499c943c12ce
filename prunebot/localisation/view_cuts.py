"""Cuts on canes only a further view saw: the scan views' pruning points the capture missed.

The segmentation of one capture can miss a whole cane (a mask dropped, a cane split into pieces
never joined again) that a scan view (`prunebot.planning.scan_views`) from a few centimetres
aside segments well. Such a cane gets no cut from the capture, whatever its nodes. Each further
view is perceived as the capture is (plant graph, pruning policy) and its selected points are
localised with its own depth and camera (`localise`); `view_cuts` keeps the ones the capture
could not have made:

- a view's cut whose nominal point lies within the two radii plus `tolerance_m` of a centre
  line of the capture's canes (`perceive_vine`) is on wood the capture saw: the capture's own
  count decided that cane, and it is dropped;
- a cut within `same_cut_m` of one kept from an earlier view is the same cut seen twice: the
  earlier view's is kept;
- a cut whose wood only its own view saw is uncertain: one view's mask may be two canes merged
  or a line traced across a gap, and no other image says where the cane really runs. A view
  corroborates the cut when its traced centre lines (`perceive_vine`, the seen stretches only)
  pass within the two radii plus `corroboration_m` of at least `corroborated_fraction` of the
  cut's valid interval (sampled every `_STRETCH_STEP_M`), or when its own cut fell on it; a cut
  needs `min_views` views in all (its own included; 1: every cut is kept);
- a cut one view counted can still be counted wrong (a node that view missed, or a merged mask
  whose base lies elsewhere): a node another view sees (`view_node_centres`) within the cut
  region's radius plus `node_tolerance_m` of its centre line, `node_margin_m` or more inside
  its valid interval, says the interval holds a node, and the cut is uncertain (with
  `min_views` > 1);
- likewise below it: a node another view sees on the cut's cane (along its own view's traced
  centre line, base first), below the kept node and farther than `missed_node_m` along the cane
  from every node the own view saw there, is a node the own view's count missed: the cut would
  land an internode too high (redundant on the demo's degraded views) and is uncertain.

The uncertain ones are reported with the reason (`ViewCuts.uncertain`), not planned.

A view taken from another base pose (the station before, `elsewhere`) makes no cut of its own:
it saw the cane from further away and obliquely, and its count of a cane this station's images
missed moved two of its cuts below the kept node on seeds 0-9 (degraded); it still corroborates
and shows nodes inside the others' intervals.

A kept cut is renamed `<view>/<its id>` and keeps no pixel (it is not in the capture image) nor
ancestry (the view's cane ids name nothing in the capture's graph); its `cane_id` is the view's
(`<view>/<cane id>`) until the obstacles are built, when `on_obstacle_canes` gives it the id of
the obstacle cane it lies on, so the exception zone of the cut exempts its own cane.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import Field

from prunebot.formats.targets import CutTarget
from prunebot.geometry import arc_length_at, distance_to_polyline, polyline_arc_lengths
from prunebot.localisation.localise import LocalisationSettings, localise
from prunebot.localisation.node_fusion import ViewGraph, view_node_centres
from prunebot.localisation.perceived_vine import CentreLine, PerceivedVine, PerceivedVineSettings
from prunebot.settings import Settings

_STRETCH_STEP_M = 0.005
"""Spacing [m] of the points along a cut's valid interval that further views must corroborate."""


class ViewCutSettings(Settings):
    """Whether and how further views' cuts join the plan (`planning.view_fusion.cuts`)."""

    enabled: bool = Field(True, description="plan the cuts of canes only a further view saw")
    tolerance_m: float = Field(
        0.015,
        ge=0.0,
        description="[m] beyond the two radii: a view's cut this near a capture cane is on it",
    )
    same_cut_m: float = Field(
        0.03, gt=0.0, description="[m] two views' cuts this close are the same cut"
    )
    min_views: int = Field(
        2, ge=1, description="views that must see a cut's wood, its own included (1: any cut)"
    )
    corroboration_m: float = Field(
        0.008,
        ge=0.0,
        description="[m] beyond the two radii: a view's line this near the cut's interval saw it",
    )
    corroborated_fraction: float = Field(
        0.8,
        gt=0.0,
        le=1.0,
        description="share of the cut's valid interval a view's lines must pass near",
    )
    node_tolerance_m: float = Field(
        0.012,
        ge=0.0,
        description="[m] beyond the cane's radius: another view's node this near a cut's "
        "region lies on it",
    )
    node_margin_m: float = Field(
        0.005,
        ge=0.0,
        description="[m] such a node this far inside the valid interval makes the cut uncertain",
    )
    missed_node_m: float = Field(
        0.02,
        gt=0.0,
        description="[m] along the cane: another view's node below the kept node this far from "
        "every node the cut's own view saw there is a node that view missed",
    )


@dataclass(frozen=True)
class ViewCut:
    """A cut kept from a further view.

    Attributes:
        target: the cut target (id `<view>/<point id>`, base frame).
        view: the view that localised it.
        seen_by: every view whose cut fell on it (`view` first).
        corroborated_by: every view that saw its wood: `seen_by`, then the views whose lines
            pass along its valid interval.

    """

    target: CutTarget
    view: str
    seen_by: tuple[str, ...]
    corroborated_by: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready record (localisation.json's `view_cuts`)."""
        return {
            "target_id": self.target.id,
            "view": self.view,
            "seen_by": list(self.seen_by),
            "corroborated_by": list(self.corroborated_by),
            "view_cane_id": self.target.cane_id,
            "p_base_cut": [float(v) for v in self.target.p_base_cut],
        }


@dataclass(frozen=True)
class ViewCuts:
    """The further views' cuts: those kept, and the uncertain ones with the reason."""

    kept: tuple[ViewCut, ...] = ()
    uncertain: tuple[tuple[ViewCut, str], ...] = ()


CaneLine = tuple[np.ndarray, float]
"""A centre line (K, 3) in the base frame [m] and its radius [m]."""


def view_cuts(
    capture_lines: Sequence[CaneLine],
    views: Sequence[ViewGraph],
    localisation: LocalisationSettings | None,
    settings: ViewCutSettings,
    centre_lines: PerceivedVineSettings | None = None,
    elsewhere: frozenset[str] = frozenset(),
) -> ViewCuts:
    """The further views' cuts on wood the capture did not see (module docstring).

    The corroboration uses each view's traced canes (`ViewGraph.vine`, else traced here with
    `centre_lines`). The views named in `elsewhere` (taken from other base poses) make no cuts
    of their own; they corroborate and show nodes as the others do.
    """
    if not settings.enabled:
        return ViewCuts()
    cutting = [view for view in views if view.name not in elsewhere]
    found = _found_cuts(capture_lines, cutting, localisation, settings)
    if settings.min_views <= 1 or not found:
        return ViewCuts(tuple(dataclasses.replace(c, corroborated_by=c.seen_by) for c in found))
    vines = {view.name: view.traced(centre_lines) for view in views}
    traced = {name: _seen_lines(vine) for name, vine in vines.items()}
    depth = (centre_lines or PerceivedVineSettings()).depth
    nodes = {view.name: view_node_centres(view, depth) for view in views}
    kept, uncertain = [], []
    for cut in found:
        others = [
            name
            for name, lines in traced.items()
            if name not in cut.seen_by and _corroborates(cut.target, lines, settings)
        ]
        cut = dataclasses.replace(cut, corroborated_by=(*cut.seen_by, *others))
        reason = _uncertainty(cut, nodes, settings) or _missed_node(
            cut, _own_line(cut, vines[cut.view]), nodes, settings
        )
        if reason is None:
            kept.append(cut)
        else:
            uncertain.append((cut, reason))
    return ViewCuts(tuple(kept), tuple(uncertain))


def _uncertainty(
    cut: ViewCut, nodes: dict[str, list[np.ndarray]], settings: ViewCutSettings
) -> str | None:
    """Why a view's cut is uncertain (too few views saw its wood, a node inside), or None."""
    if len(cut.corroborated_by) < settings.min_views:
        seen = ", ".join(cut.corroborated_by)
        return (
            f"uncertain: only {seen} saw the wood of its cut region ({settings.min_views} "
            "views needed)"
        )
    region = cut.target.cut_region
    lo, hi = region.interval_m
    for name, centres in nodes.items():
        if name == cut.view:
            continue
        for p_base in centres:
            arc, distance = arc_length_at(region.centre_line_base, region.arc_lengths_m, p_base)
            if distance > region.radius_at(arc) + settings.node_tolerance_m:
                continue
            if lo + settings.node_margin_m <= arc <= hi - settings.node_margin_m:
                return (
                    f"uncertain: a node seen from {name} lies inside its valid interval "
                    f"({1000 * (arc - lo):.0f} mm above its start)"
                )
    return None


def _own_line(cut: ViewCut, vine: PerceivedVine) -> CentreLine | None:
    """The traced centre line of the cane the cut's own view counted it on (None: not traced)."""
    cane_id = cut.target.cane_id.removeprefix(f"{cut.view}/")
    return next((line for line in vine.lines if str(line.item_id) == cane_id), None)


def _missed_node(
    cut: ViewCut,
    line: CentreLine | None,
    nodes: dict[str, list[np.ndarray]],
    settings: ViewCutSettings,
) -> str | None:
    """Why the count below a view's cut missed a node another view sees, or None.

    Another view's node on the cut's cane (within its radius plus `node_tolerance_m` of the own
    view's centre line), below the kept node by `node_margin_m` or more and farther than
    `missed_node_m` along the cane from every node the own view saw on it, was not counted: the
    cut lies an internode too high or more.
    """
    if line is None or len(line.points_base) < 2:
        return None
    points = line.points_base
    arcs = polyline_arc_lengths(points)
    reach = line.radius_m + settings.node_tolerance_m

    def arc_on_cane(p_base: np.ndarray) -> float | None:
        arc, distance = arc_length_at(points, arcs, p_base)
        return arc if distance <= reach and arc > 0.0 else None

    kept_arc, _ = arc_length_at(points, arcs, cut.target.cut_region.centre_line_base[0])
    own = [arc for p in nodes[cut.view] if (arc := arc_on_cane(p)) is not None]
    for name, centres in nodes.items():
        if name == cut.view:
            continue
        for p_base in centres:
            arc = arc_on_cane(p_base)
            if arc is None or arc > kept_arc - settings.node_margin_m:
                continue
            if all(abs(arc - a) > settings.missed_node_m for a in own):
                return (
                    f"uncertain: a node seen from {name} lies {1000 * (kept_arc - arc):.0f} mm "
                    f"below its kept node, where {cut.view} saw none: a node it missed"
                )
    return None


def _found_cuts(
    capture_lines: Sequence[CaneLine],
    views: Sequence[ViewGraph],
    localisation: LocalisationSettings | None,
    settings: ViewCutSettings,
) -> list[ViewCut]:
    """Every view's cuts off the capture's wood, one per place (the first view's)."""
    kept: list[ViewCut] = []
    for view in views:
        if not view.points:
            continue
        found = localise(view.points, view.graph, view.depth_m, view.camera, localisation)
        for target in found.targets:
            if _on_capture_wood(target, capture_lines, settings.tolerance_m):
                continue
            same = _same_cut(target, kept, settings.same_cut_m)
            if same is not None:
                kept[same] = dataclasses.replace(
                    kept[same], seen_by=(*kept[same].seen_by, view.name)
                )
                continue
            renamed = dataclasses.replace(
                target,
                id=f"{view.name}/{target.id}",
                cane_id=f"{view.name}/{target.cane_id}",
                ancestor_ids=(),
                branch_positions={},
                pixel=None,
            )
            kept.append(ViewCut(renamed, view.name, (view.name,)))
    return kept


def _seen_lines(vine: PerceivedVine) -> list[CaneLine]:
    """A view's traced centre lines, only the stretches its image saw (base frame)."""
    lines = [(line.seen_points_base, line.radius_m) for line in vine.lines]
    return [(points, radius) for points, radius in lines if len(points) >= 2]


def _corroborates(target: CutTarget, lines: Sequence[CaneLine], settings: ViewCutSettings) -> bool:
    """Whether `lines` pass near enough of the target's valid interval (module docstring)."""
    if not lines:
        return False
    region = target.cut_region
    lo, hi = region.interval_m
    count = max(1, int(np.ceil((hi - lo) / _STRETCH_STEP_M)) + 1)
    arcs = np.linspace(lo, hi, count)
    points = np.array([region.point_at(float(s)) for s in arcs])
    reach = np.interp(arcs, region.arc_lengths_m, region.radius_m) + settings.corroboration_m
    near = np.zeros(count, dtype=bool)
    for line, radius in lines:
        near |= distance_to_polyline(points, line) <= reach + radius
    return int(near.sum()) >= settings.corroborated_fraction * count


def on_obstacle_canes(
    cuts: Sequence[ViewCut], canes: Sequence[dict[str, Any]], tolerance_m: float
) -> list[CutTarget]:
    """The cuts' targets, each with the id of the obstacle cane (`vine.canes` entry) it lies on.

    The nearest cane whose centre line passes within the two radii plus `tolerance_m` of the
    cut point; a cut with none keeps its view's cane id (no obstacle then is its own cane).
    """
    lines = [
        (str(c["id"]), np.asarray(c["points"], dtype=float).reshape(-1, 3), float(c["radius"]))
        for c in canes
    ]
    targets = []
    for cut in cuts:
        target = cut.target
        point = target.p_base_cut[None, :]
        best, best_gap = None, np.inf
        for cane_id, points, radius in lines:
            if len(points) == 0:
                continue
            gap = float(distance_to_polyline(point, points)[0]) - radius - target.cane_radius
            if gap <= tolerance_m and gap < best_gap:
                best, best_gap = cane_id, gap
        targets.append(target if best is None else dataclasses.replace(target, cane_id=best))
    return targets


def _on_capture_wood(target: CutTarget, lines: Sequence[CaneLine], tolerance_m: float) -> bool:
    point = target.p_base_cut[None, :]
    for points, radius in lines:
        if len(points) == 0:
            continue
        reach = radius + target.cane_radius + tolerance_m
        if float(distance_to_polyline(point, points)[0]) <= reach:
            return True
    return False


def _same_cut(target: CutTarget, kept: Sequence[ViewCut], same_cut_m: float) -> int | None:
    for k, cut in enumerate(kept):
        if float(np.linalg.norm(cut.target.p_base_cut - target.p_base_cut)) <= same_cut_m:
            return k
    return None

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
  earlier view's is kept.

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
from prunebot.geometry import distance_to_polyline
from prunebot.localisation.localise import LocalisationSettings, localise
from prunebot.localisation.node_fusion import ViewGraph
from prunebot.settings import Settings


class ViewCutSettings(Settings):
    """Whether and how further views' cuts join the plan (`planning.view_fusion.cuts`)."""

    enabled: bool = Field(False, description="plan the cuts of canes only a further view saw")
    tolerance_m: float = Field(
        0.015,
        ge=0.0,
        description="[m] beyond the two radii: a view's cut this near a capture cane is on it",
    )
    same_cut_m: float = Field(
        0.03, gt=0.0, description="[m] two views' cuts this close are the same cut"
    )


@dataclass(frozen=True)
class ViewCut:
    """A cut kept from a further view.

    Attributes:
        target: the cut target (id `<view>/<point id>`, base frame).
        view: the view that localised it.
        seen_by: every view whose cut fell on it (`view` first).

    """

    target: CutTarget
    view: str
    seen_by: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready record (localisation.json's `view_cuts`)."""
        return {
            "target_id": self.target.id,
            "view": self.view,
            "seen_by": list(self.seen_by),
            "view_cane_id": self.target.cane_id,
            "p_base_cut": [float(v) for v in self.target.p_base_cut],
        }


CaneLine = tuple[np.ndarray, float]
"""A centre line (K, 3) in the base frame [m] and its radius [m]."""


def view_cuts(
    capture_lines: Sequence[CaneLine],
    views: Sequence[ViewGraph],
    localisation: LocalisationSettings | None,
    settings: ViewCutSettings,
) -> tuple[ViewCut, ...]:
    """The further views' cuts on wood the capture did not see (module docstring)."""
    if not settings.enabled:
        return ()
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
    return tuple(kept)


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

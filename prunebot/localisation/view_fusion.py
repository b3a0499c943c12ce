"""Obstacles seen from several views: the canes of the scan views joined to the capture's.

One capture sees part of the vine: a cane that leaves the image or hides behind a nearer one is
not among its perceived canes, and a plan clear of them can drive the forearm into it. The scan
views (`prunebot.planning.scan_views`) see the vine from other places; each is perceived as the
capture is (plant graph, then `perceive_vine`), and `fuse_descriptions` joins their centre
lines to the capture's obstacle description:

- every cane and cordon of the capture is kept as it is (its id names the target canes, so the
  exception zone of a cut still exempts its own cane);
- each centre line of a further view is resampled every `step_m` (5 mm); a sample is
  *explained* when it lies within the two radii plus `tolerance_m` (15 mm) of a centre line
  already kept (what the capture saw, or one added from an earlier view): the same wood seen
  twice. The capture's guesses (a cane continued straight beyond the image border, a base
  piece) explain nothing: a view that sees that wood adds it where it really is, beside the
  guess, which stays;
- each run of unexplained samples, with one explained sample either side where there is one so
  the added piece meets the wood it continues, is added as a cane `<view>/<id>.<k>` with the
  view's radius.

So the same cane seen from two places is one obstacle, and the target cane's duplicate never
stands between the jaws and the cut, while wood that only a scan view saw is added. The
tolerance covers the disagreement of two views' centre lines (depth noise, the radius estimate);
two distinct canes closer than it are merged, which leaves the nearer one's piece as the
obstacle.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import Field

from prunebot.geometry import distance_to_polyline
from prunebot.localisation.node_fusion import NodeFusionSettings
from prunebot.localisation.view_cuts import ViewCutSettings
from prunebot.settings import Settings


class ViewFusionSettings(Settings):
    """How the scan views' canes join the capture's (`planning.view_fusion`).

    `nodes`: how their nodes join the capture's canes for the count (`node_fusion`).
    `cuts`: whether their cuts on canes the capture did not see are planned (`view_cuts`).
    """

    step_m: float = Field(0.005, gt=0.0, description="[m] centre-line resampling step")
    tolerance_m: float = Field(
        0.015, ge=0.0, description="[m] beyond the two radii: a sample this near is the same wood"
    )
    nodes: NodeFusionSettings = NodeFusionSettings()
    cuts: ViewCutSettings = ViewCutSettings()


@dataclass(frozen=True)
class ViewCanes:
    """The obstacle description's canes (`vine.canes` entries) one view perceived."""

    view: str
    canes: Sequence[dict[str, Any]]


@dataclass(frozen=True)
class FusedDescription:
    """The fused obstacle description and what each view added.

    Attributes:
        description: the capture's description with the added canes.
        added: view name -> ids of the canes it added (every view, in order, possibly empty).

    """

    description: dict[str, Any]
    added: dict[str, list[str]]


def fuse_descriptions(
    capture: dict[str, Any],
    views: Sequence[ViewCanes],
    settings: ViewFusionSettings,
    *,
    observed: Sequence[tuple[np.ndarray, float]] | None = None,
) -> FusedDescription:
    """`capture` (an obstacle description) with the wood only the `views` saw (module docstring).

    `observed`: the stretches of the capture's lines it saw (points (K, 3) [m], radius [m]), when
    some of its lines are guessed (continued beyond the image border, base pieces): only those
    explain a view's samples. None: every line of `capture` does.
    """
    if observed is None:
        kept = [_line(c) for c in capture["vine"]["canes"]]
    else:
        kept = [(np.asarray(p, dtype=float).reshape(-1, 3), float(r)) for p, r in observed]
    added_canes: list[dict[str, Any]] = []
    added: dict[str, list[str]] = {}
    for view in views:
        added[view.view] = []
        for cane in view.canes:
            for k, points in enumerate(_unexplained_runs(cane, kept, settings)):
                entry = {
                    "id": f"{view.view}/{cane['id']}.{k}",
                    "radius": float(cane["radius"]),
                    "points": points.tolist(),
                }
                added_canes.append(entry)
                added[view.view].append(entry["id"])
                kept.append((points, float(cane["radius"])))
    vine = dict(capture["vine"])
    vine["canes"] = list(capture["vine"]["canes"]) + added_canes
    return FusedDescription({**capture, "vine": vine}, added)


def _line(cane: dict[str, Any]) -> tuple[np.ndarray, float]:
    return np.asarray(cane["points"], dtype=float).reshape(-1, 3), float(cane["radius"])


def _unexplained_runs(
    cane: dict[str, Any], kept: list[tuple[np.ndarray, float]], settings: ViewFusionSettings
) -> list[np.ndarray]:
    """The stretches of `cane` no kept line explains, each as points (K >= 2, 3)."""
    points = resample(np.asarray(cane["points"], dtype=float).reshape(-1, 3), settings.step_m)
    if len(points) < 2:
        return []
    radius = float(cane["radius"])
    explained = np.zeros(len(points), dtype=bool)
    for line, line_radius in kept:
        if len(line) == 0:
            continue
        reach = radius + line_radius + settings.tolerance_m
        explained |= distance_to_polyline(points, line) <= reach
    runs = []
    index = np.flatnonzero(~explained)
    if index.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(index) > 1)
    for start, end in zip(
        np.r_[index[0], index[breaks + 1]], np.r_[index[breaks], index[-1]], strict=True
    ):
        lo, hi = max(int(start) - 1, 0), min(int(end) + 1, len(points) - 1)
        if hi > lo:
            runs.append(points[lo : hi + 1])
    return runs


def resample(points: np.ndarray, step_m: float) -> np.ndarray:
    """The polyline `points` (N, 3) with vertices at most `step_m` apart, its own kept."""
    if len(points) < 2:
        return points
    out = [points[:1]]
    for a, b in itertools.pairwise(points):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / step_m))
        t = np.arange(1, n + 1)[:, None] / n
        out.append(a + (b - a) * t)
    return np.vstack(out)

"""Obstacles seen from several views: the canes of the scan views joined to the capture's.

One capture sees part of the vine: a cane that leaves the image or hides behind a nearer one is
not among its perceived canes, and a plan clear of them can drive the forearm into it. The scan
views (`prunebot.planning.scan_views`) see the vine from other places; each is perceived as the
capture is (plant graph, then `perceive_vine`), and `fuse_descriptions` joins their centre
lines to the capture's obstacle description:

- every cane and cordon of the capture is kept as it is (its id names the target canes, so the
  exception zone of a cut still exempts its own cane);
- each centre line of a further view is resampled every `step_m` (5 mm); a sample is *explained*
  when it lies within the two radii plus `tolerance_m` (15 mm) of a centre line already kept
  (what the capture saw, or one added from an earlier view), and where that line passes the
  sample no other centre line the view saw lies nearer than the sample's own: the same wood seen
  twice (a kept line explains the view's nearest line to it, not a second cane the view saw
  beside it). What was guessed (a cane continued straight beyond the image border, a base piece)
  never explains what a view saw: a view that sees that wood adds it where it really is, beside
  the guess, which stays; a view's own guess is added only where no line, seen or guessed,
  explains it, and where no image (the capture or a view) saw empty the cube about it whose half
  side is its radius plus `guess_clearance_m` (3 mm, for depth noise)
  (`prunebot.localisation.occupancy.EmptySpace`): a view turned away from the capture continues
  a cane straight beyond its border, right beside the capture's cuts, through space the capture
  saw empty;
- a view taken from another base pose (an earlier station of the platform, `from_elsewhere`)
  fills in only what this station's images could not show: its samples where the capture or a
  scan view of this station looked (`prunebot.localisation.occupancy.LookedAt`: the image's
  ray reached the sample, within `tolerance_m`) count as explained. That view saw the wood
  obliquely and from further away: its line of a cane this station saw can lie beyond the
  tolerance from this station's line of it, a second obstacle beside a target;
- each run of unexplained samples, with one explained sample either side where there is one so
  the added piece meets the wood it continues, is added as a cane `<view>/<id>.<k>` with the
  view's radius.

So the same cane seen from two places is one obstacle, and the target cane's duplicate never
stands between the jaws and the cut, while wood that only a scan view saw is added. The
tolerance covers the disagreement of two views' centre lines (depth noise, the radius estimate);
two distinct canes closer than it are kept apart where a view saw both (on a degraded capture
whose mask of a neighbour merged into another cane's, the views' accurate line of it was
otherwise explained by the target's line 17-21 mm away, and the anvil ran into it); where no
view saw both they are merged, which leaves the nearer one's piece as the obstacle.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import Field

from prunebot.geometry import distance_to_polyline, nearest_on_polyline
from prunebot.localisation.node_fusion import NodeFusionSettings
from prunebot.localisation.occupancy import EmptySpace, LookedAt
from prunebot.localisation.perceived_vine import PerceivedVine, obstacle_entry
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
    guess_clearance_m: float = Field(
        0.003, ge=0.0, description="[m] beyond its radius: a view's guess seen empty this far off"
    )
    nodes: NodeFusionSettings = NodeFusionSettings()
    cuts: ViewCutSettings = ViewCutSettings()


@dataclass(frozen=True)
class ViewCanes:
    """The obstacle description's canes (`vine.canes` entries) one view perceived.

    An entry with `"guess": True` is a stretch the view did not see (`view_canes`).
    `from_elsewhere`: the view was taken from another base pose (an earlier station of the
    platform): its wood joins only where this station's images did not look (`fuse_descriptions`).
    """

    view: str
    canes: Sequence[dict[str, Any]]
    from_elsewhere: bool = False


def view_canes(view: str, vine: PerceivedVine) -> ViewCanes:
    """A view's perceived vine as entries, what it saw apart from what it guessed.

    A line's points with a pixel are seen (id: the item's); each stretch continued beyond the
    image border (with the seen point it starts from) is a guess (`<item>-beyond<k>`), and so is
    each base piece (`<cane>-base`).
    """
    entries: list[dict[str, Any]] = []
    for line in vine.lines:
        seen = line.seen
        entries.append(_entry(str(line.item_id), line.radius_m, line.seen_points_base))
        index = np.flatnonzero(seen)
        if index.size == 0:
            continue
        first, last = int(index[0]), int(index[-1])
        beyond = [line.points_base[: first + 1], line.points_base[last:]]
        for k, points in enumerate(p for p in beyond if len(p) >= 2):
            entries.append(_entry(f"{line.item_id}-beyond{k}", line.radius_m, points, guess=True))
    for base in vine.bases:
        entries.append(_entry(f"{base.cane_id}-base", base.radius_m, base.points_base, guess=True))
    return ViewCanes(view, entries)


def _entry(
    name: str, radius_m: float, points: np.ndarray, *, guess: bool = False
) -> dict[str, Any]:
    entry = obstacle_entry(name, radius_m, points)
    return {**entry, "guess": True} if guess else entry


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
    empty_space: EmptySpace | None = None,
    looked_at: LookedAt | None = None,
) -> FusedDescription:
    """`capture` (an obstacle description) with the wood only the `views` saw (module docstring).

    `observed`: the stretches of the capture's lines it saw (points (K, 3) [m], radius [m]), when
    some of its lines are guessed (continued beyond the image border, base pieces): only those
    (and what earlier views saw) explain what a view saw; a view's own guesses (`"guess": True`
    entries) are explained by any line. None: every line of `capture` is seen.
    `empty_space`: where the depth images (the capture's and the views') saw empty space, which
    removes a view's guesses; None: nothing is removed so.
    `looked_at`: where this station's own images (the capture's and its scan views') looked; a
    view `from_elsewhere` adds nothing there, seen or guessed: this station saw that space
    itself, nearer and square on, and another station's line of the same wood, seen obliquely
    from further away, would stand beside it. None: such views join like the others.
    """
    every = [_line(c) for c in capture["vine"]["canes"]]
    if observed is None:
        seen, guessed = every, []
    else:
        seen = [(np.asarray(p, dtype=float).reshape(-1, 3), float(r)) for p, r in observed]
        guessed = every
    added_canes: list[dict[str, Any]] = []
    added: dict[str, list[str]] = {}
    for view in views:
        added[view.view] = []
        view_lines = [(c, _line(c)[0]) for c in view.canes if not c.get("guess")]
        for cane in view.canes:
            guess = bool(cane.get("guess", False))
            explaining = seen + guessed if guess else seen
            carving = empty_space if guess else None
            rivals = [line for c, line in view_lines if c is not cane and len(line)]
            looked = looked_at if view.from_elsewhere else None
            runs = _unexplained_runs(cane, explaining, settings, carving, rivals, looked)
            for k, points in enumerate(runs):
                entry = {
                    "id": f"{view.view}/{cane['id']}.{k}",
                    "radius": float(cane["radius"]),
                    "points": points.tolist(),
                }
                added_canes.append(entry)
                added[view.view].append(entry["id"])
                (guessed if guess else seen).append((points, float(cane["radius"])))
    vine = dict(capture["vine"])
    vine["canes"] = list(capture["vine"]["canes"]) + added_canes
    return FusedDescription({**capture, "vine": vine}, added)


def _line(cane: dict[str, Any]) -> tuple[np.ndarray, float]:
    return np.asarray(cane["points"], dtype=float).reshape(-1, 3), float(cane["radius"])


def _unexplained_runs(
    cane: dict[str, Any],
    kept: list[tuple[np.ndarray, float]],
    settings: ViewFusionSettings,
    empty_space: EmptySpace | None = None,
    rivals: Sequence[np.ndarray] = (),
    looked_at: LookedAt | None = None,
) -> list[np.ndarray]:
    """The stretches of `cane` no kept line explains and no image saw empty, as (K >= 2, 3).

    With `looked_at`, what those images looked at counts as explained too.

    A kept line explains a sample within the reach when, where it passes the sample, `cane` is
    the view's nearest line: none of `rivals` (the view's other seen lines) lies nearer there.
    Two canes a view saw 15-20 mm apart are then two, even where the kept line of one lies
    within the reach of the other.
    """
    points = resample(np.asarray(cane["points"], dtype=float).reshape(-1, 3), settings.step_m)
    if len(points) < 2:
        return []
    radius = float(cane["radius"])
    if empty_space is None:
        explained = np.zeros(len(points), dtype=bool)
    else:
        side_m = 2.0 * (radius + settings.guess_clearance_m)
        explained = empty_space.cubes_seen_free(points, side_m)
    if looked_at is not None:
        explained |= looked_at.points_looked_at(points, radius)
    lo, hi = points.min(axis=0), points.max(axis=0)
    for line, line_radius in kept:
        if len(line) == 0:
            continue
        reach = radius + line_radius + settings.tolerance_m
        gap = np.maximum(np.maximum(line.min(axis=0) - hi, lo - line.max(axis=0)), 0.0)
        if float(np.linalg.norm(gap)) > reach:
            continue  # the two bounding boxes are farther apart than the reach
        feet, distance = nearest_on_polyline(points, line)
        close = distance <= reach
        if rivals and close.any():
            own = distance_to_polyline(feet[close], points)
            rival = np.min([distance_to_polyline(feet[close], r) for r in rivals], axis=0)
            close[close] = own <= rival
        explained |= close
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

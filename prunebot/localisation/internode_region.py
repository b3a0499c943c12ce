"""The cut region of a localised target: the internode above the last kept node, in 3-D.

A pruning point lies between two consecutive points along its cane (`PruningPoint.between`): p1,
the last kept node (or the cane's base, or a child cane's base), and p2 above it. The region is
the cane's centre line from p1 upwards, as 3-D samples ordered by their position along the
cane's image centre line (`CentreLineSample.arc_px`):
- its first point is p1, its last the next node p2 when it is seen, else the cane's visible end
  (the last centre-line sample with depth); the nominal point (the paper's internode midpoint,
  the target's pose origin) is one of its vertices;
- the valid interval runs from `bud_clearance_m` above p1 to `upper_clearance_m` below p2, both
  as arc lengths along the 3-D polyline; without a seen next node it ends `nominal_internode_m`
  above p1 or at the visible end, whichever is nearer (and the line stops there); a next node
  more than `max_internode_m` above p1 counts as not seen (the nodes between were missed);
- the radius is the target's cane radius for every point (a cane tapers little over one
  internode).
`internode_region` returns the reason instead of a region when there is none: too few samples
with depth, a next node not above the kept node, an interval that the clearances leave empty, or
a nominal point outside the interval. The target then keeps a region of zero length at its pose.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import Field

from prunebot.errors import TargetFileError
from prunebot.formats.cut_region import CutRegion
from prunebot.geometry import polyline_arc_lengths
from prunebot.settings import Settings, SpacingM

XY = tuple[float, float]


class CutRegionSettings(Settings):
    """Where along the internode a cut is valid, and how its centre line is sampled."""

    bud_clearance_m: float = Field(
        default=0.01, ge=0, description="The interval starts this far above the kept node [m]."
    )
    upper_clearance_m: float = Field(
        default=0.005, ge=0, description="The interval ends this far below the next node [m]."
    )
    nominal_internode_m: float = Field(
        default=0.05,
        gt=0,
        description="Without a seen next node, the interval ends this far above the kept "
        "node [m] (the short end of 5-12 cm internodes: spur cuts sit low on the cane, where "
        "internodes are shortest).",
    )
    max_internode_m: float = Field(
        default=0.15,
        gt=0,
        description="A next node farther above the kept node is taken as not the next one (nodes "
        "between were missed) [m] (internodes are 5-12 cm).",
    )
    step_m: SpacingM = Field(default=0.005, description="Centre-line sample spacing [m].")
    min_samples: int = Field(
        default=3, ge=2, description="Centre-line points with depth needed, the ends included."
    )
    closing_px: int = Field(default=3, ge=0, description="Mask closing kernel side [px].")
    min_piece_px: int = Field(default=6, ge=1, description="Smaller mask pieces are ignored.")


@dataclass(frozen=True, eq=False)
class CentreLineSample:
    """A centre-line point of a cane.

    Attributes:
        arc_px: its position along the cane's image centre line, from the cane base [px].
        p_base: the point on the cane axis in the base frame [m], shape (3,).

    """

    arc_px: float
    p_base: np.ndarray


def arc_position_px(line_px: np.ndarray, xy: XY) -> tuple[float, XY]:
    """Where `xy` lies along the polyline `line_px` (shape (n, 2), n >= 2, (x, y)) [px].

    Returns the arc length [px] from the polyline's start of its point nearest `xy`, and that
    point.
    """
    a, b = line_px[:-1], line_px[1:]
    ab = b - a
    squared = np.maximum((ab * ab).sum(axis=1), 1e-12)
    t = np.clip(((np.asarray(xy) - a) * ab).sum(axis=1) / squared, 0.0, 1.0)
    feet = a + t[:, None] * ab
    k = int(np.argmin(np.linalg.norm(feet - np.asarray(xy), axis=1)))
    steps = np.linalg.norm(ab, axis=1)
    arc = float(steps[:k].sum() + t[k] * steps[k])
    return arc, (float(feet[k, 0]), float(feet[k, 1]))


def internode_region(
    kept: CentreLineSample,
    inner: Sequence[CentreLineSample],
    upper: CentreLineSample | None,
    nominal: CentreLineSample,
    *,
    radius_m: float,
    settings: CutRegionSettings,
) -> CutRegion | str:
    """The cut region from p1 (`kept`) to p2 (`upper`; None: not seen), or why there is none.

    Args:
        kept: the centre line at the last kept node (p1).
        inner: centre-line samples with depth above `kept` (any order; those not between
            `kept` and `upper` are left out); without `upper`, the farthest is the visible end.
        upper: the centre line at the next node (p2), None when the next node is not seen.
        nominal: the nominal cut point (the target's pose origin).
        radius_m: the cane radius [m], for every point.
        settings: clearances and the number of samples needed.

    """
    chain = _chain(kept, inner, upper, nominal, min_samples=settings.min_samples)
    if isinstance(chain, str):
        return chain
    points = np.array([s.p_base for s in chain], dtype=float)
    arcs = polyline_arc_lengths(points)
    s_nominal = float(arcs[chain.index(nominal)])
    length = float(arcs[-1])
    lo = settings.bud_clearance_m
    seen = upper is not None and length <= settings.max_internode_m
    if seen:
        hi = length - settings.upper_clearance_m
    else:
        hi = min(settings.nominal_internode_m, length)
        points = _truncated(points, arcs, hi)
    if hi <= lo:
        clearances = f"{lo * 1000:.1f} mm above the kept node"
        if seen:
            clearances += f", {settings.upper_clearance_m * 1000:.1f} mm below the next node"
        return (
            f"the {length * 1000:.1f} mm from the kept node to the {_end_name(upper)} leave no "
            f"valid interval after the clearances ({clearances})"
        )
    if not lo <= s_nominal <= hi:
        missed = ""
        if upper is not None and not seen:
            missed = f" (the next node seen lies {length * 1000:.0f} mm up: nodes were missed)"
        return (
            f"the cut point lies {s_nominal * 1000:.1f} mm above the kept node, outside the "
            f"valid interval [{lo * 1000:.1f}, {hi * 1000:.1f}] mm{missed}"
        )
    try:
        return CutRegion(points, (lo, hi), s_nominal, np.array([radius_m]))
    except TargetFileError as exc:  # e.g. a radius that is not positive
        return str(exc)


def _chain(
    kept: CentreLineSample,
    inner: Sequence[CentreLineSample],
    upper: CentreLineSample | None,
    nominal: CentreLineSample,
    *,
    min_samples: int,
) -> list[CentreLineSample] | str:
    """The samples from `kept` to `upper` (else the visible end), ordered, or why there are none.

    `nominal` is among them; `inner` samples outside the span are left out.
    """
    top = upper.arc_px if upper is not None else np.inf
    between = [s for s in inner if kept.arc_px < s.arc_px < top]
    end = upper
    if end is None and between:
        end = max(between, key=lambda s: s.arc_px)
        between.remove(end)
    where = _end_name(upper)
    if end is None or end.arc_px <= kept.arc_px:
        return f"the {where} does not lie above the kept node along the cane"
    if len(between) + 2 < min_samples:
        return (
            f"only {len(between) + 2} centre-line points with depth from the kept node to the "
            f"{where} (at least {min_samples} needed)"
        )
    if not kept.arc_px < nominal.arc_px < end.arc_px:
        return f"the cut point does not lie between the kept node and the {where} along the cane"
    return sorted([kept, *between, nominal, end], key=lambda s: s.arc_px)


def _end_name(upper: CentreLineSample | None) -> str:
    return "next node" if upper is not None else "visible end of the cane"


def _truncated(points: np.ndarray, arcs: np.ndarray, end_m: float) -> np.ndarray:
    """The polyline `points` (arc lengths `arcs` [m]) cut at arc length `end_m`."""
    keep = int(np.searchsorted(arcs, end_m, side="left"))
    if keep >= len(points):
        return points
    end = np.array([np.interp(end_m, arcs, points[:, k]) for k in range(3)])
    return np.vstack((points[:keep], end[None]))

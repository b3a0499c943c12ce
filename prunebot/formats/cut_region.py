"""`CutRegion`: the stretch of cane a cut may go through, as a grower sees it.

Spur pruning keeps the buds below the cut: the cut goes anywhere through the internode above the
last kept node, clear of that node's bud and below the next node. A region is that internode's
3-D centre line in the robot base frame (a polyline from the last kept node towards the next node
or the cane's visible end), the valid interval along it as arc lengths [m] from the polyline's
first point, the nominal point (the paper's internode midpoint: the first one tried) and the cane
radius along it.

targets.json form (the `region` field of a target, optional):
`{"centre_line": [[x, y, z], ...], "interval_m": [s_lo, s_hi], "nominal_m": s,
"radius_m": [r, ...]}` with one radius per centre-line point (or one number for all). A target
without a region is cut at its pose only: a region of zero length (`CutRegion.at_point`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from prunebot.errors import TargetFileError
from prunebot.geometry import polyline_arc_lengths

TANGENT_HALF_WINDOW_M = 0.02
"""Half length [m] of the stretch of centre line the cane direction is fitted to (4 cm in all)."""


@dataclass(frozen=True, eq=False)
class CutRegion:
    """Where along a cane a cut is valid.

    Attributes:
        centre_line_base: the cane's centre line through the region [m], base frame, shape (K, 3),
            K >= 1, from the last kept node upwards (K = 1: a region of zero length).
        interval_m: (s_lo, s_hi) arc lengths [m] along `centre_line_base` of the valid interval,
            0 <= s_lo <= s_hi <= the polyline's length.
        nominal_m: arc length [m] of the nominal cut point (the internode midpoint), inside the
            interval.
        radius_m: cane radius [m] at each centre-line point, shape (K,).

    """

    centre_line_base: np.ndarray
    interval_m: tuple[float, float]
    nominal_m: float
    radius_m: np.ndarray

    def __post_init__(self) -> None:
        points = np.asarray(self.centre_line_base, dtype=float)
        radii = np.broadcast_to(np.asarray(self.radius_m, dtype=float), (len(points),)).copy()
        object.__setattr__(self, "centre_line_base", points)
        object.__setattr__(self, "radius_m", radii)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
            raise TargetFileError(f"region centre line must have shape (K, 3), got {points.shape}")
        if not (np.all(np.isfinite(points)) and np.all(np.isfinite(radii)) and np.all(radii > 0)):
            raise TargetFileError("region centre line and radii must be finite, radii positive")
        lo, hi = (float(v) for v in self.interval_m)
        length = self.length_m
        tolerance = 1e-9
        if not (-tolerance <= lo <= hi <= length + tolerance):
            raise TargetFileError(
                f"region interval [{lo:.4f}, {hi:.4f}] m must lie within the centre line's "
                f"length 0-{length:.4f} m and be ordered"
            )
        if not (lo - tolerance <= self.nominal_m <= hi + tolerance):
            raise TargetFileError(
                f"region nominal point {self.nominal_m:.4f} m lies outside its interval "
                f"[{lo:.4f}, {hi:.4f}] m"
            )
        object.__setattr__(self, "interval_m", (lo, hi))
        object.__setattr__(self, "nominal_m", float(self.nominal_m))

    @classmethod
    def at_point(cls, p_base: np.ndarray, *, radius_m: float) -> CutRegion:
        """A region of zero length at `p_base` [m]: the cut is made there or not at all."""
        point = np.asarray(p_base, dtype=float).reshape(1, 3)
        return cls(point, (0.0, 0.0), 0.0, np.array([radius_m]))

    @property
    def arc_lengths_m(self) -> np.ndarray:
        """Arc length [m] of every centre-line point from the first, shape (K,)."""
        return polyline_arc_lengths(self.centre_line_base)

    @property
    def length_m(self) -> float:
        """Length [m] of the centre line."""
        return float(self.arc_lengths_m[-1])

    @property
    def interval_length_m(self) -> float:
        """Length [m] of the valid interval."""
        return self.interval_m[1] - self.interval_m[0]

    def point_at(self, s_m: float) -> np.ndarray:
        """The centre-line point [m] at arc length `s_m` (clamped to the line), shape (3,)."""
        s = self.arc_lengths_m
        return np.array([np.interp(s_m, s, self.centre_line_base[:, k]) for k in range(3)])

    def radius_at(self, s_m: float) -> float:
        """The cane radius [m] at arc length `s_m`."""
        return float(np.interp(s_m, self.arc_lengths_m, self.radius_m))

    def tangent_at(
        self, s_m: float, *, half_window_m: float = TANGENT_HALF_WINDOW_M
    ) -> np.ndarray | None:
        """The unit cane direction at `s_m` (upwards along the cane), None if K = 1.

        The principal axis of the centre line within `half_window_m` of `s_m` (the window's
        ends included; near an end of the line the window keeps its length, shifted inside):
        a measured centre line zigzags by millimetres from point to point, so a single
        segment's direction can be tens of degrees off the cane's, while a straight fit over a
        few centimetres is not. On a smooth curve the fit is the chord of the window, parallel
        to the tangent at its middle.
        """
        if len(self.centre_line_base) < 2 or self.length_m == 0.0:
            return None
        s = self.arc_lengths_m
        # The window keeps its length near the line's ends, shifted inside it.
        lo = min(max(0.0, s_m - half_window_m), max(0.0, self.length_m - 2.0 * half_window_m))
        hi = min(self.length_m, lo + 2.0 * half_window_m)
        inside = self.centre_line_base[(s > lo) & (s < hi)]
        points = np.vstack((self.point_at(lo), inside, self.point_at(hi)))
        chord = points[-1] - points[0]
        if float(np.linalg.norm(chord)) == 0.0:
            return None
        _, _, vt = np.linalg.svd(points - points.mean(axis=0), full_matrices=False)
        axis: np.ndarray = vt[0] / float(np.linalg.norm(vt[0]))
        return axis if axis @ chord >= 0.0 else -axis

    def samples_m(self, spacing_m: float) -> list[float]:
        """Arc lengths to try, the nominal point first, then outwards from it in both directions.

        Samples lie in the interval, `spacing_m` apart on each side of the nominal point, ending
        with the interval's ends; a region of zero length gives the nominal point alone.
        """
        if spacing_m <= 0.0 or not math.isfinite(spacing_m):
            raise ValueError(f"spacing_m must be positive and finite, got {spacing_m}")
        lo, hi = self.interval_m
        samples = [self.nominal_m]
        k = 1
        while True:
            below, above = self.nominal_m - k * spacing_m, self.nominal_m + k * spacing_m
            if below <= lo and above >= hi:
                break
            if above < hi:
                samples.append(above)
            if below > lo:
                samples.append(below)
            k += 1
        samples += [s for s in (hi, lo) if all(abs(s - t) > 1e-9 for t in samples)]
        return samples

    def to_dict(self) -> dict[str, Any]:
        """The targets.json `region` record."""
        return {
            "centre_line": [[float(v) for v in p] for p in self.centre_line_base],
            "interval_m": [self.interval_m[0], self.interval_m[1]],
            "nominal_m": self.nominal_m,
            "radius_m": [float(r) for r in self.radius_m],
        }


def region_from_record(data: Any, *, where: str) -> CutRegion:
    """A region from its targets.json record; TargetFileError says which field is wrong."""
    if not isinstance(data, dict):
        raise TargetFileError(f"{where}: region must be an object, got {type(data).__name__}")
    unknown = set(data) - {"centre_line", "interval_m", "nominal_m", "radius_m"}
    missing = {"centre_line", "interval_m", "nominal_m", "radius_m"} - set(data)
    if unknown or missing:
        raise TargetFileError(
            f"{where}: region fields are centre_line, interval_m, nominal_m and radius_m"
            + (f"; unknown: {', '.join(sorted(unknown))}" if unknown else "")
            + (f"; missing: {', '.join(sorted(missing))}" if missing else "")
        )
    try:
        points = np.asarray(data["centre_line"], dtype=float)
        interval = np.asarray(data["interval_m"], dtype=float)
        nominal = float(data["nominal_m"])
        radii = np.asarray(data["radius_m"], dtype=float)
    except (TypeError, ValueError) as exc:
        raise TargetFileError(f"{where}: region fields must be numbers: {exc}") from exc
    if interval.shape != (2,) or not np.all(np.isfinite(interval)) or not math.isfinite(nominal):
        raise TargetFileError(
            f"{where}: region interval_m must be [s_lo, s_hi], nominal_m a number"
        )
    if radii.ndim > 1 or (radii.ndim == 1 and radii.shape != (len(points),)):
        raise TargetFileError(f"{where}: region radius_m needs one radius per centre-line point")
    try:
        return CutRegion(points, (float(interval[0]), float(interval[1])), nominal, radii)
    except TargetFileError as exc:
        raise TargetFileError(f"{where}: {exc}") from exc

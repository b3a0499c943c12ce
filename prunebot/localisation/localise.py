"""Localisation: pruning points (pixels + roll) + depth + camera -> `CutTarget`s in the base frame.

For each pruning point:
- the cut point is the pixel back-projected with the robust depth of the cane's own mask near it
  (`mask_depth`), moved from the visible surface to the centre line by the cane radius along the
  camera ray (`surface_to_centreline`);
- the cane tangent is the 3-D direction between the two points the cut lies between
  (`PruningPoint.between`, base side first), back-projected the same way; when either has no
  depth, the image direction at the cut's depth is used (the cane taken parallel to the image);
- the approach axis is the camera ray through the cut (`camera_ray`) or a fixed base-frame
  direction (`fixed`);
- the pose follows the TCP convention (`prunebot.cut_frame.cut_pose`);
- the cane radius is the half width of the mask at the cut (the peak of its distance transform
  near the pixel, minus half a pixel) scaled by depth / focal length;
- the ancestry (parent canes to the cordon) comes from the plant graph, with arc lengths along
  each cane of the cut and of the branch points, for dominated-cut skipping;
- the cut region (`prunebot.localisation.internode_region`) is the cane's 3-D centre line from
  the last kept node (p1 of `between`) to the next node (p2): the cane's image centre line
  (traced as the perceived vine traces it, `trace_centre_line_px`, in bands `region.step_m` wide
  at the depth of the cane's first cut) between the two, each sample lifted like the cut point,
  the cut point itself the nominal point. The next node is not seen when p2 is p1 (a cut placed
  beyond the last point of the cane's path): the line then runs towards the cane's visible end
  (see `internode_region` for the interval). When no region can be built the cut is reported
  as "uncertain: no cut region: ..." (`without_region: uncertain`, the default: where the
  internode lies is not known, so neither is where the cut may fall), or with
  `without_region: point` the target gets a region of zero length at its pose and
  `region_notes` says why.
A point without usable depth (NaN, zero, out of range, off the image) is reported with its reason,
and so is a cut whose counted nodes are spaced closer than nodes grow (`min_internode_m`, see
`prunebot.localisation.node_spacing`), and one whose internode holds another node of its cane
along the cane's traced centre line (`nodes_inside_internode: uncertain`, the default: the nodes
were counted out of order, by their distance from a misplaced base, and the cut would fall on
that node): "uncertain: ...", no target rather than a guess.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import cv2
import numpy as np
from pydantic import Field

from prunebot.camera import CameraModel
from prunebot.cut_frame import cut_pose
from prunebot.errors import InvalidInputError
from prunebot.formats.cut_region import CutRegion
from prunebot.formats.targets import CutTarget
from prunebot.geometry import polyline_arc_lengths
from prunebot.localisation.depth_image import DepthImage, check_depth_fits
from prunebot.localisation.internode_region import (
    CentreLineSample,
    CutRegionSettings,
    arc_position_px,
    internode_region,
)
from prunebot.localisation.mask_depth import DepthSamplingSettings, mask_depth
from prunebot.localisation.node_spacing import (
    MAX_MERGED_NODES,
    Internode,
    doubtful_internode,
    recounted_index,
)
from prunebot.localisation.perceived_vine import trace_centre_line_px
from prunebot.perception.categories import Category
from prunebot.perception.plant_graph import PlantGraph, PlantItem
from prunebot.perception.pruning_points import PathPoint, PathPointKind, PruningPoint, cane_path
from prunebot.perception.segmentation import CroppedMask
from prunebot.settings import Settings

logger = logging.getLogger(__name__)

XY = tuple[float, float]

NODE_OFF_LINE_PX = 3.0
"""How far beyond its own thickness a node's centre may lie from its cane's centre line [px] and
still count as on it (`nodes_inside_internode`)."""


class LocalisationSettings(Settings):
    """How pruning points become cut poses (see the module docstring)."""

    depth: DepthSamplingSettings = DepthSamplingSettings()
    approach: Literal["camera_ray", "fixed"] = Field(
        default="camera_ray", description="Approach axis: along the camera ray or fixed."
    )
    fixed_approach_base: tuple[float, float, float] = Field(
        default=(1.0, 0.0, 0.0), description="Approach direction in the base frame (`fixed`)."
    )
    surface_to_centreline: bool = Field(
        default=True, description="Move each point from the surface to the cane axis."
    )
    radius_window_px: int = Field(default=2, ge=0, description="Half width search [px].")
    min_radius_m: float = Field(default=0.001, gt=0, description="Smallest radius reported [m].")
    max_radius_m: float = Field(default=0.03, gt=0, description="Largest radius reported [m].")
    selected_only: bool = Field(default=True, description="Localise only the selected points.")
    min_internode_m: float = Field(
        default=0.025,
        ge=0,
        le=0.2,
        description="A counted internode above the basal one shorter than this ends at a node "
        "counted twice or another cane's (`node_spacing`; 0: no check) [m].",
    )
    short_internodes: Literal["uncertain", "recount"] = Field(
        default="uncertain",
        description="Such a cut is left out as uncertain, or counted again with the too-close "
        "nodes merged (the cut moves up).",
    )
    nodes_inside_internode: Literal["uncertain", "ignore"] = Field(
        default="uncertain",
        description="A cut whose internode holds another node of its cane along the cane's "
        "centre line (the nodes were counted out of order) is left out as uncertain, or planned.",
    )
    region: CutRegionSettings = CutRegionSettings()
    without_region: Literal["uncertain", "point"] = Field(
        default="uncertain",
        description="A cut whose region cannot be built is left out as uncertain, or planned "
        "at its point alone (a region of zero length).",
    )


@dataclass(frozen=True)
class LocalisationFailure:
    """A pruning point that could not be localised, and why."""

    point_id: int
    cane_id: int
    pixel: XY
    reason: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "point_id": self.point_id,
            "cane_id": self.cane_id,
            "pixel": list(self.pixel),
            "reason": self.reason,
        }


@dataclass(frozen=True)
class Localisation:
    """Targets for the localised points and the points that could not be localised.

    Attributes:
        targets: one cut target per localised point (id `pp<point id>`).
        failures: the others, each with its reason.
        depth_m: the depth of each target's cut point [m], by target id.
        tangent_sources: `3d` or `image` per target id (how the tangent was found).
        points_given: number of pruning points handed in (after `selected_only`).
        region_notes: why a target's region has zero length, by target id (the cut at its
            pose is still possible).
        recounts: targets whose cut a recount of the nodes moved up, by target id: from
            which pruning point (`short_internodes: recount`).

    """

    targets: tuple[CutTarget, ...]
    failures: tuple[LocalisationFailure, ...]
    depth_m: dict[str, float] = field(default_factory=dict)
    tangent_sources: dict[str, str] = field(default_factory=dict)
    points_given: int = 0
    region_notes: dict[str, str] = field(default_factory=dict)
    recounts: dict[str, str] = field(default_factory=dict)

    @property
    def reason(self) -> str | None:
        """Why no target came out (None when there is at least one)."""
        if self.targets:
            return None
        if self.points_given == 0:
            return "no pruning points to localise"
        first = self.failures[0].reason if self.failures else "unknown"
        return f"none of the {self.points_given} pruning points could be localised: {first}"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (targets in the targets.json format)."""
        return {
            "targets": [t.to_dict() for t in self.targets],
            "failures": [f.to_dict() for f in self.failures],
            "depth_m": dict(self.depth_m),
            "tangent_sources": dict(self.tangent_sources),
            "regions": {t.id: _region_summary(t.cut_region) for t in self.targets},
            "region_notes": dict(self.region_notes),
            "recounts": dict(self.recounts),
            "reason": self.reason,
        }


def _region_summary(region: CutRegion) -> dict[str, Any]:
    return {
        "length_m": region.length_m,
        "interval_m": list(region.interval_m),
        "interval_length_m": region.interval_length_m,
        "nominal_m": region.nominal_m,
    }


def localise(
    points: Sequence[PruningPoint],
    graph: PlantGraph,
    depth_m: DepthImage,
    camera: CameraModel,
    settings: LocalisationSettings | None = None,
) -> Localisation:
    """Cut targets in the base frame for `points` (see the module docstring).

    Args:
        points: pruning points of `graph` (only the selected ones are used when
            `settings.selected_only`).
        graph: the plant graph the points were found on (masks, ancestry).
        depth_m: depth image [m], shape (camera.height, camera.width), NaN or 0 = hole.
        camera: intrinsics and T_base_camera.
        settings: localisation settings (defaults when None).

    """
    settings = settings or LocalisationSettings()
    check_depth_fits(depth_m, camera)
    if graph.image_size_wh != (camera.width, camera.height):
        raise InvalidInputError(
            f"the segmentation is {graph.image_size_wh[0]}x{graph.image_size_wh[1]} px but the "
            f"camera is {camera.width}x{camera.height} px"
        )
    chosen = [p for p in points if p.selected or not settings.selected_only]
    run = _Localiser(graph, depth_m, camera, settings, points)
    targets, failures = [], []
    depths, sources, notes = {}, {}, {}
    for point in chosen:
        outcome = run.point(point)
        if isinstance(outcome, LocalisationFailure):
            failures.append(outcome)
            logger.debug("pruning point %d not localised: %s", point.id, outcome.reason)
            continue
        target, depth, source, note = outcome
        targets.append(target)
        depths[target.id], sources[target.id] = depth, source
        if note is not None:
            notes[target.id] = note
            logger.debug("target %s has no cut region: %s", target.id, note)
    return Localisation(
        targets=tuple(targets),
        failures=tuple(failures),
        depth_m=depths,
        tangent_sources=sources,
        points_given=len(chosen),
        region_notes=notes,
        recounts=dict(run.recounts),
    )


class _Localiser:
    """Per-call state: caches of distance transforms and cane arc lengths."""

    def __init__(
        self,
        graph: PlantGraph,
        depth_m: DepthImage,
        camera: CameraModel,
        settings: LocalisationSettings,
        points: Sequence[PruningPoint] = (),
    ) -> None:
        self.graph, self.depth_m, self.camera, self.settings = graph, depth_m, camera, settings
        self._cane_points: dict[int, list[PruningPoint]] = {}
        for p in sorted(points, key=lambda p: p.index_along_cane):
            self._cane_points.setdefault(p.cane_id, []).append(p)
        self.recounts: dict[str, str] = {}
        self._distance: dict[int, np.ndarray] = {}
        self._arcs: dict[int, list[float | None]] = {}
        self._lines: dict[int, np.ndarray] = {}

    def point(
        self, point: PruningPoint
    ) -> tuple[CutTarget, float, str, str | None] | LocalisationFailure:
        """The target of `point`, its depth, tangent source and why it has no region (None).

        The node count below the cut is checked first (`node_spacing`): a doubtful cut is a
        failure ("uncertain: ..."), or with `short_internodes: recount` the cut moves up to the
        pruning point the recount gives (`recounts` says from where).
        """
        cane = self.graph.item(point.cane_id)
        sample = mask_depth(self.depth_m, [cane.mask], point.xy, self.settings.depth)
        if sample.depth_m is None:
            return LocalisationFailure(point.id, point.cane_id, point.xy, str(sample.reason))
        depth: float = sample.depth_m
        radius = self.radius_m(cane, point.xy, depth)
        counted = self.counted_point(point, cane, depth, radius)
        if isinstance(counted, str):
            return LocalisationFailure(point.id, point.cane_id, point.xy, f"uncertain: {counted}")
        if counted is not point:
            merged = counted.index_along_cane - point.index_along_cane
            self.recounts[f"pp{counted.id}"] = (
                f"counted again from pp{point.id}: {merged} too-close node(s) merged into the "
                "node below"
            )
            point = counted
            sample = mask_depth(self.depth_m, [cane.mask], point.xy, self.settings.depth)
            if sample.depth_m is None:
                return LocalisationFailure(point.id, point.cane_id, point.xy, str(sample.reason))
            depth = sample.depth_m
            radius = self.radius_m(cane, point.xy, depth)
        if self.settings.nodes_inside_internode == "uncertain":
            inside = self.node_inside_internode(point, cane, depth)
            if inside is not None:
                return LocalisationFailure(
                    point.id, point.cane_id, point.xy, f"uncertain: {inside}"
                )
        p_camera = self.centreline_camera(point.xy, depth, radius)
        tangent_camera, source = self.tangent_camera(point, cane, p_camera, radius)
        p_base = self.camera.camera_to_base(p_camera)[0]
        tangent_base = self.camera.T_base_camera[:3, :3] @ tangent_camera
        try:
            pose = cut_pose(p_base, self.approach_base(p_base), tangent_base)
        except InvalidInputError as exc:
            return LocalisationFailure(point.id, point.cane_id, point.xy, str(exc))
        ancestors = self.ancestors(cane)
        region = self.region(point, cane, p_base, depth, radius)
        note = region if isinstance(region, str) else None
        if isinstance(region, str):
            if self.settings.without_region == "uncertain":
                why = f"uncertain: no cut region: {region}"
                return LocalisationFailure(point.id, point.cane_id, point.xy, why)
            region = CutRegion.at_point(p_base, radius_m=radius)
        target = CutTarget(
            id=f"pp{point.id}",
            T_base_cut=pose,
            cane_id=str(cane.id),
            ancestor_ids=tuple(str(a.id) for a in ancestors),
            position_on_cane=self.position_of_cut(cane, point, p_camera),
            branch_positions=self.branch_positions(cane, ancestors),
            cane_radius=radius,
            pixel=(float(point.xy[0]), float(point.xy[1])),
            cane_tangent_base=np.asarray(tangent_base, dtype=float),
            region=region,
        )
        return target, depth, source, note

    def counted_point(
        self, point: PruningPoint, cane: PlantItem, depth: float, radius: float
    ) -> PruningPoint | str:
        """`point`, the pruning point a recount moves the cut to, or why the cut is uncertain."""
        minimum = self.settings.min_internode_m
        if minimum <= 0.0:
            return point
        internodes = self.internodes(cane, depth, radius)
        if self.settings.short_internodes == "uncertain":
            doubt = doubtful_internode(internodes, point.index_along_cane, minimum)
            return point if doubt is None else doubt
        index = recounted_index(internodes, point.index_along_cane, minimum)
        if index is None:
            return f"more than {MAX_MERGED_NODES} nodes below the cut lie too close to count"
        if index == point.index_along_cane:
            return point
        for other in self._cane_points.get(point.cane_id, []):
            if other.index_along_cane == index:
                return other
        return "the recount runs past the cane's last seen node"

    def node_inside_internode(
        self, point: PruningPoint, cane: PlantItem, depth: float
    ) -> str | None:
        """Why another node of `cane` lies inside the cut's internode, or None.

        The cane's nodes are counted in the order of their distance from its base; along its
        traced centre line a node must not fall between the two points the cut lies between
        (its centre projected onto the line more than half its thickness inside both, and
        within its thickness plus `NODE_OFF_LINE_PX` of the line). One that does was counted
        out of order (a base placed between two canes' bases, a cane lying along its parent):
        the cut would fall on it.
        """
        line = self.centre_line_px(cane, depth)
        if len(line) < 2:
            return None
        p1, p2 = point.between
        lower, upper = (arc_position_px(line, end.xy)[0] for end in (p1, p2))
        for child_id in cane.children_ids:
            node = self.graph.item(child_id)
            if node.category is not Category.NODE or child_id in (p1.item_id, p2.item_id):
                continue
            arc, foot = arc_position_px(line, node.center_xy)
            off_line = math.dist(node.center_xy, foot)
            half = 0.5 * node.thickness_px
            if (
                off_line <= node.thickness_px + NODE_OFF_LINE_PX
                and lower + half < arc < upper - half
            ):
                return (
                    f"node {child_id} of the cane lies inside the cut's internode along its "
                    f"centre line ({arc - lower:.0f} px above the kept point): counted out of order"
                )
        return None

    def internodes(self, cane: PlantItem, depth: float, radius: float) -> list[Internode]:
        """The cane's node-to-node internodes above the basal one, measured in 3-D.

        Each is the distance between its two nodes on the cane's centre line; one whose nodes
        have no depth is left out.
        """
        line = self.centre_line_px(cane, depth)
        if len(line) < 2:
            return []
        internodes = []
        for other in self._cane_points.get(cane.id, []):
            ends = other.between
            if other.index_along_cane < 1 or not _next_node_seen(other):
                continue
            if any(end.kind is not PathPointKind.NODE for end in ends):
                continue
            lower, upper = (self.line_sample(cane, line, end, radius) for end in ends)
            if lower is None or upper is None:
                continue
            length = float(np.linalg.norm(upper.p_base - lower.p_base))
            internodes.append(Internode(other.index_along_cane, length))
        return internodes

    def region(
        self, point: PruningPoint, cane: PlantItem, p_base: np.ndarray, depth: float, radius: float
    ) -> CutRegion | str:
        """The cut region of `point` (cut at `p_base`, `depth` [m]), or why there is none."""
        line = self.centre_line_px(cane, depth)
        if len(line) < 2:
            return "the cane's mask is too small to trace its centre line"
        p1, p2 = point.between
        kept = self.line_sample(cane, line, p1, radius)
        if kept is None:
            return "no depth at the kept node"
        upper = None
        if _next_node_seen(point):
            upper = self.line_sample(cane, line, p2, radius)
            if upper is None:
                return "no depth at the next node"
        nominal = CentreLineSample(arc_position_px(line, point.xy)[0], p_base)
        top_px = upper.arc_px if upper is not None else math.inf
        inner = self.inner_samples(cane, line, (kept.arc_px, top_px), nominal.arc_px, radius)
        return internode_region(
            kept, inner, upper, nominal, radius_m=radius, settings=self.settings.region
        )

    def inner_samples(
        self,
        cane: PlantItem,
        line: np.ndarray,
        span_px: tuple[float, float],
        nominal_px: float,
        radius: float,
    ) -> list[CentreLineSample]:
        """The centre-line points with depth strictly inside `span_px` (arc lengths [px]).

        Points within half a band of the span's ends or of the nominal point are left out (those
        are samples of their own).
        """
        arcs = polyline_arc_lengths(line)
        half_band = 0.5 * float(np.median(np.diff(arcs)))
        lo, hi = span_px[0] + half_band, span_px[1] - half_band
        samples = []
        for xy, arc in zip(line, arcs, strict=True):
            if not lo < arc < hi or abs(arc - nominal_px) <= half_band:
                continue
            p_camera = self.point_camera([cane.mask], (float(xy[0]), float(xy[1])), radius)
            if p_camera is not None:
                p_base = self.camera.camera_to_base(p_camera)[0]
                samples.append(CentreLineSample(float(arc), p_base))
        return samples

    def centre_line_px(self, cane: PlantItem, depth: float) -> np.ndarray:
        """The cane's image centre line [px], shape (n, 2), base first, in `step_m` bands."""
        if cane.id not in self._lines:
            s = self.settings.region
            focal = math.sqrt(self.camera.fx * self.camera.fy)
            bands = trace_centre_line_px(
                self.graph,
                cane,
                step_px=max(1.0, s.step_m * focal / depth),
                closing_px=s.closing_px,
                min_piece_px=s.min_piece_px,
            )
            self._lines[cane.id] = np.array([b[0] for b in bands], dtype=float).reshape(-1, 2)
        return self._lines[cane.id]

    def line_sample(
        self, cane: PlantItem, line: np.ndarray, path_point: PathPoint, radius: float
    ) -> CentreLineSample | None:
        """The centre line nearest `path_point` in the image, lifted to the base frame."""
        arc, foot = arc_position_px(line, path_point.xy)
        on_line = PathPoint(path_point.kind, path_point.item_id, foot)
        p_camera = self.path_point_camera(cane, on_line, radius)
        if p_camera is None:
            return None
        return CentreLineSample(arc, self.camera.camera_to_base(p_camera)[0])

    def centreline_camera(self, xy: XY, depth: float, radius: float) -> np.ndarray:
        """The camera-frame point at `xy`, moved behind the surface by `radius` along the ray."""
        p = self.camera.back_project_camera(np.array([xy]), np.array([depth]))[0]
        if self.settings.surface_to_centreline:
            p = p + radius * p / float(np.linalg.norm(p))
        return np.asarray(p)

    def point_camera(self, masks: list[CroppedMask], xy: XY, radius: float) -> np.ndarray | None:
        sample = mask_depth(self.depth_m, masks, xy, self.settings.depth)
        if sample.depth_m is None:
            return None
        return self.centreline_camera(xy, sample.depth_m, radius)

    def tangent_camera(
        self, point: PruningPoint, cane: PlantItem, p_camera: np.ndarray, radius: float
    ) -> tuple[np.ndarray, str]:
        """Unit cane direction (towards the tip) in the camera frame, and its source."""
        ends = [self.path_point_camera(cane, p, radius) for p in point.between]
        if ends[0] is not None and ends[1] is not None:
            direction = ends[1] - ends[0]
            if float(np.linalg.norm(direction)) > 1e-6:
                return direction / float(np.linalg.norm(direction)), "3d"
        xy1, xy2 = (np.array(p.xy, dtype=float) for p in point.between)
        z = float(p_camera[2])
        flat = self.camera.back_project_camera(np.vstack((xy1, xy2)), np.array([z, z]))
        direction = flat[1] - flat[0]
        norm = float(np.linalg.norm(direction))
        if norm < 1e-9:
            direction, norm = np.array([0.0, -1.0, 0.0]), 1.0
        return direction / norm, "image"

    def path_point_camera(
        self, cane: PlantItem, path_point: PathPoint, radius: float
    ) -> np.ndarray | None:
        """A point along the cane back-projected with the cane's mask (its own mask if none)."""
        found = self.point_camera([cane.mask], path_point.xy, radius)
        if found is None and path_point.item_id != cane.id:
            own = self.graph.item(path_point.item_id).mask
            found = self.point_camera([own], path_point.xy, radius)
        return found

    def radius_m(self, cane: PlantItem, xy: XY, depth: float) -> float:
        """Half the mask's width near `xy`, in metres at `depth`."""
        distance = self._distance.get(cane.id)
        if distance is None:
            padded = np.pad(cane.mask.array.astype(np.uint8), 1)
            distance = cv2.distanceTransform(padded, cv2.DIST_L2, 5)[1:-1, 1:-1]
            self._distance[cane.id] = distance
        col = math.floor(xy[0] + 0.5) - cane.mask.x0
        row = math.floor(xy[1] + 0.5) - cane.mask.y0
        w = self.settings.radius_window_px
        r0, c0 = max(0, row - w), max(0, col - w)
        window = distance[r0 : max(r0, row + w + 1), c0 : max(c0, col + w + 1)]
        half_px = float(window.max()) - 0.5 if window.size else 0.5
        focal = math.sqrt(self.camera.fx * self.camera.fy)
        s = self.settings
        return float(np.clip(max(half_px, 0.5) * depth / focal, s.min_radius_m, s.max_radius_m))

    def approach_base(self, p_base: np.ndarray) -> np.ndarray:
        """The approach direction (TCP +z) in the base frame for a cut at `p_base`."""
        if self.settings.approach == "fixed":
            return np.array(self.settings.fixed_approach_base, dtype=float)
        return np.asarray(p_base - self.camera.T_base_camera[:3, 3])

    def ancestors(self, cane: PlantItem) -> list[PlantItem]:
        """Parent items from the nearest to the root (canes, then the cordon)."""
        chain: list[PlantItem] = []
        parent_id = cane.parent_id
        while parent_id is not None and len(chain) < len(self.graph.items):
            parent = self.graph.item(parent_id)
            chain.append(parent)
            parent_id = parent.parent_id
        return chain

    def arcs(self, cane: PlantItem) -> list[float | None]:
        """Arc length [m] from the cane base to each point of its path (None without depth)."""
        if cane.id not in self._arcs:
            path = cane_path(self.graph, cane)
            arcs: list[float | None] = []
            total, previous = 0.0, None
            for path_point in path:
                p = self.path_point_camera(cane, path_point, 0.0)
                if p is None:
                    arcs.append(None)
                    continue
                if previous is not None:
                    total += float(np.linalg.norm(p - previous))
                arcs.append(total)
                previous = p
            self._arcs[cane.id] = arcs
        return self._arcs[cane.id]

    def position_of_cut(
        self, cane: PlantItem, point: PruningPoint, p_camera: np.ndarray
    ) -> float | None:
        """Arc length [m] of the cut from the cane base (None when the path lacks depth)."""
        index = _path_index(cane_path(self.graph, cane), point.between[0])
        if index is None:
            return None
        arc = self.arcs(cane)[index]
        start = self.path_point_camera(cane, point.between[0], 0.0)
        if arc is None or start is None:
            return None
        return arc + float(np.linalg.norm(p_camera - start))

    def branch_positions(self, cane: PlantItem, ancestors: list[PlantItem]) -> dict[str, float]:
        """Per ancestor cane, the arc length [m] along it where this cane's lineage branches."""
        positions: dict[str, float] = {}
        child = cane
        for parent in ancestors:
            if parent.category is not Category.CANE:
                break
            path = cane_path(self.graph, parent)
            index = _path_index(path, PathPoint(PathPointKind.CANE_BASE, child.id, (0.0, 0.0)))
            arc = None if index is None else self.arcs(parent)[index]
            if arc is not None:
                positions[str(parent.id)] = arc
            child = parent
        return positions


def _next_node_seen(point: PruningPoint) -> bool:
    """Whether p2 is a path point of its own (a node or a child cane's base) above p1."""
    p1, p2 = point.between
    return (p1.kind, p1.item_id) != (p2.kind, p2.item_id)


def _path_index(path: Sequence[PathPoint], wanted: PathPoint) -> int | None:
    for index, path_point in enumerate(path):
        if path_point.item_id == wanted.item_id and path_point.kind is wanted.kind:
            return index
    return None

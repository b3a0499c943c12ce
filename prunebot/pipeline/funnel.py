"""The funnel: for every true cut of a simulated vine, the stage of the stack where it was lost.

Read from a station's files only (the scene folder's ground truth, true instances and camera;
the plan folder's targets.json, localisation.json and plan.json; the validation's report.json),
after the fact: nothing here feeds the stack. Each true cut lands in exactly one stage, the
furthest any selected pruning point on its cane got, in this order (`STAGES`):

1. `not in any image`: the camera does not see the cane at the cut (ground_truth.json's
   `visible`) and no selected point lies on its cane;
2. `perception missed it`: visible, but no selected point lies on its true cane: a point is on a
   cane when the true instance mask of the cane or of one of its nodes (instances.json) lies
   within `ON_CANE_PX` of its pixel;
3. `wrong internode`: a point on the cane, but the stretch of cane it stands for misses the true
   cut's valid interval: the localised region's valid interval (or, not localised, the pixel)
   projected into the image and carried onto the true cane's projected centre line, as arc
   lengths along it (the image judges perception's choice of internode whatever the depth);
4. `not localised`: the point has no target (localisation.json's failures: no depth, ...);
5. `localisation missed the cane`: the valid interval of the localised region lies nowhere
   within half the jaw opening of the true cane's centre line (3-D, base frame);
6. `left out: planned earlier`: the target was left out because an earlier station planned a
   cut within `same_cut_distance_m` of it;
7. `no candidate: <reason>`: the planner found no way to cut it: its search's deciding
   rejection (`prunebot.planning.cut_candidates.deciding_rejection`: the most common among the
   samples that got furthest through the search's checks; plan.json's skipped cut and its
   `search`), followed by `, IK budget spent` or
   `, sample budget spent` when the search stopped on a budget before it had tried every
   sample (a loss the search did not prove), or `dominated` when a lower cut removes its wood;
8. `gate: <reason>`: dropped while the plan was assembled (no transit, the safety gate);
9. `failed validation: <verdict>`: planned, but its closing was not correct for this true cut
   (`wrong: <what it severs>`, `missed`, `redundant`, `correct on another cane`);
10. `done`: a closing judged `correct` severs its cane inside its valid interval (whatever
    target that closing was planned for: two canes of one spur cut in one closing are both
    done).
Besides the stages: the closings by verdict, the wrong closings by what they sever, and the
repeats (closings that cut a true cut already cut by an earlier closing, at this or an earlier
station). `merge_funnels` joins the stations: each true cut's best stage counted once.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from prunebot.camera import CameraModel
from prunebot.errors import PlanFolderError, SceneFolderError
from prunebot.formats.cut_region import CutRegion
from prunebot.formats.ground_truth import GroundTruthCut, load_ground_truth
from prunebot.formats.json_files import read_json
from prunebot.formats.plan_folder import check_plan_schema
from prunebot.formats.scene_folder import SimScene
from prunebot.formats.targets import CutTarget, load_targets
from prunebot.geometry import arc_length_at, distance_to_polyline
from prunebot.perception.coco import load_coco
from prunebot.planning.cut_candidates import BUDGET_STOPS, deciding_rejection
from prunebot.sim.cut_regions import (
    BUD_CLEARANCE_M,
    UPPER_CLEARANCE_M,
    TrueCutRegion,
    true_cut_region,
)
from prunebot.sim.vine_model import VineModel
from prunebot.validation.report import VERDICTS, CutResult, SeveredPart, ValidationReport

STAGES = (
    "not in any image",
    "perception missed it",
    "wrong internode",
    "not localised",
    "localisation missed the cane",
    "left out: planned earlier",
    "no candidate",
    "gate",
    "failed validation",
    "done",
)
"""The stages of the funnel, from the first a true cut can be lost at to `done`."""

ON_CANE_PX = 2.0
"""A selected point lies on a true cane when the cane's mask is this close to its pixel [px]."""

PLANNED_EARLIER = "planned at station"
"""How the reason of a target left out because an earlier station planned it begins."""

_INTERVAL_STEP_M = 0.005
"""Spacing of the samples of a localised region's valid interval [m]."""


@dataclass(frozen=True)
class FunnelSettings:
    """What the funnel measures against.

    Attributes:
        jaw_opening_m: the shear's jaw opening [m] (validation's `cut.jaw_opening_m`).
        match_distance_m: a planned cut stands for the nearest true cut within this distance
            [m] (validation's `cut.match_distance_m`).
        bud_clearance_m, upper_clearance_m: the true regions' clearances [m] (validation's).
        on_cane_px: see `ON_CANE_PX` [px].

    """

    jaw_opening_m: float = 0.030
    match_distance_m: float = 0.05
    bud_clearance_m: float = BUD_CLEARANCE_M
    upper_clearance_m: float = UPPER_CLEARANCE_M
    on_cane_px: float = ON_CANE_PX


@dataclass(frozen=True)
class StationFiles:
    """The folders one station wrote: `scene` (sim), `plan` (plan folder), `report` (JSON)."""

    scene: Path
    plan: Path
    report: Path


@dataclass(frozen=True)
class CutFate:
    """Where one true cut was lost.

    Attributes:
        point_id, cane_id: the true cut and its cane.
        stage: one of `STAGES`.
        reason: the stage's reason (`no candidate`, `gate`, `failed validation`,
            `not localised`), else empty.
        station: the station where it got that far (None: not in any image).
        target_id: the selected point (target id) that got furthest, None when none did.
        cut_by: the closings that cut it correctly, `<station>:<cut id>`, in execution order.

    """

    point_id: int
    cane_id: int
    stage: str
    reason: str = ""
    station: int | None = None
    target_id: str | None = None
    cut_by: tuple[str, ...] = ()

    @property
    def label(self) -> str:
        """The stage with its reason: `no candidate: out of reach`."""
        return f"{self.stage}: {self.reason}" if self.reason else self.stage

    @property
    def rank(self) -> int:
        """Its stage's index in `STAGES` (higher: further)."""
        return STAGES.index(self.stage)


@dataclass(frozen=True)
class Funnel:
    """The funnel of one station or of several merged (see the module docstring).

    Attributes:
        true_cuts: the true cuts, each in exactly one stage.
        stages: every stage of `STAGES`, in order, with its count (they sum to `true_cuts`).
        reasons: the stages with their reasons (`CutFate.label`), most frequent first.
        closings: the closings of the plans by verdict (correct, wrong, missed, redundant).
        wrong_cuts: the wrong closings by what they sever (first cause), most frequent first.
        repeats: closings that cut a true cut an earlier closing had cut already.
        fates: each true cut's fate, in the ground truth's order.

    """

    true_cuts: int
    stages: dict[str, int]
    reasons: dict[str, int]
    closings: dict[str, int]
    wrong_cuts: dict[str, int]
    repeats: int
    fates: list[CutFate] = field(default_factory=list)


def station_funnel(files: StationFiles, settings: FunnelSettings, *, station: int = 0) -> Funnel:
    """The funnel of one station from its files (see the module docstring).

    A plan folder without targets.json (a plan from a targets file) has no selected points:
    its true cuts stop at perception unless a closing cut them.

    Raises:
        SceneFolderError, PlanFolderError, ValidationInputError: a file missing or malformed.

    """
    view = _StationView.load(files, settings)
    report = ValidationReport.load(files.report)
    plan = _PlanOutcome.load(files.plan)
    done = _done_closings(report, view, plan)
    fates = [
        _fate(cut, view, plan, report, done.get(cut.point_id, ()), station) for cut in view.truth
    ]
    results = list(report.cuts)
    return _funnel(fates, Counter(c.verdict for c in results), _wrong_causes(results))


def merge_funnels(funnels: Sequence[Funnel]) -> Funnel:
    """One funnel over stations of the same vine: each true cut's furthest stage counted once.

    Ties go to the earlier station; closings and wrong cuts are summed; a true cut's closings
    are joined in the order of the stations (its repeats are all but the first).
    """
    if not funnels:
        raise ValueError("merge_funnels needs at least one funnel")
    merged: dict[int, CutFate] = {}
    for funnel in funnels:
        for fate in funnel.fates:
            known = merged.get(fate.point_id)
            if known is None:
                merged[fate.point_id] = fate
                continue
            best = fate if fate.rank > known.rank else known
            merged[fate.point_id] = _with_cut_by(best, known.cut_by + fate.cut_by)
    closings: Counter[str] = Counter()
    wrong: Counter[str] = Counter()
    for funnel in funnels:
        closings.update(funnel.closings)
        wrong.update(funnel.wrong_cuts)
    return _funnel(list(merged.values()), closings, wrong)


def funnel_line(funnel: Funnel) -> str:
    """The funnel in one line: `30 true cuts: 4 not in any image, ..., 9 done; 2 wrong cuts`."""
    stages = ", ".join(f"{n} {stage}" for stage, n in funnel.stages.items() if n)
    wrong = funnel.closings.get("wrong", 0)
    line = f"{funnel.true_cuts} true cuts: {stages or 'none'}; {wrong} wrong cuts"
    if funnel.wrong_cuts:
        line += " (" + ", ".join(f"{n} {cause}" for cause, n in funnel.wrong_cuts.items()) + ")"
    return line + (f", {funnel.repeats} repeats" if funnel.repeats else "")


def _funnel(fates: list[CutFate], closings: Counter[str], wrong: Counter[str]) -> Funnel:
    stages = Counter(f.stage for f in fates)
    return Funnel(
        true_cuts=len(fates),
        stages={stage: stages.get(stage, 0) for stage in STAGES},
        reasons=dict(Counter(f.label for f in fates).most_common()),
        closings={verdict: closings.get(verdict, 0) for verdict in VERDICTS},
        wrong_cuts=dict(wrong.most_common()),
        repeats=sum(max(0, len(f.cut_by) - 1) for f in fates),
        fates=fates,
    )


def _with_cut_by(fate: CutFate, cut_by: tuple[str, ...]) -> CutFate:
    return CutFate(
        point_id=fate.point_id,
        cane_id=fate.cane_id,
        stage=fate.stage,
        reason=fate.reason,
        station=fate.station,
        target_id=fate.target_id,
        cut_by=cut_by,
    )


# --- what the station saw -------------------------------------------------------------------


@dataclass(frozen=True)
class _Point:
    """A selected pruning point: its target (None: not localised), pixel and failure reason."""

    id: str
    pixel: tuple[float, float]
    target: CutTarget | None
    failure: str = ""


@dataclass(frozen=True, eq=False)
class _StationView:
    """One station's truth and selection, with what is needed to judge the points."""

    truth: tuple[GroundTruthCut, ...]
    regions: dict[int, TrueCutRegion]
    vine: VineModel
    T_base_row: np.ndarray
    camera: CameraModel
    labels: np.ndarray
    cane_of: dict[int, int]
    points: tuple[_Point, ...]
    settings: FunnelSettings

    @classmethod
    def load(cls, files: StationFiles, settings: FunnelSettings) -> _StationView:
        scene = SimScene.load(files.scene)
        truth = load_ground_truth(files.scene).cuts
        try:
            vine = VineModel.from_dict(scene.vine_document, source=str(scene.scene_json))
        except (KeyError, TypeError, ValueError) as exc:
            raise SceneFolderError(f"{scene.scene_json}: malformed vine ({exc})") from exc
        regions = {
            cut.point_id: true_cut_region(
                vine,
                cut,
                scene.T_base_row,
                bud_clearance_m=settings.bud_clearance_m,
                upper_clearance_m=settings.upper_clearance_m,
            )
            for cut in truth
        }
        camera = CameraModel.load_yaml(scene.camera)
        cane_of = {c.id: c.id for c in vine.canes}
        cane_of.update({n.id: n.cane_id for n in vine.nodes})
        return cls(
            truth=truth,
            regions=regions,
            vine=vine,
            T_base_row=scene.T_base_row,
            camera=camera,
            labels=_label_image(scene.segmentation, camera),
            cane_of=cane_of,
            points=_selected_points(files.plan, camera),
            settings=settings,
        )

    def canes_at(self, pixel: tuple[float, float]) -> set[int]:
        """The true canes whose mask (or a node's) lies within `on_cane_px` of `pixel`."""
        r = self.settings.on_cane_px
        height, width = self.labels.shape
        x, y = pixel
        x0, x1 = max(0, math.floor(x - r)), min(width - 1, math.ceil(x + r))
        y0, y1 = max(0, math.floor(y - r)), min(height - 1, math.ceil(y + r))
        if x0 > x1 or y0 > y1:
            return set()
        ys, xs = np.mgrid[y0 : y1 + 1, x0 : x1 + 1]
        near = (xs - x) ** 2 + (ys - y) ** 2 <= r * r + 1e-9
        ids = np.unique(self.labels[y0 : y1 + 1, x0 : x1 + 1][near])
        return {self.cane_of[int(i)] for i in ids if int(i) in self.cane_of}

    def cane_base(self, cane_id: int) -> tuple[np.ndarray, np.ndarray]:
        """A true cane's centre line in the base frame (K, 3) [m] and its arc lengths (K,) [m]."""
        tube = self.vine.cane(cane_id).tube
        R, t = self.T_base_row[:3, :3], self.T_base_row[:3, 3]
        return tube.points @ R.T + t, tube.arc_lengths_m


def _label_image(instances: Path, camera: CameraModel) -> np.ndarray:
    """The true instances (instances.json) as a label image: instance id, 0 = background."""
    segmentation = load_coco(instances, image_size_wh=(camera.width, camera.height))
    width, height = segmentation.image_size_wh
    labels = np.zeros((height, width), dtype=np.int64)
    for instance in segmentation.instances:
        mask = instance.mask
        x0, y0 = max(0, mask.x0), max(0, mask.y0)
        x1, y1 = min(width, mask.x1), min(height, mask.y1)
        if x0 >= x1 or y0 >= y1:
            continue
        crop = mask.array[y0 - mask.y0 : y1 - mask.y0, x0 - mask.x0 : x1 - mask.x0]
        window = labels[y0:y1, x0:x1]
        window[crop] = int(instance.id)
    return labels


def _selected_points(plan_dir: Path, camera: CameraModel) -> tuple[_Point, ...]:
    """The targets (targets.json) and the points localisation could not lift (localisation.json)."""
    path = plan_dir / "targets.json"
    if not path.is_file():
        return ()
    points = []
    for target in load_targets(path):
        pixel = target.pixel
        if pixel is None:
            xy, _ = camera.project(target.p_base_cut[None, :])
            pixel = (float(xy[0, 0]), float(xy[0, 1]))
        points.append(_Point(target.id, pixel, target))
    localisation = plan_dir / "localisation.json"
    if localisation.is_file():
        data = read_json(localisation, what="localisation file", error=PlanFolderError)
        failures = data.get("failures", []) if isinstance(data, dict) else []
        for k, failure in enumerate(failures):
            try:
                x, y = (float(v) for v in failure["pixel"])
                point_id, reason = int(failure["point_id"]), str(failure["reason"])
            except (KeyError, TypeError, ValueError) as exc:
                raise PlanFolderError(
                    f"{localisation}: failures[{k}] needs point_id, pixel [x, y] and reason ({exc})"
                ) from exc
            points.append(_Point(f"pp{point_id}", (x, y), None, reason))
    return tuple(points)


# --- what the planner and the validator did --------------------------------------------------


@dataclass(frozen=True)
class _Skipped:
    reason: str
    search: dict[str, Any] | None


@dataclass(frozen=True)
class _PlanOutcome:
    """plan.json's planned target ids (with their requested cut points) and skipped targets."""

    planned: dict[str, np.ndarray]
    skipped: dict[str, _Skipped]

    @classmethod
    def load(cls, plan_dir: Path) -> _PlanOutcome:
        path = plan_dir / "plan.json"
        data = read_json(path, what="plan file", error=PlanFolderError)
        check_plan_schema(data, path=path)
        try:
            planned = {
                str(c["target"]["id"]): np.asarray(c["target"]["T_base_cut"], dtype=float)[:3, 3]
                for c in data["cuts"]
            }
            skipped = {
                str(s["target_id"]): _Skipped(str(s["reason"]), s.get("search"))
                for s in data.get("skipped", [])
            }
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise PlanFolderError(f"{path}: malformed plan ({type(exc).__name__}: {exc})") from exc
        return cls(planned, skipped)


def _done_closings(
    report: ValidationReport, view: _StationView, plan: _PlanOutcome
) -> dict[int, tuple[str, ...]]:
    """Per true cut, the correct closings that sever its cane inside its valid interval.

    A cane with several true cuts credits the closing only to the true cut nearest the planned
    cut point (within the match distance).
    """
    by_cane: dict[str, list[GroundTruthCut]] = {}
    for cut in view.truth:
        by_cane.setdefault(str(cut.cane_id), []).append(cut)
    done: dict[int, list[str]] = {}
    for result in report.cuts:
        if result.verdict != "correct":
            continue
        nearest = _nearest_true_cut(plan.planned.get(result.cut_id), view)
        for part in result.severed:
            cuts = by_cane.get(part.cane_id or "", [])
            if part.judged != "correct" or not cuts:
                continue
            if len(cuts) > 1:
                cuts = [c for c in cuts if c.point_id == nearest]
            for cut in cuts:
                done.setdefault(cut.point_id, []).append(result.cut_id)
    return {k: tuple(v) for k, v in done.items()}


def _nearest_true_cut(p_base: np.ndarray | None, view: _StationView) -> int | None:
    """The true cut nearest `p_base` within the match distance (None: none that close)."""
    if p_base is None or not view.truth:
        return None
    distances = [float(np.linalg.norm(c.p_base - p_base)) for c in view.truth]
    k = int(np.argmin(distances))
    return view.truth[k].point_id if distances[k] <= view.settings.match_distance_m else None


def _fate(
    cut: GroundTruthCut,
    view: _StationView,
    plan: _PlanOutcome,
    report: ValidationReport,
    cut_by: tuple[str, ...],
    station: int,
) -> CutFate:
    """The furthest stage a selected point on this true cut's cane got to at this station."""
    tagged = tuple(f"{station}:{c}" for c in cut_by)
    if cut_by:
        return CutFate(cut.point_id, cut.cane_id, "done", "", station, None, tagged)
    first = "perception missed it" if cut.visible else "not in any image"
    best = CutFate(cut.point_id, cut.cane_id, first, "", station if cut.visible else None)
    results = {r.cut_id: r for r in report.cuts}
    for point in view.points:
        if cut.cane_id not in view.canes_at(point.pixel):
            continue
        stage, reason = _point_stage(point, cut, view, plan, results)
        fate = CutFate(cut.point_id, cut.cane_id, stage, reason, station, point.id)
        if fate.rank > best.rank:
            best = fate
    return best


def _point_stage(
    point: _Point,
    cut: GroundTruthCut,
    view: _StationView,
    plan: _PlanOutcome,
    results: dict[str, CutResult],
) -> tuple[str, str]:
    """The stage a point on the true cut's cane reached, and its reason."""
    region = view.regions[cut.point_id]
    if not _same_internode(point, region, view):
        return "wrong internode", ""
    if point.target is None:
        return "not localised", _first_clause(point.failure)
    if _distance_to_cane(point.target.cut_region, region.cane_id, view) > (
        view.settings.jaw_opening_m / 2.0
    ):
        return "localisation missed the cane", ""
    skipped = plan.skipped.get(point.id)
    if skipped is not None:
        return _skipped_stage(skipped)
    if point.id not in plan.planned:
        return "gate", "not in the plan"
    result = results.get(point.id)
    if result is None:
        return "failed validation", "not validated"
    if result.verdict == "wrong":
        return "failed validation", f"wrong: {_wrong_cause(result)}"
    if result.verdict == "correct":
        return "failed validation", "correct on another cane"
    return "failed validation", result.verdict


def _skipped_stage(skipped: _Skipped) -> tuple[str, str]:
    reason = skipped.reason
    if reason.startswith(PLANNED_EARLIER):
        return "left out: planned earlier", ""
    if reason.startswith("dominated"):
        return "no candidate", "dominated"
    if skipped.search is not None:
        rejections = skipped.search.get("rejections") or {}
        if not rejections:
            return "no candidate", "no IK solution"
        deciding = deciding_rejection({str(k): int(v) for k, v in rejections.items()})
        stopped = str(skipped.search.get("stopped") or "")
        if stopped in BUDGET_STOPS:
            return "no candidate", f"{_short(deciding)}, {stopped} spent"
        return "no candidate", _short(deciding)
    if reason.startswith("safety gate: "):
        check = reason.removeprefix("safety gate: ").split(" at t =")[0]
        return "gate", f"safety gate: {_short(check)}"
    return "gate", _first_clause(reason)


def _short(reason: str) -> str:
    """A reason without its figures: parentheses, `at t = ...`, numbers with units dropped."""
    text = re.sub(r"\s*\([^)]*\)", "", reason)
    text = re.sub(r"\s+at t = .*$", "", text)
    text = re.sub(r"\s+(at|in|of|by)\s+[-+]?\d[\d.]*\s*(mm|m|s|deg|rad)?\b", "", text)
    text = re.sub(r"[-+]?\d+(\.\d+)?", "N", text)
    return text.strip()


def _first_clause(reason: str) -> str:
    return _short(reason.split(":")[0]) if reason else ""


# --- geometry ---------------------------------------------------------------------------------


def _interval_samples(region: CutRegion) -> np.ndarray:
    """Points along a region's valid interval, base frame (n, 3) [m], at most 5 mm apart."""
    lo, hi = region.interval_m
    n = max(2, math.ceil((hi - lo) / _INTERVAL_STEP_M) + 1)
    return np.array([region.point_at(float(s)) for s in np.linspace(lo, hi, n)])


def _same_internode(point: _Point, region: TrueCutRegion, view: _StationView) -> bool:
    """Whether the stretch the point stands for overlaps the true cut's valid interval.

    Both are compared as arc lengths along the true cane's centre line projected into the
    image: the localised region's valid interval projected (the pixel alone when the point was
    not localised), each pixel carried to the nearest point of the projected centre line.
    """
    points_base, arcs = view.cane_base(region.cane_id)
    line_px, line_depth = view.camera.project(points_base)
    keep = line_depth > 0
    if keep.sum() < 2:
        return False
    if point.target is None:
        pixels = np.array([point.pixel])
    else:
        samples_px, depth = view.camera.project(_interval_samples(point.target.cut_region))
        pixels = samples_px[depth > 0] if np.any(depth > 0) else np.array([point.pixel])
    s = [arc_length_at(line_px[keep], arcs[keep], p)[0] for p in pixels]
    lo, hi = region.cane_interval_m
    return max(s) >= lo - 1e-9 and min(s) <= hi + 1e-9


def _distance_to_cane(region: CutRegion, cane_id: int, view: _StationView) -> float:
    """How near the localised region's valid interval comes to the true cane's centre line [m]."""
    points_base, _ = view.cane_base(cane_id)
    return float(distance_to_polyline(_interval_samples(region), points_base).min())


# --- wrong cuts -------------------------------------------------------------------------------

_CANE_CAUSES = (
    ("on its kept node", "a kept node"),
    ("below its kept node", "below the kept node"),
    ("on the bud of its kept node", "a kept bud"),
    ("below its cut region", "below the cut region"),
    ("across the upper end", "across the region's upper end"),
    ("which should stay", "a cane that stays"),
)


def _wrong_causes(results: Iterable[CutResult]) -> Counter[str]:
    return Counter(_wrong_cause(r) for r in results if r.verdict == "wrong")


def _wrong_cause(result: CutResult) -> str:
    """What a wrong closing severs, in a few words (its first wrong part decides)."""
    for part in result.severed:
        if part.judged == "wrong":
            return _part_cause(part)
    if result.forbidden_contacts:
        return "contact with the vine"
    if any("off square" in r for r in result.reasons):
        return "off square"
    return "other"


def _part_cause(part: SeveredPart) -> str:
    if part.text.startswith("second "):
        return "a second cane beside the target"
    kind = part.label.split(" ")[0]
    if kind in ("cane", "node"):
        for phrase, cause in _CANE_CAUSES:
            if phrase in part.text:
                return cause
        return "a cane"
    if kind in ("wire", "post"):
        return "the trellis"
    return {"cordon": "the cordon", "pot": "the pot"}.get(kind, "other wood")

"""`run_demo`: one simulated vine through the whole stack, every artefact written.

Steps, each a library call of its stage: grow and render a vine (`prunebot.sim`), segment it
(the simulator's degraded instances, or a Mask R-CNN weights file), perceive, localise and plan
(`prunebot.pipeline.plan.run_plan` in scene mode, never reading the ground truth; the
perceived obstacles get the trellis of the simulated row and the vine's trunk as a grower
measures them once, `sim_row_description`), then validate the plan in PyBullet against the
scene's ground truth (`prunebot.validation`) and follow every true cut through the stages
(`prunebot.pipeline.funnel`). With `inputs: oracle` the planner is fed the true cuts and the
true meshes instead of what perception found (`prunebot.pipeline.oracle`): the arm and the
planner measured alone. The caller resolves everything the demo runs with once: the `Robot`
and the `DemoSettings` (demo options, sim, planning, perception and validation settings,
`demo_settings`); the demo reports its stages through a `ProgressCallback`.

The robot works the vine from one or more stations: base positions along the row (the row
frame's y, `DemoOptions.stations_m`). Every station sees the same vine (the same seed; only
`T_base_row` moves) from its own capture pose and plans from its own image, leaving out the
localised cuts that lie within `same_cut_distance_m` of a cut planned at an earlier station
(compared in the row frame). Each station's plan starts and ends at its capture configuration.

After its capture each station plans its scan (`planning.scan`: further eye-in-hand views,
`prunebot.planning.scan_views`, checked against the row's trellis, the ground and what the capture's
depth saw, `prunebot.pipeline.station_scan`); the simulator renders the views, the planner fuses the
views' canes into the perceived obstacles, and the scan's moves are replayed against the true scene
like the plan (`prunebot.validation.scan_check`): a contact there fails the station.

Output folder layout, one station: scene/ (as `prunebot sim generate --scan`: with views/<name>/
and scan.json, the scan plan), segmentation.json (with weights), plan/ (as `prunebot plan`),
validation/ (as `prunebot validate`, and scan_report.json), demo.json (the summary). Several
stations: stations/<k>/{scene,segmentation.json,plan,validation} for station k = 0, 1, ... in the
order given, and one demo.json with the per-station and merged figures (the funnel of each
station and the merged one included).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Literal, get_args

import numpy as np
from pydantic import Field, field_validator

from prunebot.errors import InvalidInputError, PrunebotError
from prunebot.formats.ground_truth import GroundTruthCut, load_ground_truth
from prunebot.formats.json_files import read_json, write_json
from prunebot.formats.scene_folder import SimScene
from prunebot.formats.targets import CutTarget, save_targets
from prunebot.geometry import Pose
from prunebot.perception.coco import segmentation_to_coco_results
from prunebot.perception.overlay import read_image
from prunebot.perception.settings import PerceptionSettings
from prunebot.pipeline.funnel import (
    PLANNED_EARLIER,
    Funnel,
    FunnelSettings,
    StationFiles,
    merge_funnels,
    station_funnel,
)
from prunebot.pipeline.oracle import oracle_inputs
from prunebot.pipeline.plan import MovedView, PlannedVine, PlanRequest, plan_inputs, run_plan
from prunebot.pipeline.station_scan import SCAN_FILE, sim_row_description, simulate_station
from prunebot.planning.planning_settings import PlanningSettings
from prunebot.progress import ProgressCallback, no_progress
from prunebot.robot.model import Robot
from prunebot.settings import (
    Settings,
    load_settings,
    merged_settings_data,
    read_yaml,
    shipped_settings_path,
    validate_settings,
)
from prunebot.sim.vine_model import VineModel
from prunebot.sim.vine_settings import SimSettings
from prunebot.validation.settings import ValidationSettings

logger = logging.getLogger(__name__)


class StationError(InvalidInputError):
    """A list of robot base stations that cannot be used (empty, not numbers, repeated)."""


def _stations_problem(stations: Sequence[float]) -> str | None:
    """Why `stations` cannot be used, or None."""
    if not stations:
        return "give at least one station"
    bad = [v for v in stations if not math.isfinite(v)]
    if bad:
        return f"offsets must be finite numbers of metres, got {bad[0]}"
    repeated = sorted({v for v in stations if list(stations).count(v) > 1})
    if repeated:
        return f"offset {repeated[0]:g} m is given more than once"
    return None


DemoInputs = Literal["perceived", "oracle"]
DEMO_INPUTS: tuple[str, ...] = get_args(DemoInputs)
"""What the demo's planner may be fed (`DemoOptions.inputs`)."""


class DemoOptions(Settings):
    """The `demo` section of config/demo.yaml.

    Attributes:
        sim: merged over config/sim.yaml (see `demo_sim_settings`).
        stations_m: robot base offsets along the row [m] (the row frame's y), in the order the
            robot visits them; [0.0] is the single view from the scene's `T_base_row`.
        same_cut_distance_m: a localised cut this close (row frame) to a cut planned at an
            earlier station is not planned again.
        obstacles: the planner's collision scene (perceived inputs).
        inputs: what the planner is fed: `perceived` (perception and localisation on the
            capture) or `oracle` (the true cuts the station sees, with their true regions,
            against the true meshes: `prunebot.pipeline.oracle`).
        earlier_views: each station also perceives the capture and scan views of the station
            before it (their poses carried by the base's move): their canes join its obstacles
            where its own images did not look (`view_fusion`), their nodes join the count and
            they corroborate the views' cuts, but make no cuts of their own (`view_cuts`).
        dynamic: also execute under PyBullet position control.
        media: renders at each cut, joint plots, GIF.

    """

    settings_file = "demo.yaml"
    settings_section = "demo"
    renamed_keys: ClassVar[dict[str, str]] = {"stations": "stations_m"}

    sim: dict[str, Any] = Field(default_factory=dict)
    stations_m: list[float] = Field(default_factory=lambda: [0.0])
    same_cut_distance_m: float = Field(default=0.03, gt=0)
    obstacles: Literal["perceived", "scene"] = "perceived"
    inputs: DemoInputs = "perceived"
    earlier_views: bool = True
    dynamic: bool = False
    media: bool = True

    @field_validator("stations_m")
    @classmethod
    def _check_stations(cls, value: list[float]) -> list[float]:
        problem = _stations_problem(value)
        if problem is not None:
            raise ValueError(problem)
        return value


def parse_stations(text: str, *, option: str = "--stations") -> list[float]:
    """Comma-separated base offsets along the row [m] ("-0.5,0,0.5"); StationError if unusable."""
    values = []
    for item in text.split(","):
        try:
            values.append(float(item.strip()))
        except ValueError:
            raise StationError(
                f"{option} takes base offsets along the row in metres separated by commas "
                f"(e.g. -0.5,0,0.5); {item.strip()!r} in {text!r} is not a number"
            ) from None
    problem = _stations_problem(values)
    if problem is not None:
        raise StationError(f"{option} {text!r}: {problem}")
    return values


def with_stations(options: DemoOptions, stations: Sequence[float]) -> DemoOptions:
    """`options` with other stations (checked: StationError if unusable)."""
    problem = _stations_problem(list(stations))
    if problem is not None:
        raise StationError(f"stations {list(stations)}: {problem}")
    return options.model_copy(update={"stations_m": [float(v) for v in stations]})


def with_inputs(options: DemoOptions, inputs: str) -> DemoOptions:
    """`options` with other planner inputs (`perceived` or `oracle`; InvalidInputError else)."""
    if inputs not in DEMO_INPUTS:
        raise InvalidInputError(f"--inputs takes one of {', '.join(DEMO_INPUTS)}, got {inputs!r}")
    return options.model_copy(update={"inputs": inputs})


def demo_sim_settings(
    options: DemoOptions, sim_config: Path | None = None, *, base: SimSettings | None = None
) -> SimSettings:
    """config/sim.yaml (or `sim_config`, or `base`: a preset's) with the demo's `sim` over it."""
    source = sim_config or shipped_settings_path(SimSettings)
    data = merged_settings_data(
        read_yaml(source) if base is None else base.model_dump(mode="json"), options.sim
    )
    return validate_settings(SimSettings, data, source=f"{source} + demo.sim")


@dataclass(frozen=True)
class DemoSettings:
    """Everything the demo runs with, resolved once by its caller (`demo_settings`).

    Attributes:
        options: the demo's own options (config/demo.yaml).
        sim: the simulator settings with the options' `sim` section merged in; they place the
            base of station 0 (`station_sim_settings` moves it to the others).
        planning: the planner's settings; the demo plans with `return_home` on.
        perception: perception's settings.
        validation: validation's settings; the demo matches plan cuts to true cuts by distance
            (`match_cuts_by_distance`).

    """

    options: DemoOptions
    sim: SimSettings
    planning: PlanningSettings
    perception: PerceptionSettings
    validation: ValidationSettings


def demo_settings(
    options: DemoOptions,
    *,
    sim_config: Path | None = None,
    sim_base: SimSettings | None = None,
    planning_config: Path | None = None,
    perception_config: Path | None = None,
    validation_config: Path | None = None,
) -> DemoSettings:
    """The demo's settings: `options`, and each stage's settings file (the shipped one if None).

    The sim settings are `sim_base` (a preset's) or `sim_config`'s, with the options' `sim`
    section merged over them (`demo_sim_settings`).

    Raises:
        AssetNotFoundError, ConfigError: a settings file that is missing or does not fit.

    """
    return DemoSettings(
        options=options,
        sim=demo_sim_settings(options, sim_config, base=sim_base),
        planning=load_settings(PlanningSettings, planning_config),
        perception=load_settings(PerceptionSettings, perception_config),
        validation=load_settings(ValidationSettings, validation_config),
    )


def match_cuts_by_distance(settings: ValidationSettings) -> ValidationSettings:
    """`settings` with plan cuts matched to true cuts by distance (`cut.match_by: distance`).

    A plan made from a perceived capture names its canes after perception's instances, not the
    scene's, so its cuts cannot be matched to the ground truth by cane.
    """
    cut = settings.cut.model_copy(update={"match_by": "distance"})
    return settings.model_copy(update={"cut": cut})


def funnel_settings(settings: ValidationSettings) -> FunnelSettings:
    """The funnel measured against the validator's jaws, match distance and clearances."""
    cut = settings.cut
    return FunnelSettings(
        jaw_opening_m=cut.jaw_opening_m,
        match_distance_m=cut.match_distance_m,
        bud_clearance_m=cut.bud_clearance_m,
        upper_clearance_m=cut.upper_clearance_m,
    )


def station_sim_settings(settings: SimSettings, offset_m: float) -> SimSettings:
    """`settings` with the robot base moved `offset_m` along the row (the row frame's +y).

    Only `scene.T_base_row` changes (T_base_row @ translation(0, -offset, 0)): the vine, the
    trellis, the rows behind and the textures are grown from the seed alone, so every station
    sees the same vine. Offset 0 returns `settings` itself.
    """
    if offset_m == 0.0:
        return settings
    pose = settings.scene.T_base_row
    T = pose.matrix()
    xyz = T[:3, 3] - T[:3, :3] @ np.array([0.0, offset_m, 0.0])
    moved = Pose(xyz=(float(xyz[0]), float(xyz[1]), float(xyz[2])), rpy=pose.rpy)
    scene = settings.scene.model_copy(update={"T_base_row": moved})
    return settings.model_copy(update={"scene": scene})


@dataclass(frozen=True)
class StationCut:
    """A cut planned at one station, scored against the ground truth (never used to plan).

    Attributes:
        cut_id: the plan's cut (perception's pruning point id at that station).
        p_row: the planned cut point in the row frame [m], (x, y, z).
        true_cut: `point_id` of the true cut validation compared it with (the nearest within
            the validation's match distance), None when no true cut lies that close.
        passed: the cut passed validation (its verdict is `correct`).
        position_error_m, roll_error_rad: TCP to the true cut at the shear-close event.
        verdict: the validator's verdict (correct, wrong, missed, redundant; None: not validated).

    """

    cut_id: str
    p_row: list[float]
    true_cut: int | None
    passed: bool
    position_error_m: float | None
    roll_error_rad: float | None
    verdict: str | None = None


@dataclass(frozen=True)
class StationSummary:
    """The figures of one station (see `DemoSummary` for the columns).

    Attributes:
        station: its index, in the order visited; offset_m: the base along the row [m].
        planned_earlier: localised cuts left out because an earlier station planned them.
        cuts: the planned cuts, in execution order.
        funnel: where each true cut was lost at this station (`prunebot.pipeline.funnel`).
        scan_views: the scan views taken (scene/scan.json); scan_time_s: the scan's moves [s].

    """

    station: int
    offset_m: float
    true_cuts: int
    true_cuts_visible: int
    selected: int
    localised: int
    planned_earlier: int
    planned: int
    validated: int
    plan_passed: bool
    planning_time_s: float
    execution_time_s: float
    wall_time_s: float
    errors: list[str]
    cuts: list[StationCut]
    funnel: Funnel | None = None
    scan_views: int = 0
    scan_time_s: float = 0.0


@dataclass(frozen=True)
class DemoSummary:
    """The figures `prunebot demo` prints and writes to demo.json, merged over the stations.

    Attributes:
        seed, robot: the scene.
        true_cuts: cuts of the ground truth (the same vine's at every station, counted once);
            true_cuts_visible: those in the image of at least one station.
        selected: cuts perception selected; localised: those lifted to 3D (summed over the
            stations: a cut two stations see counts twice; the oracle: its targets, both).
        planned: cuts in the plans; validated: planned cuts that passed validation (summed).
        plan_passed: every station's plan and scan passed validation (no scan contact).
        planning_time_s: perception + localisation + planning; execution_time_s: the
            trajectories (both summed over the stations).
        wall_time_s: the whole demo.
        errors: the reasons of skipped or failed cuts ("station k: ..." with several).
        planned_earlier: localised cuts left out because an earlier station planned them.
        stations: the figures of each station.
        inputs: what the planner was fed (`DemoOptions.inputs`).
        funnel: the stations' funnels merged: each true cut's furthest stage, counted once.
        scan_time_s: the stations' scan moves, summed [s].

    """

    seed: int
    robot: str
    true_cuts: int
    true_cuts_visible: int
    selected: int
    localised: int
    planned: int
    validated: int
    plan_passed: bool
    planning_time_s: float
    execution_time_s: float
    wall_time_s: float
    errors: list[str]
    planned_earlier: int = 0
    stations: list[StationSummary] = field(default_factory=list)
    inputs: str = "perceived"
    funnel: Funnel | None = None
    scan_time_s: float = 0.0


@dataclass(frozen=True)
class _EarlierCut:
    """A cut planned at an earlier station, in the row frame."""

    station: int
    cut_id: str
    p_row: np.ndarray


@dataclass(frozen=True)
class _StationViews:
    """The views one station took (its capture first) and its row frame T_base_row (4, 4)."""

    station: int
    views: tuple[MovedView, ...]
    T_base_row: np.ndarray

    def moved_to(self, T_base_row: np.ndarray) -> list[MovedView]:
        """These views as seen from a base whose row frame is `T_base_row` (the platform's move)."""
        T_base_from = T_base_row @ np.linalg.inv(self.T_base_row)
        return [
            dataclasses.replace(v, name=f"station {self.station}/{v.name}", T_base_from=T_base_from)
            for v in self.views
        ]


@dataclass(frozen=True)
class _StationRun:
    summary: StationSummary
    planned: list[_EarlierCut]
    truth: tuple[GroundTruthCut, ...]
    views: _StationViews


def run_demo(
    *,
    seed: int,
    robot: Robot,
    out: Path,
    settings: DemoSettings,
    weights: Path | None = None,
    progress: ProgressCallback = no_progress,
) -> DemoSummary:
    """Run the whole stack on one simulated vine from every station; write every artefact.

    With several stations, `progress` hears of them as the stage `stations` (k of n done), and
    of each station's stages in turn (`simulation`, perception, ..., `replay`).
    """
    started = time.perf_counter()
    stations = settings.options.stations_m
    several = len(stations) > 1
    earlier: list[_EarlierCut] = []
    runs: list[_StationRun] = []
    seen: list[_StationViews] = []
    for k, offset in enumerate(stations):
        if several:
            progress("stations", k, len(stations))
        folder = out / "stations" / str(k) if several else out
        looked = seen[-1:] if settings.options.earlier_views else []
        run = _run_station(
            k, offset, seed, robot, folder, settings, weights, progress, earlier, looked
        )
        earlier += run.planned
        seen.append(run.views)
        runs.append(run)
    if several:
        progress("stations", len(stations), len(stations))
    summary = _merged(
        seed, robot.name, runs, time.perf_counter() - started, settings.options.inputs
    )
    write_json(out / "demo.json", asdict(summary), indent=2, end="\n")
    return summary


def _run_station(
    k: int,
    offset: float,
    seed: int,
    robot: Robot,
    folder: Path,
    settings: DemoSettings,
    weights: Path | None,
    progress: ProgressCallback,
    earlier: list[_EarlierCut],
    seen: list[_StationViews],
) -> _StationRun:
    """One station: simulate, segment, plan (without the cuts planned before), validate.

    `seen`: the views of the station before (none for the first), perceived with this station's.
    """
    started = time.perf_counter()
    settings = dataclasses.replace(settings, sim=station_sim_settings(settings.sim, offset))
    T_base_row = settings.sim.scene.T_base_row.matrix()
    exclude = _planned_earlier(earlier, T_base_row, settings.options.same_cut_distance_m)
    moved = tuple(view for station in seen for view in station.moved_to(T_base_row))
    scene_dir, planned = plan_station(
        seed,
        robot,
        settings,
        folder,
        weights=weights,
        exclude=exclude,
        progress=progress,
        moved_views=moved,
    )
    report = _validate(folder / "plan", scene_dir, settings, folder / "validation", progress)
    scan_reasons = _validate_scan(folder, scene_dir, settings)
    funnel = station_funnel(
        StationFiles(scene_dir, folder / "plan", folder / "validation" / "report.json"),
        funnel_settings(settings.validation),
        station=k,
    )
    view = _summary(seed, robot.name, scene_dir, planned, report, time.perf_counter() - started)
    truth = load_ground_truth(scene_dir).cuts
    match_m = settings.validation.cut.match_distance_m
    cuts = _station_cuts(planned, report, truth, T_base_row, match_m)
    before = sum(s.reason.startswith(PLANNED_EARLIER) for s in planned.plan.skipped)
    station = StationSummary(
        station=k,
        offset_m=offset,
        true_cuts=view.true_cuts,
        true_cuts_visible=view.true_cuts_visible,
        selected=view.selected,
        localised=view.localised,
        planned_earlier=before,
        planned=view.planned,
        validated=view.validated,
        plan_passed=view.plan_passed and not scan_reasons,
        planning_time_s=view.planning_time_s,
        execution_time_s=view.execution_time_s,
        wall_time_s=view.wall_time_s,
        errors=view.errors + scan_reasons,
        cuts=cuts,
        funnel=funnel,
        **_scan_figures(scene_dir / SCAN_FILE),
    )
    done = [_EarlierCut(k, c.cut_id, np.array(c.p_row)) for c in cuts]
    network = folder / "segmentation.json" if weights is not None else None
    capture = MovedView("capture", scene_dir, T_base_row, segmentation=network)
    scan = [MovedView(v.name, v.folder, T_base_row) for v in SimScene.load(scene_dir).views]
    return _StationRun(station, done, truth, _StationViews(k, (capture, *scan), T_base_row))


def _scan_figures(path: Path) -> dict[str, Any]:
    """A station's scan figures from its scan.json (none: no scan)."""
    if not path.is_file():
        return {}
    scan = read_json(path, what="scan plan")
    return {"scan_views": len(scan["views"]), "scan_time_s": float(scan["scan_time_s"])}


def plan_station(
    seed: int,
    robot: Robot,
    settings: DemoSettings,
    folder: Path,
    *,
    weights: Path | None = None,
    exclude: Callable[[CutTarget], str | None] | None = None,
    progress: ProgressCallback = no_progress,
    moved_views: tuple[MovedView, ...] = (),
) -> tuple[Path, PlannedVine]:
    """Simulate the vine as seen from one station, segment it and plan it, as the demo does.

    `settings.sim` places the base (`station_sim_settings`). Writes `folder/scene` (the
    capture and its scan views), `folder/segmentation.json` (only with network `weights`; else
    the scene's degraded instances are perceived) and `folder/plan`; `exclude` leaves targets
    out of the plan; `moved_views` (views of earlier stations) join its perceived obstacles.
    With the oracle inputs (`settings.options.inputs`) nothing is segmented: the true cuts are
    planned (`_plan_oracle`). Returns the scene folder and the plan.
    """
    folder.mkdir(parents=True, exist_ok=True)
    scene_dir = _simulate(seed, robot, settings, folder, progress)
    if settings.options.inputs == "oracle":
        plan = _plan_oracle(scene_dir, robot, settings, folder / "plan", exclude, progress)
        return scene_dir, plan
    segmentation = _segment(scene_dir, weights, folder)
    planned = _plan(
        scene_dir,
        segmentation,
        robot,
        settings,
        folder / "plan",
        exclude=exclude,
        progress=progress,
        moved_views=moved_views,
    )
    return scene_dir, planned


def _to_row(T_base_row: np.ndarray, p_base: np.ndarray) -> np.ndarray:
    R, t = T_base_row[:3, :3], T_base_row[:3, 3]
    return np.asarray(R.T @ (np.asarray(p_base, dtype=float) - t))


def _planned_earlier(
    earlier: list[_EarlierCut], T_base_row: np.ndarray, distance_m: float
) -> Callable[[CutTarget], str | None] | None:
    """The plan's `exclude`: the reason a target was planned at an earlier station, or None."""
    if not earlier:
        return None
    points = np.array([c.p_row for c in earlier])

    def exclude(target: CutTarget) -> str | None:
        p_row = _to_row(T_base_row, target.p_base_cut)
        distances = np.linalg.norm(points - p_row, axis=1)
        nearest = int(np.argmin(distances))
        if distances[nearest] > distance_m:
            return None
        cut = earlier[nearest]
        return (
            f"{PLANNED_EARLIER} {cut.station} as {cut.cut_id} "
            f"({1000 * distances[nearest]:.0f} mm away in the row frame)"
        )

    return exclude


def _station_cuts(
    planned: PlannedVine,
    report: Any,
    truth: Sequence[GroundTruthCut],
    T_base_row: np.ndarray,
    match_m: float,
) -> list[StationCut]:
    """The planned cuts in the row frame with the true cut each was validated against.

    A planned cut is compared with the nearest true cut within `match_m` [m] (validation's
    match distance), as validation compares them.
    """
    results = {c.cut_id: c for c in report.cuts}
    true_row = np.array([c.p_row for c in truth], dtype=float).reshape(-1, 3)
    cuts = []
    for cut in planned.plan.cuts:
        p_row = _to_row(T_base_row, cut.target.p_base_cut)
        true_cut = None
        if len(truth):
            distances = np.linalg.norm(true_row - p_row, axis=1)
            nearest = int(np.argmin(distances))
            if distances[nearest] <= match_m:
                true_cut = truth[nearest].point_id
        result = results.get(cut.target.id)
        cuts.append(
            StationCut(
                cut_id=cut.target.id,
                p_row=[float(v) for v in p_row],
                true_cut=true_cut,
                passed=bool(result is not None and result.passed),
                position_error_m=None if result is None else result.position_error_m,
                roll_error_rad=None if result is None else result.roll_error_rad,
                verdict=None if result is None else result.verdict,
            )
        )
    return cuts


def _merged(
    seed: int, robot_name: str, runs: list[_StationRun], wall: float, inputs: str
) -> DemoSummary:
    """One summary over the stations: true cuts once, visible in any image, the rest summed.

    The funnel is the stations' merged (`merge_funnels`).
    """
    first = runs[0]
    _check_same_truth(runs)
    stations = [r.summary for r in runs]
    visible = {c.point_id for r in runs for c in r.truth if c.visible}
    several = len(runs) > 1
    funnels = [s.funnel for s in stations if s.funnel is not None]
    return DemoSummary(
        seed=seed,
        robot=robot_name,
        true_cuts=first.summary.true_cuts,
        true_cuts_visible=len(visible),
        selected=sum(s.selected for s in stations),
        localised=sum(s.localised for s in stations),
        planned=sum(s.planned for s in stations),
        validated=sum(s.validated for s in stations),
        plan_passed=all(s.plan_passed for s in stations),
        planning_time_s=sum(s.planning_time_s for s in stations),
        execution_time_s=sum(s.execution_time_s for s in stations),
        wall_time_s=wall,
        errors=[f"station {s.station}: {e}" if several else e for s in stations for e in s.errors],
        planned_earlier=sum(s.planned_earlier for s in stations),
        stations=stations,
        inputs=inputs,
        funnel=merge_funnels(funnels) if funnels else None,
        scan_time_s=sum(s.scan_time_s for s in stations),
    )


def _check_same_truth(runs: list[_StationRun]) -> None:
    """PrunebotError unless every station's ground truth holds the same cuts (the same vine)."""

    def cuts(run: _StationRun) -> tuple[list[int], np.ndarray]:
        ids = [c.point_id for c in run.truth]
        return ids, np.array([c.p_row for c in run.truth], dtype=float).reshape(-1, 3)

    ids0, p0 = cuts(runs[0])
    for run in runs[1:]:
        ids, p = cuts(run)
        if ids != ids0 or not np.allclose(p, p0, rtol=0.0, atol=1e-9):
            raise PrunebotError(
                f"station {run.summary.station} sees other true cuts than station 0 "
                f"({len(ids)} vs {len(ids0)}): the vine must not depend on the base placement"
            )


def _simulate(
    seed: int,
    robot: Robot,
    settings: DemoSettings,
    folder: Path,
    progress: ProgressCallback,
) -> Path:
    """Plan the station's scan, render the capture and the scan views into folder/scene.

    See `simulate_station`; the oracle inputs (nothing is perceived) take no scan.
    """
    progress("simulation", 0, 1)
    scene_dir = folder / "scene"
    scan = settings.options.inputs != "oracle"
    simulate_station(seed, robot, settings.sim, settings.planning, scene_dir, scan=scan)
    progress("simulation", 1, 1)
    return scene_dir


def _segment(scene_dir: Path, weights: Path | None, out: Path) -> Path:
    """The segmentation to perceive: a network's on the image, else the degraded instances.

    With `weights` the network also segments every scan view, into its folder's
    segmentation.json (which the planner then reads, `prunebot.formats.view_folder`).
    """
    if weights is None:
        detections = scene_dir / "detections.json"
        return detections if detections.is_file() else scene_dir / "instances.json"
    # torch: imported only when a network segments the image.
    from prunebot.segmenter.inference import MaskRCNNSegmenter

    segmenter = MaskRCNNSegmenter(weights)
    path = out / "segmentation.json"
    images = [(scene_dir / "rgb.png", path)]
    images += [(v.rgb, v.folder / "segmentation.json") for v in SimScene.load(scene_dir).views]
    for image, written in images:
        segmentation = segmenter.segment(read_image(image)[:, :, ::-1].copy())
        write_json(written, segmentation_to_coco_results(segmentation), indent=None)
    return path


def _plan(
    scene_dir: Path,
    segmentation: Path,
    robot: Robot,
    settings: DemoSettings,
    plan_dir: Path,
    *,
    exclude: Callable[[CutTarget], str | None] | None = None,
    progress: ProgressCallback = no_progress,
    moved_views: tuple[MovedView, ...] = (),
) -> PlannedVine:
    """Plan for `robot` from the scene's capture (see `run_plan`); `exclude` leaves targets out.

    The plan ends where it starts, at the capture configuration (`return_home`), so the
    platform moves on to the next station with the arm in its capture pose. The scene's scan
    views and `moved_views` join the perceived obstacles.
    """
    request = PlanRequest(
        None,
        None,
        _station_planning(settings),
        scene=scene_dir,
        segmentation=segmentation,
        obstacles=settings.options.obstacles,
        perception=settings.perception,
        robot=robot,
        row=sim_row_description(settings.sim.vine.trellis, _scene_vine(scene_dir)),
        moved_views=moved_views,
    )
    return run_plan(request, plan_dir, exclude=exclude, progress=progress)


def _scene_vine(scene_dir: Path) -> VineModel:
    """The simulated vine, for its trunk: surveyed once like the trellis, never perceived."""
    return VineModel.from_dict(SimScene.load(scene_dir).vine_document, source=str(scene_dir))


def _station_planning(settings: DemoSettings) -> PlanningSettings:
    """The planning settings with `return_home` on: each plan ends at the capture pose."""
    planning = settings.planning
    if planning.return_home:
        return planning
    return planning.model_copy(update={"return_home": True})


def _plan_oracle(
    scene_dir: Path,
    robot: Robot,
    settings: DemoSettings,
    plan_dir: Path,
    exclude: Callable[[CutTarget], str | None] | None,
    progress: ProgressCallback,
) -> PlannedVine:
    """Plan the true cuts the station sees against the true meshes (`oracle_inputs`).

    Writes the plan folder as `_plan` does, and targets.json with every oracle target. Obstacle
    pieces the arm touches at its capture configuration are left out of the planner's scene
    (and logged).
    """
    cut = settings.validation.cut
    planning = _station_planning(settings)
    oracle = oracle_inputs(
        scene_dir,
        robot,
        planning,
        bud_clearance_m=cut.bud_clearance_m,
        upper_clearance_m=cut.upper_clearance_m,
    )
    progress("obstacles", 1, 1)
    planned = plan_inputs(oracle.inputs, planning, plan_dir, exclude=exclude, progress=progress)
    save_targets(oracle.inputs.targets, plan_dir / "targets.json")
    if oracle.released:
        logger.info(
            "%s: the capture configuration touches %s; left out of the planner's scene",
            scene_dir,
            ", ".join(oracle.released),
        )
    return planned


def _validate(
    plan_dir: Path, scene_dir: Path, settings: DemoSettings, out: Path, progress: ProgressCallback
) -> Any:
    # PyBullet: imported where a plan is validated.
    from prunebot.validation.validator import Validator, load_inputs

    validation = match_cuts_by_distance(settings.validation)
    options = settings.options
    out.mkdir(parents=True, exist_ok=True)
    with Validator(load_inputs(plan_dir, scene_dir), validation) as validator:
        report = validator.validate(dynamic=options.dynamic, progress=progress)
        if options.media:
            from prunebot.validation.media import write_media  # matplotlib, for media only

            report = write_media(validator, report, out, progress=progress)
    report.save(out / "report.json")
    return report


def _validate_scan(folder: Path, scene_dir: Path, settings: DemoSettings) -> list[str]:
    """Replay the station's scan (scene/scan.json, if any) against the scene; its contacts.

    Writes folder/validation/scan_report.json.
    """
    scan_file = scene_dir / SCAN_FILE
    if not scan_file.is_file():
        return []
    # PyBullet: imported where a scan is validated.
    from prunebot.validation.scan_check import check_scan

    checked = check_scan(scan_file, scene_dir, settings.validation)
    write_json(folder / "validation" / "scan_report.json", checked.to_dict(), indent=2, end="\n")
    return checked.reasons()


def _summary(
    seed: int, robot_name: str, scene_dir: Path, planned: PlannedVine, report: Any, wall: float
) -> DemoSummary:
    true_cuts = load_ground_truth(scene_dir).cuts
    observed = planned.inputs.observed
    plan = planned.plan
    errors = [f"{s.target_id}: {s.reason}" for s in plan.skipped] + list(report.reasons)
    given = len(plan.cuts) + len(plan.skipped)  # every target handed to the planner
    return DemoSummary(
        seed=seed,
        robot=robot_name,
        true_cuts=len(true_cuts),
        true_cuts_visible=sum(c.visible for c in true_cuts),
        selected=len(observed.perception.selection.selected) if observed else given,
        localised=len(observed.localisation.targets) if observed else given,
        planned=len(plan.cuts),
        validated=report.cuts_passed,
        plan_passed=bool(report.passed),
        planning_time_s=plan.statistics.planning_time,
        execution_time_s=plan.statistics.execution_time,
        wall_time_s=wall,
        errors=errors,
    )

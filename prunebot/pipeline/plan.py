"""`run_plan`: cut targets (or an RGB-D capture) in, a validated plan and its exports out.

A `PlanRequest` names the inputs of exactly one input mode; a small registry of input modes
(`INPUT_MODES`) turns it into `PlanInputs` (targets + obstacles + robot + start configuration):
- `targets`: a targets.json file and an optional vine file (`vine`);
- `scene`: a simulated scene folder (`scene`): its rgb/depth/camera.yaml/instances.json go
  through perception and localisation, the robot and start configuration come from scene.json
  (the ground truth is never read);
- `images`: a real capture (`rgb`, `depth`, `camera`, `segmentation`), perceived and localised.
The collision scene of the perceiving modes comes from `OBSTACLE_SOURCES` (`obstacles`):
`scene` (the scene folder's meshes; default of `scene`), `perceived` (centre lines of the canes
and cordons reconstructed from the masks and depth; default of `images`), `none`, or a `vine`
file when one is given. The perceived and vine-file scenes also get the trellis of a row
description (`PlanRequest.row`, by default config/row.yaml; `prunebot.planning.trellis_obstacles`)
when the row frame is known: `PlanRequest.row_pose`, else the scene folder's `T_base_row`;
without one (a capture with no row pose) the trellis is left out with a note in plan.json. The
`perceived` scene also gets the canes of further views (`PlanRequest.views`, else the scene
folder's scan views; `moved_views` from other base poses), where the capture did not see them
(`prunebot.localisation.view_fusion`).

`run_plan` plans the inputs, writes every export (and, for the perceiving modes, targets.json,
localisation.json and obstacles.json) and returns a `PlannedVine`; it reports its stages through
a `ProgressCallback`.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from prunebot.camera import CameraModel, check_transform
from prunebot.errors import InvalidInputError, NotFoundError
from prunebot.formats.json_files import write_json
from prunebot.formats.row_description import RowDescription, load_row_description
from prunebot.formats.scene_folder import SimScene
from prunebot.formats.targets import CutTarget, load_targets, save_targets
from prunebot.formats.view_folder import ViewFolder
from prunebot.localisation.depth_image import load_depth
from prunebot.localisation.localise import Localisation
from prunebot.localisation.observation import Observation, ObservedCuts, observe_cuts
from prunebot.localisation.occupancy import EmptySpace, LookedAt, build_occupancy, vine_envelope
from prunebot.localisation.perceived_vine import perceive_vine
from prunebot.localisation.view_cuts import on_obstacle_canes
from prunebot.localisation.view_fusion import (
    ViewCanes,
    ViewFusionSettings,
    fuse_descriptions,
    view_canes,
)
from prunebot.perception.settings import PerceptionSettings
from prunebot.planning.occupancy_obstacles import occupancy_obstacles
from prunebot.planning.planning_settings import PlanningSettings
from prunebot.planning.start_release import release_at_start
from prunebot.planning.trellis_obstacles import TRELLIS_CROP_RADIUS_M, trellis_obstacles
from prunebot.planning.unexplained_surface import PREFIX as UNEXPLAINED
from prunebot.planning.unexplained_surface import unexplained_surface
from prunebot.planning.vine_obstacles import (
    VineObstacles,
    floor_piece,
    obstacles_from_description,
    scene_obstacles,
)
from prunebot.progress import ProgressCallback, no_progress
from prunebot.robot.model import Robot

if TYPE_CHECKING:
    # The planner and the exports import toppra, which imports matplotlib: the commands that
    # do not plan should not pay for that, so they are imported where a plan is made.
    from prunebot.planning.cut_plan import CutPlan, SkippedCut

DEFAULT_ROBOT = "ur5"
"""The robot of the targets and images modes when the request names none."""


@dataclass(frozen=True)
class MovedView:
    """A view folder taken from another base pose (an earlier station of the platform).

    Attributes:
        name: what the plan's notes call it (e.g. `station 0/left`).
        folder: the view folder (`prunebot.formats.view_folder`); its camera.yaml pose is in the
            base frame the view was taken from.
        T_base_from: that base frame in this plan's base frame, shape (4, 4) (odometry).
        segmentation: the view's segmentation file, when not the folder's own (a network's
            output kept beside it).

    """

    name: str
    folder: Path
    T_base_from: np.ndarray
    segmentation: Path | None = None


@dataclass(frozen=True)
class PlanRequest:
    """What to plan from and how: the files of one input mode, the settings, the robot.

    Attributes:
        targets: targets.json (`targets` mode).
        vine: a vine mesh (OBJ/STL/PLY) or obstacle description (JSON/YAML) as the collision
            scene, in any mode.
        settings: the planning settings.
        scene: a simulated scene folder (`scene` mode).
        rgb, depth, camera, segmentation: a capture (`images` mode); `segmentation` also
            replaces the scene's instances.json in `scene` mode.
        obstacles: the perceiving modes' collision scene, a name of `OBSTACLE_SOURCES` (None:
            the mode's default).
        perception: the perception settings.
        robot: the robot to plan for (None: the scene's robot in `scene` mode, else
            `DEFAULT_ROBOT`); in `scene` mode it must be the scene's robot.
        order: the ordering policy (None: the settings').
        row: the row description whose wires and posts join the perceived and vine-file
            scenes (None: the shipped config/row.yaml).
        row_pose: the row frame in the base frame, shape (4, 4) (None: the scene folder's).
        trellis: add the row description's trellis (False: leave it out).
        views: further view folders (`prunebot.formats.view_folder`) whose perceived canes join
            the `perceived` obstacles (`prunebot.localisation.view_fusion`); None: the scene
            folder's scan views (none in `images` mode).
        moved_views: further views taken from other base poses, joined after `views`.

    """

    targets: Path | None
    vine: Path | None
    settings: PlanningSettings
    scene: Path | None = None
    rgb: Path | None = None
    depth: Path | None = None
    camera: Path | None = None
    segmentation: Path | None = None
    obstacles: str | None = None
    perception: PerceptionSettings = field(default_factory=PerceptionSettings)
    robot: Robot | None = None
    order: str | None = None
    row: RowDescription | None = None
    row_pose: np.ndarray | None = None
    trellis: bool = True
    views: tuple[Path, ...] | None = None
    moved_views: tuple[MovedView, ...] = ()

    @property
    def elsewhere(self) -> frozenset[str]:
        """The names of the views taken from other base poses (`moved_views`)."""
        return frozenset(moved.name for moved in self.moved_views)


@dataclass(frozen=True)
class PlanInputs:
    """What the planner needs, whatever the input mode.

    Attributes:
        targets: the cut targets.
        obstacles: the collision scene.
        robot: the robot to plan for.
        files: the input files (never overwritten by the exports).
        q_start: the start configuration [rad] (None: the robot's home).
        observed: perception and localisation, for the perceiving modes.
        obstacle_source: where the obstacles came from.
        obstacle_description: the reconstructed obstacles (`perceived`), written as
            obstacles.json.
        notes: remarks on the inputs, added to the plan's notes (the trellis added or not).

    """

    targets: list[CutTarget]
    obstacles: VineObstacles
    robot: Robot
    files: list[Path] = field(default_factory=list)
    q_start: np.ndarray | None = None
    observed: ObservedCuts | None = None
    obstacle_source: str = "none"
    obstacle_description: dict[str, Any] | None = None
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class ObstacleRequest:
    """What an obstacle source may use."""

    request: PlanRequest
    scene: SimScene | None
    observation: Observation
    observed: ObservedCuts


def _vine_file(request: PlanRequest) -> VineObstacles:
    if request.vine is None:
        return VineObstacles()
    c = request.settings.collision
    return VineObstacles.from_file(
        request.vine, piece_length=c.capsule_piece_length_m, chunk_size=c.mesh_chunk_size_m
    )


@dataclass(frozen=True)
class ObstacleScene:
    """A collision scene, its obstacle description when reconstructed, and notes on it."""

    obstacles: VineObstacles
    description: dict[str, Any] | None = None
    notes: tuple[str, ...] = ()


def _scene_obstacles(source: ObstacleRequest) -> ObstacleScene:
    if source.scene is None:
        raise InvalidInputError("--obstacles scene needs --scene (a simulated scene folder)")
    chunk = source.request.settings.collision.mesh_chunk_size_m
    return ObstacleScene(scene_obstacles(source.scene, chunk_size=chunk))


def _perceived_obstacles(source: ObstacleRequest) -> ObstacleScene:
    settings = source.request.settings
    vine = source.observed.capture_vine
    if vine is None:
        vine = perceive_vine(
            source.observed.perception.graph,
            source.observation.depth_m,
            source.observation.camera,
            settings.perceived_vine,
        )
    seen = [(line.seen_points_base, line.radius_m) for line in vine.lines]
    elsewhere = source.request.elsewhere
    views = source.observed.views
    own = [(source.observation.depth_m, source.observation.camera)] + [
        (view.depth_m, view.camera) for view in views if view.name not in elsewhere
    ]
    images = own + [(view.depth_m, view.camera) for view in views if view.name in elsewhere]
    fused = fuse_descriptions(
        vine.description(),
        _view_canes(source, elsewhere),
        settings.view_fusion,
        observed=seen,
        empty_space=EmptySpace(images, settings.occupancy),
        looked_at=LookedAt(own, settings.view_fusion.tolerance_m) if elsewhere else None,
    )
    description, notes = fused.description, _fusion_notes(fused.added)
    obstacles = obstacles_from_description(
        description,
        folder=Path(),
        piece_length=settings.collision.capsule_piece_length_m,
        chunk_size=settings.collision.mesh_chunk_size_m,
        source="perceived vine",
    )
    obstacles = with_unseen_space(obstacles, source, description)
    return ObstacleScene(obstacles, description, tuple(notes))


def _view_canes(source: ObstacleRequest, elsewhere: frozenset[str]) -> list[ViewCanes]:
    """The canes each further view perceives (its plant graph, then `perceive_vine`).

    The views named in `elsewhere` were taken from other base poses (`from_elsewhere`).
    """
    settings = source.request.settings.perceived_vine
    return [
        dataclasses.replace(
            view_canes(view.name, view.traced(settings)), from_elsewhere=view.name in elsewhere
        )
        for view in source.observed.views
    ]


def _node_notes(observed: ObservedCuts) -> list[str]:
    """plan.json's line on the nodes further views added to the count (none: no line)."""
    if not observed.fused_nodes:
        return []
    parts = ", ".join(
        f"cane {n.cane_id} at {n.arc_m * 1000:.0f} mm ({', '.join(n.views)})"
        for n in observed.fused_nodes
    )
    count = _count(len(observed.fused_nodes), "node")
    return [f"{count} the capture missed, seen from further views, counted: {parts}"]


def load_views(request: PlanRequest, scene: SimScene | None) -> tuple[tuple[str, Observation], ...]:
    """The further views of a request, read and checked.

    Its `views` (else the scene's), then its `moved_views` with their cameras carried into this
    plan's base frame.
    """
    if request.views is None:
        folders = list(scene.views) if scene is not None else []
    else:
        folders = [ViewFolder(Path(v)) for v in request.views]
    loaded = [(folder.name, _load_view(folder, request)) for folder in folders]
    for moved in request.moved_views:
        view = _load_view(ViewFolder(moved.folder), request, moved.segmentation)
        camera = dataclasses.replace(
            view.camera,
            T_base_camera=check_transform(moved.T_base_from) @ view.camera.T_base_camera,
        )
        loaded.append((moved.name, dataclasses.replace(view, camera=camera)))
    return tuple(loaded)


def _load_view(
    folder: ViewFolder, request: PlanRequest, segmentation: Path | None = None
) -> Observation:
    folder.check()
    return Observation.load(
        rgb=folder.rgb,
        depth=folder.depth,
        camera=folder.camera,
        segmentation=segmentation or folder.segmentation,
        perception=request.perception,
    )


def _release_view_pieces_at_start(
    obstacles: VineObstacles,
    description: dict[str, Any],
    robot: Robot,
    settings: PlanningSettings,
    q_start: np.ndarray,
) -> tuple[VineObstacles, list[str]]:
    """`obstacles` without the further views' canes and unexplained blocks touched at the start.

    The arm stands there already (the capture configuration): it cannot keep out of them, and
    the planner refuses a start in collision. Such a cane (`<view>/<id>.<k>`) or block
    (`unexplained/<i>`) is left out, and the note names it; a touch of the capture's own canes
    is still refused by the planner.
    """
    added = {c["id"] for c in description["vine"]["canes"] if "/" in str(c["id"])}

    def view_cane_of(piece_name: str) -> str | None:
        if piece_name.startswith(f"{UNEXPLAINED}/"):
            return piece_name
        return next((c for c in added if piece_name.startswith(f"vine/{c}/")), None)

    obstacles, released = release_at_start(
        obstacles, robot, settings.collision, q_start, view_cane_of
    )
    if not released:
        return obstacles, []
    names = ", ".join(released)
    return obstacles, [
        f"the start configuration touches {names} (seen from a further view, or seen and not "
        "explained by the perceived vine): left out of the collision scene"
    ]


def _view_targets(
    observed: ObservedCuts, description: dict[str, Any] | None, fusion: ViewFusionSettings
) -> list[CutTarget]:
    """The further views' cuts, on the obstacle canes they lie on when obstacles were built."""
    kept = observed.view_cuts.kept
    if description is None:
        return [cut.target for cut in kept]
    canes = description["vine"]["canes"]
    return on_obstacle_canes(kept, canes, fusion.cuts.tolerance_m)


def _view_cut_notes(observed: ObservedCuts) -> list[str]:
    """plan.json's lines on the cuts further views added and left uncertain (none: no line)."""
    notes = []
    kept, uncertain = observed.view_cuts.kept, observed.view_cuts.uncertain
    if kept:
        parts = ", ".join(f"{c.target.id} ({', '.join(c.corroborated_by)})" for c in kept)
        count = _count(len(kept), "cut")
        notes.append(f"{count} on canes the capture did not see, from further views: {parts}")
    if uncertain:
        parts = "; ".join(f"{c.target.id}: {r.removeprefix('uncertain: ')}" for c, r in uncertain)
        count = _count(len(uncertain), "cut")
        notes.append(f"{count} of further views left uncertain: {parts}")
    return notes


def _fusion_notes(added: dict[str, list[str]]) -> list[str]:
    if not added:
        return []
    parts = ", ".join(
        f"{_count(len(ids), 'cane piece')} from {view}" for view, ids in added.items()
    )
    return [f"obstacles from {_count(len(added), 'further view')}: {parts}"]


def with_unseen_space(
    obstacles: VineObstacles, source: ObstacleRequest, description: dict[str, Any]
) -> VineObstacles:
    """`obstacles` with the capture's occupied and unknown voxels, when `occupancy.enabled`.

    The map (`prunebot.localisation.occupancy`) covers the row's envelope when the row frame is
    known (`PlanRequest.row_pose`, else the scene folder's), else the perceived vine's and the
    targets' bounding box; its voxels near each target's cut region are exemptible for the jaws
    (`prunebot.planning.occupancy_obstacles`).
    """
    settings = source.request.settings
    if not settings.occupancy.enabled:
        return obstacles
    targets = source.observed.localisation.targets
    T_base_row = source.request.row_pose
    if T_base_row is None and source.scene is not None:
        T_base_row = source.scene.T_base_row
    points = [np.asarray(cane["points"], dtype=float) for cane in description["vine"]["canes"]]
    points += [t.p_base_cut[None, :] for t in targets]
    envelope = vine_envelope(
        settings.occupancy.envelope,
        T_base_row=T_base_row,
        points_base=np.vstack(points) if points else None,
    )
    if envelope is None:
        return obstacles
    views = [(source.observation.depth_m, source.observation.camera)]
    views += [(view.depth_m, view.camera) for view in source.observed.views]
    occupancy = build_occupancy(views, envelope, settings.occupancy)
    unseen = occupancy_obstacles(
        occupancy, targets, exception_radius_m=settings.collision.exception_radius_m
    )
    return obstacles.merged(unseen)


OBSTACLE_SOURCES: dict[str, Callable[[ObstacleRequest], ObstacleScene]] = {
    "scene": _scene_obstacles,
    "perceived": _perceived_obstacles,
    "none": lambda source: ObstacleScene(VineObstacles()),
}
"""Collision scenes of the perceiving modes, by name (`PlanRequest.obstacles`)."""


def _targets_mode(request: PlanRequest, progress: ProgressCallback) -> PlanInputs:
    if request.targets is None:
        raise InvalidInputError("give --targets targets.json")
    files = [request.targets] + ([request.vine] if request.vine is not None else [])
    source = "vine file" if request.vine is not None else "none"
    obstacles, notes = with_trellis(_vine_file(request), request, source, None)
    return PlanInputs(
        load_targets(request.targets),
        with_floor(obstacles, request.settings.collision.floor_z_m, None),
        request.robot or Robot.load(DEFAULT_ROBOT),
        files,
        obstacle_source=source,
        notes=notes,
    )


def _scene_mode(request: PlanRequest, progress: ProgressCallback) -> PlanInputs:
    if request.scene is None:
        raise InvalidInputError("give --scene DIR (a folder written by `prunebot sim generate`)")
    scene = SimScene.load(request.scene)
    robot = _scene_robot(request.robot, scene)
    # --segmentation replaces the scene's perfect instances (a detector's output, say).
    segmentation = request.segmentation or scene.segmentation
    observation = Observation.load(
        rgb=scene.rgb,
        depth=scene.depth,
        camera=scene.camera,
        segmentation=segmentation,
        perception=request.perception,
    )
    files = [scene.rgb, scene.depth, scene.camera, segmentation, scene.folder / "scene.json"]
    return _perceived_inputs(
        request, progress, observation, scene, files, robot, scene.q_capture, "scene"
    )


def _images_mode(request: PlanRequest, progress: ProgressCallback) -> PlanInputs:
    given = {
        "--rgb": request.rgb,
        "--depth": request.depth,
        "--camera": request.camera,
        "--segmentation": request.segmentation,
    }
    missing = [name for name, value in given.items() if value is None]
    if missing:
        raise InvalidInputError(f"planning from images needs {', '.join(missing)} as well")
    files = [p for p in given.values() if p is not None]
    observation = Observation.load(
        rgb=files[0],
        depth=files[1],
        camera=files[2],
        segmentation=files[3],
        perception=request.perception,
    )
    robot = request.robot or Robot.load(DEFAULT_ROBOT)
    return _perceived_inputs(request, progress, observation, None, files, robot, None, "perceived")


def with_unexplained_surface(
    obstacles: VineObstacles,
    settings: PlanningSettings,
    observation: Observation,
    observed: ObservedCuts,
    scene: SimScene | None,
) -> tuple[VineObstacles, list[str], list[Path]]:
    """`obstacles` with the seen surface they do not explain (`unexplained_surface`).

    The images: the capture, every further view (this station's and other stations', each in
    this base frame) and a scene folder's arrival view. Also the note on what was added (none
    when nothing was) and the files read for it (the arrival view's depth and camera).
    """
    surface = settings.unexplained_surface
    if not surface.enabled:
        return obstacles, [], []
    images = [(observation.depth_m, observation.camera)]
    images += [(view.depth_m, view.camera) for view in observed.views]
    arrival = scene.arrival if scene is not None else None
    read: list[Path] = []
    if arrival is not None:
        images.append((load_depth(arrival.depth), CameraModel.load_yaml(arrival.camera)))
        read = [arrival.depth, arrival.camera]
    added = unexplained_surface(images, obstacles, surface)
    if not added.pieces:
        return obstacles, [], read
    cells = sum(len(piece.geometry.toBoxes()) for piece in added.pieces)
    note = (
        f"the seen surface no perceived piece explains: {_count(cells, 'cell')} in "
        f"{_count(len(added.pieces), 'block')}, from {_count(len(images), 'depth image')}"
    )
    return obstacles.merged(added), [note], read


def with_floor(
    obstacles: VineObstacles, floor_z_m: float | None, scene: SimScene | None
) -> VineObstacles:
    """`obstacles` with the floor: at `floor_z_m` [m] (base frame), else a scene's ground."""
    if floor_z_m is None and scene is not None:
        floor_z_m = float(scene.T_base_row[2, 3])  # the row frame's origin lies on the ground
    if floor_z_m is None:
        return obstacles
    return obstacles.merged(VineObstacles((floor_piece(floor_z_m),)))


TRELLIS_SOURCES = frozenset({"perceived", "vine file"})
"""The obstacle sources the row description's trellis joins (a scene's meshes hold it already)."""


def with_trellis(
    obstacles: VineObstacles, request: PlanRequest, source: str, scene: SimScene | None
) -> tuple[VineObstacles, list[str]]:
    """`obstacles` with the request's trellis when `source` takes one, and a note saying so.

    The trellis (`trellis_obstacles`: the row description's wires, posts and trunks near the
    base) is placed by `request.row_pose`, else by the scene folder's `T_base_row`; with
    neither, or with `request.trellis` off, it is left out and the note says why.
    """
    if source not in TRELLIS_SOURCES:
        return obstacles, []
    if not request.trellis:
        return obstacles, ["the trellis is left out of the collision scene (--no-trellis)"]
    T_base_row = request.row_pose
    if T_base_row is None and scene is not None:
        T_base_row = scene.T_base_row
    if T_base_row is None:
        return obstacles, [
            "the trellis is left out of the collision scene: the row frame is not known "
            "(give --row-pose FILE, the row's pose in the base frame)"
        ]
    row = request.row if request.row is not None else load_row_description()
    built = trellis_obstacles(row, T_base_row)
    parts = [_count(len(built.wires), "wire"), _count(len(built.posts), "post")]
    if built.trunks:
        parts.append(_count(len(built.trunks), "trunk"))
    note = (
        f"trellis from the row description: {', '.join(parts[:-1])} and {parts[-1]} within "
        f"{TRELLIS_CROP_RADIUS_M:g} m of the base ({_count(len(built.obstacles), 'piece')})"
    )
    return obstacles.merged(built.obstacles), [note]


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


def _perceived_inputs(
    request: PlanRequest,
    progress: ProgressCallback,
    observation: Observation,
    scene: SimScene | None,
    files: list[Path],
    robot: Robot,
    q_start: np.ndarray | None,
    default_obstacles: str,
) -> PlanInputs:
    source = "vine file" if request.vine is not None else request.obstacles or default_obstacles
    if source not in (*OBSTACLE_SOURCES, "vine file"):
        raise NotFoundError("obstacle source", source, OBSTACLE_SOURCES, where="--obstacles")
    fusion = request.settings.view_fusion
    views_used = fusion.nodes.enabled or fusion.cuts.enabled or source == "perceived"
    views = load_views(request, scene) if views_used else ()
    for v in request.views or ():
        view = ViewFolder(Path(v))
        files += [view.rgb, view.depth, view.camera, view.segmentation]
    observed = observe_cuts(
        observation,
        perception=request.perception,
        localisation=request.settings.localisation,
        progress=progress,
        views=views,
        node_fusion=fusion.nodes,
        centre_lines=request.settings.perceived_vine,
        cuts_from_views=fusion.cuts,
        elsewhere=request.elsewhere,
    )
    description = None
    view_notes = _node_notes(observed)
    if request.vine is not None:
        files.append(request.vine)
        obstacles = _vine_file(request)
    else:
        started = time.perf_counter()
        built = OBSTACLE_SOURCES[source](ObstacleRequest(request, scene, observation, observed))
        obstacles, description = built.obstacles, built.description
        view_notes += built.notes
        times = {**observed.stage_times, "obstacles": time.perf_counter() - started}
        observed = dataclasses.replace(observed, stage_times=times)
        progress("obstacles", 1, 1)
    if request.views and not views_used:
        view_notes.append(
            "--view left unused: further views join the node count, make their own cuts and "
            "join perceived obstacles only"
        )
    obstacles, notes = with_trellis(obstacles, request, source, scene)
    obstacles = with_floor(obstacles, request.settings.collision.floor_z_m, scene)
    if source == "perceived":
        started = time.perf_counter()
        obstacles, surface_notes, read = with_unexplained_surface(
            obstacles, request.settings, observation, observed, scene
        )
        view_notes += surface_notes
        files += read
        times = {**observed.stage_times, "unexplained surface": time.perf_counter() - started}
        observed = dataclasses.replace(observed, stage_times=times)
    if description is not None and q_start is not None:
        obstacles, released = _release_view_pieces_at_start(
            obstacles, description, robot, request.settings, q_start
        )
        view_notes += released
    notes = view_notes + _view_cut_notes(observed) + notes
    return PlanInputs(
        targets=list(observed.localisation.targets) + _view_targets(observed, description, fusion),
        obstacles=obstacles,
        robot=robot,
        files=files,
        q_start=q_start,
        observed=observed,
        obstacle_source=source,
        obstacle_description=description,
        notes=notes,
    )


def _scene_robot(requested: Robot | None, scene: SimScene) -> Robot:
    """The scene's robot: `requested` if it is that robot (by name), else InvalidInputError."""
    if requested is None:
        return Robot.load(scene.robot_name)
    if requested.name != scene.robot_name:
        raise InvalidInputError(
            f"--robot {requested.name!r} differs from the scene's robot {scene.robot_name!r} "
            "(the camera pose and start configuration belong to that robot); leave --robot out"
        )
    return requested


INPUT_MODES: dict[str, Callable[[PlanRequest, ProgressCallback], PlanInputs]] = {
    "targets": _targets_mode,
    "scene": _scene_mode,
    "images": _images_mode,
}
"""Input modes by name: each turns a request into planner inputs."""


def input_mode(request: PlanRequest) -> str:
    """The input mode the request asks for; InvalidInputError when none or several."""
    asked = []
    if request.targets is not None:
        asked.append("targets")
    if request.scene is not None:
        asked.append("scene")
    images = (request.rgb, request.depth, request.camera)
    if any(p is not None for p in images) or (
        request.segmentation is not None and request.scene is None
    ):
        asked.append("images")
    if len(asked) != 1:
        raise InvalidInputError(
            "give exactly one input: --targets FILE, --scene DIR, or --rgb/--depth/--camera/"
            f"--segmentation (got {', '.join(asked) or 'none'})"
        )
    return asked[0]


@dataclass(frozen=True)
class PlannedVine:
    """What `run_plan` produced: the plan, its inputs and the files written."""

    plan: CutPlan
    inputs: PlanInputs
    written: dict[str, Path]


def run_plan(
    request: PlanRequest,
    out: Path,
    *,
    exclude: Callable[[CutTarget], str | None] | None = None,
    progress: ProgressCallback = no_progress,
) -> PlannedVine:
    """Plan from the request's input mode, reporting every stage to `progress`; write the exports.

    `exclude`, when given, is asked about every target before planning: a target it returns a
    reason for is left out of the plan and listed first among the skipped cuts with that reason
    (targets.json still lists every localised target).
    """
    inputs = INPUT_MODES[input_mode(request)](request, progress)
    return plan_inputs(
        inputs, request.settings, out, order=request.order, exclude=exclude, progress=progress
    )


def plan_inputs(
    inputs: PlanInputs,
    settings: PlanningSettings,
    out: Path,
    *,
    order: str | None = None,
    exclude: Callable[[CutTarget], str | None] | None = None,
    progress: ProgressCallback = no_progress,
) -> PlannedVine:
    """Plan `inputs` made by any input mode (or by the caller) and write the exports to `out`.

    `order` is the ordering policy (None: the settings'); `exclude` as in `run_plan`.
    """
    # toppra (and matplotlib with it): imported where a plan is made, not by every command.
    from prunebot.planning.exports import default_formats, write_exports
    from prunebot.planning.planner import plan_cuts

    excluded = _excluded(inputs.targets, exclude)
    if excluded:
        left_out = {s.target_id for s in excluded}
        kept = [t for t in inputs.targets if t.id not in left_out]
        inputs = dataclasses.replace(inputs, targets=kept)
    plan = plan_cuts(
        inputs.targets,
        inputs.robot,
        inputs.obstacles,
        settings,
        q_start=inputs.q_start,
        order_policy=order,
        progress=progress,
    )
    if excluded:
        plan = dataclasses.replace(plan, skipped=excluded + list(plan.skipped))
    if inputs.notes:
        plan = dataclasses.replace(plan, notes=list(plan.notes) + inputs.notes)
    plan = _with_observation_times(plan, inputs.observed)
    written = write_exports(plan, out, default_formats(inputs.robot.name), inputs=inputs.files)
    if inputs.observed is not None:
        written.update(_write_observed(inputs, out))
    return PlannedVine(plan, inputs, written)


def _excluded(
    targets: list[CutTarget], exclude: Callable[[CutTarget], str | None] | None
) -> list[SkippedCut]:
    """The targets `exclude` gives a reason for, as skipped cuts (none without `exclude`)."""
    if exclude is None:
        return []
    from prunebot.planning.cut_plan import SkippedCut  # toppra, as in run_plan

    skipped = []
    for target in targets:
        reason = exclude(target)
        if reason is not None:
            skipped.append(SkippedCut(target.id, reason))
    return skipped


def _with_observation_times(plan: CutPlan, observed: ObservedCuts | None) -> CutPlan:
    """The plan with perception, localisation and obstacle times first in its stage times."""
    if observed is None:
        return plan
    stats = plan.statistics
    stage_times = {**observed.stage_times, **stats.stage_times}
    statistics = dataclasses.replace(
        stats,
        stage_times=stage_times,
        planning_time=stats.planning_time + sum(observed.stage_times.values()),
    )
    return dataclasses.replace(plan, statistics=statistics)


def _write_observed(inputs: PlanInputs, out: Path) -> dict[str, Path]:
    """targets.json, localisation.json and (perceived obstacles) obstacles.json."""
    if inputs.observed is None:
        return {}
    localised: Localisation = inputs.observed.localisation
    protected = {p.resolve() for p in inputs.files}
    paths = {"targets": out / "targets.json", "localisation": out / "localisation.json"}
    if inputs.obstacle_description is not None:
        paths["obstacles"] = out / "obstacles.json"
    for path in paths.values():
        if path.resolve() in protected:
            raise InvalidInputError(f"{path} is an input file: choose another output folder")
    save_targets(inputs.targets, paths["targets"])
    record = localised.to_dict()
    from_views = inputs.observed.view_cuts
    record["view_cuts"] = [cut.to_dict() for cut in from_views.kept]
    record["view_cuts_uncertain"] = [
        {**cut.to_dict(), "reason": reason} for cut, reason in from_views.uncertain
    ]
    write_json(paths["localisation"], record, indent=1)
    if inputs.obstacle_description is not None:
        write_json(paths["obstacles"], inputs.obstacle_description, indent=1)
    return paths

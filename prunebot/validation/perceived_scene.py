"""The perceived scene of a plan folder: the vine reconstructed from the images, and its targets.

`prunebot plan` from images (or from a scene with `--obstacles perceived`) writes, next to the
plan, the cut targets it localised (targets.json) and the vine it reconstructed (obstacles.json:
the obstacle description of `prunebot.formats.obstacles`, base frame). `perceived_scene`
turns them into a `ValidationScene` with `source = "perceived"`:
- every `vine.canes` entry (a cane or a cordon centre line with one radius; perception does not
  say which) becomes a cane of a `VineModel` with a constant-radius tube, in a row frame that is
  the base frame (`T_base_row` = identity). What perception does not know is left empty: no
  cordons, nodes or trellis in the model, no parent (`parent_id` -1, habit upright). Canes are
  the entries with integer ids (perception's instance ids); the pieces planning adds around them
  (a cane's base piece `<id>-base`, a further view's `<view>/<id>.<k>`) are wood of no known cane,
  static meshes;
- every other entry (`vine` capsules, boxes, meshes; the whole `trellis` group) becomes a
  `StaticObstacle` mesh: a vine capsule with a `cane_id` counts as that cane;
- the reference cuts are the targets: the point of `T_base_cut`, the measured `cane_tangent`
  (else the pose's y axis), `cane_radius`, the target's region (if it has one) and the target
  id, by which the plan's cuts are matched;
- the world has no ground: the camera does not say where it is.

Errors measured against such a scene are relative to perception: they say whether the robot
executes what was planned on what was seen, not whether the cut is right on the real vine.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Literal

import numpy as np

from prunebot.errors import (
    AssetNotFoundError,
    ConfigError,
    InvalidInputError,
    PlanFolderError,
    format_names,
)
from prunebot.formats.meshes import load_mesh_triangles
from prunebot.formats.obstacles import CaneLine, ObstacleGroup, load_obstacle_description
from prunebot.formats.plan_folder import plan_robot_name
from prunebot.formats.targets import CutTarget, load_targets
from prunebot.geometry import Pose
from prunebot.sim.meshes import TriMesh, box_mesh, tube_mesh
from prunebot.sim.vine_model import Cane, Habit, ParentKind, Trellis, Tube, VineModel
from prunebot.sim.vine_settings import MeshSettings, SceneSettings, SimSettings
from prunebot.validation.scene_input import ReferenceCut, StaticObstacle, ValidationScene

logger = logging.getLogger(__name__)

PERCEIVED_FILES = ("targets.json", "obstacles.json")
"""What a plan folder needs to be validated against its perceived vine."""

_MIN_STEP_M = 1e-6
"""Centre-line points closer than this to the previous one are dropped [m]."""


def perceived_scene(plan_dir: Path, *, settings: SimSettings | None = None) -> ValidationScene:
    """The vine perceived in `plan_dir` (obstacles.json) with its targets (targets.json).

    `settings` gives the tessellation and rendering (default: `SimSettings()`); its scene
    placement is replaced by the base frame. PlanFolderError names the missing or malformed file.
    """
    if not plan_dir.is_dir():
        raise PlanFolderError(f"plan folder {plan_dir} does not exist or is not a folder")
    missing = [name for name in PERCEIVED_FILES if not (plan_dir / name).is_file()]
    if missing:
        present = sorted(p.name for p in plan_dir.iterdir())
        raise PlanFolderError(
            f"{plan_dir} has no {' or '.join(missing)}: this plan was not made from images with "
            "perceived obstacles (`prunebot plan --rgb ... --depth ... --camera ... "
            "--segmentation ...`, or `--scene DIR --obstacles perceived`); validate it against "
            f"its scene with --scene SCENE_DIR instead. The folder holds: {format_names(present)}"
        )
    base = settings or SimSettings()
    scene_settings = SceneSettings.model_validate(
        {**base.scene.model_dump(), "T_base_row": Pose(), "other_rows": 0}
    )
    world_settings = base.model_copy(update={"scene": scene_settings})
    targets = _targets(plan_dir / "targets.json")
    canes, obstacles = _vine(plan_dir / "obstacles.json", world_settings)
    vine = VineModel(
        seed=0, age_years=0.0, trellis=Trellis((), ()), cordons=(), canes=canes, nodes=()
    )
    references = tuple(_reference(t) for t in targets)
    logger.debug(
        "perceived scene %s: %d canes, %d other obstacles, %d targets",
        plan_dir,
        len(canes),
        len(obstacles),
        len(references),
    )
    return ValidationScene(
        name=plan_dir.name,
        vine=vine,
        settings=world_settings,
        T_base_row=np.eye(4),
        reference_cuts=references,
        robot_name=plan_robot_name(plan_dir),
        source="perceived",
        obstacles=obstacles,
        ground=False,
    )


def _targets(path: Path) -> list[CutTarget]:
    try:
        return load_targets(path)
    except ConfigError as exc:
        raise PlanFolderError(str(exc)) from exc


def _reference(target: CutTarget) -> ReferenceCut:
    return ReferenceCut(
        cane_id=target.cane_id,
        p_base=target.p_base_cut,
        tangent_base=target.cane_axis_base,
        radius_m=float(target.cane_radius),
        target_id=target.id,
        region=target.region,
    )


def _vine(path: Path, settings: SimSettings) -> tuple[tuple[Cane, ...], tuple[StaticObstacle, ...]]:
    """The canes and the other obstacles of an obstacle description file."""
    try:
        description = load_obstacle_description(path)
    except (ConfigError, AssetNotFoundError) as exc:
        raise PlanFolderError(str(exc)) from exc
    meshes = settings.meshes
    canes: list[Cane] = []
    obstacles: list[StaticObstacle] = []
    for entry in description.vine.canes:
        if not _is_instance_id(entry.id):
            mesh = _tube_mesh(entry.points_base, entry.radius_m, meshes)
            if mesh is not None:
                obstacles.append(StaticObstacle(f"vine line {entry.id}", "vine", mesh))
            continue
        cane = _cane(entry, where=str(path))
        if cane is not None:
            canes.append(cane)
    ids = [c.id for c in canes]
    repeated = sorted({i for i in ids if ids.count(i) > 1})
    if repeated:
        raise PlanFolderError(f"{path}: cane ids {repeated} appear more than once")
    for role, group in description.groups():
        try:
            obstacles += _group_obstacles(group, role=role, meshes=meshes)
        except (ConfigError, InvalidInputError) as exc:
            raise PlanFolderError(f"{path}: {role}: {exc}") from exc
    return tuple(canes), tuple(obstacles)


def _is_instance_id(text: str) -> bool:
    try:
        int(text)
    except ValueError:
        return False
    return True


def _cane(entry: CaneLine, *, where: str) -> Cane | None:
    text = entry.id
    cane_id = int(text)
    points = _polyline(entry.points_base)
    if len(points) < 2:
        logger.warning("%s: cane %s has fewer than two distinct points; left out", where, text)
        return None
    radii = np.full(len(points), entry.radius_m)
    return Cane(
        id=cane_id,
        parent_kind=ParentKind.CORDON,
        parent_id=-1,
        parent_s_m=0.0,
        spur_index=None,
        habit=Habit.UPRIGHT,
        tube=Tube(points, radii),
    )


def _polyline(points: np.ndarray) -> np.ndarray:
    """The points without those that repeat the previous one (a tube needs distinct points)."""
    keep = [0]
    for i in range(1, len(points)):
        if np.linalg.norm(points[i] - points[keep[-1]]) > _MIN_STEP_M:
            keep.append(i)
    kept: np.ndarray = points[keep]
    return kept


def _tube_mesh(points: np.ndarray, radius_m: float, meshes: MeshSettings) -> TriMesh | None:
    """A tube of constant radius along `points` (None: fewer than two distinct points)."""
    kept = _polyline(points)
    if len(kept) < 2:
        return None
    return tube_mesh(
        Tube(kept, np.full(len(kept), radius_m)),
        sides=meshes.tube_sides,
        max_ring_spacing_m=meshes.max_ring_spacing_m,
    )


def _group_obstacles(
    group: ObstacleGroup, *, role: str, meshes: MeshSettings
) -> list[StaticObstacle]:
    """Static meshes of one description group (`vine` without its canes, or `trellis`)."""
    kind: Literal["trellis", "vine"] = "trellis" if role == "trellis" else "vine"
    found: list[StaticObstacle] = []
    if role == "trellis":
        for line in group.canes:
            mesh = _tube_mesh(line.points_base, line.radius_m, meshes)
            if mesh is not None:
                found.append(StaticObstacle(f"trellis line {line.id}", kind, mesh))
    for i, capsule in enumerate(group.capsules):
        mesh = _tube_mesh(np.vstack((capsule.a_base, capsule.b_base)), capsule.radius_m, meshes)
        cane_id = capsule.cane_id if role == "vine" else None
        if mesh is None:
            continue
        if cane_id is None:
            found.append(StaticObstacle(f"{role} capsule {i}", kind, mesh))
        else:
            label = f"{role} capsule {i} (cane {cane_id})"
            found.append(StaticObstacle(label, "cane", mesh, str(cane_id)))
    for i, box in enumerate(group.boxes):
        mesh = box_mesh(centre=np.zeros(3), size=box.size_m)
        found.append(StaticObstacle(f"{role} box {i}", kind, mesh.transformed(box.T_base_box())))
    for i, entry in enumerate(group.meshes):
        vertices, faces = load_mesh_triangles(entry.file, scale=entry.scale)
        mesh = TriMesh(vertices, faces, np.zeros((1, 2)), np.zeros_like(faces))
        found.append(StaticObstacle(f"{role} mesh {i} ({entry.path})", kind, mesh))
    return found

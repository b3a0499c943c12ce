"""The oracle inputs: the planner fed the true cuts of a simulated scene and its true meshes.

It measures the arm and the planner alone, without perception and localisation. Every true cut
the station's camera sees (ground_truth.json's `visible`) becomes a `CutTarget`:
- the pose: the true cut point (the nominal point of its true region), the true cane tangent,
  and the approach along the camera ray through the point made square to the cane (its part
  normal to the tangent; a ray along the cane turns to the horizontal normal);
- the region: the true cut region (`prunebot.sim.cut_regions.true_cut_region`, with the
  validation's bud and upper clearances), so the planner may cut anywhere the validator judges
  correct;
- the cane id, its ancestry (parent canes to the cordon, with the arc lengths where each
  lineage branches off) and the arc length of the cut along it, from the true tree; the cane
  radius and the pixel from the ground truth.
The collision scene is the scene folder's meshes (the true vine and trellis, as the `scene`
obstacle source of `prunebot.pipeline.plan`); the plan starts at the capture configuration.
Where the simulator's capture configuration already touches the true vine (within the planner's
collision margin; perceived obstacles never reach that far), the pieces it touches are left out
of the planner's scene, so the arm may move away (`OracleInputs.released`); the validator still
judges every cut against the whole scene. Target ids are `gt<point id>`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from prunebot.camera import CameraModel
from prunebot.cut_frame import MIN_CANE_TO_APPROACH_ANGLE, cut_pose
from prunebot.errors import SceneFolderError
from prunebot.formats.cut_region import CutRegion
from prunebot.formats.ground_truth import GroundTruthCut, load_ground_truth
from prunebot.formats.scene_folder import SimScene
from prunebot.formats.targets import CutTarget
from prunebot.pipeline.plan import PlanInputs, with_floor
from prunebot.planning.planning_settings import PlanningSettings
from prunebot.planning.start_release import release_at_start
from prunebot.planning.vine_obstacles import scene_obstacles
from prunebot.robot.model import Robot
from prunebot.sim.cut_regions import BUD_CLEARANCE_M, UPPER_CLEARANCE_M, true_cut_region
from prunebot.sim.vine_model import ParentKind, VineModel

ORACLE_PREFIX = "gt"
"""Oracle target ids are this prefix and the true cut's point id."""


def oracle_target_id(point_id: int) -> str:
    """The id of the oracle target of the true cut `point_id`."""
    return f"{ORACLE_PREFIX}{point_id}"


def oracle_targets(
    scene_dir: Path,
    *,
    bud_clearance_m: float = BUD_CLEARANCE_M,
    upper_clearance_m: float = UPPER_CLEARANCE_M,
) -> list[CutTarget]:
    """The targets of the true cuts the scene's camera sees (see the module docstring).

    Raises:
        SceneFolderError: the scene folder is missing a file or holds a malformed one.

    """
    scene = SimScene.load(scene_dir)
    truth = load_ground_truth(scene_dir)
    camera = CameraModel.load_yaml(scene.camera)
    try:
        vine = VineModel.from_dict(scene.vine_document, source=str(scene.scene_json))
    except (KeyError, TypeError, ValueError) as exc:
        raise SceneFolderError(f"{scene.scene_json}: malformed vine ({exc})") from exc
    eye_base = np.asarray(camera.T_base_camera[:3, 3], dtype=float)
    targets = []
    for cut in truth.cuts:
        if not cut.visible:
            continue
        region = true_cut_region(
            vine,
            cut,
            scene.T_base_row,
            bud_clearance_m=bud_clearance_m,
            upper_clearance_m=upper_clearance_m,
        ).region
        targets.append(_target(cut, vine, region, eye_base))
    return targets


@dataclass(frozen=True)
class OracleInputs:
    """The oracle's planner inputs and the obstacle pieces left out at the start (names)."""

    inputs: PlanInputs
    released: tuple[str, ...]


def oracle_inputs(
    scene_dir: Path,
    robot: Robot,
    settings: PlanningSettings,
    *,
    bud_clearance_m: float = BUD_CLEARANCE_M,
    upper_clearance_m: float = UPPER_CLEARANCE_M,
) -> OracleInputs:
    """Planner inputs of the oracle: `oracle_targets`, the scene's meshes, the capture pose."""
    scene = SimScene.load(scene_dir)
    targets = oracle_targets(
        scene_dir, bud_clearance_m=bud_clearance_m, upper_clearance_m=upper_clearance_m
    )
    obstacles = with_floor(
        scene_obstacles(scene, chunk_size=settings.collision.mesh_chunk_size_m),
        settings.collision.floor_z_m,
        scene,
    )
    names = {p.name for p in obstacles.pieces}
    obstacles, released = release_at_start(
        obstacles,
        robot,
        settings.collision,
        scene.q_capture,
        lambda name: name if name in names else None,
    )
    inputs = PlanInputs(
        targets=targets,
        obstacles=obstacles,
        robot=robot,
        files=[scene.scene_json, scene.folder / "ground_truth.json"],
        q_start=scene.q_capture,
        obstacle_source="scene",
    )
    return OracleInputs(inputs, released)


def square_approach(ray_base: np.ndarray, tangent_base: np.ndarray) -> np.ndarray:
    """The part of `ray_base` normal to the unit `tangent_base`, unit, shape (3,).

    A ray within `MIN_CANE_TO_APPROACH_ANGLE` of the cane turns to the horizontal normal of the
    cane (the base frame's z-axis crossed with it), or to the base x-axis for an upright cane.
    """
    ray = np.asarray(ray_base, dtype=float)
    normal = ray - float(ray @ tangent_base) * tangent_base
    if float(np.linalg.norm(normal)) < np.sin(MIN_CANE_TO_APPROACH_ANGLE) * float(
        np.linalg.norm(ray)
    ):
        normal = np.cross([0.0, 0.0, 1.0], tangent_base)
        if float(np.linalg.norm(normal)) < 1e-6:
            normal = np.array([1.0, 0.0, 0.0])
        normal = normal - float(normal @ tangent_base) * tangent_base
    unit: np.ndarray = normal / float(np.linalg.norm(normal))
    return unit


def _target(
    cut: GroundTruthCut, vine: VineModel, region: CutRegion, eye_base: np.ndarray
) -> CutTarget:
    p_base = region.point_at(region.nominal_m)
    tangent = np.asarray(cut.tangent_base, dtype=float)
    tangent = tangent / float(np.linalg.norm(tangent))
    ancestors, branches = _lineage(vine, cut.cane_id)
    return CutTarget(
        id=oracle_target_id(cut.point_id),
        T_base_cut=cut_pose(p_base, square_approach(p_base - eye_base, tangent), tangent),
        cane_id=str(cut.cane_id),
        ancestor_ids=ancestors,
        position_on_cane=float(cut.s_m),
        branch_positions=branches,
        cane_radius=float(cut.radius_m),
        pixel=(float(cut.x_px), float(cut.y_px)),
        cane_tangent_base=tangent,
        region=region,
    )


def _lineage(vine: VineModel, cane_id: int) -> tuple[tuple[str, ...], dict[str, float]]:
    """The parent canes of `cane_id` to its cordon, nearest first, and where each branches.

    The second value maps each ancestor cane to the arc length [m] along it where the lineage
    of `cane_id` grows from it.
    """
    canes = {c.id: c for c in vine.canes}
    ancestors: list[str] = []
    branches: dict[str, float] = {}
    cane = canes[cane_id]
    while cane.parent_kind is ParentKind.CANE and cane.parent_id in canes:
        if len(ancestors) > len(canes):
            raise SceneFolderError(f"cane {cane_id}: its parent canes form a loop")
        ancestors.append(str(cane.parent_id))
        branches[str(cane.parent_id)] = float(cane.parent_s_m)
        cane = canes[cane.parent_id]
    ancestors.append(str(cane.parent_id))  # the cordon
    return tuple(ancestors), branches

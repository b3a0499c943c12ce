"""One simulated capture, end to end.

Grow the vine, build the world, place the camera, render, degrade, compute the ground truth, and
write the scene folder.

Files written by `write_scene` (formats in docs/sim.md): scene.json, meshes/*.obj, rgb.png,
depth.png (uint16 mm), depth.npy (float32 m), camera.yaml, instances.json (COCO ground truth),
ground_truth.json; with degradation on, detections.json (COCO results) too; with depth noise on,
depth_true.npy as well. Each scan view (`simulate(views=...)`: further eye-in-hand views at given
configurations, rendered without the robot) gets views/<name>/ with the same image files
(rgb.png, depth.png, depth.npy, camera.yaml, instances.json, detections.json with degradation),
its noise and degradation drawn from the seed and the view's place in the list; scene.json lists
them under `views` (name, q, folder). The ground truth stays the capture's.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from prunebot.camera import CameraModel, look_at
from prunebot.errors import ConfigError, InvalidInputError, OutputPathError
from prunebot.formats.json_files import write_json
from prunebot.formats.output_paths import refuse_input_folder
from prunebot.formats.scene_folder import SCENE_SCHEMA
from prunebot.perception.categories import Category
from prunebot.perception.coco import segmentation_to_coco_dataset, segmentation_to_coco_results
from prunebot.perception.segmentation import CroppedMask, Instance, Segmentation
from prunebot.robot.model import Robot
from prunebot.sim import degrade as degrade_module
from prunebot.sim import depth_noise
from prunebot.sim.ground_truth import GroundTruth, compute_ground_truth, ground_truth_dict
from prunebot.sim.growth import check_seed, grow_vine
from prunebot.sim.meshes import concatenate
from prunebot.sim.render import RenderResult, render
from prunebot.sim.scene import VineWorld, build_meshes, fixed_structure_meshes
from prunebot.sim.vine_model import FloatArray, VineModel
from prunebot.sim.vine_settings import SimSettings

logger = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class SimView:
    """One scan view: the vine seen from the eye-in-hand camera at configuration `q`.

    Attributes:
        name: the view's name (its folder under views/).
        q: the robot configuration [rad], shape (nq,).
        camera: intrinsics and T_base_camera.
        rgb: the colour image (H, W, 3) uint8.
        segmentation: the visible instances, perfect; detections: the degraded segmentation.
        depth_m: the depth after the noise model [m].

    """

    name: str
    q: FloatArray
    camera: CameraModel
    rgb: np.ndarray
    segmentation: Segmentation
    detections: Segmentation
    depth_m: FloatArray


VIEW_SEED_STRIDE = 7919
"""A scan view's noise and degradation seed: the scene seed plus this times (its index + 1)."""


@dataclass(frozen=True, eq=False)
class SimCapture:
    """Everything one capture produced.

    Attributes:
        seed: the scene seed.
        vine: the vine (row frame).
        T_base_row: the row's pose in the base frame, shape (4, 4).
        robot_name: the robot description's name.
        q_capture: the robot configuration at capture, shape (nq,).
        camera: intrinsics and T_base_camera.
        render: the noise-free rendering (rgb, depth, label image).
        segmentation: the visible instances, perfect.
        detections: the degraded segmentation (the same object when degradation is off).
        depth_m: the depth after the noise model (equal to render.depth_m when off).
        truth: the ground-truth tree and cuts.
        world: the world, still open when `keep_world` was asked for, otherwise None.
        views: the scan views, in the order given.

    """

    seed: int
    vine: VineModel
    T_base_row: FloatArray
    robot_name: str
    q_capture: FloatArray
    camera: CameraModel
    render: RenderResult
    segmentation: Segmentation
    detections: Segmentation
    depth_m: FloatArray
    truth: GroundTruth
    world: VineWorld | None = None
    views: tuple[SimView, ...] = ()


def capture_configuration(robot: Robot, settings: SimSettings) -> FloatArray:
    """The robot configuration at capture: `camera.capture_q[robot name]`, else home."""
    q = settings.camera.capture_q.get(robot.spec.name)
    if q is None:
        return np.asarray(robot.q_home, dtype=np.float64)
    if len(q) != robot.nq:
        raise ConfigError(
            f"camera.capture_q[{robot.spec.name!r}] has {len(q)} values; {robot.name} has "
            f"{robot.nq} joints: {', '.join(robot.joint_names)}"
        )
    return robot.check_configuration(np.asarray(q, dtype=np.float64))


def make_camera(robot: Robot, q: FloatArray, settings: SimSettings) -> CameraModel:
    """The camera: eye-in-hand at `q` (the robot description's mount) or fixed (look-at)."""
    cs = settings.camera
    if cs.mount == "eye_in_hand":
        T = np.asarray(robot.camera_pose(q).homogeneous, dtype=np.float64)
    else:
        T = look_at(
            eye=np.array(cs.fixed_eye_m),
            target=np.array(cs.fixed_target_m),
            up=np.array([0, 0, 1.0]),
        )
    return CameraModel.from_fov(
        width=cs.width_px,
        height=cs.height_px,
        hfov_deg=cs.hfov_deg,
        vfov_deg=cs.vfov_deg,
        T_base_camera=T,
        name="d435_colour",
    )


def segmentation_from_labels(
    instance_ids: np.ndarray, vine: VineModel, *, min_area_px: int
) -> Segmentation:
    """One instance per visible organ (score 1), masks cropped; tiny fragments dropped."""
    height, width = instance_ids.shape
    categories = {c.id: Category.CORDON for c in vine.cordons}
    categories.update({c.id: Category.CANE for c in vine.canes})
    categories.update({n.id: Category.NODE for n in vine.nodes})
    flat = instance_ids.ravel()
    pixels = np.flatnonzero(flat > 0)
    order = np.argsort(flat[pixels], kind="stable")
    pixels = pixels[order]
    labels = flat[pixels]
    ids, starts = np.unique(labels, return_index=True)
    ends = np.append(starts[1:], labels.size)[: len(starts)]  # no vine in view: no instance
    instances = []
    for instance_id, start, end in zip(ids.tolist(), starts, ends, strict=True):
        if end - start < min_area_px:
            continue
        ys, xs = np.divmod(pixels[start:end], width)
        x0, y0 = int(xs.min()), int(ys.min())
        crop = np.zeros((int(ys.max()) - y0 + 1, int(xs.max()) - x0 + 1), dtype=bool)
        crop[ys - y0, xs - x0] = True
        mask = CroppedMask(x0, y0, crop)
        bbox = (float(x0), float(y0), float(mask.width), float(mask.height))
        instances.append(Instance(int(instance_id), categories[int(instance_id)], bbox, 1.0, mask))
    return Segmentation((width, height), tuple(instances), image_id=1, file_name="rgb.png")


def simulate(
    settings: SimSettings,
    *,
    seed: int,
    robot: Robot,
    robot_dir: Path | None = None,
    include_robot: bool | None = None,
    keep_world: bool = False,
    views: Sequence[tuple[str, FloatArray]] = (),
) -> SimCapture:
    """Grow, build, render, degrade and label one scene (see the module docstring).

    `views`: scan views as (name, configuration) pairs, rendered from the eye-in-hand camera at
    each configuration (an eye-in-hand mount only).
    """
    seed = check_seed(seed)
    if views and settings.camera.mount != "eye_in_hand":
        raise ConfigError("scan views need the eye-in-hand camera (camera.mount: eye_in_hand)")
    vine = grow_vine(settings.vine, seed=seed)
    q = capture_configuration(robot, settings)
    camera = make_camera(robot, q, settings)
    with_robot = settings.scene.include_robot if include_robot is None else include_robot
    world = VineWorld(vine, settings, robot=robot if with_robot else None, q=q, robot_dir=robot_dir)
    try:
        if world.bodies.robot is not None and not settings.render.show_robot:
            world.hide_robot()
        rendered = render(world, camera)
        scan = _render_views(world, vine, robot, settings, views, seed)
    except BaseException:
        world.close()
        raise
    if not keep_world:
        world.close()
    segmentation = segmentation_from_labels(
        rendered.instance_ids, vine, min_area_px=settings.render.min_instance_area_px
    )
    detections = degrade_module.degrade(segmentation, settings.degrade, seed=seed)
    depth = depth_noise.add_depth_noise(rendered.depth_m, settings.depth_noise, seed=seed)
    T_base_row = settings.scene.T_base_row.matrix()
    truth = compute_ground_truth(
        vine, camera, T_base_row, visible=segmentation, instance_ids=rendered.instance_ids
    )
    return SimCapture(
        seed=seed,
        vine=vine,
        T_base_row=T_base_row,
        robot_name=robot.spec.name,
        q_capture=q,
        camera=camera,
        render=rendered,
        segmentation=segmentation,
        detections=detections,
        depth_m=depth,
        truth=truth,
        world=world if keep_world else None,
        views=scan,
    )


def with_views(
    capture: SimCapture,
    settings: SimSettings,
    robot: Robot,
    views: Sequence[tuple[str, FloatArray]],
) -> SimCapture:
    """`capture` with further scan views rendered from its world (kept open: `keep_world`).

    The views follow those it has, seeded by their place in the whole list; the robot is hidden.
    """
    if capture.world is None:
        raise InvalidInputError("scan views are rendered from the capture's world: keep_world")
    if views and settings.camera.mount != "eye_in_hand":
        raise ConfigError("scan views need the eye-in-hand camera (camera.mount: eye_in_hand)")
    first = len(capture.views)
    added = _render_views(
        capture.world, capture.vine, robot, settings, views, capture.seed, first=first
    )
    return dataclasses.replace(capture, views=capture.views + added)


def _render_views(
    world: VineWorld,
    vine: VineModel,
    robot: Robot,
    settings: SimSettings,
    views: Sequence[tuple[str, FloatArray]],
    seed: int,
    *,
    first: int = 0,
) -> tuple[SimView, ...]:
    return tuple(
        _render_view(world, vine, robot, settings, name, q, seed + VIEW_SEED_STRIDE * (k + 1))
        for k, (name, q) in enumerate(views, start=first)
    )


def _render_view(
    world: VineWorld,
    vine: VineModel,
    robot: Robot,
    settings: SimSettings,
    name: str,
    q: FloatArray,
    seed: int,
) -> SimView:
    """One scan view rendered, labelled, degraded and given depth noise (robot hidden)."""
    q = robot.check_configuration(np.asarray(q, dtype=np.float64))
    camera = make_camera(robot, q, settings)
    if world.bodies.robot is not None:
        world.hide_robot()
    rendered = render(world, camera)
    segmentation = segmentation_from_labels(
        rendered.instance_ids, vine, min_area_px=settings.render.min_instance_area_px
    )
    return SimView(
        name=name,
        q=q,
        camera=camera,
        rgb=rendered.rgb,
        segmentation=segmentation,
        detections=degrade_module.degrade(segmentation, settings.degrade, seed=seed),
        depth_m=depth_noise.add_depth_noise(rendered.depth_m, settings.depth_noise, seed=seed),
    )


def scene_dict(capture: SimCapture, settings: SimSettings) -> dict[str, Any]:
    """The scene.json document."""
    meshes: dict[str, Any] = {
        "frame": "row",
        "instances": {str(i): f"meshes/{i:04d}.obj" for i in capture.vine.instance_ids()},
    }
    if fixed_structure_meshes(capture.vine, settings.scene):
        meshes["trellis"] = "meshes/trellis.obj"
    return {
        "schema": SCENE_SCHEMA,
        "seed": capture.seed,
        "frames": "poses in the robot base frame [m]; vine geometry in the row frame",
        "T_base_row": capture.T_base_row.tolist(),
        "robot": {"name": capture.robot_name, "q_capture": capture.q_capture.tolist()},
        "camera": capture.camera.to_dict(),
        "meshes": meshes,
        "settings": settings.model_dump(mode="json"),
        "vine": capture.vine.to_dict(),
        "views": [
            {"name": v.name, "q": v.q.tolist(), "folder": f"views/{v.name}"} for v in capture.views
        ],
    }


def check_output_dir(out: Path, *, force: bool, inputs: tuple[Path, ...] = ()) -> None:
    """Refuse a non-empty output folder (unless `force`) and one that holds an input file."""
    refuse_input_folder(out, inputs)
    if out.exists() and not out.is_dir():
        raise OutputPathError(f"output path {out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise OutputPathError(f"output folder {out} is not empty; pass --force to write into it")


def _write_json(path: Path, data: Any) -> None:
    write_json(path, data, indent=1, end="\n")


def write_scene(capture: SimCapture, settings: SimSettings, out: Path) -> list[Path]:
    """Write the scene folder (see the module docstring); returns the files written."""
    out.mkdir(parents=True, exist_ok=True)
    meshes_dir = out / "meshes"
    meshes_dir.mkdir(exist_ok=True)
    written = []
    meshes = build_meshes(capture.vine, settings.meshes)
    for instance_id, (category, mesh) in meshes.instances.items():
        path = meshes_dir / f"{instance_id:04d}.obj"
        mesh.write_obj(path, name=f"{category}_{instance_id}")
        written.append(path)
    structures = fixed_structure_meshes(capture.vine, settings.scene)
    if structures:
        concatenate(structures).write_obj(meshes_dir / "trellis.obj", name="trellis")
        written.append(meshes_dir / "trellis.obj")
    files: dict[str, Any] = {
        "scene.json": scene_dict(capture, settings),
        "ground_truth.json": ground_truth_dict(capture.truth, capture.vine, capture.camera),
        "instances.json": segmentation_to_coco_dataset(capture.segmentation, image_id=1),
    }
    if capture.detections is not capture.segmentation:
        files["detections.json"] = segmentation_to_coco_results(capture.detections, image_id=1)
    for name, data in files.items():
        _write_json(out / name, data)
        written.append(out / name)
    cv2.imwrite(str(out / "rgb.png"), cv2.cvtColor(capture.render.rgb, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(out / "depth.png"), depth_noise.to_millimetre_png(capture.depth_m))
    np.save(out / "depth.npy", capture.depth_m.astype(np.float32))
    written += [out / "rgb.png", out / "depth.png", out / "depth.npy"]
    if not depth_noise.is_identity(settings.depth_noise):
        np.save(out / "depth_true.npy", capture.render.depth_m.astype(np.float32))
        written.append(out / "depth_true.npy")
    capture.camera.save_yaml(out / "camera.yaml")
    written.append(out / "camera.yaml")
    for view in capture.views:
        written += write_view(view, out / "views" / view.name)
    logger.info("wrote %d files to %s", len(written), out)
    return written


def write_view(view: SimView, folder: Path) -> list[Path]:
    """A view's image files in `folder` (see the module docstring); returns the files written."""
    folder.mkdir(parents=True, exist_ok=True)
    _write_json(
        folder / "instances.json", segmentation_to_coco_dataset(view.segmentation, image_id=1)
    )
    written = [folder / "instances.json"]
    if view.detections is not view.segmentation:
        _write_json(
            folder / "detections.json", segmentation_to_coco_results(view.detections, image_id=1)
        )
        written.append(folder / "detections.json")
    cv2.imwrite(str(folder / "rgb.png"), cv2.cvtColor(view.rgb, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(folder / "depth.png"), depth_noise.to_millimetre_png(view.depth_m))
    np.save(folder / "depth.npy", view.depth_m.astype(np.float32))
    view.camera.save_yaml(folder / "camera.yaml")
    return written + [folder / n for n in ("rgb.png", "depth.png", "depth.npy", "camera.yaml")]

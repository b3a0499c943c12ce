"""Scan views rendered by the simulator and written beside the capture (views/<name>/)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from prunebot.camera import CameraModel
from prunebot.errors import ConfigError, InvalidInputError, SceneFolderError
from prunebot.formats.scene_folder import SimScene
from prunebot.localisation.depth_image import load_depth
from prunebot.perception.coco import load_coco
from prunebot.robot.model import Robot
from prunebot.sim.generate import (
    SimView,
    capture_configuration,
    simulate,
    with_views,
    write_scene,
)
from tests.sim.conftest import small_settings


@pytest.fixture(scope="module")
def scene_with_views(tmp_path_factory: pytest.TempPathFactory, ur5: Robot) -> tuple[Path, dict]:
    settings = small_settings(degrade={"false_positives_per_image": 1.0})
    q = capture_configuration(ur5, settings)
    q_left = q + np.array([0.12, 0.0, 0.0, 0.0, 0.0, 0.0])
    capture = simulate(settings, seed=3, robot=ur5, views=[("left", q_left)])
    out = tmp_path_factory.mktemp("scene")
    write_scene(capture, settings, out)
    return out, {"q_left": q_left, "capture": capture}


def test_each_view_gets_the_capture_files_in_its_folder(scene_with_views, ur5: Robot) -> None:
    folder, made = scene_with_views
    view = folder / "views" / "left"
    for name in ("rgb.png", "depth.png", "depth.npy", "camera.yaml", "instances.json"):
        assert (view / name).is_file(), name
    assert (view / "detections.json").is_file()  # degradation is on
    camera = CameraModel.load_yaml(view / "camera.yaml")
    expected = np.asarray(ur5.camera_pose(made["q_left"]).homogeneous)
    assert np.allclose(camera.T_base_camera, expected)
    # Another place, another picture: the depth differs from the capture's.
    depth, capture_depth = load_depth(view / "depth.npy"), load_depth(folder / "depth.npy")
    assert depth.shape == capture_depth.shape
    assert np.nanmean(np.abs(depth - capture_depth)) > 0.005
    seg = load_coco(view / "instances.json", image_size_wh=(camera.width, camera.height))
    assert seg.instances


def test_scene_json_lists_the_views_and_the_scene_folder_reads_them(scene_with_views) -> None:
    folder, made = scene_with_views
    data = json.loads((folder / "scene.json").read_text())
    (entry,) = data["views"]
    assert entry["name"] == "left" and entry["folder"] == "views/left"
    assert np.allclose(entry["q"], made["q_left"])
    scene = SimScene.load(folder)
    (view,) = scene.views
    assert view.folder == folder / "views" / "left" and view.check() is view
    assert view.segmentation.name == "detections.json"


def test_a_view_folder_outside_the_scene_is_refused(scene_with_views, tmp_path: Path) -> None:
    folder, _ = scene_with_views
    data = json.loads((folder / "scene.json").read_text())
    data["views"][0]["folder"] = "../elsewhere"
    (tmp_path / "scene.json").write_text(json.dumps(data))
    with pytest.raises(SceneFolderError, match="inside the scene folder"):
        SimScene.load(tmp_path)


def test_views_need_the_eye_in_hand_camera(ur5: Robot) -> None:
    settings = small_settings(camera={"width_px": 320, "height_px": 180, "mount": "fixed"})
    with pytest.raises(ConfigError, match="eye-in-hand"):
        simulate(
            settings, seed=3, robot=ur5, views=[("left", capture_configuration(ur5, settings))]
        )


def test_views_added_to_a_capture_match_views_rendered_with_it(
    scene_with_views, ur5: Robot
) -> None:
    _, made = scene_with_views
    settings = small_settings(degrade={"false_positives_per_image": 1.0})
    kept = simulate(settings, seed=3, robot=ur5, keep_world=True)
    try:
        later = with_views(kept, settings, ur5, [("left", made["q_left"])])
    finally:
        assert kept.world is not None
        kept.world.close()
    (view,) = later.views
    (together,) = made["capture"].views
    assert np.array_equal(view.depth_m, together.depth_m)

    def summary(view: SimView) -> list[tuple[int, tuple[float, ...], float]]:
        return [(i.id, i.bbox_xywh, i.score) for i in view.detections.instances]

    assert summary(view) == summary(together)
    with pytest.raises(InvalidInputError, match="keep_world"):
        with_views(made["capture"], settings, ur5, [("left", made["q_left"])])

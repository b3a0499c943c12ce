import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from prunebot.errors import SceneFolderError
from prunebot.formats.ground_truth import GROUND_TRUTH_SCHEMA, load_ground_truth
from prunebot.formats.scene_folder import SCENE_SCHEMA, SimScene


def _copy(scene_dir: Path, tmp_path: Path) -> Path:
    folder = tmp_path / "scene"
    shutil.copytree(scene_dir, folder)
    return folder


def test_scene_json_as_written_by_sim_generate(scene_dir: Path) -> None:
    written = json.loads((scene_dir / "scene.json").read_text())
    scene = SimScene.load(scene_dir)
    assert written["schema"] == SCENE_SCHEMA
    assert scene.robot_name == written["robot"]["name"]
    assert np.allclose(scene.T_base_row, written["T_base_row"])
    assert np.allclose(scene.q_capture, written["robot"]["q_capture"])
    assert sorted(scene.vine_meshes) == sorted(int(k) for k in written["meshes"]["instances"])
    assert scene.trellis_mesh == scene_dir / written["meshes"]["trellis"]
    assert scene.vine_document == written["vine"]
    vertices, faces = scene.mesh_base(scene.trellis_mesh)
    assert vertices.shape[1] == 3 and faces.shape[1] == 3


def test_ground_truth_as_written_by_sim_generate(scene_dir: Path) -> None:
    written = json.loads((scene_dir / "ground_truth.json").read_text())
    truth = load_ground_truth(scene_dir)
    assert written["schema"] == GROUND_TRUTH_SCHEMA
    assert [c.point_id for c in truth.cuts] == [c["point_id"] for c in written["cuts"]]
    for cut, entry in zip(truth.cuts, written["cuts"], strict=True):
        assert np.array_equal(cut.p_row, entry["p_row"]) and cut.visible == entry["visible"]


@pytest.mark.parametrize("name", ["scene.json", "ground_truth.json"])
def test_another_schema_tag_is_refused(scene_dir: Path, tmp_path: Path, name: str) -> None:
    folder = _copy(scene_dir, tmp_path)
    data = json.loads((folder / name).read_text())
    data["schema"] = "prunebot.sim.scene/0"
    (folder / name).write_text(json.dumps(data))
    read = SimScene.load if name == "scene.json" else load_ground_truth
    with pytest.raises(SceneFolderError, match="expected schema"):
        read(folder)


@pytest.mark.parametrize("name", ["scene.json", "ground_truth.json"])
def test_malformed_files_are_scene_folder_errors(
    scene_dir: Path, tmp_path: Path, name: str
) -> None:
    folder = _copy(scene_dir, tmp_path)
    read = SimScene.load if name == "scene.json" else load_ground_truth
    data = json.loads((folder / name).read_text())
    if name == "scene.json":
        del data["robot"]
        match = "missing or malformed field"
    else:
        data["cuts"][0]["p_row"] = [0.0, 1.0]
        match = r"cuts\[0\]: p_row"
    (folder / name).write_text(json.dumps(data))
    with pytest.raises(SceneFolderError, match=match):
        read(folder)
    (folder / name).write_text("{not json")
    with pytest.raises(SceneFolderError, match="not valid JSON"):
        read(folder)
    (folder / name).unlink()
    with pytest.raises(SceneFolderError, match=f"{name} does not exist.*rgb.png"):
        read(folder)


def test_a_capture_configuration_that_is_not_finite_is_refused(
    scene_dir: Path, tmp_path: Path
) -> None:
    folder = _copy(scene_dir, tmp_path)
    data = json.loads((folder / "scene.json").read_text())
    data["robot"]["q_capture"][2] = "NaN"
    (folder / "scene.json").write_text(json.dumps(data))
    with pytest.raises(SceneFolderError, match="robot.q_capture must be a list of finite numbers"):
        SimScene.load(folder)


@pytest.mark.parametrize(("field", "value"), [("s_m", "NaN"), ("depth_m", "Infinity")])
def test_a_true_cut_number_that_is_not_finite_is_refused(
    scene_dir: Path, tmp_path: Path, field: str, value: str
) -> None:
    folder = _copy(scene_dir, tmp_path)
    data = json.loads((folder / "ground_truth.json").read_text())
    data["cuts"][0][field] = value
    (folder / "ground_truth.json").write_text(json.dumps(data))
    with pytest.raises(SceneFolderError, match=rf"cuts\[0\]: {field}: Input should be a finite"):
        load_ground_truth(folder)


def test_the_arrival_view_is_found_only_when_its_depth_and_camera_are_there(
    scene_dir: Path, tmp_path: Path
) -> None:
    folder = _copy(scene_dir, tmp_path)
    assert SimScene.load(folder).arrival is None
    arrival = folder / "arrival"
    arrival.mkdir()
    shutil.copy(folder / "camera.yaml", arrival / "camera.yaml")
    assert SimScene.load(folder).arrival is None
    shutil.copy(SimScene.load(folder).depth, arrival / SimScene.load(folder).depth.name)
    found = SimScene.load(folder).arrival
    assert found is not None and found.folder == arrival

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from prunebot.camera import CameraModel, check_transform, look_at
from prunebot.errors import ConfigError, InvalidInputError

POSE = look_at(
    eye=np.array([0.3, 0.1, 0.5]), target=np.array([1.0, 0.0, 0.7]), up=np.array([0, 0, 1.0])
)
CAMERA = CameraModel.d435_colour(T_base_camera=POSE)


def test_d435_defaults() -> None:
    camera = CameraModel.d435_colour()
    assert (camera.width, camera.height) == (1280, 720)
    assert camera.fx == pytest.approx(931.1, abs=0.5)
    assert (camera.cx, camera.cy) == (639.5, 359.5)


def test_look_at_is_an_optical_frame() -> None:
    R = POSE[:3, :3]
    assert np.allclose(R.T @ R, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
    assert R[2, 1] < 0  # image down points down in the world
    assert np.allclose(R[:, 2], [0.7, -0.1, 0.2] / np.linalg.norm([0.7, -0.1, 0.2]))


@settings(max_examples=50, deadline=None)
@given(st.floats(-600, 600), st.floats(-350, 350), st.floats(0.1, 10.0))
def test_back_project_then_project(dx: float, dy: float, z: float) -> None:
    xy = np.array([[CAMERA.cx + dx, CAMERA.cy + dy]])
    p_base = CAMERA.back_project(xy, np.array([z]))
    again, depth = CAMERA.project(p_base)
    assert np.allclose(again, xy, atol=1e-6) and depth[0] == pytest.approx(z)


def test_project_the_optical_axis_to_the_principal_point() -> None:
    p_base = POSE[:3, 3] + 2.0 * POSE[:3, 2]
    xy, depth = CAMERA.project(p_base)
    assert np.allclose(xy, [[CAMERA.cx, CAMERA.cy]]) and depth[0] == pytest.approx(2.0)


def test_yaml_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "camera.yaml"
    CAMERA.save_yaml(path)
    again = CameraModel.load_yaml(path)
    assert np.allclose(again.K, CAMERA.K) and np.allclose(again.T_base_camera, POSE)
    assert (again.width, again.height, again.name) == (1280, 720, "d435_colour")


def test_yaml_errors(tmp_path: Path) -> None:
    path = tmp_path / "camera.yaml"
    data = CAMERA.to_dict()
    data["focal"] = 3
    import yaml

    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="unknown keys"):
        CameraModel.load_yaml(path)
    data = CAMERA.to_dict()
    data["K"][0][1] = 0.5
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="K must be"):
        CameraModel.load_yaml(path)


def test_bad_values() -> None:
    with pytest.raises(InvalidInputError):
        CameraModel(0, 10, 1.0, 1.0, 0.0, 0.0)
    with pytest.raises(InvalidInputError):
        CameraModel(10, 10, -1.0, 1.0, 0.0, 0.0)
    with pytest.raises(InvalidInputError, match="rotation"):
        CameraModel(10, 10, 1.0, 1.0, 0.0, 0.0, np.diag([1.0, 1.0, -1.0, 1.0]))


def test_scaled_keeps_the_field_of_view() -> None:
    small = CAMERA.scaled(width=320, height=180)
    xy_big, _ = CAMERA.project(POSE[:3, 3] + POSE[:3, :3] @ np.array([0.1, 0.05, 1.0]))
    xy_small, _ = small.project(POSE[:3, 3] + POSE[:3, :3] @ np.array([0.1, 0.05, 1.0]))
    assert np.allclose((xy_small + 0.5) * 4, xy_big + 0.5)


def test_a_camera_larger_than_the_image_limit_is_refused() -> None:
    CameraModel(width=10_000, height=16, fx=1.0, fy=1.0, cx=0.0, cy=0.0)
    with pytest.raises(
        InvalidInputError, match="camera width is 10001 px, over the limit of 10000"
    ):
        CameraModel(width=10_001, height=16, fx=1.0, fy=1.0, cx=0.0, cy=0.0)
    data = CameraModel.d435_colour(width=64, height=36).to_dict()
    data["height"] = 50_000
    with pytest.raises(ConfigError, match="cam.yaml: camera height is 50000 px, over the limit"):
        CameraModel.from_dict(data, source="cam.yaml")


def test_a_transform_with_a_huge_rotation_entry_is_refused_without_a_warning() -> None:
    T = np.eye(4)
    T[1, 1] = 1e308
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InvalidInputError, match="not a rotation"):
            check_transform(T)

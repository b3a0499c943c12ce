"""Small, fast sim settings and one shared capture for the sim tests."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import yaml

from prunebot.robot.model import Robot
from prunebot.sim.generate import SimCapture, capture_configuration, simulate, write_scene
from prunebot.sim.vine_settings import SimSettings

SMALL = {
    "camera": {"width_px": 320, "height_px": 180},
    "scene": {"other_rows": 0},
    "render": {"texture_size_px": 64},
}


def small_settings(**overrides: object) -> SimSettings:
    data = {**SMALL, **overrides}
    return SimSettings.model_validate(data)


def write_scene_with_views(
    out: Path, robot: Robot, *, seed: int, size_px: tuple[int, int], left_rad: float
) -> Path:
    """A small scene folder with two scan views: `left` (the base joint turned by `left_rad`)
    and `up` (the shoulder lifted by 0.08 rad), both from the capture configuration."""
    settings = small_settings(camera={"width_px": size_px[0], "height_px": size_px[1]})
    q = capture_configuration(robot, settings)
    views = [
        ("left", q + np.array([left_rad, 0.0, 0.0, 0.0, 0.0, 0.0])),
        ("up", q + np.array([0.0, -0.08, 0.0, 0.0, 0.0, 0.0])),
    ]
    write_scene(simulate(settings, seed=seed, robot=robot, views=views), settings, out)
    return out


@pytest.fixture(scope="session")
def settings() -> SimSettings:
    return small_settings()


@pytest.fixture(scope="session")
def capture(settings: SimSettings, panda: Robot) -> Iterator[SimCapture]:
    result = simulate(settings, seed=7, robot=panda, include_robot=False, keep_world=True)
    yield result
    assert result.world is not None
    result.world.close()


@pytest.fixture
def small_config(tmp_path: Path) -> Path:
    path = tmp_path / "inputs" / "sim.yaml"
    path.parent.mkdir()
    path.write_text(yaml.safe_dump(SMALL), encoding="utf-8")
    return path

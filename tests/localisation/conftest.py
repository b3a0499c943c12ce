"""Fixtures of the localisation tests: a small scene with two scan views."""

from __future__ import annotations

import pytest

from prunebot.formats.scene_folder import SimScene
from prunebot.formats.view_folder import ViewFolder
from prunebot.localisation.observation import Observation
from prunebot.robot.model import Robot
from tests.sim.conftest import write_scene_with_views


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory, ur5: Robot) -> SimScene:
    """Seed 3 at 640 x 360 px, with the views `left` (base turned by 0.12 rad) and `up`."""
    out = tmp_path_factory.mktemp("scene")
    return SimScene.load(
        write_scene_with_views(out, ur5, seed=3, size_px=(640, 360), left_rad=0.12)
    )


def observation_of(folder: SimScene | ViewFolder) -> Observation:
    """The capture or view of a scene or view folder (its rgb, depth, camera, segmentation)."""
    return Observation.load(
        rgb=folder.rgb, depth=folder.depth, camera=folder.camera, segmentation=folder.segmentation
    )

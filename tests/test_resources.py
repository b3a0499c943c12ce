from __future__ import annotations

from pathlib import Path

import pytest

from prunebot.errors import AssetNotFoundError, NotFoundError
from prunebot.resources import config_dir, resolve_robot_file, robots_dir, shipped_robot_names


def test_shipped_robots_by_short_and_full_name() -> None:
    assert shipped_robot_names() == ["panda", "ur5"]
    assert resolve_robot_file("ur5") == robots_dir() / "ur5_shear.yaml"
    assert resolve_robot_file("panda_shear") == robots_dir() / "panda_shear.yaml"
    assert (config_dir() / "ik.yaml").is_file()


def test_robot_by_path(tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text("{}")
    assert resolve_robot_file(path) == path
    with pytest.raises(AssetNotFoundError, match="other.yaml"):
        resolve_robot_file(tmp_path / "other.yaml")


def test_unknown_robot_lists_the_shipped_ones() -> None:
    with pytest.raises(NotFoundError, match="robot 'kuka' does not exist.*panda, ur5"):
        resolve_robot_file("kuka")

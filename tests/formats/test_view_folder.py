"""A view folder's files (`prunebot.formats.view_folder`)."""

from __future__ import annotations

from pathlib import Path

import pytest

from prunebot.errors import AssetNotFoundError
from prunebot.formats.view_folder import ViewFolder


def _touch(folder: Path, *names: str) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for name in names:
        (folder / name).write_text("x")


def test_the_segmentation_is_the_network_s_then_the_detector_s_then_the_instances(
    tmp_path: Path,
) -> None:
    view = ViewFolder(tmp_path / "left")
    _touch(view.folder, "rgb.png", "depth.png", "camera.yaml", "instances.json")
    assert view.name == "left" and view.check() is view
    assert view.segmentation.name == "instances.json" and view.depth.name == "depth.png"
    _touch(view.folder, "detections.json", "depth.npy")
    assert view.segmentation.name == "detections.json" and view.depth.name == "depth.npy"
    _touch(view.folder, "segmentation.json")
    assert view.segmentation.name == "segmentation.json"


def test_a_missing_file_or_folder_is_named(tmp_path: Path) -> None:
    with pytest.raises(AssetNotFoundError, match="not a folder"):
        ViewFolder(tmp_path / "none").check()
    _touch(tmp_path / "up", "rgb.png", "depth.npy", "instances.json")
    with pytest.raises(AssetNotFoundError, match=r"has no camera\.yaml"):
        ViewFolder(tmp_path / "up").check()
    (tmp_path / "file").write_text("x")
    with pytest.raises(AssetNotFoundError, match="not a folder"):
        ViewFolder(tmp_path / "file").check()

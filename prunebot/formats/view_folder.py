"""A view folder: one further RGB-D view of the vine (a scan view), as the capture's files.

Files: rgb.png, depth.npy [m] (or depth.png [mm]), camera.yaml (intrinsics and
T_base_camera, `prunebot.camera`), and the view's segmentation: segmentation.json (a network's
COCO results, `prunebot segment`) when present, else detections.json (a detector's, or the
simulator's degraded instances), else instances.json (a COCO dataset). A scene folder is also a
view folder (its capture). A simulated scene folder
keeps its scan views as views/<name>/ (listed in scene.json's `views`); `prunebot plan --view DIR`
names further ones.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from prunebot.errors import AssetNotFoundError


@dataclass(frozen=True)
class ViewFolder:
    """The files of one view folder (see the module docstring)."""

    folder: Path

    @property
    def name(self) -> str:
        """The folder's name."""
        return self.folder.name

    @property
    def rgb(self) -> Path:
        """rgb.png."""
        return self.folder / "rgb.png"

    @property
    def depth(self) -> Path:
        """depth.npy when present, else depth.png."""
        npy = self.folder / "depth.npy"
        return npy if npy.is_file() else self.folder / "depth.png"

    @property
    def camera(self) -> Path:
        """camera.yaml."""
        return self.folder / "camera.yaml"

    @property
    def segmentation(self) -> Path:
        """segmentation.json, else detections.json, else instances.json (the first present)."""
        for name in ("segmentation.json", "detections.json"):
            if (self.folder / name).is_file():
                return self.folder / name
        return self.folder / "instances.json"

    def check(self) -> ViewFolder:
        """The folder itself when complete, else AssetNotFoundError naming a missing file."""
        if not self.folder.is_dir():
            raise AssetNotFoundError(f"view folder {self.folder} does not exist or is not a folder")
        for path in (self.rgb, self.depth, self.camera, self.segmentation):
            if not path.is_file():
                raise AssetNotFoundError(
                    f"view folder {self.folder} has no {path.name} (expected rgb.png, depth.npy "
                    "or depth.png, camera.yaml, and segmentation.json, detections.json or "
                    "instances.json)"
                )
        return self

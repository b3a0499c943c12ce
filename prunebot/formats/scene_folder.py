"""A simulated scene folder (`prunebot sim generate`): scene.json and the capture files beside it.

Only what a real capture also has is used for the cuts: rgb.png, depth.npy (or depth.png),
camera.yaml, instances.json, and the robot named in scene.json with its capture configuration.
The ground truth (ground_truth.json, `prunebot.formats.ground_truth`) is read only by those that
score or validate a plan.

scene.json, schema tag `schema: "prunebot.sim.scene/1"` (`SCENE_SCHEMA`, written by
`prunebot.sim.generate.scene_dict`). Fields used here:
- `robot`: `name` (the robot description's name) and `q_capture` (the configuration at capture
  [rad]);
- `T_base_row`: the row frame in the robot base frame (4x4, row-major);
- `meshes`: `instances` (instance id -> mesh file, relative to the folder, row frame) and
  `trellis` (a mesh file, optional);
- `vine`: the vine model (`prunebot.sim.vine_model`, schema `prunebot.sim.vine/1`); its `nodes`
  (`id`, `cane_id`) label each node mesh with its cane;
- `settings`: the sim settings the scene was made with (`prunebot.sim.vine_settings`);
- `views` (optional): the scan views, each `name`, `q` (its configuration [rad]) and `folder`
  (relative to the scene folder; a view folder, `prunebot.formats.view_folder`).
The `vine` and `settings` documents are handed on unparsed (their formats belong to the
simulator); `seed`, `frames` and `camera` are informative. `SimScene.load` raises
`SceneFolderError` naming the file and what is wrong. A scene mesh is refused when a vertex is not
finite or it is larger than `MAX_SCENE_EXTENT_M` (20 m) on an axis (`prunebot.formats.meshes`); the
`vine` and `settings` documents are checked likewise where they are parsed.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from prunebot.camera import check_transform
from prunebot.errors import AssetNotFoundError, InvalidInputError, SceneFolderError, format_names
from prunebot.formats.json_files import read_json
from prunebot.formats.meshes import load_mesh_triangles
from prunebot.formats.view_folder import ViewFolder

SCENE_SCHEMA = "prunebot.sim.scene/1"
"""The scene.json schema tag this reader understands (written by prunebot.sim.generate)."""

ARRIVAL_FOLDER = "arrival"
"""The folder of the view taken on the way to the capture (`prunebot.pipeline.station_scan`)."""


@dataclass(frozen=True, eq=False)
class SimScene:
    """A scene folder as read from its scene.json.

    Attributes:
        folder: the scene folder.
        robot_name: the robot description's name (e.g. `ur5_shear`).
        q_capture: the robot configuration at capture [rad], shape (nq,).
        T_base_row: the row frame in the base frame, shape (4, 4).
        vine_meshes: instance id -> mesh file (row frame).
        trellis_mesh: the trellis mesh file (row frame), when there is one.
        cane_of: instance id -> the cane id its mesh is labelled with (a node's cane, else itself).
        vine_document: scene.json's `vine` (a `prunebot.sim.vine/1` document), unparsed.
        settings_document: scene.json's `settings` (sim settings), unparsed.
        views: the scan views' folders, in the order taken.

    """

    folder: Path
    robot_name: str
    q_capture: np.ndarray
    T_base_row: np.ndarray
    vine_meshes: dict[int, Path]
    trellis_mesh: Path | None
    cane_of: dict[int, int]
    vine_document: dict[str, Any]
    settings_document: dict[str, Any]
    views: tuple[ViewFolder, ...] = ()

    @property
    def rgb(self) -> Path:
        """The colour image."""
        return self.folder / "rgb.png"

    @property
    def depth(self) -> Path:
        """The depth image: depth.npy [m] when present, else depth.png [mm]."""
        npy = self.folder / "depth.npy"
        return npy if npy.is_file() else self.folder / "depth.png"

    @property
    def camera(self) -> Path:
        """camera.yaml."""
        return self.folder / "camera.yaml"

    @property
    def segmentation(self) -> Path:
        """instances.json (COCO)."""
        return self.folder / "instances.json"

    @property
    def arrival(self) -> ViewFolder | None:
        """arrival/: the view the arm took on its way to the capture, when the scene has one."""
        folder = ViewFolder(self.folder / ARRIVAL_FOLDER)
        complete = all(p.is_file() for p in (folder.depth, folder.camera))
        return folder if complete else None

    @property
    def scene_json(self) -> Path:
        """scene.json."""
        return self.folder / "scene.json"

    @classmethod
    def load(cls, folder: Path) -> SimScene:
        """Read scene.json of `folder`; SceneFolderError when it is not a scene folder."""
        path = scene_file(folder, "scene.json")
        data = read_json(path, what="scene file", error=SceneFolderError)
        if not isinstance(data, dict) or data.get("schema") != SCENE_SCHEMA:
            found = data.get("schema") if isinstance(data, dict) else type(data).__name__
            raise SceneFolderError(f"{path}: expected schema {SCENE_SCHEMA!r}, got {found!r}")
        try:
            return cls._from_data(folder, data)
        except (
            KeyError,
            TypeError,
            ValueError,
            OverflowError,
            AttributeError,
            InvalidInputError,
        ) as exc:
            raise SceneFolderError(
                f"{path}: missing or malformed field ({type(exc).__name__}: {exc})"
            ) from exc

    @classmethod
    def _from_data(cls, folder: Path, data: dict[str, Any]) -> SimScene:
        meshes = data["meshes"]
        trellis = meshes.get("trellis")
        vine, settings = data["vine"], data["settings"]
        if not isinstance(vine, dict) or not isinstance(settings, dict):
            raise TypeError("vine and settings must be objects")
        q_capture = np.asarray(data["robot"]["q_capture"], dtype=float)
        if q_capture.ndim != 1 or not np.all(np.isfinite(q_capture)):
            raise ValueError(f"robot.q_capture must be a list of finite numbers, got {q_capture}")
        return cls(
            folder=folder,
            robot_name=str(data["robot"]["name"]),
            q_capture=q_capture,
            T_base_row=check_transform(data["T_base_row"]),
            vine_meshes={int(k): folder / v for k, v in meshes["instances"].items()},
            trellis_mesh=None if trellis is None else folder / trellis,
            cane_of={int(n["id"]): int(n["cane_id"]) for n in vine.get("nodes", [])},
            vine_document=vine,
            settings_document=settings,
            views=tuple(_view_folder(folder, v) for v in data.get("views", [])),
        )

    def mesh_base(self, path: Path) -> tuple[np.ndarray, np.ndarray]:
        """A scene mesh's vertices in the base frame (V, 3) [m] and its faces (F, 3)."""
        if not path.is_file():
            raise AssetNotFoundError(f"scene mesh {path} does not exist")
        vertices, faces = load_mesh_triangles(path)
        R, t = self.T_base_row[:3, :3], self.T_base_row[:3, 3]
        return vertices @ R.T + t, faces


def _view_folder(folder: Path, entry: dict[str, Any]) -> ViewFolder:
    relative = Path(str(entry["folder"]))
    if relative.is_absolute() or ".." in relative.parts:
        raise ValueError(f"views[].folder must lie inside the scene folder, got {relative}")
    return ViewFolder(folder / relative)


def scene_file(folder: Path, name: str) -> Path:
    """`folder / name`; SceneFolderError, listing what the folder holds, when it is missing."""
    if not folder.is_dir():
        raise SceneFolderError(f"scene folder {folder} does not exist or is not a folder")
    path = folder / name
    if not path.is_file():
        present = sorted(p.name for p in folder.iterdir())
        raise SceneFolderError(
            f"scene file {path} does not exist (write a scene with `prunebot sim generate`); "
            f"the folder holds: {format_names(present)}"
        )
    return path

"""`CameraModel`: a pinhole camera (intrinsics + pose in the robot base frame) and its YAML form.

Pixels follow the design's convention: x right, y down, origin top-left, pixel (x, y) has its
centre at (x, y). The camera frame is the OpenCV optical frame (x right, y down, z forward); depth
is the z coordinate in that frame [m] (what a RealSense reports), not the distance along the ray.
Lens distortion is not modelled (the RealSense colour stream is rectified).

Images are at most `MAX_IMAGE_SIDE_PX` (10000 px) on a side: a camera, or an image file whose
header says it is larger, is refused before any pixel is read (`check_image_size_px`,
`png_size_px`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from prunebot.errors import ConfigError, InvalidInputError, PrunebotError
from prunebot.text_files import read_yaml_file

FloatArray = NDArray[np.float64]

SCHEMA = "prunebot.camera/1"

#: Intel RealSense D435 RGB sensor (OV2740) field of view at 1280 x 720 [deg], horizontal x
#: vertical, from the D400 series datasheet (rev. 0.7, table "RGB sensor properties": 69 x 42).
D435_COLOUR_FOV_DEG = (69.0, 42.0)

MAX_IMAGE_SIDE_PX = 10_000
"""Largest width or height [px] of a camera image, a depth image or an annotated image."""

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _identity() -> FloatArray:
    return np.eye(4)


@dataclass(frozen=True, eq=False)
class CameraModel:
    """A pinhole camera.

    Attributes:
        width, height: image size [px].
        fx, fy: focal lengths [px].
        cx, cy: principal point [px] (pixel-centre convention: the image centre of a 1280 px
            wide image is 639.5).
        T_base_camera: pose of the optical frame in the robot base frame, shape (4, 4).
        name: a label (e.g. `d435_colour`).

    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    T_base_camera: FloatArray = field(default_factory=_identity)
    name: str = "camera"

    def __post_init__(self) -> None:
        for key in ("width", "height"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value <= 0:
                raise InvalidInputError(f"camera {key} must be a positive integer, got {value!r}")
            if value > MAX_IMAGE_SIDE_PX:
                raise InvalidInputError(
                    f"camera {key} is {value} px, over the limit of {MAX_IMAGE_SIDE_PX} px"
                )
            object.__setattr__(self, key, int(value))
        for key in ("fx", "fy", "cx", "cy"):
            value = float(getattr(self, key))
            if not math.isfinite(value):
                raise InvalidInputError(f"camera {key} must be finite, got {value}")
            object.__setattr__(self, key, value)
        if self.fx <= 0 or self.fy <= 0:
            raise InvalidInputError(f"focal lengths must be positive, got {self.fx}, {self.fy}")
        object.__setattr__(self, "T_base_camera", check_transform(self.T_base_camera))

    @classmethod
    def from_fov(
        cls,
        *,
        width: int,
        height: int,
        hfov_deg: float,
        vfov_deg: float,
        T_base_camera: FloatArray | None = None,
        name: str = "camera",
    ) -> CameraModel:
        """A camera with the principal point at the image centre and the given field of view."""
        if not (0 < hfov_deg < 180 and 0 < vfov_deg < 180):
            raise InvalidInputError(
                f"fields of view must lie in (0, 180) deg: {hfov_deg, vfov_deg}"
            )
        return cls(
            width=width,
            height=height,
            fx=width / 2.0 / math.tan(math.radians(hfov_deg) / 2.0),
            fy=height / 2.0 / math.tan(math.radians(vfov_deg) / 2.0),
            cx=(width - 1) / 2.0,
            cy=(height - 1) / 2.0,
            T_base_camera=_identity() if T_base_camera is None else T_base_camera,
            name=name,
        )

    @classmethod
    def d435_colour(
        cls, *, width: int = 1280, height: int = 720, T_base_camera: FloatArray | None = None
    ) -> CameraModel:
        """An Intel RealSense D435 colour stream (69 x 42 deg at 16:9), at any resolution."""
        return cls.from_fov(
            width=width,
            height=height,
            hfov_deg=D435_COLOUR_FOV_DEG[0],
            vfov_deg=D435_COLOUR_FOV_DEG[1],
            T_base_camera=T_base_camera,
            name="d435_colour",
        )

    @property
    def K(self) -> FloatArray:
        """The intrinsic matrix, shape (3, 3)."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def T_camera_base(self) -> FloatArray:
        """Inverse of `T_base_camera`, shape (4, 4)."""
        return invert_transform(self.T_base_camera)

    def with_pose(self, T_base_camera: FloatArray) -> CameraModel:
        """The same intrinsics at another pose."""
        return CameraModel(
            width=self.width,
            height=self.height,
            fx=self.fx,
            fy=self.fy,
            cx=self.cx,
            cy=self.cy,
            T_base_camera=T_base_camera,
            name=self.name,
        )

    def scaled(self, *, width: int, height: int) -> CameraModel:
        """The same camera resampled to another image size (same field of view and pose)."""
        sx, sy = width / self.width, height / self.height
        return CameraModel(
            width=width,
            height=height,
            fx=self.fx * sx,
            fy=self.fy * sy,
            cx=(self.cx + 0.5) * sx - 0.5,
            cy=(self.cy + 0.5) * sy - 0.5,
            T_base_camera=self.T_base_camera,
            name=self.name,
        )

    def to_camera(self, p_base: FloatArray) -> FloatArray:
        """Points from the base frame to the camera frame: shape (n, 3) -> (n, 3) [m]."""
        points = _points(p_base)
        T = self.T_camera_base
        return np.asarray(points @ T[:3, :3].T + T[:3, 3], dtype=np.float64)

    def project(self, p_base: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Project base-frame points, shape (n, 3), to pixels (n, 2) (x, y) and depths (n,) [m].

        Points behind the camera get a depth <= 0 and pixels that are not meaningful.
        """
        p_camera = self.to_camera(p_base)
        return self.project_camera(p_camera), p_camera[:, 2].copy()

    def project_camera(self, p_camera: FloatArray) -> FloatArray:
        """Project camera-frame points, shape (n, 3), to pixels (n, 2)."""
        points = _points(p_camera)
        z = points[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            x = self.fx * points[:, 0] / z + self.cx
            y = self.fy * points[:, 1] / z + self.cy
        return np.stack((x, y), axis=1)

    def back_project(self, xy: FloatArray, depth: FloatArray) -> FloatArray:
        """Pixels (n, 2) with depths (n,) [m] to base-frame points (n, 3)."""
        return self.camera_to_base(self.back_project_camera(xy, depth))

    def back_project_camera(self, xy: FloatArray, depth: FloatArray) -> FloatArray:
        """Pixels (n, 2) with depths (n,) [m] to camera-frame points (n, 3)."""
        pixels = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        z = np.asarray(depth, dtype=np.float64).reshape(-1)
        if z.shape[0] != pixels.shape[0]:
            raise InvalidInputError(f"{pixels.shape[0]} pixels but {z.shape[0]} depths")
        x = (pixels[:, 0] - self.cx) / self.fx * z
        y = (pixels[:, 1] - self.cy) / self.fy * z
        return np.stack((x, y, z), axis=1)

    def camera_to_base(self, p_camera: FloatArray) -> FloatArray:
        """Points from the camera frame to the base frame: shape (n, 3) -> (n, 3) [m]."""
        points = _points(p_camera)
        T = self.T_base_camera
        return np.asarray(points @ T[:3, :3].T + T[:3, 3], dtype=np.float64)

    def ray_directions_camera(self) -> FloatArray:
        """Per pixel, the ray through its centre with z = 1, shape (height, width, 3)."""
        xs, ys = np.meshgrid(np.arange(self.width), np.arange(self.height))
        return np.stack(
            ((xs - self.cx) / self.fx, (ys - self.cy) / self.fy, np.ones(xs.shape)), axis=-1
        )

    def in_image(self, xy: FloatArray) -> NDArray[np.bool_]:
        """Whether each pixel position (n, 2) lies on the image (within its outer edges)."""
        pixels = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        return np.asarray(
            (pixels[:, 0] >= -0.5)
            & (pixels[:, 0] < self.width - 0.5)
            & (pixels[:, 1] >= -0.5)
            & (pixels[:, 1] < self.height - 0.5)
        )

    def to_dict(self) -> dict[str, Any]:
        """The camera.yaml document."""
        return {
            "schema": SCHEMA,
            "name": self.name,
            "width": self.width,
            "height": self.height,
            "K": [[float(v) for v in row] for row in self.K],
            "distortion": {"model": "none", "coefficients": []},
            "T_base_camera": [[float(v) for v in row] for row in self.T_base_camera],
            "depth": "z in the camera frame (OpenCV optical: x right, y down, z forward) [m]",
        }

    @classmethod
    def from_dict(cls, data: Any, *, source: str = "camera data") -> CameraModel:
        """Read a camera.yaml document (see `to_dict`)."""
        if not isinstance(data, dict):
            raise ConfigError(f"{source}: expected a mapping, got {type(data).__name__}")
        expected = {
            "schema",
            "name",
            "width",
            "height",
            "K",
            "distortion",
            "T_base_camera",
            "depth",
        }
        unknown = sorted(set(data) - expected)
        if unknown:
            raise ConfigError(f"{source}: unknown keys {unknown}; expected: {sorted(expected)}")
        missing = sorted({"width", "height", "K", "T_base_camera"} - set(data))
        if missing:
            raise ConfigError(f"{source}: missing keys {missing}")
        if data.get("schema", SCHEMA) != SCHEMA:
            raise ConfigError(f"{source}: schema {data['schema']!r} is not {SCHEMA!r}")
        K = _matrix(data["K"], (3, 3), f"{source}: K")
        T = _matrix(data["T_base_camera"], (4, 4), f"{source}: T_base_camera")
        if K[0, 1] != 0 or K[1, 0] != 0 or K[2, 0] != 0 or K[2, 1] != 0 or K[2, 2] != 1:
            raise ConfigError(f"{source}: K must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]")
        try:
            return cls(
                width=data["width"],
                height=data["height"],
                fx=K[0, 0],
                fy=K[1, 1],
                cx=K[0, 2],
                cy=K[1, 2],
                T_base_camera=T,
                name=str(data.get("name", "camera")),
            )
        except InvalidInputError as exc:
            raise ConfigError(f"{source}: {exc}") from exc

    def save_yaml(self, path: Path) -> None:
        """Write camera.yaml."""
        path.write_text(yaml.safe_dump(self.to_dict(), sort_keys=False), encoding="utf-8")

    @classmethod
    def load_yaml(cls, path: Path) -> CameraModel:
        """Read camera.yaml (`prunebot.text_files.read_yaml_file`); ConfigError names problems."""
        data = read_yaml_file(path, what="camera file", error=ConfigError)
        return cls.from_dict(data, source=str(path))


def check_image_size_px(
    width: int, height: int, *, what: str, error: type[PrunebotError] = InvalidInputError
) -> None:
    """`error` naming `what` when the image is empty or over `MAX_IMAGE_SIDE_PX` on a side."""
    if width <= 0 or height <= 0:
        raise error(f"{what}: the image is empty ({width}x{height} px)")
    if max(width, height) > MAX_IMAGE_SIDE_PX:
        raise error(
            f"{what}: the image is {width}x{height} px, over the limit of "
            f"{MAX_IMAGE_SIDE_PX} px on a side"
        )


def png_size_px(path: Path) -> tuple[int, int] | None:
    """(width, height) [px] from a PNG file's header; None when the file is not a PNG."""
    with path.open("rb") as stream:
        head = stream.read(24)
    if len(head) < 24 or head[:8] != _PNG_SIGNATURE or head[12:16] != b"IHDR":
        return None
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def check_image_file(
    path: Path, *, what: str, error: type[PrunebotError] = InvalidInputError
) -> None:
    """`error` when a PNG file's header gives a size over `MAX_IMAGE_SIDE_PX` (or empty).

    Other formats are checked once read (their size is the decoded array's).
    """
    size = png_size_px(path)
    if size is not None:
        check_image_size_px(*size, what=f"{what} {path}", error=error)


def _points(p: FloatArray) -> FloatArray:
    points = np.asarray(p, dtype=np.float64)
    if points.ndim == 1:
        points = points.reshape(1, -1)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InvalidInputError(f"points must have shape (n, 3), got {np.shape(p)}")
    return points


def _matrix(value: Any, shape: tuple[int, int], where: str) -> FloatArray:
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: not a numeric matrix") from exc
    if array.shape != shape or not np.all(np.isfinite(array)):
        raise ConfigError(f"{where}: expected a finite {shape[0]}x{shape[1]} matrix")
    return array


def check_transform(T: Any) -> FloatArray:
    """`T` as a (4, 4) rigid transform; InvalidInputError when it is not one."""
    array = np.asarray(T, dtype=np.float64)
    if array.shape != (4, 4) or not np.all(np.isfinite(array)):
        raise InvalidInputError(f"a transform must be a finite 4x4 matrix, got shape {array.shape}")
    R = array[:3, :3]
    if np.abs(R).max() > 1.0 + 1e-6:  # a rotation's entries are in [-1, 1]; no overflow below
        raise InvalidInputError("the rotation part of the transform is not a rotation")
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise InvalidInputError("the rotation part of the transform is not a rotation")
    if not np.allclose(array[3], [0.0, 0.0, 0.0, 1.0]):
        raise InvalidInputError("the last row of the transform must be [0, 0, 0, 1]")
    return array.copy()


def invert_transform(T: FloatArray) -> FloatArray:
    """The inverse of a rigid transform, shape (4, 4)."""
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def look_at(*, eye: FloatArray, target: FloatArray, up: FloatArray) -> FloatArray:
    """T_base_camera of an optical frame at `eye` looking at `target`, image-up along `up`."""
    eye_, target_, up_ = (np.asarray(v, dtype=np.float64).reshape(3) for v in (eye, target, up))
    z = target_ - eye_
    if np.linalg.norm(z) < 1e-9:
        raise InvalidInputError("look_at: eye and target coincide")
    z /= np.linalg.norm(z)
    x = np.cross(-up_, z)
    if np.linalg.norm(x) < 1e-9:
        raise InvalidInputError("look_at: the viewing direction is parallel to `up`")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye_
    return T

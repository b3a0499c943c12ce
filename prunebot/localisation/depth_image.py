"""Depth images as float arrays in metres: reading `.npy` (metres) and 16-bit `.png` (millimetres).

A depth image holds, per pixel, z in the camera's optical frame [m] (see `prunebot.camera`).
Invalid pixels (holes) are NaN after loading: a 16-bit PNG stores them as 0, a `.npy` file as NaN,
0 or a negative value.

A file is checked before its pixels are read: a `.npy` must hold a 2-D array of real numbers
(a float, signed or unsigned integer dtype; not bool, complex, text or objects), a PNG must be
16-bit single-channel, and neither may be larger than `MAX_IMAGE_SIDE_PX` on a side.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from prunebot.camera import CameraModel, check_image_file, check_image_size_px
from prunebot.errors import AssetNotFoundError, DepthImageError
from prunebot.native_output import quiet_native_stderr

DepthImage = NDArray[np.float64]
"""Depth [m], shape (height, width); NaN where there is none."""

MILLIMETRE = 1e-3

DEPTH_DTYPE_KINDS = frozenset("fiu")
"""numpy dtype kinds a depth `.npy` may hold: float, signed and unsigned integer."""


def load_depth(path: Path) -> DepthImage:
    """Read a depth image: `.npy` in metres or a 16-bit `.png` in millimetres (0 = hole)."""
    if not path.is_file():
        raise AssetNotFoundError(f"depth image {path} does not exist")
    suffix = path.suffix.lower()
    if suffix == ".npy":
        depth_m = _load_npy(path)
    elif suffix == ".png":
        check_image_file(path, what="depth image", error=DepthImageError)
        with quiet_native_stderr():
            raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if raw is None:
            raise DepthImageError(f"{path}: cannot read the PNG")
        if raw.dtype != np.uint16 or raw.ndim != 2:
            raise DepthImageError(
                f"{path}: a depth PNG must be single-channel 16-bit millimetres, got "
                f"{raw.dtype} with shape {raw.shape}"
            )
        depth_m = raw.astype(np.float64) * MILLIMETRE
    else:
        raise DepthImageError(f"{path}: unknown depth format {suffix!r}; expected .npy or .png")
    return clean_depth(depth_m, source=str(path))


def _load_npy(path: Path) -> DepthImage:
    """A depth `.npy` [m] as float64, its dtype and shape checked before its data is read."""
    try:
        mapped = np.load(path, mmap_mode="r", allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise DepthImageError(f"{path}: not a numeric .npy array: {exc}") from exc
    if not isinstance(mapped, np.ndarray):
        raise DepthImageError(f"{path}: not a single .npy array ({type(mapped).__name__})")
    if mapped.dtype.kind not in DEPTH_DTYPE_KINDS:
        raise DepthImageError(
            f"{path}: a depth .npy must hold real numbers (float or integer), got dtype "
            f"{mapped.dtype}"
        )
    if mapped.ndim != 2:
        raise DepthImageError(f"{path}: a depth image must be 2-D, got shape {mapped.shape}")
    check_image_size_px(
        int(mapped.shape[1]), int(mapped.shape[0]), what=str(path), error=DepthImageError
    )
    return np.array(mapped, dtype=np.float64)


def clean_depth(depth_m: NDArray[np.floating], *, source: str = "depth") -> DepthImage:
    """A 2-D float copy with holes (NaN, inf, <= 0) set to NaN."""
    array = np.array(depth_m, dtype=np.float64)
    if array.ndim != 2:
        raise DepthImageError(f"{source}: a depth image must be 2-D, got shape {array.shape}")
    array[~np.isfinite(array) | (array <= 0.0)] = np.nan
    return array


def check_depth_fits(depth_m: DepthImage, camera: CameraModel, *, source: str = "depth") -> None:
    """DepthImageError unless the image is (camera.height, camera.width)."""
    if depth_m.shape != (camera.height, camera.width):
        raise DepthImageError(
            f"{source}: depth image is {depth_m.shape[1]}x{depth_m.shape[0]} px but the camera "
            f"is {camera.width}x{camera.height} px"
        )

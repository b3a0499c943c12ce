"""Shape measures of one mask, shared by both plant-graph implementations.

Each takes a boolean array and the image position of its pixel (0, 0), so the same numbers come
out whether the array is a crop or the full frame: sums are taken in integers before dividing.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from prunebot.perception.segmentation import BoolArray, CroppedMask


@dataclass(frozen=True)
class MaskGeometry:
    """Measures of one mask.

    Attributes:
        center_xy: centroid of the pixels [px].
        bottom_xy: centroid of the pixels in the mask's lowest row [px].
        area_px: number of pixels.
        thickness_px: mean width estimate 2 * area / perimeter [px] (a strip of length L and
            width t has area L t and perimeter about 2 L); 1 for a single pixel.

    """

    center_xy: tuple[float, float]
    bottom_xy: tuple[float, float]
    area_px: int
    thickness_px: float


def measure_mask(array: BoolArray, *, x0: int = 0, y0: int = 0) -> MaskGeometry:
    """Measure the nonzero pixels of `array` whose pixel (0, 0) is image pixel (x0, y0)."""
    pixels = array.view(np.uint8)
    count, sum_x, sum_y = pixel_sums(pixels, x0=x0, y0=y0)
    if count == 0:
        return MaskGeometry((float("nan"), float("nan")), (float("nan"), float("nan")), 0, 0.0)
    _, top, _, rows = cv2.boundingRect(pixels)
    bottom = top + rows - 1
    bottom_cols = np.flatnonzero(array[bottom])
    bottom_x = (int(bottom_cols.sum()) + x0 * int(bottom_cols.size)) / bottom_cols.size
    return MaskGeometry(
        center_xy=(sum_x / count, sum_y / count),
        bottom_xy=(bottom_x, float(y0 + bottom)),
        area_px=count,
        thickness_px=thickness_px(pixels, count),
    )


def pixel_sums(pixels: NDArray[np.uint8], *, x0: int = 0, y0: int = 0) -> tuple[int, int, int]:
    """Count, sum of x and sum of y of the pixels equal to 1 (values 0 or 1 only) [px]."""
    per_row = cv2.reduce(pixels, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel().astype(np.int64)
    per_col = cv2.reduce(pixels, 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel().astype(np.int64)
    count = int(per_row.sum())
    rows = np.arange(y0, y0 + pixels.shape[0], dtype=np.int64)
    cols = np.arange(x0, x0 + pixels.shape[1], dtype=np.int64)
    return count, int(per_col @ cols), int(per_row @ rows)


def thickness_px(array: NDArray[np.uint8] | BoolArray, area_px: int) -> float:
    """Mean width of a mask, 2 * area / perimeter [px] (contours traced on a zero-padded copy)."""
    padded = cv2.copyMakeBorder(array.view(np.uint8), 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)
    contours, _ = cv2.findContours(padded, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    perimeter = 0.0
    for contour in contours:
        perimeter += float(cv2.arcLength(contour, True))
    if perimeter <= 0.0:
        return 1.0
    return 2.0 * area_px / perimeter


def mask_pixels_xy(mask: CroppedMask) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The image coordinates (x, y) of a cropped mask's pixels [px]."""
    ys, xs = np.nonzero(mask.array)
    return (xs + mask.x0).astype(np.float64), (ys + mask.y0).astype(np.float64)


def nearest_mask_pixel(mask: CroppedMask, xy: tuple[float, float]) -> tuple[float, float]:
    """The mask's pixel nearest to `xy` [px]."""
    xs, ys = mask_pixels_xy(mask)
    best = int(np.argmin((xs - xy[0]) ** 2 + (ys - xy[1]) ** 2))
    return float(xs[best]), float(ys[best])


def median_valid_depth(values: NDArray[np.floating]) -> float | None:
    """The median of the valid depths (finite, > 0) among `values` [m]; None without any."""
    valid = values[np.isfinite(values) & (values > 0)]
    return float(np.median(valid)) if valid.size else None


def median_depth_near(
    depth_m: NDArray[np.floating], mask: CroppedMask, xy: tuple[float, float], radius_px: float
) -> float | None:
    """The median valid depth of the mask's pixels within `radius_px` of `xy` [m]."""
    xs, ys = mask_pixels_xy(mask)
    near = (xs - xy[0]) ** 2 + (ys - xy[1]) ** 2 <= radius_px**2
    return median_valid_depth(depth_m[ys[near].astype(int), xs[near].astype(int)])

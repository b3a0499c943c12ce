"""Shape measures of one mask, shared by both plant-graph implementations.

Each takes a boolean array and the image position of its pixel (0, 0), so the same numbers come
out whether the array is a crop or the full frame: sums are taken in integers before dividing.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from prunebot.perception.segmentation import BoolArray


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
    ys, xs = np.nonzero(array)
    count = int(ys.size)
    if count == 0:
        return MaskGeometry((float("nan"), float("nan")), (float("nan"), float("nan")), 0, 0.0)
    sum_x = int(xs.sum(dtype=np.int64)) + x0 * count
    sum_y = int(ys.sum(dtype=np.int64)) + y0 * count
    bottom_row = int(ys[-1])
    bottom_cols = xs[ys == bottom_row]
    bottom_x = (
        int(bottom_cols.sum(dtype=np.int64)) + x0 * int(bottom_cols.size)
    ) / bottom_cols.size
    return MaskGeometry(
        center_xy=(sum_x / count, sum_y / count),
        bottom_xy=(bottom_x, float(bottom_row + y0)),
        area_px=count,
        thickness_px=thickness_px(array, count),
    )


def thickness_px(array: BoolArray, area_px: int) -> float:
    """Mean width of a mask, 2 * area / perimeter [px] (contours traced on a zero-padded copy)."""
    padded = np.pad(array.astype(np.uint8), 1)
    contours, _ = cv2.findContours(padded, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    perimeter = 0.0
    for contour in contours:
        perimeter += float(cv2.arcLength(contour, True))
    if perimeter <= 0.0:
        return 1.0
    return 2.0 * area_px / perimeter

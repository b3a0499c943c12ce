"""Draw a segmentation, its plant graph and pruning points over an image (PNG via OpenCV).

Colours are the paper's: cordon blue, cane orange, node green, pruning points red. Selected cuts
are filled discs with the blade drawn as a short line at the roll angle; other potential points
are small rings.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from prunebot.camera import check_image_file
from prunebot.errors import AssetNotFoundError, PerceptionError
from prunebot.formats.atomic_write import write_bytes_atomic
from prunebot.native_output import quiet_native_stderr
from prunebot.perception.categories import (
    CLASS_COLOURS_RGB,
    PRUNING_POINT_COLOUR_RGB,
    RGB,
    Category,
)
from prunebot.perception.perceive import PerceptionResult

Image = NDArray[np.uint8]  # shape (height, width, 3), BGR as OpenCV stores it


def _bgr(rgb: RGB) -> tuple[int, int, int]:
    return (rgb[2], rgb[1], rgb[0])


def _pt(xy: tuple[float, float]) -> tuple[int, int]:
    return (math.floor(xy[0] + 0.5), math.floor(xy[1] + 0.5))


def draw_overlay(
    result: PerceptionResult, image_bgr: Image | None = None, *, alpha: float = 0.5
) -> Image:
    """Draw the result on a copy of `image_bgr` (a black canvas of the image size when None)."""
    width, height = result.graph.image_size_wh
    if image_bgr is None:
        canvas = np.zeros((height, width, 3), dtype=np.uint8)
    elif image_bgr.shape[:2] != (height, width):
        raise PerceptionError(
            f"image is {image_bgr.shape[1]}x{image_bgr.shape[0]} but the segmentation is "
            f"{width}x{height}"
        )
    else:
        canvas = image_bgr.copy()
    scale = max(1, round(min(width, height) / 540))
    _draw_masks(canvas, result, alpha)
    _draw_edges(canvas, result, scale)
    _draw_points(canvas, result, scale)
    return canvas


def _draw_masks(canvas: Image, result: PerceptionResult, alpha: float) -> None:
    for category in (Category.CORDON, Category.CANE, Category.NODE):
        colour = np.array(_bgr(CLASS_COLOURS_RGB[category]), dtype=np.float32)
        for item in result.graph.of_category(category):
            m = item.mask
            window = canvas[m.y0 : m.y1, m.x0 : m.x1]
            blended = window[m.array].astype(np.float32) * (1 - alpha) + colour * alpha
            window[m.array] = blended.astype(np.uint8)


def _draw_edges(canvas: Image, result: PerceptionResult, scale: int) -> None:
    graph = result.graph
    for edge in graph.edges:
        parent, child = graph.item(edge.parent_id), graph.item(edge.child_id)
        start = parent.base_xy if parent.base_xy is not None else child.anchor_xy
        cv2.line(canvas, _pt(start), _pt(child.anchor_xy), (255, 255, 255), scale, cv2.LINE_AA)
    for item in graph.items:
        cv2.circle(canvas, _pt(item.anchor_xy), 2 * scale, (255, 255, 255), -1, cv2.LINE_AA)


def _draw_points(canvas: Image, result: PerceptionResult, scale: int) -> None:
    red = _bgr(PRUNING_POINT_COLOUR_RGB)
    for point in result.selection.points:
        centre = _pt(point.xy)
        if not point.selected:
            cv2.circle(canvas, centre, 3 * scale, red, scale, cv2.LINE_AA)
            continue
        half = 8 * scale
        dx, dy = half * math.cos(point.roll_rad), half * math.sin(point.roll_rad)
        a = _pt((point.xy[0] - dx, point.xy[1] - dy))
        b = _pt((point.xy[0] + dx, point.xy[1] + dy))
        cv2.line(canvas, a, b, red, 2 * scale, cv2.LINE_AA)
        cv2.circle(canvas, centre, 4 * scale, red, -1, cv2.LINE_AA)


def read_image(path: Path) -> Image:
    """Read an image file as BGR, raising a PrunebotError when it is missing or unreadable."""
    if not path.is_file():
        raise AssetNotFoundError(f"image {path} does not exist")
    check_image_file(path, what="image", error=PerceptionError)
    with quiet_native_stderr():
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise PerceptionError(f"{path}: not an image OpenCV can read")
    return np.asarray(image, dtype=np.uint8)


def write_png(path: Path, image: Image) -> None:
    """Write `image` (BGR) as PNG, whatever the file name's extension, whole or not at all."""
    ok, encoded = cv2.imencode(".png", image)
    if not ok:
        raise PerceptionError(f"could not encode the overlay for {path} as PNG")
    write_bytes_atomic(path, encoded.tobytes())

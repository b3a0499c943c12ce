"""Image and mask resizing between an image's own size and the network's input size.

The network sees images whose shorter side is `min_size` unless the longer side would pass
`max_size` (torchvision's and Detectron2's rule). Large images (4K) are shrunk here, on the CPU
with area averaging, before they become tensors; masks are mapped back box by box so that no
full-frame mask is ever held at the original resolution.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from prunebot.perception.segmentation import CroppedMask


def fit_scale(width: int, height: int, *, min_size: int, max_size: int) -> float:
    """The factor that brings a `width` x `height` image to the network's size."""
    short, long = min(width, height), max(width, height)
    return min(min_size / short, max_size / long)


def scaled_size(width: int, height: int, *, scale: float) -> tuple[int, int]:
    """(width, height) [px] of an image scaled by `scale`, at least 1 px each."""
    return max(1, round(width * scale)), max(1, round(height * scale))


def resize_image(image: NDArray[np.uint8], *, size_wh: tuple[int, int]) -> NDArray[np.uint8]:
    """Resize an (h, w, 3) image to `size_wh`: area averaging to shrink, bilinear to grow."""
    if (image.shape[1], image.shape[0]) == size_wh:
        return image
    shrinking = size_wh[0] < image.shape[1]
    method = cv2.INTER_AREA if shrinking else cv2.INTER_LINEAR
    return np.asarray(cv2.resize(image, size_wh, interpolation=method), dtype=np.uint8)


def mask_to_frame(
    mask: CroppedMask, *, scale_x: float, scale_y: float, size_wh: tuple[int, int]
) -> NDArray[np.uint8]:
    """Paint a cropped mask, scaled, into a (height, width) uint8 frame of `size_wh` (0/1)."""
    width, height = size_wh
    frame = np.zeros((height, width), dtype=np.uint8)
    if mask.area_px == 0:
        return frame
    x0, y0 = math.floor(mask.x0 * scale_x), math.floor(mask.y0 * scale_y)
    x1 = max(x0 + 1, math.ceil(mask.x1 * scale_x))
    y1 = max(y0 + 1, math.ceil(mask.y1 * scale_y))
    box_wh = (x1 - x0, y1 - y0)
    crop = cv2.resize(mask.array.astype(np.uint8) * 255, box_wh, interpolation=cv2.INTER_LINEAR)
    inside = crop >= 128
    if not inside.any():  # a thin mask shrunk below a pixel: keep its nearest pixels
        nearest = cv2.resize(mask.array.astype(np.uint8), box_wh, interpolation=cv2.INTER_NEAREST)
        inside = nearest > 0
    cx0, cy0, cx1, cy1 = max(x0, 0), max(y0, 0), min(x1, width), min(y1, height)
    if cx1 > cx0 and cy1 > cy0:
        frame[cy0:cy1, cx0:cx1] = inside[cy0 - y0 : cy1 - y0, cx0 - x0 : cx1 - x0]
    return frame


def probabilities_to_mask(
    probabilities: NDArray[np.float32],
    box_xyxy: tuple[float, float, float, float],
    *,
    threshold: float,
    size_wh: tuple[int, int],
) -> CroppedMask:
    """Stretch a box's mask probabilities (e.g. 28 x 28) over the box and threshold them.

    Args:
        probabilities: shape (m, m), the mask head's output for one box.
        box_xyxy: the box in image pixels (x0, y0, x1, y1).
        threshold: probability above which a pixel is inside.
        size_wh: the image's (width, height); pixels outside it are dropped.

    """
    x0, y0 = math.floor(box_xyxy[0]), math.floor(box_xyxy[1])
    x1 = max(x0 + 1, math.ceil(box_xyxy[2]))
    y1 = max(y0 + 1, math.ceil(box_xyxy[3]))
    stretched = cv2.resize(probabilities, (x1 - x0, y1 - y0), interpolation=cv2.INTER_LINEAR)
    inside = np.asarray(stretched, dtype=np.float32).reshape(y1 - y0, x1 - x0) > threshold
    return CroppedMask.from_full(inside, x0=x0, y0=y0).clipped(*size_wh)

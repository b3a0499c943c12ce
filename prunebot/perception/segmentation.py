"""Instance segmentation results: `Instance` (one mask) and `Segmentation` (one image).

Masks are stored cropped to their own tight box (`CroppedMask`), never as one full-frame array
per instance, so an image of 3840x2160 pixels with 80 instances takes a few megabytes.
Coordinates are pixels, x right, y down, origin top-left; pixel (x, y) has its centre at (x, y).
"""

from __future__ import annotations

import math
import warnings
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pycocotools import mask as coco_mask

from prunebot.errors import SegmentationError
from prunebot.perception.categories import Category

BoolArray = NDArray[np.bool_]


@dataclass(frozen=True, eq=False)
class CroppedMask:
    """A binary mask kept inside a box: `array[r, c]` is pixel (x0 + c, y0 + r) of the image.

    Attributes:
        x0: column of the box's left edge in the image [px] (may be negative or off-image).
        y0: row of the box's top edge in the image [px].
        array: boolean pixels, shape (height, width).

    """

    x0: int
    y0: int
    array: BoolArray

    def __post_init__(self) -> None:
        if not isinstance(self.array, np.ndarray) or self.array.ndim != 2:
            raise SegmentationError("a mask must be a 2D numpy array")
        if self.array.dtype != np.bool_:
            object.__setattr__(self, "array", self.array.astype(bool))
        object.__setattr__(self, "x0", int(self.x0))
        object.__setattr__(self, "y0", int(self.y0))

    @property
    def width(self) -> int:
        """Box width [px]."""
        return int(self.array.shape[1])

    @property
    def height(self) -> int:
        """Box height [px]."""
        return int(self.array.shape[0])

    @property
    def x1(self) -> int:
        """Column just right of the box (exclusive) [px]."""
        return self.x0 + self.width

    @property
    def y1(self) -> int:
        """Row just below the box (exclusive) [px]."""
        return self.y0 + self.height

    @property
    def area_px(self) -> int:
        """Number of mask pixels."""
        return int(np.count_nonzero(self.array))

    @property
    def nbytes(self) -> int:
        """Memory held by the pixels [bytes]."""
        return int(self.array.nbytes)

    @classmethod
    def empty(cls) -> CroppedMask:
        """Return a mask without pixels."""
        return cls(0, 0, np.zeros((0, 0), dtype=bool))

    @classmethod
    def from_full(cls, full: NDArray[Any], *, x0: int = 0, y0: int = 0) -> CroppedMask:
        """Crop a larger array (nonzero = inside) to its tight box; `x0, y0` is its offset."""
        if full.ndim != 2:
            raise SegmentationError(f"a mask must be 2D, got shape {full.shape}")
        rows = np.flatnonzero(full.any(axis=1))
        if rows.size == 0:
            return cls.empty()
        cols = np.flatnonzero(full.any(axis=0))
        r0, r1, c0, c1 = int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1
        return cls(x0 + c0, y0 + r0, np.ascontiguousarray(full[r0:r1, c0:c1] != 0))

    def tight(self) -> CroppedMask:
        """Return the same pixels in their tight box (an empty mask when there are none)."""
        return CroppedMask.from_full(self.array, x0=self.x0, y0=self.y0)

    def clipped(self, width: int, height: int) -> CroppedMask:
        """Return the pixels that lie inside an image of `width` x `height`, in their tight box."""
        inside = self.x0 >= 0 and self.y0 >= 0 and self.x1 <= width and self.y1 <= height
        if inside and self._is_tight():
            return self
        cx0, cy0 = max(self.x0, 0), max(self.y0, 0)
        cx1, cy1 = min(self.x1, width), min(self.y1, height)
        if cx1 <= cx0 or cy1 <= cy0:
            return CroppedMask.empty()
        sub = self.array[cy0 - self.y0 : cy1 - self.y0, cx0 - self.x0 : cx1 - self.x0]
        return CroppedMask.from_full(sub, x0=cx0, y0=cy0)

    def _is_tight(self) -> bool:
        a = self.array
        if a.size == 0:
            return False
        return bool(a[0].any() and a[-1].any() and a[:, 0].any() and a[:, -1].any())

    def to_full(self, width: int, height: int) -> BoolArray:
        """Return the mask as a full-frame array (height, width); off-image pixels dropped."""
        full = np.zeros((height, width), dtype=bool)
        inside = self.clipped(width, height)
        if inside.area_px:
            full[inside.y0 : inside.y1, inside.x0 : inside.x1] = inside.array
        return full

    def to_rle(self, width: int, height: int) -> dict[str, Any]:
        """COCO compressed RLE of the mask in an image of `width` x `height` (`counts` as str)."""
        full = np.asfortranarray(self.to_full(width, height).astype(np.uint8))
        rle = coco_mask.encode(full)
        return {"size": [int(rle["size"][0]), int(rle["size"][1])], "counts": _counts_str(rle)}

    @classmethod
    def from_rle(cls, rle: dict[str, Any]) -> CroppedMask:
        """Decode a COCO compressed RLE (`counts` as str or bytes) into a cropped mask."""
        counts = rle["counts"]
        encoded = {"size": list(rle["size"]), "counts": counts}
        if isinstance(counts, str):
            encoded["counts"] = counts.encode("ascii")
        return cls.from_full(decode_rle(encoded))


def decode_rle(rle: dict[str, Any]) -> NDArray[np.uint8]:
    """Decode one pycocotools RLE to a (height, width) uint8 array.

    pycocotools 2.0 under numpy 2 warns about a `copy` keyword on every decode; the warning
    concerns its own internals, so it is silenced here.
    """
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning, module="pycocotools")
        warnings.filterwarnings(
            "ignore", message=r"__array__ implementation", category=DeprecationWarning
        )
        return np.asarray(coco_mask.decode(rle), dtype=np.uint8)


def _counts_str(rle: dict[str, Any]) -> str:
    counts = rle["counts"]
    return counts.decode("ascii") if isinstance(counts, bytes) else str(counts)


@dataclass(frozen=True, eq=False)
class Instance:
    """One detected or annotated object.

    Attributes:
        id: unique non-negative id within its segmentation.
        category: cordon, cane or node.
        bbox_xywh: box (x, y, width, height) [px], COCO convention (x, y = top-left corner).
        score: detector confidence in [0, 1] (1 for ground truth).
        mask: the pixels, cropped to their box.

    """

    id: int
    category: Category
    bbox_xywh: tuple[float, float, float, float]
    score: float
    mask: CroppedMask

    def __post_init__(self) -> None:
        if isinstance(self.id, bool) or not isinstance(self.id, int | np.integer) or self.id < 0:
            raise SegmentationError(f"instance id must be a non-negative integer, got {self.id!r}")
        where = f"instance {self.id}"
        try:
            category = Category(self.category)
        except ValueError:
            names = ", ".join(c.value for c in Category)
            raise SegmentationError(
                f"{where}: category {self.category!r} is not one of {names}"
            ) from None
        try:
            bbox = tuple(float(v) for v in self.bbox_xywh)
        except (TypeError, ValueError):
            bbox = ()
        if len(bbox) != 4:
            raise SegmentationError(f"{where}: bbox must be 4 numbers (x, y, width, height)")
        if not all(math.isfinite(v) for v in bbox) or bbox[2] < 0 or bbox[3] < 0:
            raise SegmentationError(f"{where}: bbox {bbox} must be finite with width, height >= 0")
        try:
            score = float(self.score)
        except (TypeError, ValueError):
            score = math.nan
        if not (0.0 <= score <= 1.0):
            raise SegmentationError(f"{where}: score {score} must lie in [0, 1]")
        if not isinstance(self.mask, CroppedMask):
            raise SegmentationError(f"{where}: mask must be a CroppedMask")
        object.__setattr__(self, "id", int(self.id))
        object.__setattr__(self, "category", category)
        object.__setattr__(self, "bbox_xywh", bbox)
        object.__setattr__(self, "score", score)

    def bbox_pixels(self, width: int, height: int) -> tuple[int, int, int, int]:
        """Return the box's pixels clipped to the image: (x0, y0, x1, y1), exclusive ends."""
        x, y, w, h = self.bbox_xywh
        x0 = min(max(math.floor(x), 0), width)
        y0 = min(max(math.floor(y), 0), height)
        x1 = min(max(math.ceil(x + w), 0), width)
        y1 = min(max(math.ceil(y + h), 0), height)
        return x0, y0, max(x1, x0), max(y1, y0)


@dataclass(frozen=True, eq=False)
class Segmentation:
    """All instances found in one image.

    Attributes:
        image_size_wh: (width, height) of the image [px].
        instances: the instances, ids unique.
        image_id: the image's id in its COCO file, if it came from one.
        file_name: the image's file name in its COCO file, if any.

    """

    image_size_wh: tuple[int, int]
    instances: tuple[Instance, ...] = field(default_factory=tuple)
    image_id: int | None = None
    file_name: str | None = None

    def __post_init__(self) -> None:
        try:
            width, height = (int(v) for v in self.image_size_wh)
        except (TypeError, ValueError):
            width = height = 0
        if width <= 0 or height <= 0:
            raise SegmentationError(f"image size {self.image_size_wh} must be positive (w, h)")
        object.__setattr__(self, "image_size_wh", (width, height))
        object.__setattr__(self, "instances", tuple(self.instances))
        repeated = sorted(i for i, n in Counter(x.id for x in self.instances).items() if n > 1)
        if repeated:
            raise SegmentationError(f"instance ids must be unique; repeated: {repeated}")

    @property
    def width(self) -> int:
        """Image width [px]."""
        return self.image_size_wh[0]

    @property
    def height(self) -> int:
        """Image height [px]."""
        return self.image_size_wh[1]

    @property
    def mask_nbytes(self) -> int:
        """Memory held by all mask pixels [bytes]."""
        return sum(inst.mask.nbytes for inst in self.instances)

    def of_category(self, category: Category) -> list[Instance]:
        """Return the instances of one class, by ascending id."""
        return sorted((i for i in self.instances if i.category == category), key=lambda i: i.id)

"""Hand-built masks and instances for perception tests (pixels: x right, y down)."""

from __future__ import annotations

import numpy as np

from prunebot.perception.categories import Category
from prunebot.perception.segmentation import CroppedMask, Instance, Segmentation


def rect(x0: int, y0: int, x1: int, y1: int) -> CroppedMask:
    """Columns x0..x1-1, rows y0..y1-1."""
    return CroppedMask(x0, y0, np.ones((y1 - y0, x1 - x0), dtype=bool))


def union(*masks: CroppedMask) -> CroppedMask:
    x0, y0 = min(m.x0 for m in masks), min(m.y0 for m in masks)
    x1, y1 = max(m.x1 for m in masks), max(m.y1 for m in masks)
    canvas = np.zeros((y1 - y0, x1 - x0), dtype=bool)
    for m in masks:
        canvas[m.y0 - y0 : m.y1 - y0, m.x0 - x0 : m.x1 - x0] |= m.array
    return CroppedMask.from_full(canvas, x0=x0, y0=y0)


def inst(item_id: int, category: str, mask: CroppedMask, *, score: float = 1.0) -> Instance:
    bbox = (float(mask.x0), float(mask.y0), float(mask.width), float(mask.height))
    return Instance(item_id, Category(category), bbox, score, mask)


def scene(*instances: Instance, size: tuple[int, int] = (200, 200)) -> Segmentation:
    return Segmentation(size, instances)


# The reference plant used by several tests (200 x 200 px):
#   cordon 0: rows 150-169, cols 10-189
#   cane 1: cols 50-55, rows 40-159 (its bottom overlaps the cordon)
#   nodes 11, 12, 13 on cane 1 at rows 128-131, 98-101, 68-71 (centres y = 129.5, 99.5, 69.5)
#   cane 2: grows from cane 1: a foot (cols 54-75, rows 106-111) and a stem (cols 70-75,
#           rows 20-111)
CORDON = rect(10, 150, 190, 170)
CANE_1 = rect(50, 40, 56, 160)
CANE_2 = union(rect(54, 106, 76, 112), rect(70, 20, 76, 112))
NODE_ROWS = {11: 128, 12: 98, 13: 68}


def reference_plant(*, with_child: bool = True) -> Segmentation:
    items = [inst(0, "cordon", CORDON), inst(1, "cane", CANE_1)]
    if with_child:
        items.append(inst(2, "cane", CANE_2))
    items += [inst(i, "node", rect(48, y, 58, y + 4)) for i, y in NODE_ROWS.items()]
    return scene(*items)

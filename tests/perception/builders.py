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


# A node on cane 1 with a cane crossing in front of it, and the depth image of the scene.
NODE = 12
OWN_CANE = 1
CROSSING_CANE = 3


def crossing_plant() -> tuple[Segmentation, np.ndarray]:
    """Cane 1 (depth 0.50 m) carries node 12; cane 3 crosses in front of the node's lower half.

    The node's box covers cols 46-61, rows 96-103; only its upper half (rows 96-99) is seen.
    In the box cane 1 shows 24 pixels (rows 96-99) and the crossing cane 64 (rows 100-103), so
    the overlap rule alone gives the node to cane 3.
    """
    own = np.ones((120, 6), dtype=bool)
    own[100 - 40 : 105 - 40] = False  # hidden behind the crossing cane
    node_box = (46.0, 96.0, 16.0, 8.0)
    segmentation = scene(
        inst(0, "cordon", CORDON),
        inst(OWN_CANE, "cane", CroppedMask(50, 40, own)),
        inst(CROSSING_CANE, "cane", rect(30, 100, 90, 105)),
        Instance(NODE, Category.NODE, node_box, 1.0, rect(46, 96, 62, 100)),
    )
    depth = np.full((200, 200), 2.0)
    depth[40:160, 50:56] = 0.50
    depth[96:100, 46:62] = 0.497
    depth[100:105, 30:90] = 0.45
    return segmentation, depth


# A cane split by a cane crossing in front of it (200 x 200 px):
#   cordon 0 as in the reference plant (rows 150-169)
#   cane 1: the lower piece, cols 50-55, rows 110-159 (grows from the cordon), node 11 at row 128
#   cane 3: the occluder, rows 95-109, cols 20-139 (crosses in front; attached to nothing)
#   cane 2: the upper piece, cols 50-55, rows 20-94, nodes 12 and 13 at rows 78 and 48
SPLIT_LOWER, SPLIT_UPPER, SPLIT_OCCLUDER = 1, 2, 3


def split_cane_plant(*, upper_shift_px: int = 0, occluder: bool = True) -> Segmentation:
    """The split cane above; `upper_shift_px` moves the upper piece and its nodes sideways."""
    dx = upper_shift_px
    items = [
        inst(0, "cordon", CORDON),
        inst(SPLIT_LOWER, "cane", rect(50, 110, 56, 160)),
        inst(SPLIT_UPPER, "cane", rect(50 + dx, 20, 56 + dx, 95)),
        inst(11, "node", rect(48, 128, 58, 132)),
        inst(12, "node", rect(48 + dx, 78, 58 + dx, 82)),
        inst(13, "node", rect(48 + dx, 48, 58 + dx, 52)),
    ]
    if occluder:
        items.append(inst(SPLIT_OCCLUDER, "cane", rect(20, 95, 140, 110)))
    return scene(*items)


# A cane growing downwards (200 x 200 px): from the top of the cordon (rows 150-169, cols
# 10-189) up cols 150-155 to row 100, right along rows 100-105 to col 195, and down cols
# 190-195 to row 199, past the end of the cordon. Its contact with the cordon lies in the middle
# of its vertical extent, so Algorithm 1 leaves it unconnected. Nodes 21, 22, 23 along it (each
# further from the base in a straight line, as the graph orders a cane's nodes).
DOWNWARD_CANE = 5


def downward_cane_plant() -> Segmentation:
    """The downward cane above, with its three nodes."""
    cane = union(rect(150, 100, 156, 150), rect(150, 100, 196, 106), rect(190, 100, 196, 200))
    return scene(
        inst(0, "cordon", CORDON),
        inst(DOWNWARD_CANE, "cane", cane),
        inst(21, "node", rect(148, 128, 158, 132)),
        inst(22, "node", rect(168, 98, 172, 108)),
        inst(23, "node", rect(188, 185, 198, 189)),
    )


def downward_cane_depth(cane_m: float) -> np.ndarray:
    """Depth of the downward-cane scene: cordon at 0.50 m, the cane and its nodes at `cane_m`."""
    depth = np.full((200, 200), 3.0)
    depth[150:170, 10:190] = 0.50
    depth[100:150, 150:156] = cane_m
    depth[100:106, 150:196] = cane_m
    depth[100:200, 190:196] = cane_m
    depth[128:132, 148:158] = depth[98:108, 168:172] = depth[185:189, 188:198] = cane_m
    return depth

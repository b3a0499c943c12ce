"""Each node's cane, checked against depth: a node belongs to a cane at its own depth.

The paper gives a node to the cane with the most pixels inside the node's box. Where canes
cross or a spur's canes grow side by side, that is often a cane passing in front of the node
(it occludes part of the node, so it fills much of the box) or one behind it. With a depth
image the choice is made among the canes at the node's depth: a node is a swelling of its
cane, so the two surfaces lie within a few millimetres of each other.

For each node, with `depth_m` the capture's depth [m] (NaN or <= 0: no depth):
- the node's depth is the median of the valid depths under its mask;
- each cane with pixels inside the node's box has the median of the valid depths of those
  pixels; the cane is at the node's depth when the two differ by at most `tolerance_m`;
- the node goes to the cane at its depth with the most pixels in the box (ties: lower id), or
  to none when every cane in the box lies in front of or behind it. A cane whose pixels in the
  box have no valid depth, like a node without any, is judged by the overlap alone.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from prunebot.perception.instance_checks import PreparedInstances
from prunebot.perception.mask_geometry import median_valid_depth
from prunebot.perception.segmentation import Instance
from prunebot.perception.settings import NodeDepthSettings


def depth_checked_node_parents(
    prepared: PreparedInstances, depth_m: NDArray[np.floating], settings: NodeDepthSettings
) -> dict[int, int | None]:
    """Node id -> its cane at the node's depth (None: no cane in its box at that depth).

    `depth_m` has the image's shape (height, width); see the module docstring for the rule.
    """
    width, height = prepared.image_size_wh
    parents: dict[int, int | None] = {}
    for node in prepared.nodes:
        box = node.bbox_pixels(width, height)
        node_depth = _median_depth(depth_m, node)
        best_id, best_count = None, 0
        for cane in prepared.canes:
            count, cane_depth = _in_box(depth_m, cane, box)
            if count <= best_count:
                continue
            if _at_depth(cane_depth, node_depth, settings):
                best_id, best_count = cane.id, count
        parents[node.id] = best_id
    return parents


def _at_depth(cane_m: float | None, node_m: float | None, settings: NodeDepthSettings) -> bool:
    """Whether a cane with its surface at `cane_m` may carry a node with its surface at `node_m`."""
    if cane_m is None or node_m is None:
        return True
    return abs(cane_m - node_m) <= settings.tolerance_m


def _in_box(
    depth_m: NDArray[np.floating], cane: Instance, box: tuple[int, int, int, int]
) -> tuple[int, float | None]:
    """The cane's pixel count inside `box` and the median valid depth of those pixels [m]."""
    bx0, by0, bx1, by1 = box
    m = cane.mask
    x0, y0, x1, y1 = max(m.x0, bx0), max(m.y0, by0), min(m.x1, bx1), min(m.y1, by1)
    if x1 <= x0 or y1 <= y0:
        return 0, None
    inside = m.array[y0 - m.y0 : y1 - m.y0, x0 - m.x0 : x1 - m.x0]
    count = int(np.count_nonzero(inside))
    if count == 0:
        return 0, None
    return count, median_valid_depth(depth_m[y0:y1, x0:x1][inside])


def _median_depth(depth_m: NDArray[np.floating], item: Instance) -> float | None:
    """The median valid depth under the item's mask [m], None when it has none."""
    m = item.mask
    return median_valid_depth(depth_m[m.y0 : m.y1, m.x0 : m.x1][m.array])

"""Each node's cane, checked against depth: a node belongs to a cane at its own depth, on its axis.

The paper gives a node to the cane with the most pixels inside the node's box. Where canes
cross or a spur's canes grow side by side, that is often a cane passing in front of the node
(it occludes part of the node, so it fills much of the box) or one behind it. With a depth
image the choice is made among the canes at the node's depth: a node is a swelling of its
cane, so the two surfaces lie within a few millimetres of each other. Among those, a pixel
count still favours the spur's other cane: the node is thicker than its own cane and its mask
covers it, so only slivers of the own cane show in the box, while a sibling growing 1-2 cm
beside it fills a strip. A node sits on its own cane's axis, so by default (`by: axis`) the
node goes to the cane whose centre line passes nearest the node's centre.

For each node, with `depth_m` the capture's depth [m] (NaN or <= 0: no depth):
- the node's depth is the median of the valid depths under its mask;
- each cane with pixels inside the node's box has the median of the valid depths of those
  pixels; the cane is at the node's depth when the two differ by at most `tolerance_m`;
- `by: axis`: the node goes to the cane at its depth whose local axis passes nearest the
  node's centre (the centroid of its mask): the principal axis of the cane's mask pixels within
  `axis_window_radii` (3) node radii of that centre, the radius sqrt(area / pi) of the node's
  mask; a cane with fewer than 3 pixels there has no axis and comes after those that have one.
  Ties go to the most pixels in the box, then the lower id;
- `by: overlap`: the node goes to the cane at its depth with the most pixels in the box (ties:
  lower id);
- either way, to none when every cane in the box lies in front of or behind it. A cane whose
  pixels in the box have no valid depth, like a node without any, is judged by the rest alone.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from prunebot.perception.instance_checks import PreparedInstances
from prunebot.perception.mask_geometry import mask_pixels_xy, median_valid_depth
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
        centre, window = _node_centre(node, settings)
        ranked: list[tuple[float, int, int]] = []
        for cane in prepared.canes:
            count, cane_depth = _in_box(depth_m, cane, box)
            if count == 0 or not _at_depth(cane_depth, node_depth, settings):
                continue
            offset = _axis_offset_px(cane, centre, window) if settings.by == "axis" else 0.0
            ranked.append((offset, -count, cane.id))
        parents[node.id] = min(ranked)[2] if ranked else None
    return parents


def _node_centre(node: Instance, settings: NodeDepthSettings) -> tuple[np.ndarray, float]:
    """The node mask's centroid (x, y) [px] and the radius of the window around it [px]."""
    xs, ys = mask_pixels_xy(node.mask)
    radius_px = math.sqrt(len(xs) / math.pi)
    return np.array([xs.mean(), ys.mean()]), settings.axis_window_radii * radius_px


def _axis_offset_px(cane: Instance, centre: np.ndarray, window_px: float) -> float:
    """How far the cane's local axis passes from `centre` [px] (inf: no axis there).

    The axis is the principal axis of the cane's mask pixels within `window_px` of `centre`.
    """
    m = cane.mask
    x0 = max(m.x0, math.floor(centre[0] - window_px))
    y0 = max(m.y0, math.floor(centre[1] - window_px))
    x1 = min(m.x1, math.ceil(centre[0] + window_px) + 1)
    y1 = min(m.y1, math.ceil(centre[1] + window_px) + 1)
    if x1 <= x0 or y1 <= y0:
        return math.inf
    rows, cols = np.nonzero(m.array[y0 - m.y0 : y1 - m.y0, x0 - m.x0 : x1 - m.x0])
    xs, ys = cols + float(x0), rows + float(y0)
    near = (xs - centre[0]) ** 2 + (ys - centre[1]) ** 2 <= window_px**2
    if np.count_nonzero(near) < 3:
        return math.inf
    points = np.column_stack([xs[near], ys[near]])
    mean = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - mean, full_matrices=False)
    normal = np.array([-vt[0][1], vt[0][0]])
    return abs(float((centre - mean) @ normal))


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

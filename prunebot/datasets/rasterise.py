"""Draw a plant skeleton as perception instance masks (cordon, cane, node).

Permanent wood (root crown, trunk, old wood) becomes one cordon instance (id 0): the trunk and
head of a Guyot vine. Every branch with a cane label (courson = last year's spur, cane = last
year's cane, shoot, lateral shoot) becomes its own cane instance, drawn as a ribbon of its
label's width from the point it grows from, so it always touches its parent. Lateral shoots are
canes on their shoot. Optional synthetic nodes are discs along chosen branches at a fixed
internode spacing: the annotation has no buds, so they are placed, not observed.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from prunebot.datasets.settings import ThreeD2CutSettings
from prunebot.datasets.skeleton import XY, Branch, PlantSkeleton
from prunebot.perception.categories import Category
from prunebot.perception.coco import segmentation_to_coco_dataset
from prunebot.perception.segmentation import CroppedMask, Instance, Segmentation

CORDON_ID = 0
#: Label given to the cordon instance in the branch maps.
PERMANENT_WOOD = "permanentWood"


@dataclass(frozen=True, eq=False)
class RasterisedTree:
    """A skeleton drawn as a segmentation, with the ground truth the graph should recover.

    Attributes:
        segmentation: cordon id 0, canes 1..n (branch order), then synthetic nodes.
        branch_ids: instance id -> the skeleton branches it draws.
        labels: instance id -> branch label (`permanentWood` for the cordon, `node` for nodes).
        true_parents: instance id -> the instance it grows from (None for the cordon).
        scale: fraction of the full resolution the masks are drawn at.

    """

    segmentation: Segmentation
    branch_ids: dict[int, tuple[int, ...]]
    labels: dict[int, str]
    true_parents: dict[int, int | None]
    scale: float

    def cane_ids(self) -> list[int]:
        """The cane instances, ascending."""
        return [i.id for i in self.segmentation.of_category(Category.CANE)]

    def to_coco(self, *, image_id: int = 1) -> dict[str, Any]:
        """The masks as a COCO ground-truth document (compressed RLE)."""
        return segmentation_to_coco_dataset(self.segmentation, image_id=image_id)


def rasterise_skeleton(
    skeleton: PlantSkeleton, settings: ThreeD2CutSettings | None = None
) -> RasterisedTree:
    """Draw `skeleton` as instance masks at `settings.scale` (see the module docstring)."""
    settings = settings or ThreeD2CutSettings()
    size = settings.scaled_size_wh
    wood = [b for b in skeleton.branches if b.label in settings.permanent_wood_labels]
    canes = [b for b in skeleton.branches if b.label in settings.cane_labels]
    instance_of: dict[int, int] = {b.id: CORDON_ID for b in wood}
    instance_of.update({b.id: index + 1 for index, b in enumerate(canes)})
    instances = [_cordon(skeleton, wood, settings, size)] if wood else []
    labels: dict[int, str] = {CORDON_ID: PERMANENT_WOOD} if wood else {}
    parents: dict[int, int | None] = {CORDON_ID: None} if wood else {}
    branch_ids: dict[int, tuple[int, ...]] = {CORDON_ID: tuple(b.id for b in wood)} if wood else {}
    for branch in canes:
        item_id = instance_of[branch.id]
        line = _scaled(skeleton.polyline(branch), settings.scale)
        mask = _ribbon([line], settings.width_px(branch.label), size)
        instances.append(_instance(item_id, Category.CANE, mask))
        labels[item_id] = branch.label
        branch_ids[item_id] = (branch.id,)
        parent = branch.parent_branch_id
        parents[item_id] = None if parent is None else instance_of.get(parent)
    next_id = len(canes) + 1
    if settings.synthetic_nodes.enabled:
        for branch in canes:
            if branch.label not in settings.synthetic_nodes.labels:
                continue
            line = _scaled(skeleton.polyline(branch), settings.scale)
            for centre in _node_positions(
                line, settings.synthetic_nodes.internode_px * settings.scale
            ):
                diameter = (
                    settings.width_px(branch.label) * settings.synthetic_nodes.diameter_factor
                )
                instances.append(_instance(next_id, Category.NODE, _disc(centre, diameter, size)))
                labels[next_id] = "node"
                parents[next_id] = instance_of[branch.id]
                branch_ids[next_id] = (branch.id,)
                next_id += 1
    name = skeleton.image_file_name
    segmentation = Segmentation(size, tuple(instances), file_name=name)
    return RasterisedTree(segmentation, branch_ids, labels, parents, settings.scale)


def _scaled(line: Sequence[XY], scale: float) -> list[XY]:
    return [(x * scale, y * scale) for x, y in line]


def _cordon(
    skeleton: PlantSkeleton,
    wood: list[Branch],
    settings: ThreeD2CutSettings,
    size: tuple[int, int],
) -> Instance:
    masks = [
        _ribbon([_scaled(skeleton.polyline(b), settings.scale)], settings.width_px(b.label), size)
        for b in wood
    ]
    return _instance(CORDON_ID, Category.CORDON, _union(masks, size))


def _ribbon(lines: list[list[XY]], width: int, size: tuple[int, int]) -> CroppedMask:
    """Pixels whose centre lies less than `width` / 2 from a polyline, clipped to the image.

    The ends are round (a point alone gives a disc). A ribbon along an axis is exactly `width`
    pixels wide for odd widths, `width` - 1 for even ones.
    """
    radius = width / 2.0
    margin = math.ceil(radius) + 1
    xs = [x for line in lines for x, _ in line]
    ys = [y for line in lines for _, y in line]
    x0, y0 = math.floor(min(xs)) - margin, math.floor(min(ys)) - margin
    x1, y1 = math.ceil(max(xs)) + margin + 1, math.ceil(max(ys)) + margin + 1
    canvas = np.zeros((y1 - y0, x1 - x0), dtype=bool)
    for line in lines:
        segments = list(itertools.pairwise(line)) or [(line[0], line[0])]
        for a, b in segments:
            _paint_capsule(canvas, (a[0] - x0, a[1] - y0), (b[0] - x0, b[1] - y0), radius)
    return CroppedMask.from_full(canvas, x0=x0, y0=y0).clipped(*size)


def _paint_capsule(canvas: NDArray[np.bool_], a: XY, b: XY, radius: float) -> None:
    """Set the pixels of `canvas` whose centre lies less than `radius` from segment a-b."""
    c0 = max(math.floor(min(a[0], b[0]) - radius), 0)
    r0 = max(math.floor(min(a[1], b[1]) - radius), 0)
    c1 = min(math.ceil(max(a[0], b[0]) + radius) + 1, canvas.shape[1])
    r1 = min(math.ceil(max(a[1], b[1]) + radius) + 1, canvas.shape[0])
    ys, xs = np.mgrid[r0:r1, c0:c1].astype(np.float64)
    dx, dy = b[0] - a[0], b[1] - a[1]
    length2 = dx * dx + dy * dy
    t = np.zeros_like(xs) if length2 == 0 else ((xs - a[0]) * dx + (ys - a[1]) * dy) / length2
    t = np.clip(t, 0.0, 1.0)
    inside = np.hypot(xs - a[0] - t * dx, ys - a[1] - t * dy) < radius
    canvas[r0:r1, c0:c1] |= inside


def _disc(centre: XY, diameter: float, size: tuple[int, int]) -> CroppedMask:
    radius = max(1, round(diameter / 2))
    cx, cy = round(centre[0]), round(centre[1])
    canvas = np.zeros((2 * radius + 1, 2 * radius + 1), dtype=np.uint8)
    cv2.circle(canvas, (radius, radius), radius, 1, -1)
    return CroppedMask.from_full(canvas, x0=cx - radius, y0=cy - radius).clipped(*size)


def _union(masks: list[CroppedMask], size: tuple[int, int]) -> CroppedMask:
    kept = [m for m in masks if m.area_px]
    if not kept:
        return CroppedMask.empty()
    x0, y0 = min(m.x0 for m in kept), min(m.y0 for m in kept)
    x1, y1 = max(m.x1 for m in kept), max(m.y1 for m in kept)
    canvas = np.zeros((y1 - y0, x1 - x0), dtype=bool)
    for m in kept:
        canvas[m.y0 - y0 : m.y1 - y0, m.x0 - x0 : m.x1 - x0] |= m.array
    return CroppedMask.from_full(canvas, x0=x0, y0=y0).clipped(*size)


def _instance(item_id: int, category: Category, mask: CroppedMask) -> Instance:
    bbox = (float(mask.x0), float(mask.y0), float(mask.width), float(mask.height))
    return Instance(item_id, category, bbox, 1.0, mask)


def _node_positions(line: Sequence[XY], spacing: float) -> list[XY]:
    """Points every `spacing` [px] along the polyline, from one spacing above its start."""
    positions: list[XY] = []
    target = spacing
    walked = 0.0
    for (ax, ay), (bx, by) in itertools.pairwise(line):
        length = math.hypot(bx - ax, by - ay)
        while length > 0 and target <= walked + length:
            t = (target - walked) / length
            positions.append((ax + t * (bx - ax), ay + t * (by - ay)))
            target += spacing
        walked += length
    return positions

"""Degrade a perfect segmentation into network-like output.

Missed instances, eroded or dilated masks, canes split where an occluder crosses them, touching
neighbours merged, false positives, scores below one. Every knob is a `DegradeSettings` field; all
at zero return the input itself.

The steps run in a fixed order (split, merge, miss, boundary, false positives, scores) from one
seeded generator, so a seed reproduces the same degraded output.
"""

from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np

from prunebot.errors import InvalidInputError
from prunebot.perception.categories import Category
from prunebot.perception.segmentation import CroppedMask, Instance, Segmentation
from prunebot.sim.vine_settings import DegradeSettings


def is_identity(settings: DegradeSettings) -> bool:
    """Whether every knob is off."""
    return (
        all(v == 0 for v in settings.miss_probability.values())
        and settings.boundary_px == 0
        and settings.split_occluded_probability == 0
        and settings.merge_probability == 0
        and settings.false_positives_per_image == 0
        and settings.score_noise == 0
    )


def degrade(segmentation: Segmentation, settings: DegradeSettings, *, seed: int) -> Segmentation:
    """The degraded segmentation (the input itself when every knob is off)."""
    unknown = set(settings.miss_probability) - {c.value for c in Category}
    if unknown:
        names = ", ".join(c.value for c in Category)
        raise InvalidInputError(f"miss_probability: unknown classes {sorted(unknown)}; use {names}")
    if is_identity(settings):
        return segmentation
    rng = np.random.default_rng(seed)
    instances = list(segmentation.instances)
    next_id = max((i.id for i in instances), default=0) + 1
    instances, next_id = _split(rng, instances, settings, next_id)
    instances = _merge(rng, instances, settings)
    instances = [
        i for i in instances if rng.random() >= settings.miss_probability.get(i.category.value, 0.0)
    ]
    instances = _boundaries(rng, instances, settings, segmentation.image_size_wh)
    instances = [_scored(rng, i, settings) for i in instances]
    instances += _false_positives(rng, settings, segmentation.image_size_wh, next_id)
    return Segmentation(
        segmentation.image_size_wh,
        tuple(instances),
        image_id=segmentation.image_id,
        file_name=segmentation.file_name,
    )


def instance_from_mask(
    instance_id: int, category: Category, mask: CroppedMask, score: float
) -> Instance:
    """An instance whose box is the tight box of its mask."""
    tight = mask.tight()
    bbox = (float(tight.x0), float(tight.y0), float(tight.width), float(tight.height))
    return Instance(instance_id, category, bbox, score, tight)


def _split(
    rng: np.random.Generator, instances: list[Instance], settings: DegradeSettings, next_id: int
) -> tuple[list[Instance], int]:
    """Canes whose visible mask falls apart (an occluder crosses them) become several."""
    if settings.split_occluded_probability == 0:
        return instances, next_id
    out = []
    for inst in instances:
        if (
            inst.category is not Category.CANE
            or rng.random() >= settings.split_occluded_probability
        ):
            out.append(inst)
            continue
        count, labels = cv2.connectedComponents(inst.mask.array.view(np.uint8), connectivity=8)
        pieces = [labels == k for k in range(1, count)]
        pieces = [m for m in pieces if np.count_nonzero(m) >= settings.min_area_px]
        if len(pieces) < 2:
            out.append(inst)
            continue
        for index, piece in enumerate(pieces):
            mask = CroppedMask.from_full(piece, x0=inst.mask.x0, y0=inst.mask.y0)
            piece_id = inst.id if index == 0 else next_id
            next_id += 0 if index == 0 else 1
            out.append(instance_from_mask(piece_id, inst.category, mask, inst.score))
    return out, next_id


def _touching(a: CroppedMask, b: CroppedMask) -> bool:
    """Whether two masks overlap or are 8-neighbours somewhere."""
    x0, y0 = max(a.x0, b.x0) - 1, max(a.y0, b.y0) - 1
    x1, y1 = min(a.x1, b.x1) + 1, min(a.y1, b.y1) + 1
    if x1 <= x0 or y1 <= y0:
        return False
    w, h = x1 - x0, y1 - y0
    grown = cv2.dilate(_window(a, x0, y0, w, h), np.ones((3, 3), np.uint8))
    return bool(np.any(grown & _window(b, x0, y0, w, h)))


def _window(m: CroppedMask, x0: int, y0: int, w: int, h: int) -> np.ndarray:
    out = np.zeros((h, w), dtype=np.uint8)
    cx0, cy0 = max(m.x0, x0), max(m.y0, y0)
    cx1, cy1 = min(m.x1, x0 + w), min(m.y1, y0 + h)
    if cx1 > cx0 and cy1 > cy0:
        out[cy0 - y0 : cy1 - y0, cx0 - x0 : cx1 - x0] = m.array[
            cy0 - m.y0 : cy1 - m.y0, cx0 - m.x0 : cx1 - m.x0
        ]
    return out


def _union(a: CroppedMask, b: CroppedMask) -> CroppedMask:
    x0, y0 = min(a.x0, b.x0), min(a.y0, b.y0)
    w, h = max(a.x1, b.x1) - x0, max(a.y1, b.y1) - y0
    return CroppedMask.from_full(_window(a, x0, y0, w, h) | _window(b, x0, y0, w, h), x0=x0, y0=y0)


def _merge(
    rng: np.random.Generator, instances: list[Instance], settings: DegradeSettings
) -> list[Instance]:
    """Each touching pair of one class is merged with `merge_probability` (the lower id stays)."""
    if settings.merge_probability == 0:
        return instances
    alive = {i.id: i for i in instances}
    order = sorted(alive)
    for a_id in order:
        for b_id in order:
            if b_id <= a_id or a_id not in alive or b_id not in alive:
                continue
            a, b = alive[a_id], alive[b_id]
            if a.category is not b.category or not _touching(a.mask, b.mask):
                continue
            if rng.random() < settings.merge_probability:
                alive[a_id] = instance_from_mask(
                    a_id, a.category, _union(a.mask, b.mask), min(a.score, b.score)
                )
                del alive[b_id]
    return [alive[i] for i in order if i in alive]


def _boundaries(
    rng: np.random.Generator,
    instances: list[Instance],
    settings: DegradeSettings,
    size_wh: tuple[int, int],
) -> list[Instance]:
    """Erode (negative draw) or dilate (positive) each mask by a whole number of pixels."""
    if settings.boundary_px == 0:
        return instances
    out = []
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
    for inst in instances:
        steps = round(float(rng.normal(0.0, settings.boundary_px)))
        if steps == 0:
            out.append(inst)
            continue
        pad = abs(steps) + 1
        m = inst.mask
        canvas = np.zeros((m.height + 2 * pad, m.width + 2 * pad), np.uint8)
        canvas[pad:-pad, pad:-pad] = m.array
        op = cv2.dilate if steps > 0 else cv2.erode
        changed = op(canvas, kernel, iterations=abs(steps))
        mask = CroppedMask.from_full(changed, x0=m.x0 - pad, y0=m.y0 - pad).clipped(*size_wh)
        if mask.area_px >= settings.min_area_px:
            out.append(instance_from_mask(inst.id, inst.category, mask, inst.score))
    return out


def _scored(rng: np.random.Generator, inst: Instance, settings: DegradeSettings) -> Instance:
    if settings.score_noise == 0:
        return inst
    score = float(np.clip(1.0 - abs(rng.normal(0.0, settings.score_noise)), 0.05, 1.0))
    return replace(inst, score=score)


def _false_positives(
    rng: np.random.Generator, settings: DegradeSettings, size_wh: tuple[int, int], next_id: int
) -> list[Instance]:
    """Spurious detections: thin curved strokes labelled cane, small blobs labelled node."""
    if settings.false_positives_per_image == 0:
        return []
    width, height = size_wh
    scale = max(1.0, min(width, height) / 360.0)
    out = []
    for k in range(int(rng.poisson(settings.false_positives_per_image))):
        canvas = np.zeros((height, width), np.uint8)
        if rng.random() < 0.6:
            category = Category.CANE
            x, y = rng.uniform(0, width), rng.uniform(0, height)
            angle = rng.uniform(0, math.pi)
            points = []
            for _ in range(6):
                points.append((int(x), int(y)))
                angle += rng.normal(0, 0.3)
                step = rng.uniform(8, 25) * scale
                x, y = x + step * math.cos(angle), y - step * math.sin(angle)
            thickness = max(1, round(rng.uniform(1.5, 4.0) * scale))
            cv2.polylines(canvas, [np.array(points, np.int32)], False, 1, thickness)
        else:
            category = Category.NODE
            centre = (int(rng.uniform(0, width)), int(rng.uniform(0, height)))
            axes = (
                max(1, round(rng.uniform(2, 5) * scale)),
                max(1, round(rng.uniform(2, 4) * scale)),
            )
            cv2.ellipse(canvas, centre, axes, float(rng.uniform(0, 180)), 0, 360, 1, -1)
        mask = CroppedMask.from_full(canvas)
        if mask.area_px >= settings.min_area_px:
            score = float(rng.uniform(0.3, 0.75))
            out.append(instance_from_mask(next_id + k, category, mask, score))
    return out

"""Procedural vine scenes for tests and benchmarks: a cordon band, canes, nodes.

Canes are thick polylines growing up from the cordon (and, some of them, from other canes);
nodes are small discs on canes. Everything is drawn directly into per-instance crops, so a
3840x2160 scene with 80 instances is cheap to make. Deterministic for a given seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from prunebot.errors import InvalidInputError
from prunebot.perception.categories import Category
from prunebot.perception.segmentation import CroppedMask, Instance, Segmentation

Polyline = NDArray[np.float64]  # shape (k, 2), (x, y) [px]


@dataclass(frozen=True)
class SceneSpec:
    """What to generate.

    Attributes:
        width, height: image size [px].
        n_instances: total instances (cordons + canes + nodes), at least n_cordons + 1.
        seed: random seed.
        n_cordons: 1 (one band) or 2 (two arms of a bilateral cordon).
        downward_fraction: share of cordon canes that hang downwards.
        child_fraction: share of canes that grow from another cane.

    """

    width: int = 1920
    height: int = 1080
    n_instances: int = 40
    seed: int = 0
    n_cordons: int = 1
    downward_fraction: float = 0.0
    child_fraction: float = 0.3


def generate_vine_scene(spec: SceneSpec) -> Segmentation:
    """Draw one scene as a segmentation (ids 0.. in drawing order, scores in [0.6, 1])."""
    if spec.n_cordons not in (1, 2) or spec.n_instances < spec.n_cordons + 1:
        raise InvalidInputError(
            f"need n_cordons in (1, 2) and n_instances > n_cordons, got {spec.n_cordons}, "
            f"{spec.n_instances}"
        )
    rng = np.random.default_rng(spec.seed)
    scale = spec.height / 1080.0
    instances: list[Instance] = []
    cordon_lines = _cordon_lines(spec, rng)
    cordon_thickness = max(3, round(40 * scale))
    for line in cordon_lines:
        instances.append(
            _polyline_instance(len(instances), Category.CORDON, line, cordon_thickness, rng)
        )
    rest = spec.n_instances - spec.n_cordons
    n_canes = max(1, round(rest * 0.25))
    n_nodes = rest - n_canes
    cane_lines: list[Polyline] = []
    cane_thickness = max(2, round(12 * scale))
    for index in range(n_canes):
        grow_from_cane = cane_lines and index > 0 and rng.random() < spec.child_fraction
        if grow_from_cane:
            parent = cane_lines[int(rng.integers(len(cane_lines)))]
            start = _point_along(parent, float(rng.uniform(0.3, 0.7)))
            line = _cane_line(start, spec, rng, downward=False, length_factor=0.5)
        else:
            cordon = cordon_lines[int(rng.integers(len(cordon_lines)))]
            start = _point_along(cordon, float(rng.uniform(0.05, 0.95)))
            downward = bool(rng.random() < spec.downward_fraction)
            line = _cane_line(start, spec, rng, downward=downward, length_factor=1.0)
        cane_lines.append(line)
        instances.append(
            _polyline_instance(len(instances), Category.CANE, line, cane_thickness, rng)
        )
    radius = max(2, round(cane_thickness * 0.8))
    for index in range(n_nodes):
        line = cane_lines[index % n_canes]
        rank, per_cane = index // n_canes, math.ceil(n_nodes / n_canes)
        fraction = (rank + 1) / (per_cane + 1) + float(rng.uniform(-0.03, 0.03))
        centre = _point_along(line, min(max(fraction, 0.05), 0.97))
        instances.append(_disc_instance(len(instances), centre, radius, rng))
    kept = [
        Instance(i.id, i.category, i.bbox_xywh, i.score, i.mask.clipped(spec.width, spec.height))
        for i in instances
    ]
    return Segmentation((spec.width, spec.height), tuple(k for k in kept if k.mask.area_px))


def _cordon_lines(spec: SceneSpec, rng: np.random.Generator) -> list[Polyline]:
    y_c = spec.height * float(rng.uniform(0.62, 0.75))
    xs = np.linspace(0.04 * spec.width, 0.96 * spec.width, 24)
    phase, amplitude = float(rng.uniform(0, 2 * math.pi)), 0.015 * spec.height
    ys = y_c + amplitude * np.sin(xs / spec.width * 5 * math.pi + phase)
    line = np.stack([xs, ys], axis=1)
    if spec.n_cordons == 1:
        return [line]
    half = len(xs) // 2
    return [line[: half + 1], line[half + 1 :]]


def _point_along(line: Polyline, fraction: float) -> tuple[float, float]:
    """Return the point at `fraction` of the polyline's length."""
    steps = np.hypot(*np.diff(line, axis=0).T)
    cumulative = np.concatenate([[0.0], np.cumsum(steps)])
    target = fraction * cumulative[-1]
    x = float(np.interp(target, cumulative, line[:, 0]))
    y = float(np.interp(target, cumulative, line[:, 1]))
    return x, y


def _cane_line(
    start: tuple[float, float],
    spec: SceneSpec,
    rng: np.random.Generator,
    *,
    downward: bool,
    length_factor: float,
) -> Polyline:
    heading = (math.pi / 2 if downward else -math.pi / 2) + float(rng.uniform(-0.45, 0.45))
    length = spec.height * float(rng.uniform(0.2, 0.45)) * length_factor
    segments = 8
    points = [start]
    for _ in range(segments):
        heading += float(rng.uniform(-0.12, 0.12))
        x, y = points[-1]
        step = length / segments
        points.append((x + step * math.cos(heading), y + step * math.sin(heading)))
    return np.asarray(points, dtype=np.float64)


def _polyline_instance(
    item_id: int, category: Category, line: Polyline, thickness: int, rng: np.random.Generator
) -> Instance:
    margin = thickness
    x0 = math.floor(line[:, 0].min()) - margin
    y0 = math.floor(line[:, 1].min()) - margin
    x1 = math.ceil(line[:, 0].max()) + margin + 1
    y1 = math.ceil(line[:, 1].max()) + margin + 1
    canvas = np.zeros((y1 - y0, x1 - x0), dtype=np.uint8)
    local = np.round(line - [x0, y0]).astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(canvas, [local], isClosed=False, color=1, thickness=thickness)
    mask = CroppedMask.from_full(canvas, x0=x0, y0=y0)
    return _instance(item_id, category, mask, rng)


def _disc_instance(
    item_id: int, centre: tuple[float, float], radius: int, rng: np.random.Generator
) -> Instance:
    x0, y0 = round(centre[0]) - radius, round(centre[1]) - radius
    canvas = np.zeros((2 * radius + 1, 2 * radius + 1), dtype=np.uint8)
    cv2.circle(canvas, (radius, radius), radius, color=1, thickness=-1)
    return _instance(item_id, Category.NODE, CroppedMask.from_full(canvas, x0=x0, y0=y0), rng)


def _instance(
    item_id: int, category: Category, mask: CroppedMask, rng: np.random.Generator
) -> Instance:
    bbox = (float(mask.x0), float(mask.y0), float(mask.width), float(mask.height))
    return Instance(item_id, category, bbox, round(float(rng.uniform(0.6, 1.0)), 3), mask)

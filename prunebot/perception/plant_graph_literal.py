"""The paper's plant graph, step by step on full-frame masks: the reference implementation.

Slow on purpose (every mask is a full image, every dilation runs on the whole frame); it serves
as the oracle in tests and as the baseline in benchmarks/plant_graph.py. The pipeline uses
`plant_graph.build_plant_graph`, which must return the same graph.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from prunebot.perception.instance_checks import PreparedInstances, prepare_instances
from prunebot.perception.mask_geometry import measure_mask
from prunebot.perception.plant_graph import (
    ConnectionAttempt,
    EdgeKind,
    GraphConnections,
    Outcome,
    PlantGraph,
    assemble_graph,
    bottom_slot_accepts,
    with_depth_steps,
)
from prunebot.perception.pruning_points import XY, PruningPoint, find_pruning_points
from prunebot.perception.segmentation import BoolArray, CroppedMask, Instance, Segmentation
from prunebot.perception.settings import ConnectionSettings, PerceptionSettings


def build_plant_graph_literal(
    segmentation: Segmentation,
    settings: PerceptionSettings | None = None,
    *,
    depth_m: NDArray[np.floating] | None = None,
) -> PlantGraph:
    """Build the plant graph following the paper literally (full-frame masks).

    With `depth_m`, the depth steps run as in the fast implementation.
    """
    settings = settings or PerceptionSettings()
    prepared = prepare_instances(segmentation, settings)
    found = find_connections_literal(prepared, settings.connections)
    return assemble_graph(prepared, with_depth_steps(found, prepared, depth_m, settings))


def find_connections_literal(
    prepared: PreparedInstances, params: ConnectionSettings
) -> GraphConnections:
    """Find connections and shape measures on full-frame masks."""
    width, height = prepared.image_size_wh
    full = {inst.id: inst.mask.to_full(width, height) for inst in prepared.all}

    # Cordon -> canes: A = cordons, B = canes.
    cordon_labels = label_image([full[c.id] for c in prepared.cordons], width, height)
    attempts: dict[int, ConnectionAttempt] = {}
    cane_pass: dict[int, EdgeKind] = {}
    for cane in prepared.canes:
        attempts[cane.id] = algorithm_1(full[cane.id], cordon_labels, prepared.cordons, params)
        if attempts[cane.id].connected:
            cane_pass[cane.id] = EdgeKind.CORDON_CANE

    # Cane -> cane: A = canes connected so far, B = the others; repeat until nothing connects.
    while True:
        group_a = [c for c in prepared.canes if attempts[c.id].connected]
        group_b = [c for c in prepared.canes if not attempts[c.id].connected]
        if not group_a or not group_b:
            break
        cane_labels = label_image([full[c.id] for c in group_a], width, height)
        new_connection = False
        for cane in group_b:
            attempt = algorithm_1(full[cane.id], cane_labels, group_a, params)
            attempts[cane.id] = attempts[cane.id].merged(attempt)
            if attempt.connected:
                cane_pass[cane.id] = EdgeKind.CANE_CANE
                new_connection = True
        if not new_connection:
            break

    # Cane -> nodes: the cane with the largest overlap with the node's box.
    node_parents: dict[int, int | None] = {}
    for node in prepared.nodes:
        x0, y0, x1, y1 = node.bbox_pixels(width, height)
        best_id, best_overlap = None, 0
        for cane in prepared.canes:
            overlap = int(full[cane.id][y0:y1, x0:x1].sum())
            if overlap > best_overlap:
                best_id, best_overlap = cane.id, overlap
        node_parents[node.id] = best_id

    geometry = {item_id: measure_mask(mask) for item_id, mask in full.items()}
    return GraphConnections(attempts, cane_pass, node_parents, geometry)


def label_image(masks: list[BoolArray], width: int, height: int) -> NDArray[np.int32]:
    """Paint a group as a label image: mask_i * (i + 1), 0 = background.

    Masks are painted one after the other, so where two overlap the later one's label stays
    (a sum would invent labels that belong to no item).
    """
    labels = np.zeros((height, width), dtype=np.int32)
    for i, mask in enumerate(masks):
        labels[mask] = i + 1
    return labels


def algorithm_1(
    mask_b: BoolArray,
    labels_a: NDArray[np.int32],
    group_a: list[Instance] | tuple[Instance, ...],
    params: ConnectionSettings,
) -> ConnectionAttempt:
    """Algorithm 1 of the paper for one mask of group B against group A's label image.

    Up to `max_iter` tries; every try but the first dilates the mask once more. When group A
    labels lie under the mask, "the lowest correspondence" is taken: the A item whose overlap
    with the mask reaches lowest in the image (largest y), since canes grow upwards from their
    parent (ties: the smaller label, i.e. the smaller id). Its intersection with the mask must
    lie in the bottom of `n` slots of the mask's vertical extent for the connection to count.
    """
    rows = np.nonzero(mask_b.any(axis=1))[0]
    y_min, y_max = int(rows[0]), int(rows[-1])
    height_b = y_max - y_min + 1
    kernel = np.ones((params.dilation_px, params.dilation_px), dtype=np.uint8)
    mask = mask_b.astype(np.uint8)
    touched = False
    for iteration in range(params.max_iter):
        if iteration > 0:
            mask = np.asarray(cv2.dilate(mask, kernel), dtype=np.uint8)
        under = labels_a[mask > 0]
        found = sorted({int(v) for v in np.unique(under) if v > 0})
        if not found:
            continue
        touched = True
        lowest_label, lowest_y = found[0], -1
        for label in found:
            overlap_rows = np.nonzero(((mask > 0) & (labels_a == label)).any(axis=1))[0]
            if int(overlap_rows[-1]) > lowest_y:
                lowest_label, lowest_y = label, int(overlap_rows[-1])
        intersection = (mask > 0) & (labels_a == lowest_label)
        ys, xs = np.nonzero(intersection)
        count = int(ys.size)
        if bottom_slot_accepts(int(ys.sum()), count, y_min, height_b, params.n):
            return ConnectionAttempt(
                Outcome.CONNECTED,
                parent_id=group_a[lowest_label - 1].id,
                attach_xy=(int(xs.sum()) / count, int(ys.sum()) / count),
                iteration=iteration,
            )
    return ConnectionAttempt(Outcome.CONTACT_NOT_AT_BOTTOM if touched else Outcome.NO_CONTACT)


def find_pruning_points_literal(graph: PlantGraph) -> tuple[PruningPoint, ...]:
    """Find the potential pruning points, applying the midpoint rule on full-frame masks."""
    width, height = graph.image_size_wh

    def project(mask: CroppedMask, xy: XY) -> tuple[XY, bool]:
        return nearest_in_full_mask(mask.to_full(width, height), xy)

    return find_pruning_points(graph, project=project)


def nearest_in_full_mask(mask: BoolArray, xy: XY) -> tuple[XY, bool]:
    """Keep `xy` if its pixel is in the full-frame mask, else return the nearest mask pixel.

    Every pixel of the mask is measured (Euclidean distance to pixel centres); ties go to the
    first pixel in raster order.
    """
    col, row = math.floor(xy[0] + 0.5), math.floor(xy[1] + 0.5)
    height, width = mask.shape
    if 0 <= row < height and 0 <= col < width and mask[row, col]:
        return xy, False
    best, best_d2 = (0.0, 0.0), math.inf
    ys, xs = np.nonzero(mask)
    d2 = (xs.astype(np.float64) - xy[0]) ** 2 + (ys.astype(np.float64) - xy[1]) ** 2
    for x, y, d in zip(xs.tolist(), ys.tolist(), d2.tolist(), strict=True):
        if d < best_d2:
            best, best_d2 = (float(x), float(y)), d
    return best, True

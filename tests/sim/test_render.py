"""Rendered masks, depth and ground truth against the geometry, through the CameraModel."""

from __future__ import annotations

import cv2
import numpy as np
import pybullet as p

from prunebot.perception.categories import Category
from prunebot.sim.generate import SimCapture, segmentation_from_labels
from prunebot.sim.meshes import TriMesh
from prunebot.sim.vine_model import arc_lengths


def _silhouette(capture: SimCapture, mesh: TriMesh) -> np.ndarray:
    """Pixels covered by the mesh's triangles projected through the CameraModel."""
    camera = capture.camera
    p_base = mesh.vertices @ capture.T_base_row[:3, :3].T + capture.T_base_row[:3, 3]
    pixels, depths = camera.project(p_base)
    canvas = np.zeros((camera.height, camera.width), np.uint8)
    front = np.all(depths[mesh.faces] > 0, axis=1)
    scale = 16  # sub-pixel precision for fillPoly: pixel centres at integers
    triangles = np.round(pixels[mesh.faces[front]] * scale).astype(np.int32)
    cv2.fillPoly(canvas, list(triangles), 1, lineType=cv2.LINE_8, shift=4)
    return canvas.astype(bool)


def _cast(capture: SimCapture, xy: np.ndarray) -> list[tuple[object, ...]]:
    """PyBullet ray hits through the pixel centres `xy`, shape (n, 2)."""
    assert capture.world is not None
    if len(xy) == 0:
        return []
    camera = capture.camera
    origin = camera.T_base_camera[:3, 3]
    far = camera.camera_to_base(camera.back_project_camera(xy, np.full(len(xy), 5.0)))
    return list(
        p.rayTestBatch(
            [origin.tolist()] * len(xy), far.tolist(), physicsClientId=capture.world.client
        )
    )


def test_every_visible_mask_lies_where_its_mesh_projects(capture: SimCapture) -> None:
    assert capture.world is not None
    meshes = capture.world.meshes.instances
    labels = capture.render.instance_ids
    kernel = np.ones((3, 3), np.uint8)
    checked = 0
    for inst in capture.segmentation.instances:
        _category, mesh = meshes[inst.id]
        silhouette = _silhouette(capture, mesh)
        mask = inst.mask.to_full(*capture.segmentation.image_size_wh)
        grown = cv2.dilate(silhouette.astype(np.uint8), kernel).astype(bool)
        # TinyRenderer and fillPoly round grazing triangles differently: allow a stray pixel
        # beyond the 1-pixel margin (0.1 % of the mask at most).
        outside = np.count_nonzero(mask & ~grown)
        assert outside <= max(1, 0.001 * np.count_nonzero(mask)), (inst.id, outside)
        core = cv2.erode(silhouette.astype(np.uint8), kernel).astype(bool)
        # Inside its silhouette an organ is seen unless something is in front of it: where the
        # label image says "not the vine", a ray must hit the trellis (a wire, a post) first.
        # TinyRenderer leaves the odd one-pixel crack between triangles: allow 1 % of them.
        rows, cols = np.nonzero(core & (labels == 0))
        hits = _cast(capture, np.stack((cols, rows), axis=1).astype(float))
        cracks = sum(hit[0] not in capture.world.bodies.background for hit in hits)
        assert cracks <= max(2, 0.01 * np.count_nonzero(core)), (inst.id, cracks)
        checked += 1
    assert checked >= 20


def test_instances_are_the_visible_organs(capture: SimCapture) -> None:
    ids = {i.id for i in capture.segmentation.instances}
    categories = {i.category for i in capture.segmentation.instances}
    assert categories == {Category.CORDON, Category.CANE, Category.NODE}
    assert ids <= set(capture.vine.instance_ids())
    assert len(ids) < len(capture.vine.instance_ids())  # some organs are hidden or off-image


def test_depth_equals_the_distance_to_the_mesh(capture: SimCapture) -> None:
    assert capture.world is not None
    camera = capture.camera
    labels = capture.render.instance_ids
    depth = capture.render.depth_m
    interior = cv2.erode((labels > 0).astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    rows, cols = np.nonzero(interior)
    pick = np.random.default_rng(0).choice(rows.size, size=min(300, rows.size), replace=False)
    xy = np.stack((cols[pick], rows[pick]), axis=1).astype(float)
    hits = _cast(capture, xy)
    compared = 0
    for (x, y), hit in zip(xy.astype(int), hits, strict=True):
        if hit[0] < 0 or hit[0] not in capture.world.bodies.instance_of_body:
            continue
        z_ray = float(camera.to_camera(np.asarray(hit[3]))[0, 2])
        assert abs(depth[y, x] - z_ray) < 1e-3, (x, y, depth[y, x], z_ray)
        compared += 1
    assert compared >= 100


def test_true_cuts_lie_on_the_cane_between_node_2_and_node_3(capture: SimCapture) -> None:
    vine = capture.vine
    truth = capture.truth
    assert truth.cuts and truth.nodes_to_keep == 2
    cut_canes = {c.cane_id for c in truth.cuts}
    for cane in vine.canes:
        nodes = vine.nodes_of(cane.id)
        laterals_above = [k for k in vine.children_of(cane.id) if len(nodes) > 2]
        expected = len(nodes) >= 3 or (len(nodes) == 2 and laterals_above)
        assert (cane.id in cut_canes) == bool(expected), cane.id
    for cut in truth.cuts:
        cane = vine.cane(cut.cane_id)
        nodes = vine.nodes_of(cane.id)
        assert cut.below_id == nodes[1].id
        upper = nodes[2].s_m if len(nodes) > 2 else np.inf
        assert nodes[1].s_m < cut.s_m <= upper
        # On the centreline: the nearest polyline sample is within one step of the point.
        lengths = arc_lengths(cane.tube.points)
        k = int(np.searchsorted(lengths, cut.s_m))
        segment = cane.tube.points[max(k - 1, 0) : k + 1]
        a, b = segment[0], segment[-1]
        t = np.clip(np.dot(cut.p_row - a, b - a) / max(np.dot(b - a, b - a), 1e-18), 0, 1)
        assert np.linalg.norm(a + t * (b - a) - cut.p_row) < 1e-6
        assert (
            np.linalg.norm(cut.tangent_base) == np.float64(1.0)
            or abs(np.linalg.norm(cut.tangent_base) - 1) < 1e-9
        )
        p_base = capture.T_base_row[:3, :3] @ cut.p_row + capture.T_base_row[:3, 3]
        assert np.allclose(p_base, cut.p_base)
        pixel, _ = capture.camera.project(cut.p_base)
        assert np.allclose(pixel[0], cut.xy)


def test_points_between_canes_are_free_and_inside_a_cane_collide(capture: SimCapture) -> None:
    world = capture.world
    assert world is not None
    T = capture.T_base_row
    canes = [c for c in capture.vine.canes if c.tube.length_m > 0.3]
    a, b = canes[0], canes[1]
    s = 0.2
    # Inside the cane: halfway between the centreline and the surface, probe 0.6 radius.
    centre = a.tube.point_at(s)
    radius = a.tube.radius_at(s)
    side = np.cross(a.tube.tangent_at(s), [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    inside = T[:3, :3] @ (centre + 0.5 * radius * side) + T[:3, 3]
    assert a.id in world.collides(inside, radius_m=0.6 * radius)
    # Between two canes: of the midpoints between samples of a and b 4-12 cm apart, the one
    # farthest from every organ surface (centreline distance minus radius).
    surfaces = [c.tube for c in capture.vine.canes] + [c.tube for c in capture.vine.cordons]
    surfaces += [spur for c in capture.vine.cordons for spur in c.spurs]
    pa, pb = a.tube.points[::5], b.tube.points[::5]
    d = np.linalg.norm(pa[:, None, :] - pb[None, :, :], axis=2)
    candidates = ((pa[:, None, :] + pb[None, :, :]) / 2.0)[(d > 0.04) & (d < 0.12)]
    assert len(candidates), "the two canes never come within 12 cm"
    clearance = np.full(len(candidates), np.inf)
    for tube in surfaces:
        gap = np.linalg.norm(candidates[:, None, :] - tube.points[None], axis=2) - tube.radii
        clearance = np.minimum(clearance, gap.min(axis=1))
    for node in capture.vine.nodes:
        gap = np.linalg.norm(candidates - node.position, axis=1) - 2 * node.radius_m
        clearance = np.minimum(clearance, gap)
    best = int(np.argmax(clearance))
    assert clearance[best] > 0.01
    p_base = T[:3, :3] @ candidates[best] + T[:3, 3]
    assert world.collides(p_base, radius_m=clearance[best] / 2.0) == []
    # The same probe grown past the clearance touches the vine.
    assert world.collides(p_base, radius_m=clearance[best] * 1.2 + 0.002) != []


def test_a_view_that_sees_no_vine_has_no_instances(capture: SimCapture) -> None:
    labels = np.zeros((6, 8), dtype=np.int64)
    segmentation = segmentation_from_labels(labels, capture.vine, min_area_px=1)
    assert segmentation.instances == () and segmentation.image_size_wh == (8, 6)

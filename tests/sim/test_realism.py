from __future__ import annotations

import json

import numpy as np
import pytest

from prunebot.errors import InvalidInputError
from prunebot.perception.categories import Category
from prunebot.perception.coco import segmentation_to_coco_dataset
from prunebot.sim.degrade import degrade
from prunebot.sim.depth_noise import add_depth_noise, depth_sigma_m, to_millimetre_png
from prunebot.sim.generate import SimCapture
from prunebot.sim.vine_settings import DegradeSettings, DepthNoiseSettings


def _coco(seg: object) -> str:
    return json.dumps(segmentation_to_coco_dataset(seg))  # type: ignore[arg-type]


def test_degrader_at_zero_strength_is_the_identity(capture: SimCapture) -> None:
    out = degrade(capture.segmentation, DegradeSettings(), seed=1)
    assert out is capture.segmentation
    assert _coco(out) == _coco(capture.segmentation)


STRONG = DegradeSettings(
    miss_probability={"cordon": 0.0, "cane": 0.2, "node": 0.3},
    boundary_px=1.0,
    split_occluded_probability=1.0,
    merge_probability=0.5,
    false_positives_per_image=4.0,
    score_noise=0.2,
)


def test_degrader_is_seeded_and_changes_the_output(capture: SimCapture) -> None:
    a = degrade(capture.segmentation, STRONG, seed=3)
    b = degrade(capture.segmentation, STRONG, seed=3)
    c = degrade(capture.segmentation, STRONG, seed=4)
    assert _coco(a) == _coco(b) != _coco(c)
    assert _coco(a) != _coco(capture.segmentation)
    scores = [i.score for i in a.instances]
    assert min(scores) < 1.0 and all(0 < s <= 1 for s in scores)


def test_missing_every_node(capture: SimCapture) -> None:
    settings = DegradeSettings(miss_probability={"node": 1.0})
    out = degrade(capture.segmentation, settings, seed=0)
    assert not out.of_category(Category.NODE)
    assert len(out.of_category(Category.CANE)) == len(
        capture.segmentation.of_category(Category.CANE)
    )


def test_split_makes_pieces_of_occluded_canes(capture: SimCapture) -> None:
    out = degrade(capture.segmentation, DegradeSettings(split_occluded_probability=1.0), seed=0)
    assert len(out.of_category(Category.CANE)) >= len(
        capture.segmentation.of_category(Category.CANE)
    )
    for inst in out.of_category(Category.CANE):
        assert inst.mask.area_px > 0


def test_unknown_class_in_miss_probability() -> None:
    settings = DegradeSettings(miss_probability={"trunk": 0.5})
    with pytest.raises(InvalidInputError, match="trunk"):
        degrade(_empty(), settings, seed=0)


def _empty():  # type: ignore[no-untyped-def]
    from prunebot.perception.segmentation import Segmentation

    return Segmentation((10, 10))


def test_depth_noise_off_is_exact(capture: SimCapture) -> None:
    out = add_depth_noise(capture.render.depth_m, DepthNoiseSettings(), seed=0)
    assert np.array_equal(out, capture.render.depth_m)


def test_depth_noise_grows_with_distance() -> None:
    settings = DepthNoiseSettings(subpixel_px=0.08)
    near = add_depth_noise(np.full((200, 200), 0.5), settings, seed=0)
    far = add_depth_noise(np.full((200, 200), 2.0), settings, seed=0)
    assert np.std(near) == pytest.approx(float(depth_sigma_m(np.array(0.5), settings)), rel=0.05)
    assert np.std(far) == pytest.approx(16 * np.std(near), rel=0.1)


def test_depth_holes_on_thin_structures_and_edges() -> None:
    depth = np.full((60, 60), 3.0)
    depth[:, 30:32] = 0.6  # a 2 px cane in front of a wall
    depth[10:50, 5:20] = 1.0  # a broad board
    thin = add_depth_noise(
        depth, DepthNoiseSettings(thin_hole_width_px=4, thin_hole_probability=1.0), seed=0
    )
    assert np.all(thin[:, 30:32] == 0) and np.all(thin[15:45, 8:17] == 1.0)
    edges = add_depth_noise(depth, DepthNoiseSettings(edge_hole_jump_m=0.5), seed=0)
    assert edges[30, 4] == 0 and edges[30, 12] == 1.0


def test_millimetre_png() -> None:
    png = to_millimetre_png(np.array([[0.0, 0.5004, 1.2346]]))
    assert png.dtype == np.uint16 and png.tolist() == [[0, 500, 1235]]

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from prunebot.errors import PrunebotError, SegmentationError
from prunebot.perception.segmentation import CroppedMask, Instance, Segmentation
from prunebot.perception.synthetic import SceneSpec, generate_vine_scene

from .builders import rect


@given(
    arrays(np.bool_, st.tuples(st.integers(1, 30), st.integers(1, 30))),
    st.integers(-5, 5),
    st.integers(-5, 5),
)
def test_crop_roundtrip_and_rle(full, dx, dy):
    mask = CroppedMask.from_full(full)
    assert mask.area_px == int(full.sum())
    back = mask.to_full(full.shape[1], full.shape[0])
    assert np.array_equal(back, full)
    rle = mask.to_rle(full.shape[1], full.shape[0])
    assert np.array_equal(CroppedMask.from_rle(rle).to_full(full.shape[1], full.shape[0]), full)
    shifted = CroppedMask(mask.x0 + dx, mask.y0 + dy, mask.array)
    clipped = shifted.clipped(full.shape[1], full.shape[0])
    assert clipped.area_px <= mask.area_px
    if clipped.area_px:
        assert clipped.x0 >= 0 and clipped.y0 >= 0
        assert clipped.x1 <= full.shape[1] and clipped.y1 <= full.shape[0]


def test_4k_scene_with_80_instances_is_small():
    seg = generate_vine_scene(SceneSpec(width=3840, height=2160, n_instances=80, seed=7))
    assert len(seg.instances) == 80
    assert seg.mask_nbytes < 50 * 2**20  # far below one full-frame array per instance (660 MB)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"bbox_xywh": (0.0, math.nan, 1.0, 1.0)}, "instance 3: bbox"),
        ({"bbox_xywh": (0.0, 0.0, -1.0, 1.0)}, "instance 3: bbox"),
        ({"bbox_xywh": (0.0, 0.0, 1.0)}, "instance 3: bbox"),
        ({"score": 1.5}, "instance 3: score"),
        ({"score": "high"}, "instance 3: score"),
        ({"bbox_xywh": ("a", 0, 1, 1)}, "instance 3: bbox"),
        ({"category": "trunk"}, "instance 3: category 'trunk'"),
        ({"id": -1}, "non-negative"),
    ],
)
def test_instance_validation_names_the_field(kwargs, fragment):
    fields = {
        "id": 3,
        "category": "cane",
        "bbox_xywh": (0.0, 0.0, 1.0, 1.0),
        "score": 0.9,
        "mask": rect(0, 0, 1, 1),
    }
    fields.update(kwargs)
    with pytest.raises(SegmentationError, match=fragment.replace("(", r"\(")):
        Instance(**fields)


def test_segmentation_rejects_duplicate_ids_and_bad_sizes():
    a = Instance(1, "cane", (0, 0, 1, 1), 1.0, rect(0, 0, 1, 1))
    with pytest.raises(SegmentationError, match=r"repeated: \[1\]"):
        Segmentation((10, 10), (a, a))
    with pytest.raises(SegmentationError, match="positive"):
        Segmentation((0, 10), ())
    with pytest.raises(PrunebotError):
        CroppedMask(0, 0, np.zeros(3, dtype=bool))

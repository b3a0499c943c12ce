import json
import math

import pytest

from prunebot.datasets.three_d2cut_reader import read_three_d2cut, skeleton_from_three_d2cut
from prunebot.errors import (
    AnnotationFormatError,
    AssetNotFoundError,
    ConfigError,
    CoordinateOutOfImageError,
    CyclicParentLinkError,
    ParentLinkError,
    PrunebotError,
)

from .helpers import SMALL_VINE, features, small_document

SIZE = (400, 300)


def read(doc):
    return skeleton_from_three_d2cut(doc, image_size_wh=SIZE, source="doc.json")


def test_reads_points_labels_and_branches():
    skeleton = read_three_d2cut(SMALL_VINE, image_size_wh=SIZE)
    assert len(skeleton.points) == 17
    assert skeleton.points[9].xy == (110.0, 120.0) and skeleton.points[9].kind == "pruningCut"
    assert skeleton.image_file_name == "small_vine.png"
    assert skeleton.label_counts() == {
        "root": 1,
        "mainTrunk": 1,
        "courson": 1,
        "cane": 1,
        "shoot": 3,
        "lateralShoot": 1,
        "oldWood": 1,
    }
    by_label = {(b.label, b.point_ids): b for b in skeleton.branches}
    cane = by_label[("cane", (7, 8, 9))]
    assert cane.attach_point_id == 2 and cane.polyline_ids == (2, 7, 8, 9)
    shoot = by_label[("shoot", (12, 13))]
    assert shoot.parent_branch_id == cane.id and skeleton.polyline(shoot)[0] == (110.0, 120.0)
    assert skeleton.children(8) == (9, 10)


def test_same_label_fork_continues_into_the_longest_run():
    doc = small_document()
    # A second cane child at point 8, shorter than the main run (8 -> 9).
    features(doc).append(
        dict(features(doc)[9], FeatureID=17, ParentID=7, FeatureCoordinates=[170, 140])
    )
    skeleton = read(doc)
    canes = [b for b in skeleton.branches if b.label == "cane"]
    assert [c.point_ids for c in canes] == [(7, 8, 9), (17,)]
    assert canes[1].attach_point_id == 7 and canes[1].parent_branch_id == canes[0].id


def test_float_coordinates_are_accepted():
    doc = small_document()
    features(doc)[3]["FeatureCoordinates"] = [215.5, 172.0]
    assert read(doc).points[3].xy == (215.5, 172.0)


def test_missing_file_and_bad_json(tmp_path):
    with pytest.raises(AssetNotFoundError):
        read_three_d2cut(tmp_path / "none.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json", encoding="utf-8")
    with pytest.raises(AnnotationFormatError, match="not valid JSON"):
        read_three_d2cut(bad)


def _set(doc, index, key, value):
    features(doc)[index][key] = value
    return doc


def _drop(doc, index, key):
    del features(doc)[index][key]
    return doc


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda d: [d], "expected a JSON object"),
        (lambda d: {"Title": "x"}, "'VineImage' must be"),
        (lambda d: {"VineImage": [{"VineFeature": {}}]}, "VineFeature must be a list"),
        (lambda d: {"VineImage": [{"VineFeature": [[]]}]}, "holds no features"),
        (lambda d: {"VineImage": [{"VineFeature": [[7]]}]}, "expected an object"),
        (lambda d: _drop(d, 3, "BranchLabel"), "missing field 'BranchLabel'"),
        (lambda d: _set(d, 3, "FeatureID", "3"), "FeatureID must be"),
        (lambda d: _set(d, 3, "FeatureID", True), "FeatureID must be"),
        (lambda d: _set(d, 3, "FeatureID", 4), "FeatureID 4 is repeated"),
        (lambda d: _set(d, 3, "ParentID", 2.0), "ParentID must be"),
        (lambda d: _set(d, 3, "FeatureType", "bud"), "FeatureType 'bud' is not one of"),
        (lambda d: _set(d, 3, "BranchLabel", "cordon"), "BranchLabel 'cordon' is not one of"),
        (lambda d: _set(d, 3, "FeatureCoordinates", [1, 2, 3]), "FeatureCoordinates must be"),
        (lambda d: _set(d, 3, "FeatureCoordinates", ["1", 2]), "FeatureCoordinates must be"),
        (lambda d: _set(d, 3, "FeatureCoordinates", [math.nan, 2]), "FeatureCoordinates"),
    ],
)
def test_malformed_files_name_the_problem(mutate, match):
    with pytest.raises(AnnotationFormatError, match=match) as caught:
        read(mutate(small_document()))
    assert isinstance(caught.value, ConfigError | PrunebotError)


def test_broken_parent_links():
    with pytest.raises(ParentLinkError, match="ParentID 99 names no feature"):
        read(_set(small_document(), 5, "ParentID", 99))
    with pytest.raises(ParentLinkError, match="several features have ParentID null"):
        read(_set(small_document(), 5, "ParentID", None))


def test_cyclic_parent_links():
    with pytest.raises(CyclicParentLinkError, match="its own parent"):
        read(_set(small_document(), 5, "ParentID", 5))
    doc = _set(small_document(), 5, "ParentID", 6)  # 5 -> 6 -> 5
    with pytest.raises(CyclicParentLinkError, match="form a cycle"):
        read(doc)
    doc = _set(small_document(), 0, "ParentID", 16)  # no root at all: 0 -> 16 -> 1 -> 0
    with pytest.raises(CyclicParentLinkError):
        read(doc)


@pytest.mark.parametrize("xy", [[400, 10], [-1, 10], [10, 300], [10, -0.5]])
def test_coordinates_outside_the_image(xy):
    with pytest.raises(CoordinateOutOfImageError, match="outside the 400x300 image"):
        read(_set(small_document(), 6, "FeatureCoordinates", xy))


def test_the_last_pixel_is_inside():
    doc = _set(small_document(), 11, "FeatureCoordinates", [399, 0])
    assert read(doc).points[11].xy == (399.0, 0.0)


def test_real_file_round_trips_its_counts(tmp_path):
    doc = small_document()
    path = tmp_path / "x_annotation.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    assert len(read_three_d2cut(path, image_size_wh=SIZE).branches) == 9

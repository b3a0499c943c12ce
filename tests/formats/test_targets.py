import warnings
from pathlib import Path

import numpy as np
import pytest

from prunebot.errors import AssetNotFoundError, TargetFileError
from prunebot.formats.targets import load_targets, save_targets, targets_from_data
from prunebot.sim.capsule_vine import synthetic_vine


def test_targets_round_trip(tmp_path: Path) -> None:
    targets = synthetic_vine(n_cuts=3, seed=0, n_dominated=1).targets
    path = tmp_path / "targets.json"
    save_targets(targets, path)
    loaded = load_targets(path)
    assert [t.id for t in loaded] == [t.id for t in targets]
    for a, b in zip(loaded, targets, strict=True):
        assert np.allclose(a.T_base_cut.homogeneous, b.T_base_cut.homogeneous)
        assert a.ancestor_ids == b.ancestor_ids
        assert a.branch_positions == b.branch_positions


def test_vector_form_builds_the_cut_pose() -> None:
    (target,) = targets_from_data(
        [
            {
                "id": "a",
                "cane_id": "c",
                "position": [0.5, 0, 0.4],
                "approach": [1, 0, 0],
                "cane_tangent": [0, 0, 1],
                "pixel": [10, 20],
            }
        ]
    )
    assert np.allclose(target.approach_base, [1, 0, 0])
    assert target.pixel == (10.0, 20.0)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"targets": 3}, "expected a list"),
        ([{"id": "a", "cane_id": "c"}], "missing pose"),
        ([{"id": "a", "cane_id": "c", "T_base_cut": [[1, 0], [0, 1]]}], "4x4"),
        ([{"id": "a", "cane_id": "c", "T_base_cut": (2 * np.eye(4)).tolist()}], "rigid"),
        (
            [{"id": "a", "cane_id": "c", "T_base_cut": np.eye(4).tolist(), "colour": 1}],
            "unknown key",
        ),
        ([{"id": "a", "cane_id": "c", "T_base_cut": np.eye(4).tolist()}] * 2, "appears twice"),
        (
            [
                {
                    "id": "a",
                    "cane_id": "c",
                    "position": [0, 0, 0],
                    "approach": [1, 0, 0],
                    "cane_tangent": [1, 0, 0],
                }
            ],
            "within 5 deg",
        ),
    ],
)
def test_bad_targets_name_the_problem(data: object, message: str) -> None:
    with pytest.raises(TargetFileError, match=message):
        targets_from_data(data)


def test_bad_files(tmp_path: Path) -> None:
    with pytest.raises(AssetNotFoundError):
        load_targets(tmp_path / "missing.json")
    broken = tmp_path / "broken.json"
    broken.write_text("[{")
    with pytest.raises(TargetFileError, match="not valid JSON"):
        load_targets(broken)


def test_a_pose_may_come_with_the_measured_cane_tangent() -> None:
    pose = np.eye(4).tolist()
    record = {"id": "a", "cane_id": "c", "T_base_cut": pose, "cane_tangent": [0, 2, 1]}
    (target,) = targets_from_data([record])
    assert np.allclose(target.cane_axis_base, np.array([0, 2, 1]) / np.sqrt(5))
    (again,) = targets_from_data([target.to_dict()])
    assert np.allclose(again.cane_axis_base, target.cane_axis_base)
    (plain,) = targets_from_data([{"id": "b", "cane_id": "c", "T_base_cut": np.eye(4).tolist()}])
    assert plain.cane_tangent_base is None and np.allclose(plain.cane_axis_base, [0, 1, 0])
    with pytest.raises(TargetFileError, match="cane_tangent"):
        targets_from_data([{**record, "cane_tangent": [0, 0, 0]}])


def _record(**fields: object) -> dict[str, object]:
    record: dict[str, object] = {
        "id": "a",
        "cane_id": "c",
        "position": [0.5, 0.0, 0.4],
        "approach": [1.0, 0.0, 0.0],
        "cane_tangent": [0.0, 0.0, 1.0],
    }
    record.update(fields)
    return record


@pytest.mark.parametrize(
    ("field", "value", "where"),
    [
        ("position_on_cane", float("nan"), "position_on_cane"),
        ("branch_positions", {"c0": float("inf")}, "branch_positions.c0"),
        ("pixel", [float("nan"), 3.0], "pixel.0"),
        ("position", [float("inf"), 0.0, 0.4], "position.0"),
    ],
)
def test_nan_and_infinity_are_refused_naming_the_field(field, value, where) -> None:
    with pytest.raises(TargetFileError, match=rf"t\[0\]: {where}: Input should be a finite number"):
        targets_from_data([_record(**{field: value})], source="t")


def test_a_target_far_from_the_base_is_refused() -> None:
    with pytest.raises(TargetFileError, match=r"t\[1\] \(id 'b'\): the cut point lies 1e\+06 m"):
        targets_from_data([_record(), _record(id="b", position=[1e6, 0.0, 0.4])], source="t")
    far = [[0.5, 0.0, 0.4], [0.5, 0.0, 1e6]]
    region = {"centre_line": far, "interval_m": [0.0, 0.05], "nominal_m": 0.02, "radius_m": 0.004}
    with pytest.raises(TargetFileError, match=r"region.centre_line lies 1e\+06 m .* limit of 20 m"):
        targets_from_data([_record(region=region)], source="t")
    (near,) = targets_from_data([_record(position=[19.0, -19.0, 0.4])], source="t")
    assert near.p_base_cut[0] == 19.0


def test_a_pose_with_a_huge_entry_is_refused_without_a_warning() -> None:
    pose = np.eye(4)
    pose[1, 2] = -1e308
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(TargetFileError, match="rigid"):
            targets_from_data([{"id": "a", "cane_id": "c", "T_base_cut": pose.tolist()}])

import hashlib
import json
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from prunebot.errors import PlanFolderError
from prunebot.formats.plan_folder import PLAN_SCHEMA, load_plan, plan_robot_name
from prunebot.planning.cut_plan import CutPlan
from prunebot.planning.exports import write_exports


@pytest.fixture
def plan_dir(small_plan: CutPlan, tmp_path: Path) -> Path:
    write_exports(small_plan, tmp_path, ["json", "npz"])
    return tmp_path


def test_plan_folder_round_trip(small_plan: CutPlan, plan_dir: Path) -> None:
    assert json.loads((plan_dir / "plan.json").read_text())["schema"] == PLAN_SCHEMA
    loaded = load_plan(plan_dir)
    trajectory = small_plan.trajectory
    assert loaded.robot_name == small_plan.robot_name == plan_robot_name(plan_dir)
    assert loaded.joint_names == trajectory.joint_names
    assert np.allclose(loaded.q, trajectory.q) and loaded.rate_hz == trajectory.rate_hz
    assert loaded.segments == trajectory.segments and loaded.events == trajectory.events
    assert [c.id for c in loaded.cuts] == [c.target.id for c in small_plan.cuts]


def test_the_csv_trajectory_is_read_when_there_is_no_npz(
    small_plan: CutPlan, plan_dir: Path
) -> None:
    (plan_dir / "trajectory.npz").unlink()
    write_exports(small_plan, plan_dir, ["json", "csv"])
    assert np.allclose(load_plan(plan_dir).qd, small_plan.trajectory.qd, atol=1e-6)


def test_a_plan_without_schema_is_the_current_version_another_tag_is_refused(
    plan_dir: Path,
) -> None:
    data = json.loads((plan_dir / "plan.json").read_text())
    del data["schema"]
    (plan_dir / "plan.json").write_text(json.dumps(data))
    assert load_plan(plan_dir).robot_name == data["robot"]
    data["schema"] = "prunebot.plan/2"
    (plan_dir / "plan.json").write_text(json.dumps(data))
    with pytest.raises(PlanFolderError, match="unknown plan schema 'prunebot.plan/2'"):
        load_plan(plan_dir)
    with pytest.raises(PlanFolderError, match="unknown plan schema"):
        plan_robot_name(plan_dir)


def test_malformed_plans_are_plan_folder_errors(plan_dir: Path) -> None:
    data = json.loads((plan_dir / "plan.json").read_text())
    data["segments"][0]["kind"] = "dance"
    (plan_dir / "plan.json").write_text(json.dumps(data))
    with pytest.raises(PlanFolderError, match="malformed plan.*'dance'"):
        load_plan(plan_dir)
    (plan_dir / "plan.json").write_text("[1, 2")
    with pytest.raises(PlanFolderError, match="not valid JSON"):
        load_plan(plan_dir)
    (plan_dir / "plan.json").unlink()
    with pytest.raises(PlanFolderError, match="no plan.json"):
        load_plan(plan_dir)


# --- digests ------------------------------------------------------------------------------------


def _plan_json(folder: Path) -> dict[str, Any]:
    data: dict[str, Any] = json.loads((folder / "plan.json").read_text())
    return data


def _write_plan_json(folder: Path, data: dict[str, Any]) -> None:
    """plan.json; an infinity as `1e400` (strict JSON, read as inf), so the plan checks see it."""
    (folder / "plan.json").write_text(json.dumps(data).replace("Infinity", "1e400"))


def _rewrite_npz(folder: Path, **changes: np.ndarray) -> None:
    """trajectory.npz with some arrays replaced; plan.json's digests dropped (an older folder)."""
    with np.load(folder / "trajectory.npz") as old:
        arrays = {k: old[k] for k in old.files}
    arrays.update(changes)
    np.savez(folder / "trajectory.npz", **arrays)
    data = _plan_json(folder)
    data.pop("sha256", None)
    _write_plan_json(folder, data)


def test_plan_json_records_the_digest_of_each_file_written_with_it(plan_dir: Path) -> None:
    digests = _plan_json(plan_dir)["sha256"]
    assert set(digests) == {"trajectory.npz"}
    assert (
        digests["trajectory.npz"]
        == hashlib.sha256((plan_dir / "trajectory.npz").read_bytes()).hexdigest()
    )


def test_a_file_that_does_not_match_its_digest_is_refused(plan_dir: Path) -> None:
    """A trajectory.npz valid on its own but not the one plan.json was written with: mixed."""
    with np.load(plan_dir / "trajectory.npz") as old:
        arrays = {k: old[k] for k in old.files}
    arrays["q"] = arrays["q"] + 1e-3
    np.savez(plan_dir / "trajectory.npz", **arrays)
    with pytest.raises(
        PlanFolderError, match=r"trajectory.npz does not match plan.json's sha256: .*half-copied"
    ):
        load_plan(plan_dir)
    (plan_dir / "trajectory.npz").unlink()
    with pytest.raises(PlanFolderError, match="neither trajectory.npz nor trajectory.csv"):
        load_plan(plan_dir)


def test_a_plan_json_without_digests_loads_unchecked(plan_dir: Path) -> None:
    data = _plan_json(plan_dir)
    del data["sha256"]
    _write_plan_json(plan_dir, data)
    assert load_plan(plan_dir).robot_name == data["robot"]


def test_the_trajectory_read_must_be_among_the_recorded_files(
    small_plan: CutPlan, plan_dir: Path
) -> None:
    (plan_dir / "trajectory.npz").unlink()
    write_exports(small_plan, plan_dir, ["csv"])  # plan.json records the npz only
    with pytest.raises(PlanFolderError, match=r"trajectory.csv is not among the files"):
        load_plan(plan_dir)


@pytest.mark.parametrize("name", ["../plan.json", "sub/trajectory.npz", ""])
def test_a_digest_must_name_a_file_of_the_folder(plan_dir: Path, name: str) -> None:
    data = _plan_json(plan_dir)
    data["sha256"][name] = "0" * 64
    _write_plan_json(plan_dir, data)
    with pytest.raises(PlanFolderError, match="not a file of the plan folder"):
        load_plan(plan_dir)


def test_a_digest_must_be_64_hex_digits(plan_dir: Path) -> None:
    data = _plan_json(plan_dir)
    data["sha256"]["trajectory.npz"] = "abc"
    _write_plan_json(plan_dir, data)
    with pytest.raises(PlanFolderError, match=r"sha256.trajectory.npz is 'abc'"):
        load_plan(plan_dir)


# --- the trajectory file ------------------------------------------------------------------------


def test_a_truncated_npz_is_not_a_readable_archive(plan_dir: Path) -> None:
    npz = plan_dir / "trajectory.npz"
    with pytest.raises(PlanFolderError, match="does not match plan.json's sha256"):
        npz.write_bytes(npz.read_bytes()[:100])
        load_plan(plan_dir)
    data = _plan_json(plan_dir)
    del data["sha256"]
    _write_plan_json(plan_dir, data)
    with pytest.raises(PlanFolderError, match=r"trajectory.npz: not a readable numpy archive"):
        load_plan(plan_dir)
    npz.write_text("not a zip")
    with pytest.raises(PlanFolderError, match=r"trajectory.npz: not a readable numpy archive"):
        load_plan(plan_dir)


def test_an_npz_without_an_array_names_it(plan_dir: Path) -> None:
    with np.load(plan_dir / "trajectory.npz") as old:
        arrays = {k: old[k] for k in old.files if k != "qdd"}
    np.savez(plan_dir / "trajectory.npz", **arrays)
    data = _plan_json(plan_dir)
    del data["sha256"]
    _write_plan_json(plan_dir, data)
    with pytest.raises(PlanFolderError, match=r"trajectory.npz: has no array qdd"):
        load_plan(plan_dir)


@pytest.mark.parametrize("name", ["q", "qd", "qdd"])
def test_non_finite_samples_are_refused(plan_dir: Path, name: str) -> None:
    with np.load(plan_dir / "trajectory.npz") as arrays:
        values = arrays[name].copy()
    values[3, 1] = np.nan
    _rewrite_npz(plan_dir, **{name: values})
    with pytest.raises(PlanFolderError, match=rf"trajectory.npz: {name} holds nan \(sample 3"):
        load_plan(plan_dir)


def test_all_nan_velocities_are_refused(plan_dir: Path) -> None:
    with np.load(plan_dir / "trajectory.npz") as arrays:
        qd = np.full_like(arrays["qd"], np.nan)
    _rewrite_npz(plan_dir, qd=qd)
    with pytest.raises(PlanFolderError, match=r"qd holds nan"):
        load_plan(plan_dir)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda t: t[::-1].copy(), "t is not strictly increasing"),
        (np.zeros_like, "t is not strictly increasing"),
        (lambda t: np.where(np.arange(len(t)) == 5, np.nan, t), r"t holds nan \(sample 5\)"),
        (lambda t: t[:1], r"t has shape \(1,\); expected \(N,\) with N >= 2"),
    ],
    ids=["reversed", "all-zero", "nan", "one-sample"],
)
def test_bad_sample_times_are_refused(
    plan_dir: Path, change: Callable[[np.ndarray], np.ndarray], message: str
) -> None:
    with np.load(plan_dir / "trajectory.npz") as arrays:
        t = change(arrays["t"])
    _rewrite_npz(plan_dir, t=t)
    with pytest.raises(PlanFolderError, match=message):
        load_plan(plan_dir)


def test_arrays_of_the_wrong_shape_are_refused(plan_dir: Path) -> None:
    with np.load(plan_dir / "trajectory.npz") as arrays:
        qd = arrays["qd"][:, :-1]
    _rewrite_npz(plan_dir, qd=qd)
    with pytest.raises(PlanFolderError, match=r"qd has shape \(\d+, 5\); expected \(\d+, 6\)"):
        load_plan(plan_dir)


def test_a_csv_with_another_header_or_no_samples_is_refused(
    small_plan: CutPlan, plan_dir: Path
) -> None:
    (plan_dir / "trajectory.npz").unlink()
    write_exports(small_plan, plan_dir, ["json", "csv"])
    csv = plan_dir / "trajectory.csv"
    header, *rows = csv.read_text().splitlines()
    data = _plan_json(plan_dir)
    del data["sha256"]
    _write_plan_json(plan_dir, data)
    csv.write_text("\n".join([header.replace("q_", "x_", 1), *rows]))
    with pytest.raises(PlanFolderError, match=r"trajectory.csv: header column 2 is 'x_"):
        load_plan(plan_dir)
    csv.write_text(header + "\n")
    with pytest.raises(PlanFolderError, match=r"trajectory.csv: has no samples"):
        load_plan(plan_dir)
    csv.write_text("\n".join([header, rows[0].replace(",", ",abc,", 1)]))
    with pytest.raises(PlanFolderError, match=r"trajectory.csv: not a table of numbers"):
        load_plan(plan_dir)


# --- plan.json values ---------------------------------------------------------------------------


def _edit(data: dict[str, Any], field: str, value: Any) -> None:
    """Set a dotted field (`cuts.0.t_shear_close`) of plan.json's data."""
    *parents, last = field.split(".")
    node: Any = data
    for key in parents:
        node = node[int(key)] if isinstance(node, list) else node[key]
    node[int(last) if isinstance(node, list) else last] = value


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("rate_hz", 0, r"plan.json: rate_hz is 0; expected a sample rate in \[1, 10000\] Hz"),
        ("rate_hz", float("nan"), r"plan.json: rate_hz is nan; expected a finite number"),
        ("rate_hz", 20000.0, r"rate_hz is 20000"),
        ("rate_hz", "125", r"rate_hz is '125'; expected a number"),
        ("cuts.0.t_shear_close", float("nan"), r"cuts\[0\].t_shear_close is nan"),
        ("cuts.0.t_shear_close", 1e6, r"cuts\[0\].t_shear_close is 1e\+06 s, outside"),
        ("cuts.1.t_shear_close", 0.0, r"cuts\[1\] at 0 s comes before cuts\[0\]"),
        ("segments.0.t_end", float("nan"), r"segments\[0\].t_end is nan"),
        ("segments.1.t_start", float("inf"), r"segments\[1\].t_start is inf"),
        ("segments.1.t_start", -5.0, r"segments\[1\].t_start is -5 s, outside"),
        ("events.0.t", float("nan"), r"events\[0\].t is nan"),
    ],
)
def test_bad_plan_values_are_refused_naming_the_field(
    plan_dir: Path, field: str, value: Any, message: str
) -> None:
    data = _plan_json(plan_dir)
    _edit(data, field, value)
    _write_plan_json(plan_dir, data)
    with pytest.raises(PlanFolderError, match=message):
        load_plan(plan_dir)


def test_a_segment_that_ends_before_it_starts_is_refused(plan_dir: Path) -> None:
    data = _plan_json(plan_dir)
    segment = data["segments"][1]
    segment["t_start"], segment["t_end"] = segment["t_end"], segment["t_start"]
    _write_plan_json(plan_dir, data)
    with pytest.raises(PlanFolderError, match=r"segments\[1\] ends at .* before it starts"):
        load_plan(plan_dir)


def test_duplicate_cut_ids_are_refused(plan_dir: Path) -> None:
    data = _plan_json(plan_dir)
    assert len(data["cuts"]) >= 2
    data["cuts"][1]["target"]["id"] = data["cuts"][0]["target"]["id"]
    _write_plan_json(plan_dir, data)
    with pytest.raises(PlanFolderError, match=r"cuts\[1\].target.id '.*' appears more than once"):
        load_plan(plan_dir)


@pytest.mark.parametrize("part", ["target", "candidate"])
@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda T: T @ np.diag([1.0, 1.0, 1.001, 1.0]), "not a rigid pose"),
        (lambda T: T @ np.diag([1.0, 1.0, -1.0, 1.0]), "not a rigid pose"),  # a reflection
        (lambda T: np.where(np.eye(4) == 1, np.inf, T), "holds NaN or infinity"),
        (lambda T: T + np.outer([0, 0, 0, 1], [0.5, 0, 0, 0]), "has last row"),
        (lambda T: T[:3], r"has shape \(3, 4\); expected 4x4"),
    ],
    ids=["scaled", "reflected", "infinite", "last-row", "3x4"],
)
def test_poses_must_be_rigid(
    plan_dir: Path, part: str, change: Callable[[np.ndarray], np.ndarray], message: str
) -> None:
    data = _plan_json(plan_dir)
    pose = np.array(data["cuts"][0][part]["T_base_cut"])
    data["cuts"][0][part]["T_base_cut"] = change(pose).tolist()
    _write_plan_json(plan_dir, data)
    with pytest.raises(PlanFolderError, match=rf"cuts\[0\].{part}.T_base_cut .*{message}"):
        load_plan(plan_dir)


def test_the_sample_at_a_time_is_found_by_the_sample_times(plan_dir: Path) -> None:
    """plan.json's rate disagreeing with the samples (an npz written at another rate)."""
    data = _plan_json(plan_dir)
    data["rate_hz"] = data["rate_hz"] * 4
    _write_plan_json(plan_dir, data)
    plan = load_plan(plan_dir)
    for i in (0, 7, len(plan.t) - 1):
        assert plan.sample_at(float(plan.t[i])) == i
        assert plan.sample_at(float(plan.t[i]) + 0.1 / 125.0) == i
    assert plan.sample_at(-1.0) == 0 and plan.sample_at(1e9) == len(plan.t) - 1


@pytest.mark.parametrize("dtype", [complex, bool, str])
def test_a_trajectory_array_of_no_real_numbers_is_refused(plan_dir: Path, dtype: type) -> None:
    with np.load(plan_dir / "trajectory.npz") as data:
        q = data["q"]
    _rewrite_npz(plan_dir, q=q.astype(dtype))
    with pytest.raises(PlanFolderError, match=r"trajectory.npz: q \(.*\) not real numbers"):
        load_plan(plan_dir)


def test_a_pose_with_a_huge_entry_is_refused_without_a_warning(plan_dir: Path) -> None:
    data = _plan_json(plan_dir)
    data["cuts"][0]["target"]["T_base_cut"][1][2] = -1e308
    _write_plan_json(plan_dir, data)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(PlanFolderError, match="is not a rigid pose"):
            load_plan(plan_dir)

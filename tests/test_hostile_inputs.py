"""Hostile inputs to every reader: a `PrunebotError`, or a result whose every number is finite.

Each reader is given hypothesis-drawn mutations of a valid file (the mutations of the fuzz
benchmark, `benchmarks.fuzz.mutations`): one node of the document replaced by a hostile number
(NaN, infinity, 1e308, zero, negative, tiny), a value of the wrong type, an empty list, a key
removed or added, a list item duplicated, a list reversed or made ragged; or the file's bytes
replaced (UTF-16, binary, truncated, empty, deeply nested, a YAML alias bomb); or one array of a
numpy file broken. The readers run in-process, so each example costs milliseconds.
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
import json
import random
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel

from benchmarks.fuzz import mutations as m
from benchmarks.fuzz.cases import ANNOTATION, REPO
from prunebot.camera import CameraModel
from prunebot.datasets.three_d2cut_reader import read_three_d2cut
from prunebot.errors import PrunebotError
from prunebot.formats.ground_truth import load_ground_truth
from prunebot.formats.obstacles import load_obstacle_description
from prunebot.formats.plan_folder import load_plan
from prunebot.formats.row_description import load_row_description, load_row_pose
from prunebot.formats.scene_folder import SimScene
from prunebot.formats.start_check import read_joint_state
from prunebot.formats.targets import load_targets, save_targets
from prunebot.localisation.depth_image import load_depth
from prunebot.perception.coco import load_coco
from prunebot.perception.settings import PerceptionSettings
from prunebot.planning.ik import IKSettings
from prunebot.planning.planning_settings import PlanningSettings
from prunebot.resources import config_dir, robots_dir
from prunebot.robot.spec import RobotSpec
from prunebot.settings import Settings, load_settings
from prunebot.sim.capsule_vine import synthetic_vine
from prunebot.sim.vine_settings import SimSettings
from prunebot.validation.roll_tune import read_blade_angles
from prunebot.validation.settings import ValidationSettings

EXAMPLES = 25
"""Examples per reader and mutation family (the suite stays well under a minute)."""

HOSTILE = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

JOINT_STATE = (
    "header:\n  stamp:\n    sec: 1\n    nanosec: 2\n  frame_id: ''\n"
    "name: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint,"
    " wrist_2_joint, wrist_3_joint]\n"
    "position: [0.0, -1.9, 1.9, 0.0, 1.570796, 0.0]\nvelocity: []\neffort: []\n---\n"
)
JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)


def assert_finite(value: Any, where: str = "result", depth: int = 0) -> None:
    """Every number reachable from `value` (models, dataclasses, arrays, containers) is finite."""
    if depth > 40:
        return
    if isinstance(value, float | np.floating | complex):
        assert np.isfinite(value), f"{where} is {value}"
    elif isinstance(value, np.ndarray):
        bad = ~np.isfinite(value) if value.dtype.kind in "fc" else np.zeros(value.shape, bool)
        assert not bad.any(), f"{where} holds {value[bad][:3]}"
    elif isinstance(value, BaseModel):
        for name in type(value).model_fields:
            assert_finite(getattr(value, name), f"{where}.{name}", depth + 1)
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        for field in dataclasses.fields(value):
            assert_finite(getattr(value, field.name), f"{where}.{field.name}", depth + 1)
    elif isinstance(value, dict):
        for key, item in value.items():
            assert_finite(item, f"{where}[{key!r}]", depth + 1)
    elif isinstance(value, list | tuple):
        for i, item in enumerate(value):
            assert_finite(item, f"{where}[{i}]", depth + 1)
    elif hasattr(value, "homogeneous"):  # a pinocchio SE3
        assert_finite(np.asarray(value.homogeneous), f"{where}.homogeneous", depth + 1)
    elif not isinstance(value, str | bytes | int | bool | enum.Enum | Path | type(None)):
        for name, item in vars(value).items() if hasattr(value, "__dict__") else ():
            assert_finite(item, f"{where}.{name}", depth + 1)


def read_hostile(reader: Callable[[Path], Any], path: Path) -> None:
    """Call the reader: a PrunebotError is the right answer to bad input, else finite values."""
    try:
        result = reader(path)
    except PrunebotError:
        return
    assert_finite(result)


def read_depth_holes(path: Path) -> Any:
    """A depth image with its holes (NaN by definition) set to 0, for `assert_finite`."""
    depth = load_depth(path)
    assert not np.isinf(depth).any()
    return np.nan_to_num(depth, nan=0.0)


@dataclasses.dataclass(frozen=True)
class Reader:
    """A reader, the valid file it reads and how the file is written.

    `read(path)` reads `path`; `folder` copies the seed folder for each example (a reader of a
    folder), `name` is the file mutated (in the folder).
    """

    label: str
    read: Callable[[Path], Any]
    fmt: str
    name: str
    seed: Path
    folder: bool = False


def _settings_reader(cls: type[Settings]) -> Callable[[Path], Any]:
    return lambda path: load_settings(cls, path)


@pytest.fixture(scope="module")
def readers(
    tmp_path_factory: pytest.TempPathFactory, scene_dir: Path, clean_plan_dir: Path
) -> dict[str, Reader]:
    """Every reader with a valid input to mutate."""
    root = tmp_path_factory.mktemp("hostile_seeds")
    vine = synthetic_vine(n_cuts=2, seed=0)
    save_targets(vine.targets, root / "targets.json")
    text = json.dumps(vine.description)
    (root / "vine.json").write_text(text)
    (root / "vine.yaml").write_text(yaml.safe_dump(json.loads(text)))
    (root / "measured.csv").write_text(
        "# blade angles\ncut_id,commanded_deg,measured_deg\nc0,10.0,12.5\nc1,-30,-27.0\n"
    )
    (root / "joint_state.yaml").write_text(JOINT_STATE)
    shutil.copytree(robots_dir() / "tools", root / "robot" / "tools")
    shutil.copy(robots_dir() / "ur5_shear.yaml", root / "robot")
    configs = {
        "perception": PerceptionSettings,
        "planning": PlanningSettings,
        "sim": SimSettings,
        "validation": ValidationSettings,
        "ik": IKSettings,
    }
    listed = [
        Reader(f"{name}.yaml", _settings_reader(cls), "yaml", f"{name}.yaml", config_dir())
        for name, cls in configs.items()
    ]
    listed += [
        Reader("row.yaml", load_row_description, "yaml", "row.yaml", config_dir()),
        Reader("robot yaml", _settings_reader(RobotSpec), "yaml", "ur5_shear.yaml", root / "robot"),
        Reader("targets.json", load_targets, "json", "targets.json", root),
        Reader("vine.json", load_obstacle_description, "json", "vine.json", root),
        Reader("vine.yaml", load_obstacle_description, "yaml", "vine.yaml", root),
        Reader("measured.csv", read_blade_angles, "csv", "measured.csv", root),
        Reader(
            "joint state",
            lambda p: read_joint_state(p, JOINTS),
            "yaml",
            "joint_state.yaml",
            root,
        ),
        Reader("instances.json", load_coco, "json", "instances.json", scene_dir),
        Reader("camera.yaml", CameraModel.load_yaml, "yaml", "camera.yaml", scene_dir),
        Reader("depth.npy", read_depth_holes, "npy", "depth.npy", scene_dir),
        Reader(
            "scene.json",
            lambda p: SimScene.load(p.parent),
            "json",
            "scene.json",
            scene_dir,
            folder=True,
        ),
        Reader(
            "ground_truth.json",
            lambda p: load_ground_truth(p.parent),
            "json",
            "ground_truth.json",
            scene_dir,
            folder=True,
        ),
        Reader(
            "plan.json",
            lambda p: load_plan(p.parent),
            "json",
            "plan.json",
            clean_plan_dir,
            folder=True,
        ),
        Reader(
            "trajectory.npz",
            lambda p: load_plan(p.parent),
            "npz",
            "trajectory.npz",
            clean_plan_dir,
            folder=True,
        ),
    ]
    (root / "row_pose.yaml").write_text(
        "version: 1\nT_base_row:\n  xyz: [0.65, 0.0, -0.8]\n  rpy: [0.0, 0.0, 0.0]\n"
    )
    listed.append(Reader("row pose", load_row_pose, "yaml", "row_pose.yaml", root))
    annotations = REPO.parent / "shared" / "data" / "3d2cut"
    if (annotations / ANNOTATION).is_file():
        listed.append(Reader("3d2cut", read_three_d2cut, "json", ANNOTATION, annotations))
    return {reader.label: reader for reader in listed}


@contextlib.contextmanager
def example_file(reader: Reader) -> Iterator[Path]:
    """A fresh copy of the reader's valid file (in a copy of its folder for a folder reader)."""
    with tempfile.TemporaryDirectory() as folder:
        if reader.folder:
            copy = Path(folder) / "copy"
            shutil.copytree(reader.seed, copy, ignore=shutil.ignore_patterns("validation"))
        else:
            copy = Path(folder)
            shutil.copy(reader.seed / reader.name, copy)
        yield copy / reader.name


DOCUMENTS = [
    "perception.yaml", "planning.yaml", "sim.yaml", "validation.yaml", "ik.yaml", "row.yaml",
    "robot yaml", "targets.json", "vine.json", "vine.yaml", "joint state", "instances.json",
    "camera.yaml", "scene.json", "ground_truth.json", "plan.json", "row pose", "3d2cut",
]  # fmt: skip
TEXTS = [*DOCUMENTS, "measured.csv"]


@pytest.mark.parametrize("label", DOCUMENTS)
@HOSTILE
@given(kind=st.sampled_from(m.TREE_KINDS), seed=st.integers(0, 2**32 - 1))
def test_a_mutated_document_is_refused_or_read_finite(
    readers: dict[str, Reader], label: str, kind: str, seed: int
) -> None:
    if label not in readers:
        pytest.skip(f"no {label} file here")
    reader = readers[label]
    with example_file(reader) as path:
        data = path.read_bytes()
        document = json.loads(data) if reader.fmt == "json" else next(yaml.safe_load_all(data))
        mutated, _ = m.mutate_tree(document, kind, random.Random(seed))
        path.write_bytes(m.dump_json(mutated) if reader.fmt == "json" else m.dump_yaml(mutated))
        read_hostile(reader.read, path)


@pytest.mark.parametrize("label", TEXTS)
@settings(HOSTILE, max_examples=8)
@given(kind=st.sampled_from([*m.TEXT_KINDS, "alias_bomb"]), seed=st.integers(0, 2**32 - 1))
def test_mutated_bytes_are_refused_or_read_finite(
    readers: dict[str, Reader], label: str, kind: str, seed: int
) -> None:
    if label not in readers:
        pytest.skip(f"no {label} file here")
    reader = readers[label]
    with example_file(reader) as path:
        path.write_bytes(m.mutate_text_bytes(path.read_bytes(), kind, random.Random(seed)))
        read_hostile(reader.read, path)


@HOSTILE
@given(kind=st.sampled_from(m.CSV_KINDS), seed=st.integers(0, 2**32 - 1))
def test_a_mutated_csv_is_refused_or_read_finite(
    readers: dict[str, Reader], kind: str, seed: int
) -> None:
    reader = readers["measured.csv"]
    with example_file(reader) as path:
        text, _ = m.mutate_csv(path.read_text(), kind, random.Random(seed))
        path.write_text(text)
        read_hostile(reader.read, path)


@HOSTILE
@given(kind=st.sampled_from([*m.ARRAY_KINDS, "truncate", "binary", "empty", "text"]),
       seed=st.integers(0, 2**32 - 1))  # fmt: skip
def test_a_mutated_depth_array_is_refused_or_read_finite(
    readers: dict[str, Reader], kind: str, seed: int
) -> None:
    reader = readers["depth.npy"]
    with example_file(reader) as path:
        rng = random.Random(seed)
        if kind in m.ARRAY_KINDS:
            array, _ = m.mutate_array(np.load(path), kind, rng)
            path.write_bytes(m.npy_bytes(array))
        else:
            path.write_bytes(m.mutate_image_bytes(path.read_bytes(), kind, rng))
        read_hostile(reader.read, path)


@HOSTILE
@given(
    name=st.sampled_from(["t", "q", "qd", "qdd"]),
    kind=st.sampled_from(m.ARRAY_KINDS),
    seed=st.integers(0, 2**32 - 1),
)
def test_a_mutated_trajectory_is_refused_even_with_a_matching_digest(
    readers: dict[str, Reader], name: str, kind: str, seed: int
) -> None:
    reader = readers["trajectory.npz"]
    with example_file(reader) as path:
        with np.load(path) as data:
            arrays = {key: data[key] for key in data.files}
        arrays[name], _ = m.mutate_array(arrays[name], kind, random.Random(seed))
        path.write_bytes(m.npz_bytes(arrays))
        plan_json = path.parent / "plan.json"
        plan = json.loads(plan_json.read_text())
        plan["sha256"][path.name] = file_digest(path)
        plan_json.write_text(json.dumps(plan))
        read_hostile(reader.read, path)


def file_digest(path: Path) -> str:
    import hashlib

    return hashlib.sha256(path.read_bytes()).hexdigest()

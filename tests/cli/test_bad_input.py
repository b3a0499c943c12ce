"""Bad input files and bad usage end with one line `error: ...` and status 2, at every entry."""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

from prunebot.cli import run
from prunebot.formats.targets import save_targets
from prunebot.perception.coco import segmentation_to_coco_dataset
from prunebot.resources import config_dir, robots_dir
from prunebot.sim.capsule_vine import synthetic_vine
from prunebot.text_files import MAX_JSON_BYTES, MAX_YAML_BYTES
from tests.perception.builders import reference_plant
from tests.test_text_files import ALIAS_BOMB

DEEP = 100_000


def _sparse(size: int) -> Callable[[Path], None]:
    """A writer of a file of `size` zero bytes that takes no disk space."""

    def write(path: Path) -> None:
        with path.open("wb") as stream:
            stream.truncate(size)

    return write


def _content(data: bytes) -> Callable[[Path], None]:
    return lambda path: path.write_bytes(data)


#: Bad contents shared by every format: (name, writer, a fragment of the expected message).
COMMON = [
    ("utf-16", _content('{"a": 1}\n'.encode("utf-16")), "is not UTF-8 text (byte 0xff at offset 0"),
    ("binary", _content(b"\x89PNG\r\n\x1a\n" + bytes(range(256))), "is not UTF-8 text (byte 0x89"),
]
JSON_CASES = [
    *COMMON,
    ("deep", _content(b"[" * DEEP + b"]" * DEEP), "not valid JSON: nested more than 100 levels"),
    ("syntax", _content(b'{"a": [1,\n 2,,]}'), "line 2, column 4: not valid JSON: Expecting"),
    ("too large", _sparse(MAX_JSON_BYTES + 1), "over the 64 MiB limit for a JSON file"),
]
YAML_CASES = [
    *COMMON,
    ("deep", _content(b"[" * DEEP), "line 1, column 101: not valid YAML: nested more than 100"),
    ("alias bomb", _content(ALIAS_BOMB.encode()), "line 2, column 8: not valid YAML: aliases"),
    ("syntax", _content(b"a: 1\n b: 2\n"), "line 2, column 3: not valid YAML: mapping values"),
    ("too large", _content(b"a: 1\n" * (MAX_YAML_BYTES // 5 + 1)), "over the 512 KiB limit"),
]


def _fingerprint(path: Path) -> tuple[int, int, str]:
    with path.open("rb") as stream:
        head = hashlib.sha256(stream.read(1 << 20)).hexdigest()
    stat = path.stat()
    return stat.st_size, stat.st_mtime_ns, head


def _expect_one_error_line(
    argv: list[str], bad: Path, fragment: str, capsys: pytest.CaptureFixture[str]
) -> None:
    before = _fingerprint(bad)
    assert run(argv) == 2
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err[:2000]
    assert lines[0].startswith("error: ") and str(bad) in lines[0] and fragment in lines[0]
    assert "Traceback" not in err
    assert _fingerprint(bad) == before


@pytest.fixture(scope="module")
def good_targets(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("targets") / "targets.json"
    save_targets(synthetic_vine(n_cuts=1, seed=0).targets, path)
    return path


@pytest.mark.parametrize(("kind", "write", "fragment"), YAML_CASES, ids=[c[0] for c in YAML_CASES])
def test_a_bad_settings_file_given_to_plan_config(
    kind: str,
    write: Callable[[Path], None],
    fragment: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    bad = tmp_path / "planning.yaml"
    write(bad)
    argv = ["plan", "--config", str(bad), "--targets", str(tmp_path / "t.json")]
    _expect_one_error_line([*argv, "--out", str(tmp_path / "out")], bad, fragment, capsys)


@pytest.mark.parametrize(("kind", "write", "fragment"), JSON_CASES, ids=[c[0] for c in JSON_CASES])
def test_a_bad_targets_file_given_to_plan(
    kind: str,
    write: Callable[[Path], None],
    fragment: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    bad = tmp_path / "targets.json"
    write(bad)
    argv = ["plan", "--targets", str(bad), "--out", str(tmp_path / "out")]
    _expect_one_error_line(argv, bad, fragment, capsys)


@pytest.mark.parametrize(("kind", "write", "fragment"), JSON_CASES, ids=[c[0] for c in JSON_CASES])
def test_a_bad_scene_json_given_to_plan_scene(
    kind: str,
    write: Callable[[Path], None],
    fragment: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    bad = tmp_path / "scene" / "scene.json"
    bad.parent.mkdir()
    write(bad)
    argv = ["plan", "--scene", str(bad.parent), "--out", str(tmp_path / "out")]
    _expect_one_error_line(argv, bad, fragment, capsys)


@pytest.mark.parametrize(
    ("suffix", "kind", "write", "fragment"),
    [(".json", *case) for case in JSON_CASES] + [(".yaml", *case) for case in YAML_CASES],
    ids=[f"json-{c[0]}" for c in JSON_CASES] + [f"yaml-{c[0]}" for c in YAML_CASES],
)
def test_a_bad_obstacle_description_given_to_plan_vine(
    suffix: str,
    kind: str,
    write: Callable[[Path], None],
    fragment: str,
    good_targets: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    bad = tmp_path / f"vine{suffix}"
    write(bad)
    argv = ["plan", "--targets", str(good_targets), "--vine", str(bad)]
    _expect_one_error_line([*argv, "--out", str(tmp_path / "out")], bad, fragment, capsys)


@pytest.mark.parametrize(("kind", "write", "fragment"), JSON_CASES, ids=[c[0] for c in JSON_CASES])
def test_a_bad_coco_file_given_to_perceive(
    kind: str,
    write: Callable[[Path], None],
    fragment: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    bad = tmp_path / "gt.json"
    write(bad)
    fragment = fragment.replace("64 MiB", "512 MiB") if kind == "too large" else fragment
    if kind == "too large":
        _sparse(512 * 1024 * 1024 + 1)(bad)
    argv = ["perceive", "--coco", str(bad), "--out", str(tmp_path / "points.json")]
    _expect_one_error_line(argv, bad, fragment, capsys)


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["plan", "--bogus"], "error: No such option: --bogus"),
        (["plan", "--targets", "t.json"], "error: Missing option '--out'."),
        (["demo", "--seed", "x"], "error: Invalid value for '--seed'"),
        (["no-such-command"], "error: No such command 'no-such-command'."),
    ],
)
def test_a_usage_error_is_one_line_naming_the_help(
    argv: list[str], expected: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run(argv) == 2
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(expected) and lines[0].endswith("--help)")
    assert "╭" not in captured.err and "Usage:" not in captured.err


def test_help_still_prints_the_full_help(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["plan", "--help"]) == 0
    out = capsys.readouterr().out
    assert "Usage:" in out and "--targets" in out and "--config" in out


def test_a_very_long_error_message_is_cut_on_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "targets.json"
    bad.write_text(json.dumps([{"id": "a", "cane_radius": "x" * 10_000}]))
    assert run(["plan", "--targets", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("error: ") and err.endswith("more characters)")
    assert len(err) < 2100


def _yaml_with(source: Path, where: list[str], text: str, bad: Path) -> None:
    """Write `source` to `bad` with the value at `where` replaced by the YAML `text`."""
    data = yaml.safe_load(source.read_text(encoding="utf-8"))
    mapping = data
    for key in where[:-1]:
        mapping = mapping[key]
    mapping[where[-1]] = "@VALUE@"
    bad.write_text(yaml.safe_dump(data).replace("'@VALUE@'", text), encoding="utf-8")


@pytest.mark.parametrize(
    ("where", "text", "fragment"),
    [
        (["tool", "mount", "xyz"], "[.nan, 0, 0]", "tool.mount.xyz.0: Input should be a finite"),
        (["joints", "elbow_joint", "jerk"], "1.0e+308", "elbow_joint.jerk: Input should be less"),
        (
            ["joints", "elbow_joint", "lower"],
            "-.inf",
            "elbow_joint.lower: Input should be a finite",
        ),
    ],
)
def test_a_robot_description_with_a_bad_number_given_to_robot(
    where: list[str], text: str, fragment: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "robot.yaml"
    _yaml_with(robots_dir() / "ur5_shear.yaml", where, text, bad)
    _expect_one_error_line(["robot", "--robot", str(bad)], bad, fragment, capsys)


@pytest.mark.parametrize(
    ("where", "text", "fragment"),
    [
        (
            ["planning", "gate", "jerk_tolerance"],
            ".inf",
            "jerk_tolerance: Input should be a finite",
        ),
        (["planning", "timing", "default_rate_hz"], ".nan", "default_rate_hz: Input should be a"),
        (["planning", "transit", "check_step_deg"], "1.0e-9", "check_step_deg: Input should be"),
    ],
)
def test_a_settings_file_with_a_bad_number_given_to_plan_config(
    where: list[str],
    text: str,
    fragment: str,
    good_targets: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    bad = tmp_path / "planning.yaml"
    _yaml_with(config_dir() / "planning.yaml", where, text, bad)
    argv = ["plan", "--config", str(bad), "--targets", str(good_targets)]
    _expect_one_error_line([*argv, "--out", str(tmp_path / "out")], bad, fragment, capsys)


def test_a_targets_file_with_a_nan_position_given_to_plan(
    good_targets: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = json.loads(good_targets.read_text(encoding="utf-8"))
    data[0]["position_on_cane"] = "NaN"
    bad = tmp_path / "targets.json"
    bad.write_text(json.dumps(data), encoding="utf-8")
    fragment = "position_on_cane: Input should be a finite number"
    _expect_one_error_line(
        ["plan", "--targets", str(bad), "--out", str(tmp_path / "o")], bad, fragment, capsys
    )


def test_ik_json_onto_the_robot_description_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    robot = tmp_path / "robot" / "ur5_shear.yaml"
    shutil.copytree(robots_dir() / "tools", robot.parent / "tools")
    shutil.copy(robots_dir() / "ur5_shear.yaml", robot)
    argv = ["ik", "--position", "0.5", "0.1", "0.4", "--robot", str(robot), "--json"]
    _expect_one_error_line([*argv, str(robot)], robot, "it would overwrite the input", capsys)


def test_an_overlay_of_any_extension_is_written_as_png(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    coco = tmp_path / "gt.json"
    coco.write_text(json.dumps(segmentation_to_coco_dataset(reference_plant(), image_id=4)))
    overlay = tmp_path / "overlay.txt"
    argv = ["perceive", "--coco", str(coco), "--overlay", str(overlay)]
    assert run([*argv, "--out", str(tmp_path / "points.json")]) == 0
    assert overlay.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_bad_option_value_given_to_eval_3d2cut_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "a_annotation.json").write_text("{}")
    argv = ["eval-3d2cut", str(tmp_path), "--out", str(tmp_path / "r.json"), "--scale", "0"]
    assert run(argv) == 2
    err = capsys.readouterr().err.strip()
    assert (
        err == "error: --scale / --synthetic-nodes: scale: Input should be greater than 0 (got 0.0)"
    )


def test_pybullet_commands_print_one_error_line_in_a_fresh_process(tmp_path: Path) -> None:
    argv = [sys.executable, "-m", "prunebot.cli", "validate", str(tmp_path / "none")]
    done = subprocess.run([*argv, "--scene", str(tmp_path)], capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stderr.startswith("error: ") and done.stderr.count("\n") == 1, done.stderr

"""The start check: a joint state (typed, JSON list, ROS 2 JointState echo) against a plan start."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from prunebot.errors import InvalidInputError, StartMismatchError
from prunebot.formats.start_check import (
    START_TOLERANCE_RAD,
    check_start,
    compare_start,
    parse_joint_list,
    read_joint_state,
)

JOINTS = ("a", "b", "c")
START = [0.1, -1.0, 2.0]

ECHO = """header:
  stamp:
    sec: 1712345678
    nanosec: 5
  frame_id: ''
name:
- gripper
- c
- a
- b
position:
- 0.04
- 2.0
- 0.1
- -1.0
velocity: []
effort: []
---
"""


def test_a_start_within_the_tolerance_matches_and_names_the_worst_joint() -> None:
    result = check_start([0.1, -1.0 + 0.004, 2.0 - 0.008], START, JOINTS)
    assert result.matches and result.joint == "c"
    assert result.difference_rad == pytest.approx(0.008)
    assert result.tolerance_rad == START_TOLERANCE_RAD == 0.01


def test_a_start_beyond_the_tolerance_names_the_joint_and_the_difference() -> None:
    with pytest.raises(StartMismatchError, match=r"b is 0\.0200 rad .* \(tolerance 0\.01 rad\)"):
        check_start([0.1, -1.02, 2.0], START, JOINTS)


def test_a_nan_position_never_matches() -> None:
    result = compare_start([0.1, math.nan, 2.0], START, JOINTS)
    assert result.joint == "b" and not result.matches


def test_a_wrong_number_of_positions_is_refused() -> None:
    with pytest.raises(InvalidInputError, match="2 joint positions for a plan of 3 joints"):
        compare_start([0.1, 0.2], START, JOINTS)


def test_typed_positions_are_parsed_and_bad_ones_named() -> None:
    assert parse_joint_list("0.1, -1, 2", n_joints=3) == START
    with pytest.raises(InvalidInputError, match="position 1 is 'x', not a number"):
        parse_joint_list("0.1,x,2", n_joints=3)
    with pytest.raises(InvalidInputError, match="position 2 is inf; expected a finite"):
        parse_joint_list("0.1,1,1e999", n_joints=3)
    with pytest.raises(InvalidInputError, match="2 values; expected a list of 3"):
        parse_joint_list("0.1,1", n_joints=3)


def test_a_ros2_joint_state_echo_is_read_by_name(tmp_path: Path) -> None:
    path = tmp_path / "joint_state.yaml"
    path.write_text(ECHO + ECHO.replace("2.0", "9.0"))
    assert read_joint_state(path, JOINTS) == START


def test_a_json_list_is_read_in_the_plan_order(tmp_path: Path) -> None:
    path = tmp_path / "q.json"
    path.write_text("[0.1, -1.0, 2]")
    assert read_joint_state(path, JOINTS) == START


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("[0.1, NaN, 2]", "[1] is nan; expected a finite number"),
        ("[0.1, 1e400, 2]", "position 1 is inf"),
        ("[0.1, " + "9" * 400 + ", 2]", "position 1 is 9999"),
        ("[0.1, true, 2]", "position 1 is True, not a number"),
        ("[[0.1], 1, 2]", "position 0 is [0.1], not a number"),
        ("[1, 2]", "2 values; expected a list of 3"),
        ("name: [a, b]\nposition: [1, 2]\n", "no position for c"),
        ("name: [a, b, c]\nposition: [1, 2]\n", "2 positions for 3 names"),
        ("name: [a, a, c]\nposition: [1, 2, 3]\n", "listed twice"),
        ("name: [a, b, c]\nposition: [1, .nan, 3]\n", "position 1 is nan"),
        ("position: [1, 2, 3]\n", "with `name:` and `position:`"),
        ("- 1\n- 2\n", "with `name:` and `position:`"),
    ],
)
def test_a_bad_joint_state_is_one_error_naming_the_problem(
    text: str, fragment: str, tmp_path: Path
) -> None:
    path = tmp_path / "state.yaml"
    path.write_text(text)
    with pytest.raises(InvalidInputError, match="state.yaml: ") as info:
        read_joint_state(path, JOINTS)
    assert fragment in str(info.value)

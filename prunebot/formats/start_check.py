"""Whether the arm stands at a plan's start: a joint state against the first configuration.

A plan starts at the configuration it was planned from; the URScript export halts when the arm is
further than `START_TOLERANCE_RAD` from it on any joint, and a ROS 2 joint_trajectory_controller
does not check it at all. `check_start` gives the same verdict before a plan is sent: for joint
positions typed in (`parse_joint_list`) or for a recorded joint state (`read_joint_state`):

- a JSON list of positions [rad], in the plan's joint order (`[0.0, -1.57, ...]`);
- a ROS 2 `sensor_msgs/JointState` as `ros2 topic echo --once /joint_states` prints it (YAML with
  `name:` and `position:`; other joints, `velocity`, `effort`, the header and a trailing `---`
  are ignored): positions are taken by joint name.

Every position must be a finite number; the comparison is written so that a NaN never matches.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from prunebot.errors import InvalidInputError, StartMismatchError
from prunebot.text_files import parse_json, parse_yaml, read_text

START_TOLERANCE_RAD = 0.01
"""How far [rad] any joint may be from the plan's first configuration when the program starts.

The URScript program halts (popup, `halt`) beyond it; the ROS 2 export states the same
requirement, and `prunebot check-start` checks a recorded joint state against it. The planner
plans from the start configuration it was given (`--q-start`, default the robot's home): an arm
elsewhere would first drive an unplanned, unchecked motion.
"""

_MAX_POSITION_RAD = 1e6
"""Positions at or beyond it [rad] are refused as not finite (and before a float overflows)."""

_DOCUMENT_END = re.compile(r"^(---|\.\.\.)\s*$", re.MULTILINE)


@dataclass(frozen=True)
class StartCheck:
    """The largest joint difference between an arm's positions and a plan's start.

    Attributes:
        joint: the joint that differs most.
        difference_rad: |actual - start| of that joint [rad].
        tolerance_rad: the largest difference accepted [rad].

    """

    joint: str
    difference_rad: float
    tolerance_rad: float

    @property
    def matches(self) -> bool:
        """Whether every joint is within the tolerance (False for a NaN difference)."""
        return self.difference_rad <= self.tolerance_rad


def compare_start(
    actual_rad: Sequence[float],
    start_rad: Sequence[float],
    joint_names: Sequence[str],
    *,
    tolerance_rad: float = START_TOLERANCE_RAD,
) -> StartCheck:
    """The worst joint of `actual_rad` against `start_rad` (both in `joint_names` order)."""
    actual = np.asarray(actual_rad, dtype=float)
    start = np.asarray(start_rad, dtype=float)
    if actual.shape != start.shape or actual.shape != (len(joint_names),):
        raise InvalidInputError(
            f"{actual.size} joint positions for a plan of {len(joint_names)} joints "
            f"({', '.join(joint_names)})"
        )
    difference = np.abs(actual - start)
    worst = int(np.argmax(np.where(np.isnan(difference), np.inf, difference)))
    return StartCheck(joint_names[worst], float(difference[worst]), tolerance_rad)


def check_start(
    actual_rad: Sequence[float],
    start_rad: Sequence[float],
    joint_names: Sequence[str],
    *,
    tolerance_rad: float = START_TOLERANCE_RAD,
    source: str = "the arm",
) -> StartCheck:
    """`compare_start`; StartMismatchError naming the worst joint when it does not match."""
    result = compare_start(actual_rad, start_rad, joint_names, tolerance_rad=tolerance_rad)
    if not result.matches:
        start = ", ".join(f"{value:.4f}" for value in start_rad)
        raise StartMismatchError(
            f"start does not match: {result.joint} is {result.difference_rad:.4f} rad from the "
            f"plan's first configuration in {source} (tolerance {tolerance_rad} rad); move the "
            f"arm to [{start}] before sending the plan"
        )
    return result


def parse_joint_list(text: str, *, n_joints: int, source: str = "--joints") -> list[float]:
    """Comma-separated joint positions [rad]: `n_joints` finite numbers."""
    values: list[float] = []
    for i, part in enumerate(text.split(",")):
        try:
            values.append(float(part))
        except ValueError:
            raise InvalidInputError(
                f"{source}: position {i} is {part.strip()!r}, not a number "
                f"(expected {n_joints} comma-separated positions in rad)"
            ) from None
    return _finite_positions(values, n_joints=n_joints, source=source)


def read_joint_state(path: Path, joint_names: Sequence[str]) -> list[float]:
    """The positions [rad] of `joint_names` in a recorded joint state file (see the module)."""
    text = read_text(path, what="joint state", error=InvalidInputError, kind="JSON or YAML")
    source = str(path)
    if text.lstrip().startswith("["):
        data = parse_json(text, source=source, error=InvalidInputError)
        return _finite_positions(data, n_joints=len(joint_names), source=source)
    data = parse_yaml(_first_document(text), source=source, error=InvalidInputError)
    return _named_positions(data, joint_names, source=source)


def _first_document(text: str) -> str:
    """The first YAML document of an echo (messages separated by `---`)."""
    return next((chunk for chunk in _DOCUMENT_END.split(text) if chunk.strip()), text)


def _named_positions(data: Any, joint_names: Sequence[str], *, source: str) -> list[float]:
    """`position` by `name` of a JointState mapping, in `joint_names` order."""
    if not isinstance(data, dict) or "name" not in data or "position" not in data:
        raise InvalidInputError(
            f"{source}: expected a JSON list of positions or a sensor_msgs/JointState "
            "with `name:` and `position:` lists"
        )
    names, positions = data["name"], data["position"]
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise InvalidInputError(f"{source}: name is not a list of joint names")
    if not isinstance(positions, list) or len(positions) != len(names):
        count = len(positions) if isinstance(positions, list) else "no list of"
        raise InvalidInputError(
            f"{source}: {count} positions for {len(names)} names; expected one per name"
        )
    if len(set(names)) != len(names):
        raise InvalidInputError(f"{source}: a joint name is listed twice in name")
    by_name = dict(zip(names, positions, strict=True))
    missing = [joint for joint in joint_names if joint not in by_name]
    if missing:
        raise InvalidInputError(
            f"{source}: no position for {', '.join(missing)}; it names {', '.join(names)}"
        )
    return _finite_positions(
        [by_name[joint] for joint in joint_names], n_joints=len(joint_names), source=source
    )


def _finite_positions(values: Any, *, n_joints: int, source: str) -> list[float]:
    """`values` as `n_joints` finite floats; InvalidInputError naming the first bad one."""
    if not isinstance(values, list) or len(values) != n_joints:
        got = f"{len(values)} values" if isinstance(values, list) else type(values).__name__
        raise InvalidInputError(f"{source}: {got}; expected a list of {n_joints} joint positions")
    positions: list[float] = []
    for i, value in enumerate(values):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InvalidInputError(f"{source}: position {i} is {value!r:.40}, not a number")
        position = float(value) if abs(value) < _MAX_POSITION_RAD else math.inf
        if not math.isfinite(position):
            raise InvalidInputError(
                f"{source}: position {i} is {value!r:.24}; expected a finite number of rad"
            )
        positions.append(position)
    return positions

"""Shared fixtures: the shipped robots are loaded once per test session."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from prunebot.planning.robot import Robot
from prunebot.planning.robot_spec import RobotSpec, load_robot_spec
from prunebot.resources import resolve_robot_file, robots_dir


@pytest.fixture(scope="session")
def ur5() -> Robot:
    return Robot.load("ur5")


@pytest.fixture(scope="session")
def panda() -> Robot:
    return Robot.load("panda")


@pytest.fixture(scope="session")
def make_robot() -> Callable[..., Robot]:
    """Build a shipped robot with parts of its description replaced.

    `joints` maps joint names to field updates ({"lower": ..., "upper": ...}); `tool` updates the
    tool section.
    """

    def build(
        name: str = "ur5",
        *,
        joints: dict[str, dict[str, float]] | None = None,
        tool: dict[str, Any] | None = None,
    ) -> Robot:
        spec: RobotSpec = load_robot_spec(resolve_robot_file(name))
        if joints:
            new_joints = {
                joint: limits.model_copy(update=joints.get(joint, {}))
                for joint, limits in spec.joints.items()
            }
            spec = spec.model_copy(update={"joints": new_joints})
        if tool:
            spec = spec.model_copy(update={"tool": spec.tool.model_copy(update=tool)})
        return Robot(spec, spec_dir=robots_dir())

    return build

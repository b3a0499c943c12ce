"""Obstacles the start configuration already touches, released from the collision scene.

The arm stands at its start configuration (the capture configuration) before anything is
planned: an obstacle piece it touches there cannot be avoided, and the planner refuses a start
in collision. Some such pieces may be left out of the scene: the piece groups a rule names (a
further view's cane, or any piece of the true vine for the oracle); every other start contact
stays and the planner reports it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from prunebot.planning.collision_world import CollisionChecker
from prunebot.planning.planning_settings import CollisionSettings
from prunebot.planning.vine_obstacles import VineObstacles
from prunebot.robot.model import Robot


def release_at_start(
    obstacles: VineObstacles,
    robot: Robot,
    collision: CollisionSettings,
    q_start: np.ndarray,
    group_of: Callable[[str], str | None],
) -> tuple[VineObstacles, tuple[str, ...]]:
    """`obstacles` without the groups of pieces touched at `q_start`, and those groups in order.

    `group_of(piece name)` is the group a piece is released with (every piece of that group
    goes), or None for a piece that may not be released. The first contact at `q_start` is
    looked at again after each release, until the start is free, a self-collision, or a piece
    that may not be released.
    """
    released: list[str] = []
    while len(released) <= len(obstacles.pieces):
        contact = CollisionChecker.from_settings(robot, obstacles, collision).contact(q_start)
        group = group_of(contact.other) if contact is not None else None
        if group is None or not any(group_of(p.name) == group for p in obstacles.pieces):
            break
        released.append(group)
        obstacles = VineObstacles(tuple(p for p in obstacles.pieces if group_of(p.name) != group))
    return obstacles, tuple(released)

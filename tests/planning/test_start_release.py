import numpy as np

from prunebot.planning.planning_settings import CollisionSettings
from prunebot.planning.start_release import release_at_start
from prunebot.planning.vine_obstacles import VineObstacles, cane_pieces
from prunebot.robot.model import Robot


def _cane(cane_id: str, at: np.ndarray) -> list:
    ends = [at - np.array([0.0, 0.1, 0.0]), at + np.array([0.0, 0.1, 0.0])]
    return cane_pieces(ends, radius=0.01, cane_id=cane_id, max_length=0.05)


def _group(name: str) -> str:
    return name.split("/")[1]


def test_only_the_groups_touched_at_the_start_are_released_whole(ur5: Robot) -> None:
    tcp = np.asarray(ur5.tcp_pose(ur5.q_home).translation)
    far = tcp + np.array([0.0, 0.0, 1.5])
    obstacles = VineObstacles(tuple(_cane("a", tcp) + _cane("b", tcp) + _cane("c", far)))
    kept, released = release_at_start(
        obstacles, ur5, CollisionSettings(), ur5.q_home, lambda name: _group(name)
    )
    assert sorted(released) == ["a", "b"]
    assert {_group(p.name) for p in kept.pieces} == {"c"}


def test_a_piece_the_rule_keeps_stops_the_release(ur5: Robot) -> None:
    tcp = np.asarray(ur5.tcp_pose(ur5.q_home).translation)
    obstacles = VineObstacles(tuple(_cane("a", tcp)))
    kept, released = release_at_start(
        obstacles, ur5, CollisionSettings(), ur5.q_home, lambda name: None
    )
    assert released == () and kept == obstacles
    # A start already free releases nothing.
    free = VineObstacles(tuple(_cane("c", tcp + np.array([0.0, 0.0, 1.5]))))
    assert release_at_start(free, ur5, CollisionSettings(), ur5.q_home, _group) == (free, ())

import numpy as np
import pinocchio as pin
import pytest

from prunebot.planning import obstacle_set
from prunebot.planning.obstacle_set import ObstacleSet
from prunebot.planning.vine_obstacles import capsule_pieces


def _scene() -> ObstacleSet:
    """Small canes and a few long posts (radii from 1 cm to 0.5 m), base = world shifted."""
    rng = np.random.default_rng(2)
    pieces = []
    for k in range(40):
        a = rng.uniform(-0.5, 0.5, 3)
        pieces += capsule_pieces(
            a,
            a + rng.normal(0, 0.05, 3),
            radius=0.005,
            max_length=0.02,
            name=f"cane/{k}",
            exemptible=True,
        )
    for k in range(3):
        a = rng.uniform(-0.5, 0.5, 3)
        pieces += capsule_pieces(
            a,
            a + np.array([0, 0, 1.0]),
            radius=0.03,
            max_length=1.0,
            name=f"post/{k}",
            exemptible=False,
        )
    return ObstacleSet.of(tuple(pieces), pin.SE3(np.eye(3), np.array([0.1, 0.0, -0.2])))


def _expected(scene: ObstacleSet, centres: np.ndarray, radii: np.ndarray) -> set[tuple[int, int]]:
    """Spheres that meet, for the query spheres that meet the box around every piece."""
    distance = np.linalg.norm(centres[:, None] - scene.centre[None], axis=2)
    lowest, highest = scene.aabb_min.min(axis=0), scene.aabb_max.max(axis=0)
    gap = np.linalg.norm(np.maximum(np.maximum(lowest - centres, centres - highest), 0.0), axis=1)
    meet = (distance <= radii[:, None] + scene.bounding_radius[None]) & (gap <= radii)[:, None]
    return {(int(q), int(p)) for q, p in zip(*np.nonzero(meet), strict=True)}


@pytest.mark.parametrize("queries", [3, 400])  # every pair at once, and the grouped kd-trees
def test_near_finds_exactly_the_meeting_spheres(queries: int) -> None:
    scene = _scene()
    assert len(scene.groups) > 1 and scene.bounding_radius.max() > 0.4
    rng = np.random.default_rng(queries)
    centres = rng.uniform(-1.0, 1.0, (queries, 3))
    centres[::2] = scene.centre[rng.integers(0, len(scene.pieces), len(centres[::2]))] + 0.03
    radii = rng.choice([0.02, 0.05, 0.1], queries)
    found = scene.near(centres, radii)
    pairs = set(zip(found[0].tolist(), found[1].tolist(), strict=True))
    assert len(pairs) == len(found[0])  # no pair twice
    assert pairs == _expected(scene, centres, radii)
    assert len(pairs) > 0


def test_the_two_searches_agree(monkeypatch: pytest.MonkeyPatch) -> None:
    scene = _scene()
    centres = np.random.default_rng(5).uniform(-0.6, 0.6, (50, 3))
    radii = np.full(50, 0.08)
    direct = scene.near(centres, radii)
    monkeypatch.setattr(obstacle_set, "_BRUTE_FORCE_PAIRS", 0)
    grouped = scene.near(centres, radii)
    assert sorted(zip(*direct, strict=True)) == sorted(zip(*grouped, strict=True))


def test_a_subset_keeps_placements_and_adds_pieces() -> None:
    scene = _scene()
    keep = np.arange(0, len(scene.pieces), 3)
    extra = tuple(
        capsule_pieces(
            np.zeros(3), np.ones(3) * 0.1, radius=0.01, max_length=1.0, name="x", exemptible=False
        )
    )
    part = scene.subset(keep, extra)
    assert len(part.pieces) == len(keep) + len(extra)
    assert part.pieces[: len(keep)] == tuple(scene.pieces[int(i)] for i in keep)
    assert np.allclose(part.centre[: len(keep)], scene.centre[keep])
    full = ObstacleSet.of(part.pieces, pin.SE3(np.eye(3), np.array([0.1, 0.0, -0.2])))
    assert np.allclose(part.centre, full.centre)
    assert np.allclose(part.bounding_radius, full.bounding_radius)

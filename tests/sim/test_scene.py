"""VineWorld's life cycle: a closed world gives its memory back."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from prunebot.sim.growth import grow_vine
from prunebot.sim.scene import VineWorld
from prunebot.sim.vine_settings import SimSettings


def _rss_mb() -> float:
    for line in Path(f"/proc/{os.getpid()}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise AssertionError("no VmRSS line")


@pytest.mark.skipif(not Path("/proc/self/status").is_file(), reason="needs Linux /proc")
def test_worlds_built_and_closed_one_after_another_do_not_pile_up(settings: SimSettings) -> None:
    # PyBullet keeps every vertex list passed to it from Python for the life of the process
    # (about 20 MB for one of these small vines); meshes loaded from files are freed on
    # disconnect.
    def build(seed: int) -> None:
        with VineWorld(grow_vine(settings.vine, seed=seed), settings) as world:
            assert world.bodies.instance_of_body

    build(0)
    build(1)  # the allocator's pools settle over the first two worlds
    before = _rss_mb()
    for seed in (2, 3, 4, 5, 6):
        build(seed)
    # Vertex lists would add about 20 MB a world here, 100 MB over these five.
    assert _rss_mb() - before < 25.0

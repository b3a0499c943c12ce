"""A station's capture with its scan: plan the scan views, render them with the capture, write.

`simulate_station` is what `prunebot demo` does at each station and `prunebot sim generate
--scan` does once: it renders the capture (`prunebot.sim.generate.simulate`), plans the scan
views of `planning.scan` from the capture configuration (`plan_station_scan`:
`prunebot.planning.scan_views.plan_scan` against what is known then: the simulated row's
trellis as a grower measures it once, `sim_row_description`, the ground, and the surface the
capture's depth image saw, `depth_surface_obstacles`, 1 cm cells), renders each view as soon as
it is reached (`with_views`), so that the moves after it are checked against its surface too,
and writes the scene folder with views/<name>/ and scan.json (`SCAN_FILE`, the
scan plan).
A fixed camera cannot move: it takes no scan, and neither does a call with `scan` off or a
`planning.scan` without views (then no scan.json is written).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from prunebot.formats.json_files import write_json
from prunebot.formats.row_description import PostRow, RowDescription, RowExtent, WireLine
from prunebot.planning.collision_world import CollisionChecker
from prunebot.planning.occupancy_obstacles import depth_surface_obstacles
from prunebot.planning.planning_settings import PlanningSettings
from prunebot.planning.scan_views import PlannedView, ScanPlan, plan_scan
from prunebot.planning.timing import Limits
from prunebot.planning.trellis_obstacles import trellis_obstacles
from prunebot.planning.vine_obstacles import VineObstacles, floor_piece
from prunebot.robot.model import Robot
from prunebot.sim.growth import build_trellis
from prunebot.sim.vine_settings import SimSettings, TrellisSettings

if TYPE_CHECKING:
    from prunebot.sim.generate import SimCapture

SCAN_FILE = "scan.json"
"""The scan plan's file in the scene folder (`ScanPlan.to_dict`)."""


def simulate_station(
    seed: int,
    robot: Robot,
    sim: SimSettings,
    planning: PlanningSettings,
    scene_dir: Path,
    *,
    scan: bool = True,
) -> tuple[SimCapture, ScanPlan]:
    """Plan the scan, render the capture and its views, write `scene_dir` (module docstring)."""
    # PyBullet: imported where a vine is simulated.
    from prunebot.sim.generate import simulate, with_views, write_scene

    plan = ScanPlan(())
    scanning = scan and sim.camera.mount == "eye_in_hand" and bool(planning.scan.views)
    capture = simulate(sim, seed=seed, robot=robot, robot_dir=robot.spec_dir, keep_world=True)
    try:
        if scanning:
            taken = [capture]

            def look(view: PlannedView) -> VineObstacles:
                taken[0] = with_views(taken[0], sim, robot, [(view.name, view.q)])
                seen = taken[0].views[-1]
                return depth_surface_obstacles(
                    seen.depth_m, seen.camera, name=f"{view.name} surface"
                )

            seen = depth_surface_obstacles(capture.depth_m, capture.camera)
            plan = plan_station_scan(robot, capture.q_capture, sim, planning, seen=seen, look=look)
            capture = taken[0]
    finally:
        if capture.world is not None:
            capture.world.close()
    capture = dataclasses.replace(capture, world=None)
    write_scene(capture, sim, scene_dir)
    if scanning:
        write_json(scene_dir / SCAN_FILE, plan.to_dict(), indent=2, end="\n")
    return capture, plan


def plan_station_scan(
    robot: Robot,
    q_capture: np.ndarray,
    sim: SimSettings,
    planning: PlanningSettings,
    *,
    seen: VineObstacles | None = None,
    look: Callable[[PlannedView], VineObstacles] | None = None,
) -> ScanPlan:
    """The scan views of `planning.scan`, checked against what is known at the capture.

    That is the row's trellis, the ground and `seen` (the capture's depth surface,
    `depth_surface_obstacles`). `look` takes a view once it is reached and returns what it saw
    (its depth surface): the moves after it are checked against that too.
    """
    T_base_row = sim.scene.T_base_row.matrix()
    row = sim_row_description(sim.vine.trellis)
    obstacles = trellis_obstacles(row, T_base_row).obstacles.merged(
        VineObstacles((floor_piece(float(T_base_row[2, 3])),))
    )
    if seen is not None:
        obstacles = obstacles.merged(seen)
    c, timing = planning.collision, planning.timing
    checker = CollisionChecker.from_settings(robot, obstacles, c)
    observe = None
    if look is not None:
        known = [obstacles]

        def observe(view: PlannedView) -> CollisionChecker:
            known[0] = known[0].merged(look(view))
            return CollisionChecker.from_settings(robot, known[0], c)

    limits = Limits.of(
        robot.limits,
        velocity=timing.velocity_scale,
        acceleration=timing.acceleration_scale,
        jerk=timing.jerk_scale,
    )
    return plan_scan(
        robot,
        q_capture,
        checker,
        planning.scan,
        limits=limits,
        dt=1.0 / timing.rate_for(robot.name),
        check_step_rad=math.radians(planning.transit.check_step_deg),
        ik_settings=planning.ik,
        observe=observe,
    )


def sim_row_description(trellis: TrellisSettings) -> RowDescription:
    """The row description of the simulated trellis, as a grower measures the block once.

    The wires and posts `build_trellis` makes of `trellis` (a preset's stake, a row without
    wires), in the row frame; the planner places them by each station's `T_base_row`.
    """
    built = build_trellis(trellis)
    wires = tuple(
        WireLine(name=w.name, height_m=w.z_m, lateral_m=w.x_m, diameter_m=w.diameter_m)
        for w in built.wires
    )
    posts = None
    if built.posts:
        first = built.posts[0]
        posts = PostRow(
            spacing_m=trellis.post_spacing_m,
            first_m=first.y_m,
            width_m=first.width_m,
            height_m=first.height_m,
            lateral_m=first.x_m,
        )
    half = trellis.row_length_m / 2.0
    return RowDescription(row=RowExtent(start_m=-half, end_m=half), wires=wires, posts=posts)

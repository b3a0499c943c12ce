"""A station's arrival, capture and scan: plan the moves, render the images, write the scene.

`simulate_station` is what `prunebot demo` does at each station and `prunebot sim generate
--scan` does once:
1. it renders the capture (`prunebot.sim.generate.simulate`) at the capture configuration;
2. the arrival (`planning.scan.arrival_back_m`, `prunebot.planning.scan_views`): the arm comes
   to the station in its travel configuration, the camera that far back along the capture's
   axis, and takes the arrival view there (rendered before the scan views, written to
   arrival/ beside the capture, not one of the scene's views: perception does not use it).
   The move on to the capture configuration is checked against what is known then: the
   simulated row's trellis and the vine's trunk as a grower measures them once
   (`sim_row_description`), the ground,
   and the surface the arrival view's depth image saw (`depth_surface_obstacles`, 1 cm
   cells). When that move is not free the capture is rendered again from the travel
   configuration, the arrival view is dropped and the scene's capture configuration is the
   travel configuration;
3. it plans the scan views of `planning.scan` from the capture configuration
   (`plan_station_scan`: `prunebot.planning.scan_views.plan_scan` against the trellis, the
   ground and the surfaces of the capture and the arrival view), renders each view as soon as
   it is reached (`with_views`), so that the moves after it are checked against its surface
   too;
4. it writes the scene folder with views/<name>/, arrival/ and scan.json (`SCAN_FILE`, the
   arrival and the scan plan).
A fixed camera cannot move: it takes neither, and neither does a call with `scan` off. With
`arrival_back_m` 0 and no `planning.scan` views no scan.json is written.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from prunebot.formats.json_files import write_json
from prunebot.formats.row_description import PostRow, RowDescription, RowExtent, Trunk, WireLine
from prunebot.formats.scene_folder import ARRIVAL_FOLDER
from prunebot.planning.collision_world import CollisionChecker
from prunebot.planning.occupancy_obstacles import depth_surface_obstacles
from prunebot.planning.planning_settings import PlanningSettings
from prunebot.planning.scan_views import (
    ARRIVAL_VIEW,
    Arrival,
    PlannedView,
    ScanPlan,
    plan_arrival,
    plan_scan,
    travel_configuration,
)
from prunebot.planning.timing import Limits
from prunebot.planning.trellis_obstacles import trellis_obstacles
from prunebot.planning.vine_obstacles import VineObstacles, floor_piece
from prunebot.robot.model import Robot
from prunebot.sim.growth import build_trellis
from prunebot.sim.vine_model import Cordon, VineModel
from prunebot.sim.vine_settings import SimSettings, TrellisSettings

if TYPE_CHECKING:
    from prunebot.sim.generate import SimCapture, SimView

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
    """Arrive, plan the scan, render the capture and its views, write `scene_dir` (module doc)."""
    # PyBullet: imported where a vine is simulated.
    from prunebot.sim.generate import simulate, write_scene, write_view

    plan = ScanPlan(())
    eye_in_hand = scan and sim.camera.mount == "eye_in_hand"
    scanning = eye_in_hand and bool(planning.scan.views)
    capture = simulate(sim, seed=seed, robot=robot, robot_dir=robot.spec_dir, keep_world=True)
    try:
        arrival: Arrival | None = None
        if eye_in_hand and planning.scan.arrival_back_m > 0.0:
            capture, sim, arrival = _arrive(seed, robot, sim, planning, capture)
        seen = depth_surface_obstacles(capture.depth_m, capture.camera)
        if arrival is not None and arrival.route is not None:
            seen = seen.merged(_surface(capture.views[-1]))
        if scanning:
            taken = [capture]

            def look(view: PlannedView) -> VineObstacles:
                taken[0] = _with_view(taken[0], sim, robot, view.name, view.q)
                return _surface(taken[0].views[-1])

            plan = plan_station_scan(
                robot, capture.q_capture, sim, planning, seen=seen, look=look, vine=capture.vine
            )
            capture = taken[0]
        plan = plan.with_arrival(arrival)
    finally:
        if capture.world is not None:
            capture.world.close()
    arrival_view = next((v for v in capture.views if v.name == ARRIVAL_VIEW), None)
    scan_views = tuple(v for v in capture.views if v.name != ARRIVAL_VIEW)
    capture = dataclasses.replace(capture, world=None, views=scan_views)
    write_scene(capture, sim, scene_dir)
    if arrival_view is not None:
        write_view(arrival_view, scene_dir / ARRIVAL_FOLDER)
    if eye_in_hand and (scanning or plan.arrival is not None):
        write_json(scene_dir / SCAN_FILE, plan.to_dict(), indent=2, end="\n")
    return capture, plan


def _arrive(
    seed: int, robot: Robot, sim: SimSettings, planning: PlanningSettings, capture: SimCapture
) -> tuple[SimCapture, SimSettings, Arrival]:
    """The arrival view and the move on to the capture; the capture, from where it is taken.

    Returns the capture (with the arrival view when the arm moved on to the capture
    configuration; else taken again from the travel configuration, the sim settings changed to
    capture there) and how the arm arrived.
    """
    # PyBullet: imported where a vine is simulated.
    from prunebot.sim.generate import simulate

    q_travel = travel_configuration(robot, capture.q_capture, planning.scan, planning.ik)
    if isinstance(q_travel, str):
        return capture, sim, Arrival(None, problem=q_travel)
    arrived = _with_view(capture, sim, robot, ARRIVAL_VIEW, q_travel)
    known = station_obstacles(sim, capture.vine).merged(_surface(arrived.views[-1]))
    checker = CollisionChecker.from_settings(robot, known, planning.collision)
    limits, dt, step = _move_timing(robot, planning)
    arrival = plan_arrival(
        checker, q_travel, capture.q_capture, limits=limits, dt=dt, check_step_rad=step
    )
    if arrival.route is not None:
        return arrived, sim, arrival
    camera = sim.camera.model_copy(
        update={"capture_q": {**sim.camera.capture_q, robot.spec.name: tuple(map(float, q_travel))}}
    )
    at_travel = sim.model_copy(update={"camera": camera})
    recaptured = simulate(
        at_travel, seed=seed, robot=robot, robot_dir=robot.spec_dir, keep_world=True
    )
    if capture.world is not None:
        capture.world.close()
    return recaptured, at_travel, arrival


def _with_view(
    capture: SimCapture, sim: SimSettings, robot: Robot, name: str, q: np.ndarray
) -> SimCapture:
    # PyBullet: imported where a vine is simulated.
    from prunebot.sim.generate import with_views

    return with_views(capture, sim, robot, [(name, q)])


def _surface(view: SimView) -> VineObstacles:
    """What a view's depth image saw, as obstacles named `<view> surface`."""
    return depth_surface_obstacles(view.depth_m, view.camera, name=f"{view.name} surface")


def station_obstacles(sim: SimSettings, vine: VineModel | None = None) -> VineObstacles:
    """What is known at a station before any image: the row's trellis, the trunk, the ground."""
    T_base_row = sim.scene.T_base_row.matrix()
    row = sim_row_description(sim.vine.trellis, vine)
    return trellis_obstacles(row, T_base_row).obstacles.merged(
        VineObstacles((floor_piece(float(T_base_row[2, 3])),))
    )


def plan_station_scan(
    robot: Robot,
    q_capture: np.ndarray,
    sim: SimSettings,
    planning: PlanningSettings,
    *,
    seen: VineObstacles | None = None,
    look: Callable[[PlannedView], VineObstacles] | None = None,
    vine: VineModel | None = None,
) -> ScanPlan:
    """The scan views of `planning.scan`, checked against what is known at the capture.

    That is the row's trellis (with `vine`'s trunk), the ground and `seen` (the capture's depth
    surface, `depth_surface_obstacles`, with the arrival view's). `look` takes a view once it is
    reached and returns what it saw (its depth surface): the moves after it are checked against
    that too.
    """
    obstacles = station_obstacles(sim, vine)
    if seen is not None:
        obstacles = obstacles.merged(seen)
    c = planning.collision
    checker = CollisionChecker.from_settings(robot, obstacles, c)
    observe = None
    if look is not None:
        known = [obstacles]

        def observe(view: PlannedView) -> CollisionChecker:
            known[0] = known[0].merged(look(view))
            return CollisionChecker.from_settings(robot, known[0], c)

    limits, dt, step = _move_timing(robot, planning)
    return plan_scan(
        robot,
        q_capture,
        checker,
        planning.scan,
        limits=limits,
        dt=dt,
        check_step_rad=step,
        ik_settings=planning.ik,
        observe=observe,
    )


def _move_timing(robot: Robot, planning: PlanningSettings) -> tuple[Limits, float, float]:
    """The scan moves' limits (`planning.timing` scales), control period [s], check step [rad]."""
    timing = planning.timing
    step = math.radians(planning.transit.check_step_deg)
    return timing.limits(robot.limits), 1.0 / timing.rate_for(robot.name), step


def sim_row_description(trellis: TrellisSettings, vine: VineModel | None = None) -> RowDescription:
    """The row description of the simulated trellis, as a grower measures the block once.

    The wires and posts `build_trellis` makes of `trellis` (a preset's stake, a row without
    wires), in the row frame, and the trunk of `vine` (`sim_trunk`), when given; the planner
    places them by each station's `T_base_row`.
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
    trunks = () if vine is None else tuple(t for c in vine.cordons if (t := sim_trunk(c)))
    return RowDescription(
        row=RowExtent(start_m=-half, end_m=half), wires=wires, posts=posts, trunks=trunks
    )


TRUNK_MIN_RISE = 0.7
"""A step of a cordon's centre line that rises at least this much per metre is still the trunk."""


def sim_trunk(cordon: Cordon) -> Trunk | None:
    """The trunk a cordon arm rises from the ground with, as a surveyed cylinder; None if none.

    The trunk is the arm's centre line from its foot (on the ground) up to its first step that
    rises less than `TRUNK_MIN_RISE` per metre (where it turns along the wire). The cylinder
    stands on the trunk's foot and holds every point of that stretch with its radius.
    """
    points, radii = cordon.tube.points, cordon.tube.radii
    if len(points) < 2 or points[0, 2] > 2.0 * float(radii[0]):
        return None
    steps = np.diff(points, axis=0)
    rising = steps[:, 2] >= TRUNK_MIN_RISE * np.linalg.norm(steps, axis=1)
    end = int(np.argmin(rising)) if not rising.all() else len(steps)
    if end == 0:
        return None
    stretch, widths = points[: end + 1], radii[: end + 1]
    foot = stretch[0, :2]
    reach = np.linalg.norm(stretch[:, :2] - foot, axis=1) + widths
    return Trunk(
        along_m=float(foot[1]),
        lateral_m=float(foot[0]),
        diameter_m=float(2.0 * reach.max()),
        height_m=float(stretch[-1, 2]),
    )

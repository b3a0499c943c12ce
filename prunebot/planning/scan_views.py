"""The scan of a station: further views of the vine taken by the eye-in-hand camera.

One capture sees part of the vine. At each station the arm also moves the camera to a few scan
views (`ScanSettings.views`) around the capture view, so that wood the capture does not see
(a cane leaving the image, one hidden behind a nearer cane) is seen from somewhere and joins the
planner's obstacles (`prunebot.localisation.view_fusion`).

A view is given in the capture camera's optical frame (x right, y down, z forward): the camera
moves `right_m` to the right and `up_m` up in the image plane, stays at the capture's distance,
and turns to look at the capture's aim point, `aim_distance_m` along the capture's optical axis
(so every view sees the same stretch of vine from another side; image-up stays the capture's).
It then turns about its own optical centre by `pan_deg` (about its image-down axis, positive
looks right) and then `tilt_deg` (about its new image-right axis, positive looks up): a view
turned so, with no move, sees the space beside the capture's image, where canes leaning out of
the row towards the arm stand.

`plan_scan` finds each view's configuration by inverse kinematics of the camera's parent frame
(`QPInverseKinematics`, seeded at the capture configuration, closed-form first on UR arms), and
checks it and the straight joint move from the configuration before it (else back through the
capture configuration, the way that move came, and out again) against the checker's scene, what is
known at the capture (`prunebot.pipeline.station_scan`: the row's trellis, the ground and the
surface the capture's depth image saw), densely, at the given check step. With `observe`, each
view is taken as soon as it is reached, and the moves after it are checked against what is known
then (the surfaces of the capture and of every view taken so far). A view that cannot be
reached, or whose configuration or move collides, is left out with its reason and the scan goes on
from the last view taken. The scan starts and ends at the capture configuration (straight from the
last view when that move is free, else back the way the scan came); each move is a jerk-limited
rest-to-rest motion (ruckig) within the robot's limits (`planning.timing` scales), and the scan time
is the sum of their durations. scan.json (`ScanPlan.to_dict`) keeps every view's route, so the moves
can be replayed and validated.

The arm arrives at a station in its travel configuration (`travel_configuration`): the capture
camera's pose moved `ScanSettings.arrival_back_m` back along its optical axis, found by the same
inverse kinematics, so that the shear stands back from the row while the platform moves. There
the camera takes an arrival view, and the move on to the capture configuration is checked
against what it saw (`plan_arrival`: the same straight, densely checked joint move). A cane
leaning out of the row into the shear's way at the capture is seen, and the capture is then
taken from the travel configuration instead. The arm leaves the station the way it came.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from pydantic import Field, field_validator
from scipy.spatial.transform import Rotation

from prunebot.camera import look_at
from prunebot.planning.cartesian_path import densify
from prunebot.planning.collision_world import CollisionChecker
from prunebot.planning.ik import IKSettings, QPInverseKinematics
from prunebot.planning.timing import Limits, rest_to_rest
from prunebot.robot.model import Robot
from prunebot.settings import Settings

ARRIVAL_VIEW = "arrival"
"""The name (and folder) of the view taken from the travel configuration on arrival."""


class ScanView(Settings):
    """One scan view: the camera's move from the capture view, in the capture's image plane."""

    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_-]+$", description="Folder-safe name.")
    right_m: float = Field(0.0, ge=-0.5, le=0.5, description="[m] to the right in the image")
    up_m: float = Field(0.0, ge=-0.5, le=0.5, description="[m] up in the image")
    pan_deg: float = Field(
        0.0, ge=-90.0, le=90.0, description="[deg] then turned about its centre, + looks right"
    )
    tilt_deg: float = Field(
        0.0, ge=-90.0, le=90.0, description="[deg] then turned about its centre, + looks up"
    )


class ScanSettings(Settings):
    """The scan views of a station (`planning.scan`); an empty list: the capture only."""

    views: list[ScanView] = Field(default_factory=list)
    aim_distance_m: float = Field(
        0.45, gt=0.05, le=3.0, description="[m] the views look at this point of the capture's axis"
    )
    position_tolerance_m: float = Field(
        0.002, gt=0.0, description="[m] a view's camera reached within this of its pose"
    )
    arrival_back_m: float = Field(
        0.15,
        ge=0.0,
        le=0.5,
        description="[m] the arm arrives with the camera this far back along the capture's "
        "axis and looks before it moves on to the capture (0: it arrives at the capture)",
    )

    @field_validator("views")
    @classmethod
    def _names_differ(cls, views: list[ScanView]) -> list[ScanView]:
        names = [v.name for v in views]
        repeated = sorted({n for n in names if names.count(n) > 1})
        if repeated:
            raise ValueError(f"scan view names must differ (each is a folder): {repeated}")
        if ARRIVAL_VIEW in names:
            raise ValueError(f"{ARRIVAL_VIEW!r} names the arrival view; give the view another name")
        return views


@dataclass(frozen=True)
class PlannedView:
    """A scan view taken.

    Attributes:
        name: the view's name.
        q: its configuration [rad], shape (nq,).
        T_base_camera: its camera pose, shape (4, 4).
        route: the configurations the move there passes, from the one before, shape (K, nq).
        move_s: the move's duration [s] (rest to rest through `route`).

    """

    name: str
    q: np.ndarray
    T_base_camera: np.ndarray
    route: np.ndarray
    move_s: float


@dataclass(frozen=True)
class Arrival:
    """How the arm came to its capture configuration at a station.

    Attributes:
        q_travel: the travel configuration [rad], shape (nq,), or None when out of reach.
        route: the move from the travel to the capture configuration, shape (K, nq); None
            when it was not taken.
        move_s: that move's duration [s] (0 when not taken).
        problem: why the move was not taken (out of reach, or what blocks it), or None.

    """

    q_travel: np.ndarray | None
    route: np.ndarray | None = None
    move_s: float = 0.0
    problem: str | None = None

    @property
    def blocked(self) -> bool:
        """The travel configuration was reached but the way on to the capture is not free."""
        return self.q_travel is not None and self.route is None

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready dictionary (scan.json's `arrival`)."""
        return {
            "q_travel": None if self.q_travel is None else [float(x) for x in self.q_travel],
            "route": None if self.route is None else np.asarray(self.route).tolist(),
            "move_s": self.move_s,
            "problem": self.problem,
        }


@dataclass(frozen=True)
class ScanPlan:
    """The views of a station's scan, in the order taken, and the views left out.

    Attributes:
        views: the views taken (the capture and the arrival view not included).
        skipped: view name -> why it was left out.
        scan_time_s: the moves capture -> views -> capture, and the arrival's move there and
            back when it was taken [s].
        return_route: the move from the last view back to the capture, shape (K, nq).
        arrival: how the arm came to the capture (None: it arrived there directly).

    """

    views: tuple[PlannedView, ...]
    skipped: dict[str, str] = field(default_factory=dict)
    scan_time_s: float = 0.0
    return_route: np.ndarray | None = None
    arrival: Arrival | None = None

    def with_arrival(self, arrival: Arrival | None) -> ScanPlan:
        """The scan with `arrival` in it: its move there and back added to the scan time."""
        if arrival is None:
            return self
        total = self.scan_time_s + 2.0 * arrival.move_s
        return dataclasses.replace(self, scan_time_s=float(total), arrival=arrival)

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready dictionary (scan.json)."""
        return {
            "arrival": None if self.arrival is None else self.arrival.to_dict(),
            "views": [
                {
                    "name": v.name,
                    "q": [float(x) for x in v.q],
                    "T_base_camera": np.asarray(v.T_base_camera).tolist(),
                    "route": np.asarray(v.route).tolist(),
                    "move_s": v.move_s,
                }
                for v in self.views
            ],
            "return_route": None if self.return_route is None else self.return_route.tolist(),
            "skipped": dict(self.skipped),
            "scan_time_s": self.scan_time_s,
        }


def view_camera_pose(
    T_base_capture: np.ndarray, view: ScanView, aim_distance_m: float
) -> np.ndarray:
    """T_base_camera of `view` from the capture camera's pose (see the module docstring)."""
    T = np.asarray(T_base_capture, dtype=float)
    right, down, forward = T[:3, 0], T[:3, 1], T[:3, 2]
    aim = T[:3, 3] + aim_distance_m * forward
    eye = T[:3, 3] + view.right_m * right - view.up_m * down
    T_view = look_at(eye=eye, target=aim, up=-down)
    T_view[:3, :3] = T_view[:3, :3] @ _turn(view.pan_deg, view.tilt_deg)
    return T_view


def _turn(pan_deg: float, tilt_deg: float) -> np.ndarray:
    """R_view_turned: pan about the optical frame's y (down), then tilt about the new x (right)."""
    turned: np.ndarray = Rotation.from_euler("YX", [pan_deg, tilt_deg], degrees=True).as_matrix()
    return turned


def plan_scan(
    robot: Robot,
    q_capture: np.ndarray,
    checker: CollisionChecker,
    settings: ScanSettings,
    *,
    limits: Limits,
    dt: float,
    check_step_rad: float,
    ik_settings: IKSettings | None = None,
    observe: Callable[[PlannedView], CollisionChecker] | None = None,
) -> ScanPlan:
    """Reach, check and time the scan views of `settings` from `q_capture` (module docstring).

    `ik_settings`: the solver's settings (default: IKSettings()); the camera pose is asked for
    exactly (no roll flip, no approach cone). `observe`: takes a view once it is reached and
    returns the checker the later moves (and the way back) are checked with, holding what is
    known then; without it every move is checked with `checker`.
    """
    q_capture = np.asarray(q_capture, dtype=float)
    T_capture = np.asarray(robot.camera_pose(q_capture).homogeneous, dtype=float)
    ik = _camera_ik(robot, ik_settings)
    T_camera_parent = robot.T_parent_camera.inverse()
    taken: list[PlannedView] = []
    skipped: dict[str, str] = {}
    q_here = q_capture
    for view in settings.views:
        T_view = view_camera_pose(T_capture, view, settings.aim_distance_m)
        found = _reach(robot, ik, T_view, T_camera_parent, q_capture, settings)
        if isinstance(found, str):
            skipped[view.name] = found
            continue
        route = _route(checker, q_here, q_capture, found, check_step_rad)
        if isinstance(route, str):
            skipped[view.name] = route
            continue
        move = sum(rest_to_rest(a, b, limits, dt=dt).duration for a, b in itertools.pairwise(route))
        taken.append(PlannedView(view.name, found, T_view, np.array(route), move))
        q_here = found
        if observe is not None:
            checker = observe(taken[-1])
    if not taken:
        return ScanPlan((), skipped)
    back = _way_back(checker, taken, q_capture, check_step_rad)
    duration = sum(rest_to_rest(a, b, limits, dt=dt).duration for a, b in itertools.pairwise(back))
    total = sum(v.move_s for v in taken) + duration
    return ScanPlan(tuple(taken), skipped, float(total), back)


def travel_configuration(
    robot: Robot,
    q_capture: np.ndarray,
    settings: ScanSettings,
    ik_settings: IKSettings | None = None,
) -> np.ndarray | str:
    """The travel configuration: the camera `arrival_back_m` behind its capture pose, or why not.

    Same orientation, moved back along the capture camera's optical axis; inverse kinematics
    as for the scan views, seeded at the capture configuration.
    """
    q_capture = np.asarray(q_capture, dtype=float)
    T_view = np.asarray(robot.camera_pose(q_capture).homogeneous, dtype=float)
    T_view[:3, 3] -= settings.arrival_back_m * T_view[:3, 2]
    found = _reach(
        robot,
        _camera_ik(robot, ik_settings),
        T_view,
        robot.T_parent_camera.inverse(),
        q_capture,
        settings,
    )
    if isinstance(found, str):
        return f"travel pose: {found}"
    return found


def plan_arrival(
    checker: CollisionChecker,
    q_travel: np.ndarray,
    q_capture: np.ndarray,
    *,
    limits: Limits,
    dt: float,
    check_step_rad: float,
) -> Arrival:
    """The move from `q_travel` on to `q_capture`, checked with `checker` (what the arrival saw)."""
    problem = _move_problem(checker, q_travel, q_capture, check_step_rad)
    if problem is not None:
        return Arrival(np.asarray(q_travel, dtype=float), problem=f"way to the capture: {problem}")
    route = np.vstack([q_travel, q_capture]).astype(float)
    move = rest_to_rest(route[0], route[1], limits, dt=dt).duration
    return Arrival(route[0], route, float(move))


def _camera_ik(robot: Robot, ik_settings: IKSettings | None) -> QPInverseKinematics:
    """IK of the camera's parent frame, asked for the camera pose exactly."""
    exact = (ik_settings or IKSettings()).model_copy(
        update={"allow_roll_flip": False, "approach_cone_deg": 0.0}
    )
    return QPInverseKinematics(robot, exact, frame=robot.spec.camera_mount.parent_frame)


def _reach(
    robot: Robot,
    ik: QPInverseKinematics,
    T_view: np.ndarray,
    T_camera_parent: pin.SE3,
    q_seed: np.ndarray,
    settings: ScanSettings,
) -> np.ndarray | str:
    """The configuration that puts the camera at `T_view`, or why none was found."""
    target = pin.SE3(T_view[:3, :3], T_view[:3, 3]) * T_camera_parent
    result = ik.solve(target, q_seed)
    if not result.success:
        return f"camera pose out of reach ({result.reason or 'no IK solution'})"
    reached = np.asarray(robot.camera_pose(result.q).homogeneous, dtype=float)
    error = float(np.linalg.norm(reached[:3, 3] - T_view[:3, 3]))
    if error > settings.position_tolerance_m:
        return f"camera pose missed by {error * 1000:.1f} mm"
    return np.asarray(result.q, dtype=float)


def _way_back(
    checker: CollisionChecker,
    taken: list[PlannedView],
    q_capture: np.ndarray,
    check_step_rad: float,
) -> np.ndarray:
    """From the last view to the capture: straight when free, else the way the scan came."""
    q_last = taken[-1].q
    if _move_problem(checker, q_last, q_capture, check_step_rad) is None:
        return np.vstack([q_last, q_capture])
    came = np.vstack([taken[0].route] + [v.route[1:] for v in taken[1:]])
    back = came[::-1]
    keep = np.r_[True, np.any(back[1:] != back[:-1], axis=1)]
    return np.asarray(back[keep])


def _route(
    checker: CollisionChecker,
    q_from: np.ndarray,
    q_capture: np.ndarray,
    q_to: np.ndarray,
    check_step_rad: float,
) -> list[np.ndarray] | str:
    """The configurations of a free move to `q_to`: straight, else back through the capture."""
    problem = _move_problem(checker, q_from, q_to, check_step_rad)
    if problem is None:
        return [q_from, q_to]
    if np.array_equal(q_from, q_capture):
        return problem
    if _move_problem(checker, q_capture, q_to, check_step_rad) is None:
        return [q_from, q_capture, q_to]  # back the way it came, then out again
    return problem


def _move_problem(
    checker: CollisionChecker, q_from: np.ndarray, q_to: np.ndarray, check_step_rad: float
) -> str | None:
    """Why the straight joint move `q_from` -> `q_to` cannot be taken, or None."""
    path = densify(np.vstack([q_from, q_to]), max_step=check_step_rad)
    hit = checker.path_contact(path)
    if hit is None:
        return None
    index, contact = hit
    where = "at the view" if index == len(path) - 1 else "on the move there"
    return f"collision {where} ({contact})"

"""Time parameterisation of joint motions: timed segments a trajectory is assembled from.

- `rest_to_rest`: ruckig, state to state (never `intermediate_positions`: the PyPI build then calls
  a cloud service), jerk-limited, phase-synchronised so that the path is the straight joint-space
  segment the transit planner checked; durations are whole multiples of the controller period.
- `through_waypoints`: ruckig state to state through a polyline's vertices without stopping at
  them (velocities chosen per corner), for via and RRT transits.
- `time_path`: toppra for a multi-waypoint path (approach/retreat lines, RRT paths). Waypoints are
  de-duplicated and parameterised by cumulative joint distance; toppra (joint velocity and
  acceleration constraints at `margin` x the limits, joint velocities tightened where the TCP
  speed is capped) gives the time-optimal path-speed profile, or None, which raises. Toppra's
  constant-acceleration profile has acceleration steps (unbounded jerk), so the path parameter is
  then smoothed by a moving average of width `window` [s] (2 x max(a/j) over the joints): this
  keeps path speed and acceleration bounded by their pre-filter values, starts and ends with zero
  acceleration, and bounds the path jerk by 2 s_ddot_max / window. Finally the segment is sampled
  at the controller period / 4 and, if any joint velocity, acceleration, finite-difference jerk or
  the TCP speed cap (approach lines) is above its limit, slowed down uniformly (time scale k:
  velocity / k, acceleration / k^2, jerk / k^3) until every sample passes.
- `Reversed`: a segment run backwards in time (the retreat is the approach reversed: with limits
  symmetric in sign, the time-optimal profile of a reversed path is the reversed profile).
- `hold`: a constant configuration (the shear's dwell at the cut).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import ruckig
import toppra
import toppra.algorithm as toppra_algorithm
import toppra.constraint as toppra_constraint

from prunebot.errors import InvalidInputError, PlanningError
from prunebot.geometry import polyline_arc_lengths
from prunebot.robot.model import JointLimits

toppra.setup_logging("WARNING")

_MAX_RESCALES = 8


class TimedSegment(Protocol):
    """A motion of known duration that can be evaluated at any time in [0, duration]."""

    @property
    def duration(self) -> float:
        """Length [s]."""
        ...

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities, accelerations at times `t` (N,), each of shape (N, nq)."""
        ...


@dataclass(frozen=True)
class Hold:
    """Standing still at `q` for `duration` [s]."""

    q: np.ndarray
    duration: float

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Constant position, zero velocity and acceleration."""
        q = np.tile(self.q, (len(t), 1))
        return q, np.zeros_like(q), np.zeros_like(q)


@dataclass(frozen=True)
class Reversed:
    """`segment` run backwards: q(T - t), -qd(T - t), qdd(T - t)."""

    segment: TimedSegment

    @property
    def duration(self) -> float:
        """Length [s], the segment's own."""
        return self.segment.duration

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The segment's samples at the mirrored times, velocities negated."""
        q, qd, qdd = self.segment.evaluate(self.duration - np.asarray(t, dtype=float))
        return q, -qd, qdd


@dataclass(frozen=True)
class RuckigSegment:
    """A ruckig trajectory between two states, possibly slowed by `time_scale` (>= 1)."""

    trajectory: ruckig.Trajectory
    time_scale: float
    duration: float

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sample ruckig's trajectory (at t / time_scale, derivatives scaled accordingly)."""
        k = self.time_scale
        rows = [
            self.trajectory.at_time(float(min(max(ti / k, 0.0), self.trajectory.duration)))
            for ti in t
        ]
        q = np.array([row[0] for row in rows])
        qd = np.array([row[1] for row in rows]) / k
        qdd = np.array([row[2] for row in rows]) / k**2
        return q, qd, qdd


@dataclass(frozen=True)
class PathSegment:
    """A path q(s) (toppra spline) timed by a smoothed toppra profile s(t), slowed by a scale.

    `grid_t`, `grid_s`, `grid_sd`, `grid_sdd`: toppra's piecewise-constant-acceleration profile
    (times [s], path positions, speeds and accelerations per interval); `window` [s] is the
    moving-average width; `time_scale` (>= 1) slows the whole segment down.
    """

    path: toppra.SplineInterpolator
    grid_t: np.ndarray
    grid_s: np.ndarray
    grid_sd: np.ndarray
    grid_sdd: np.ndarray
    grid_integral: np.ndarray
    window: float
    time_scale: float

    @property
    def duration(self) -> float:
        """Length [s]: toppra's duration plus the window, times the scale."""
        return float((self.grid_t[-1] + self.window) * self.time_scale)

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Q = P(s_f), qd = P'(s_f) sd_f, qdd = P''(s_f) sd_f^2 + P'(s_f) sdd_f (scaled)."""
        k = self.time_scale
        tau = np.asarray(t, dtype=float) / k
        s, sd, sdd = self._filtered(tau)
        d1 = self.path(s, 1)
        q = self.path(s)
        qd = d1 * sd[:, None]
        qdd = self.path(s, 2) * (sd**2)[:, None] + d1 * sdd[:, None]
        return q, qd / k, qdd / k**2

    def _raw(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Toppra's s(t), sd(t) and the integral of s over [0, t] (s held at its ends)."""
        T = self.grid_t[-1]
        clipped = np.clip(tau, 0.0, T)
        i = np.clip(
            np.searchsorted(self.grid_t, clipped, side="right") - 1, 0, len(self.grid_sdd) - 1
        )
        h = clipped - self.grid_t[i]
        a = self.grid_sdd[i]
        s = self.grid_s[i] + self.grid_sd[i] * h + 0.5 * a * h**2
        sd = self.grid_sd[i] + a * h
        integral = (
            self.grid_integral[i] + self.grid_s[i] * h + self.grid_sd[i] * h**2 / 2 + a * h**3 / 6
        )
        after = np.maximum(tau - T, 0.0)
        integral = np.where(tau < 0.0, 0.0, integral + self.grid_s[-1] * after)
        sd = np.where((tau < 0.0) | (tau > T), 0.0, sd)
        s = np.where(tau < 0.0, 0.0, s)
        return s, sd, integral

    def _filtered(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = self.window
        if w <= 0.0:
            s, sd, _ = self._raw(tau)
            return s, sd, np.zeros_like(s)
        s_now, sd_now, i_now = self._raw(tau)
        s_then, sd_then, i_then = self._raw(tau - w)
        return (i_now - i_then) / w, (s_now - s_then) / w, (sd_now - sd_then) / w


@dataclass(frozen=True)
class Limits:
    """The limits a segment is timed against: velocity, acceleration, jerk, each (nq,)."""

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray

    @classmethod
    def of(
        cls,
        limits: JointLimits,
        *,
        velocity: float = 1.0,
        acceleration: float = 1.0,
        jerk: float = 1.0,
    ) -> Limits:
        """Robot limits times the given fractions."""
        return cls(
            limits.velocity * velocity, limits.acceleration * acceleration, limits.jerk * jerk
        )


def rest_to_rest(
    q_start: np.ndarray, q_goal: np.ndarray, limits: Limits, *, dt: float
) -> RuckigSegment:
    """A jerk-limited straight joint motion from rest to rest (ruckig, phase synchronisation)."""
    zero = np.zeros(len(q_start))
    return _state_to_state(q_start, zero, q_goal, zero, limits, dt=dt, straight=True)


def through_waypoints(
    waypoints: np.ndarray, limits: Limits, *, dt: float, speed_fraction: float = 0.5
) -> list[RuckigSegment]:
    """Ruckig segments from rest through every waypoint (K, nq) to rest, without stopping.

    Each interior waypoint is passed with a velocity along the bisector of its two edges, scaled
    by how straight the corner is (zero at a right angle or sharper), to at most `speed_fraction`
    of each joint's velocity limit, and no faster than the shorter edge lets the joints stop
    (v^2 <= a d). Velocity and acceleration are continuous at every waypoint (zero acceleration
    there). Between waypoints ruckig's time-synchronised motion leaves the straight edge: the
    caller must check the samples for collisions.
    """
    points = np.asarray(waypoints, dtype=float)
    velocities = [np.zeros(points.shape[1])]
    for before, here, after in zip(points[:-2], points[1:-1], points[2:], strict=True):
        velocities.append(_pass_velocity(here - before, after - here, limits, speed_fraction))
    velocities.append(np.zeros(points.shape[1]))
    ends = zip(points[:-1], velocities[:-1], points[1:], velocities[1:], strict=True)
    return [_state_to_state(a, va, b, vb, limits, dt=dt, straight=False) for a, va, b, vb in ends]


def _pass_velocity(
    d_in: np.ndarray, d_out: np.ndarray, limits: Limits, speed_fraction: float
) -> np.ndarray:
    """The velocity [rad/s] (nq,) a blended motion passes a corner with (see through_waypoints)."""
    n_in, n_out = float(np.linalg.norm(d_in)), float(np.linalg.norm(d_out))
    if n_in < 1e-9 or n_out < 1e-9:
        return np.zeros_like(d_in)
    u_in, u_out = d_in / n_in, d_out / n_out
    straightness = float(u_in @ u_out)
    if straightness <= 0.0:
        return np.zeros_like(d_in)
    direction = (u_in + u_out) / float(np.linalg.norm(u_in + u_out))
    with np.errstate(divide="ignore"):
        by_limit = np.where(
            np.abs(direction) > 1e-12, speed_fraction * limits.velocity / np.abs(direction), np.inf
        )
    by_stop = math.sqrt(float(np.min(limits.acceleration)) * min(n_in, n_out))
    return direction * straightness * min(float(np.min(by_limit)), by_stop)


def _state_to_state(
    q_start: np.ndarray,
    v_start: np.ndarray,
    q_goal: np.ndarray,
    v_goal: np.ndarray,
    limits: Limits,
    *,
    dt: float,
    straight: bool,
) -> RuckigSegment:
    """Ruckig from (q, v, a = 0) to (q, v, a = 0); `straight`: phase synchronised (a line)."""
    n = len(q_start)
    otg = ruckig.Ruckig(n, dt)
    parameters = ruckig.InputParameter(n)
    parameters.current_position = [float(v) for v in q_start]
    parameters.target_position = [float(v) for v in q_goal]
    parameters.current_velocity = [float(v) for v in v_start]
    parameters.current_acceleration = [0.0] * n
    parameters.target_velocity = [float(v) for v in v_goal]
    parameters.target_acceleration = [0.0] * n
    parameters.max_velocity = [float(v) for v in limits.velocity]
    parameters.max_acceleration = [float(v) for v in limits.acceleration]
    parameters.max_jerk = [float(v) for v in limits.jerk]
    parameters.synchronization = (
        ruckig.Synchronization.Phase if straight else ruckig.Synchronization.Time
    )
    parameters.duration_discretization = ruckig.DurationDiscretization.Discrete
    trajectory = ruckig.Trajectory(n)
    result = otg.calculate(parameters, trajectory)
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise PlanningError(f"ruckig could not time the segment: {result}")
    return RuckigSegment(trajectory, 1.0, _whole_periods(trajectory.duration, dt))


def transit_duration(
    q_start: np.ndarray, q_goal: np.ndarray, limits: Limits, *, dt: float
) -> float:
    """Duration [s] of `rest_to_rest` (the ordering's edge cost)."""
    return rest_to_rest(q_start, q_goal, limits, dt=dt).duration


def time_path(
    waypoints: np.ndarray,
    limits: Limits,
    *,
    dt: float,
    margin: float,
    gridpoints: int = 100,
    tcp_distance: np.ndarray | None = None,
    tcp_speed: float | None = None,
) -> PathSegment:
    """Time a joint path (K, nq) from rest to rest with toppra (see the module docstring).

    Args:
        waypoints: joint positions along the path.
        limits: the limits to respect.
        dt: controller period [s]; the duration is rounded up to whole periods.
        margin: toppra sees `margin` x the velocity and acceleration limits.
        gridpoints: toppra's grid size.
        tcp_distance: TCP distance [m] travelled at each waypoint, shape (K,), for the speed cap.
        tcp_speed: TCP speed cap [m/s] (needs `tcp_distance`).

    """
    points, distance = _deduplicate(np.asarray(waypoints, dtype=float), tcp_distance)
    if len(points) < 2:
        raise InvalidInputError("a timed path needs two distinct waypoints")
    s_way = polyline_arc_lengths(points)
    path = toppra.SplineInterpolator(s_way, points)
    velocity = np.column_stack((-limits.velocity, limits.velocity)) * margin
    acceleration = np.column_stack((-limits.acceleration, limits.acceleration)) * margin
    grid = np.linspace(0.0, s_way[-1], max(gridpoints, len(points)))
    constraints = [
        _velocity_constraint(path, velocity, s_way, distance, tcp_speed, grid),
        toppra_constraint.JointAccelerationConstraint(
            acceleration, discretization_scheme=toppra_constraint.DiscretizationType.Interpolation
        ),
    ]
    algorithm = toppra_algorithm.TOPPRA(
        constraints, path, gridpoints=grid, parametrizer="ParametrizeConstAccel"
    )
    profile = algorithm.compute_parameterization(0.0, 0.0)
    sd_squared = profile[1] if profile is not None else None
    if sd_squared is None or not np.all(np.isfinite(sd_squared)):
        raise PlanningError("toppra found no feasible time parameterisation of the path")
    window = 2.0 * float(np.max(limits.acceleration / limits.jerk))
    segment = _segment(path, grid, np.sqrt(np.maximum(sd_squared, 0.0)), window)
    scale = _fit_scale(segment, limits, dt=dt, s_way=s_way, distance=distance, tcp_speed=tcp_speed)
    total = _whole_periods(segment.duration * scale, dt)
    return _scaled(segment, total / (segment.grid_t[-1] + window))


def _velocity_constraint(
    path: toppra.SplineInterpolator,
    velocity: np.ndarray,
    s_way: np.ndarray,
    distance: np.ndarray | None,
    tcp_speed: float | None,
    grid: np.ndarray,
) -> toppra_constraint.Constraint:
    """Joint velocity bounds (nq, 2), tightened along the path where the TCP speed is capped.

    The TCP moves |d'(s)| sd metres per second (d: TCP distance along the path), joint i moves
    |q_i'(s)| sd; bounding each joint by cap |q_i'(s)| / |d'(s)| bounds sd by cap / |d'(s)|,
    so toppra cruises at the cap instead of the whole profile being slowed down afterwards. The
    bounds are computed for the whole `grid` at once; toppra asks for them at its grid points.
    """
    if tcp_speed is None or distance is None:
        return toppra_constraint.JointVelocityConstraint(velocity)
    slope = np.abs(np.gradient(distance, s_way))
    d_slope = np.maximum(np.interp(grid, s_way, slope), 1e-9)
    capped = tcp_speed * np.abs(path(grid, 1)) / d_slope[:, None] + 1e-9
    upper = np.minimum(velocity[:, 1][None, :], capped)
    table: np.ndarray = np.stack((-upper, upper), axis=2)  # (N, nq, 2)

    def bounds(s: float) -> np.ndarray:
        i = int(np.clip(np.searchsorted(grid, s), 0, len(grid) - 1))
        if i > 0 and s - grid[i - 1] < grid[i] - s:
            i -= 1
        row: np.ndarray = table[i]
        return row

    return toppra_constraint.JointVelocityConstraintVarying(bounds)


def _deduplicate(
    points: np.ndarray, distance: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray | None]:
    keep = np.concatenate(([True], np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-9))
    return points[keep], (distance[keep] if distance is not None else None)


def _segment(
    path: toppra.SplineInterpolator, grid: np.ndarray, sd: np.ndarray, window: float
) -> PathSegment:
    ds = np.diff(grid)
    speed_sum = sd[:-1] + sd[1:]
    if np.any(speed_sum <= 0.0):
        raise PlanningError("toppra's profile stops inside the path")
    dt = 2.0 * ds / speed_sum
    sdd = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)
    t = np.concatenate(([0.0], np.cumsum(dt)))
    integral = np.concatenate(
        ([0.0], np.cumsum(grid[:-1] * dt + sd[:-1] * dt**2 / 2.0 + sdd * dt**3 / 6.0))
    )
    return PathSegment(
        path=path,
        grid_t=t,
        grid_s=grid,
        grid_sd=sd,
        grid_sdd=np.append(sdd, 0.0)[:-1],
        grid_integral=integral,
        window=window,
        time_scale=1.0,
    )


def _scaled(segment: PathSegment, scale: float) -> PathSegment:
    return PathSegment(
        path=segment.path,
        grid_t=segment.grid_t,
        grid_s=segment.grid_s,
        grid_sd=segment.grid_sd,
        grid_sdd=segment.grid_sdd,
        grid_integral=segment.grid_integral,
        window=segment.window,
        time_scale=scale,
    )


def _fit_scale(
    segment: PathSegment,
    limits: Limits,
    *,
    dt: float,
    s_way: np.ndarray,
    distance: np.ndarray | None,
    tcp_speed: float | None,
) -> float:
    """The smallest uniform slow-down (>= 1) under which every fine sample is within limits."""
    scale = 1.0
    for _ in range(_MAX_RESCALES):
        candidate = _scaled(segment, scale)
        fine = dt / 4.0
        t = np.arange(0.0, candidate.duration + fine, fine)
        _, qd, qdd = candidate.evaluate(t)
        jerk = np.diff(qdd, axis=0) / fine
        ratios = [
            float(np.max(np.abs(qd) / limits.velocity)),
            math.sqrt(float(np.max(np.abs(qdd) / limits.acceleration))),
            float(np.max(np.abs(jerk) / limits.jerk)) ** (1.0 / 3.0),
        ]
        if tcp_speed is not None and distance is not None:
            s, sd, _ = candidate._filtered(t / scale)
            slope = np.gradient(distance, s_way) if len(s_way) > 1 else np.zeros(1)
            speed = np.abs(np.interp(s, s_way, slope) * sd / scale)
            ratios.append(float(np.max(speed)) / tcp_speed)
        worst = max(ratios)
        if worst <= 0.99:
            return scale
        scale *= max(worst / 0.99, 1.01)
    return scale


def _whole_periods(duration: float, dt: float) -> float:
    return float(max(1, math.ceil(duration / dt - 1e-9)) * dt)

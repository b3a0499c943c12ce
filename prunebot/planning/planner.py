"""`plan_cuts`: cut targets + robot + scene -> a `CutPlan` whose trajectory passed the safety gate.

Stages: candidates (IK branches, approach lines, collision checks per target), dominance (cuts
whose wood a lower cut removes are skipped), ordering (ruckig transit times between pre-cut
states), transits (straight or RRTConnect), timing (ruckig / toppra) and the safety gate. When the
gate or a transit fails for a cut, the plan is made again with that cut's next candidate (its
other ways to be cut, best first); a cut whose candidates all failed is dropped with the reason
(at most `gate.max_replans` cuts), and a plan that still fails raises `PlanningError`, so no
unchecked trajectory is ever returned.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from prunebot.errors import InvalidInputError, PlanningError
from prunebot.formats.targets import CutTarget, check_unique_ids
from prunebot.planning.cartesian_path import track_line
from prunebot.planning.collision_world import CollisionChecker, ExceptionZone, Throat
from prunebot.planning.cut_candidates import CandidateGenerator, CutCandidate, TargetCandidates
from prunebot.planning.cut_plan import CutPlan, PlannedCut, PlanStatistics, SkippedCut
from prunebot.planning.ordering import (
    Ordering,
    OrderingProblem,
    dominated_cuts,
    held_karp,
    naive_ordering,
    order_cuts,
)
from prunebot.planning.planning_settings import PlanningSettings
from prunebot.planning.safety_gate import GateReport, check_trajectory
from prunebot.planning.timing import (
    Hold,
    Limits,
    Reversed,
    TimedSegment,
    rest_to_rest,
    through_waypoints,
    time_path,
    transit_duration,
)
from prunebot.planning.trajectory import JointTrajectory, PlannedSegment, assemble
from prunebot.planning.transit import TransitPath, TransitPlanner
from prunebot.planning.vine_obstacles import VineObstacles
from prunebot.progress import ProgressCallback, no_progress
from prunebot.robot.model import Robot

logger = logging.getLogger(__name__)


@dataclass
class _Context:
    robot: Robot
    settings: PlanningSettings
    checker: CollisionChecker
    transit: TransitPlanner
    limits: Limits
    dt: float
    q_start: np.ndarray
    stage_times: dict[str, float]
    transit_cache: dict[tuple[bytes, bytes], TransitPath]
    retract_cache: dict[bytes, np.ndarray | None]


def plan_cuts(
    targets: Sequence[CutTarget],
    robot: Robot,
    obstacles: VineObstacles | None = None,
    settings: PlanningSettings | None = None,
    *,
    q_start: np.ndarray | None = None,
    order_policy: str | None = None,
    progress: ProgressCallback = no_progress,
) -> CutPlan:
    """Plan every cut of `targets` for `robot` among `obstacles` (see the module docstring)."""
    started = time.perf_counter()
    settings = settings or PlanningSettings()
    check_unique_ids(targets)
    context = _context(robot, obstacles, settings, q_start)
    if context.checker.in_collision(context.q_start):
        contact = context.checker.contact(context.q_start)
        raise InvalidInputError(f"the start configuration is in collision ({contact})")
    skipped: list[SkippedCut] = []
    reachable = _candidates(context, targets, skipped, progress)
    skipped = _prefer_dominance(targets, reachable, skipped)
    policy = order_policy or settings.ordering.policy
    replans = retries = 0
    while True:
        plan = _attempt(context, reachable, skipped, policy, progress)
        cut_id, reason = plan.failure
        if cut_id is None:
            break
        if cut_id not in reachable:
            raise PlanningError(f"the plan does not pass the safety gate: {reason}")
        others = _other_candidates(reachable[cut_id], plan)
        if others is not None:
            logger.info("cut %s: trying its next candidate (%s)", cut_id, reason)
            reachable = {**reachable, cut_id: others}
            retries += 1
            continue
        if replans >= settings.gate.max_replans:
            raise PlanningError(f"the plan does not pass the safety gate: {reason}")
        logger.info("dropping cut %s: %s", cut_id, reason)
        skipped.append(SkippedCut(cut_id, reason))
        reachable = {k: v for k, v in reachable.items() if k != cut_id}
        replans += 1
    return _finish(context, plan, skipped, replans, retries, started, targets)


def _other_candidates(found: TargetCandidates, attempt: _Attempt) -> TargetCandidates | None:
    """The target's candidates without the one `attempt` failed with; None when none is left."""
    used = [c for tc, c in attempt.cuts if tc.target.id == found.target.id]
    left = [c for c in found.candidates if not any(c is u for u in used)]
    if not left or len(left) == len(found.candidates):
        return None
    return dataclasses.replace(found, candidates=left)


@dataclass
class _Attempt:
    ordering: Ordering
    naive_cost: float
    optimal_cost: float | None
    cuts: list[tuple[TargetCandidates, CutCandidate]]
    trajectory: JointTrajectory | None
    gate: object
    failure: tuple[str | None, str]
    dominated: dict[str, str]
    transit_methods: Counter[str]


def _context(
    robot: Robot,
    obstacles: VineObstacles | None,
    settings: PlanningSettings,
    q_start: np.ndarray | None,
) -> _Context:
    c = settings.collision
    checker = CollisionChecker(
        robot,
        obstacles,
        margin=c.margin_m,
        jaw_geometries=c.jaw_geometries,
        self_collision=c.self_collision,
        convex_hulls=c.convex_hulls,
        throat=Throat(c.throat_opening_m, c.throat_thickness_m, c.throat_depth_m),
    )
    t = settings.transit
    planner = TransitPlanner(
        checker,
        check_step=float(np.radians(t.check_step_deg)),
        max_checks=t.rrt_max_checks,
        simplify_max_checks=t.simplify_max_checks,
        planner_range=t.rrt_range_rad,
        random_seed=t.random_seed,
        attempts=t.rrt_attempts,
    )
    timing = settings.timing
    limits = timing.limits(robot.limits)
    start = robot.q_home if q_start is None else robot.check_configuration(q_start)
    return _Context(
        robot=robot,
        settings=settings,
        checker=checker,
        transit=planner,
        limits=limits,
        dt=1.0 / timing.rate_for(robot.name),
        q_start=start.copy(),
        stage_times={},
        transit_cache={},
        retract_cache={},
    )


def _timed(context: _Context, stage: str) -> Callable[[], None]:
    begun = time.perf_counter()

    def stop() -> None:
        context.stage_times[stage] = context.stage_times.get(stage, 0.0) + (
            time.perf_counter() - begun
        )

    return stop


def _candidates(
    context: _Context,
    targets: Sequence[CutTarget],
    skipped: list[SkippedCut],
    report: ProgressCallback,
) -> dict[str, TargetCandidates]:
    stop = _timed(context, "candidates")
    s = context.settings
    generator = CandidateGenerator(
        context.robot,
        context.checker,
        s.candidates,
        exception_radius=s.collision.exception_radius_m,
        check_step=float(np.radians(s.transit.check_step_deg)),
        ik_settings=s.ik,
        targets=targets,
    )
    reachable: dict[str, TargetCandidates] = {}
    for i, target in enumerate(targets):
        found = generator.for_target(target, context.q_start)
        if found.reason is None:
            reachable[target.id] = found
        else:
            skipped.append(SkippedCut(target.id, found.reason, found.search.to_dict()))
        report("candidates", i + 1, len(targets))
    stop()
    return reachable


def _prefer_dominance(
    targets: Sequence[CutTarget],
    reachable: dict[str, TargetCandidates],
    skipped: list[SkippedCut],
) -> list[SkippedCut]:
    """An unreachable cut whose wood a reachable cut removes is reported as dominated."""
    by_id = {t.id: t for t in targets}
    done = [c.target for c in reachable.values()]
    result = []
    for entry in skipped:
        reason = dominated_cuts([*done, by_id[entry.target_id]]).get(entry.target_id)
        result.append(dataclasses.replace(entry, reason=reason) if reason else entry)
    return result


def _attempt(
    context: _Context,
    reachable: dict[str, TargetCandidates],
    skipped: list[SkippedCut],
    policy: str,
    report: ProgressCallback,
) -> _Attempt:
    dominated = dominated_cuts([c.target for c in reachable.values()])
    active = [c for c in reachable.values() if c.target.id not in dominated]
    stop = _timed(context, "ordering")
    problem, nodes = _problem(context, active)
    o = context.settings.ordering
    ordering = order_cuts(
        problem, policy=policy, time_budget=o.local_search_time_s, exact_max=o.exact_max_cuts
    )
    naive = naive_ordering(problem).cost if active else 0.0
    optimal = held_karp(problem).cost if 0 < len(active) <= o.exact_max_cuts else None
    stop()
    report("ordering", 1, 1)
    cuts = [(active[problem.group[m]], nodes[m]) for m in ordering.candidates]
    attempt = _Attempt(ordering, naive, optimal, cuts, None, None, (None, ""), dominated, Counter())
    stop = _timed(context, "transits+timing")
    pieces = _pieces(context, cuts, attempt, report)
    stop()
    if attempt.failure[0] is not None:
        return attempt
    stop = _timed(context, "gate")
    trajectory = assemble(pieces, context.robot.joint_names, rate_hz=1.0 / context.dt)
    zones: dict[str, ExceptionZone] = {tc.target.id: c.zone for tc, c in cuts}
    gate = check_trajectory(
        trajectory, context.robot.limits, context.checker, zones, context.settings.gate
    )
    stop()
    report("gate", 1, 1)
    attempt.trajectory, attempt.gate = trajectory, gate
    if not gate.passed:
        first = gate.violations[0]
        attempt.failure = (
            first.cut_id,
            f"safety gate: {first.check} at t = {first.t:.3f} s: {first.detail}",
        )
    return attempt


def _problem(
    context: _Context, active: list[TargetCandidates]
) -> tuple[OrderingProblem, list[CutCandidate]]:
    nodes = [c for tc in active for c in tc.candidates]
    group = np.array([i for i, tc in enumerate(active) for _ in tc.candidates], dtype=np.int64)
    m = len(nodes)
    transit = np.zeros((m, m))
    start, finish = np.zeros(m), np.zeros(m)
    for a, node in enumerate(nodes):
        start[a] = transit_duration(context.q_start, node.q_precut, context.limits, dt=context.dt)
        if context.settings.return_home:
            finish[a] = start[a]
        for b in range(a + 1, m):
            if group[a] != group[b]:
                cost = transit_duration(
                    node.q_precut, nodes[b].q_precut, context.limits, dt=context.dt
                )
                transit[a, b] = transit[b, a] = cost
    targets = [tc.target for tc in active]
    return OrderingProblem(targets, group, transit, start, finish), nodes


def _pieces(
    context: _Context,
    cuts: list[tuple[TargetCandidates, CutCandidate]],
    attempt: _Attempt,
    report: ProgressCallback,
) -> list[PlannedSegment]:
    pieces: list[PlannedSegment] = []
    q = context.q_start
    s = context.settings
    for i, (tc, candidate) in enumerate(cuts):
        cut_id = tc.target.id
        transit = _transit(context, q, candidate.q_precut)
        if not transit.success:
            attempt.failure = (cut_id, f"no transit to the pre-cut pose: {transit.reason}")
            return pieces
        attempt.transit_methods[transit.method] += 1
        pieces += _transit_pieces(context, transit, cut_id)
        approach = time_path(
            candidate.approach_path,
            context.limits,
            dt=context.dt,
            margin=s.timing.path_limit_margin,
            gridpoints=s.timing.toppra_gridpoints,
            tcp_distance=candidate.approach_distance,
            tcp_speed=s.candidates.approach_speed_m_s,
        )
        retreat = Reversed(approach)  # the same line back out, as fast (symmetric limits)
        dwell = max(context.dt, round(s.candidates.dwell_s / context.dt) * context.dt)
        pieces += [
            PlannedSegment("approach", approach, cut_id, "toppra"),
            PlannedSegment("cut", Hold(candidate.q_cut, dwell), cut_id, "hold"),
            PlannedSegment("retreat", retreat, cut_id, "toppra"),
        ]
        q = candidate.q_precut
        report("transits+timing", i + 1, len(cuts))
    last_id = cuts[-1][0].target.id if cuts else None
    goal = context.q_start if s.return_home or not cuts else q
    if not np.allclose(goal, q):
        transit = _transit(context, q, goal)
        if not transit.success:
            attempt.failure = (last_id, f"no transit back to the start: {transit.reason}")
            return pieces
        attempt.transit_methods[transit.method] += 1
        pieces += _transit_pieces(context, transit, last_id)
    if not pieces:
        pieces.append(PlannedSegment("transit", Hold(q, context.dt), None, "hold"))
    return pieces


def _transit(context: _Context, q_from: np.ndarray, q_to: np.ndarray) -> TransitPath:
    key = (q_from.tobytes(), q_to.tobytes())
    if key not in context.transit_cache:
        exits = (_retracted(context, q_from), _retracted(context, q_to))
        context.transit_cache[key] = context.transit.plan(
            q_from, q_to, via=_via_configurations(context, q_from, q_to), exits=exits
        )
    return context.transit_cache[key]


def _via_configurations(
    context: _Context, q_from: np.ndarray, q_to: np.ndarray
) -> list[np.ndarray]:
    """Middle vertices tried for a segmented transit before RRTConnect.

    The plan's start and the robot's home (free poses away from the vine), the two corners of the
    path that moves the first (base) joint alone (first, or last), then backing off: both ends
    retracted `transit.retract_distance_m` along their approach axes (from -> back -> across ->
    in -> to), and backing off to the start or home pose in between.
    """
    base_first = np.concatenate((q_to[:1], q_from[1:]))
    base_last = np.concatenate((q_from[:1], q_to[1:]))
    via: list[np.ndarray] = [context.q_start, context.robot.q_home, base_first, base_last]
    back_from, back_to = _retracted(context, q_from), _retracted(context, q_to)
    if back_from is not None and back_to is not None:
        via.append(np.vstack((back_from, back_to)))
        via += [np.vstack((back_from, q, back_to)) for q in (context.q_start, context.robot.q_home)]
    return via


def _retracted(context: _Context, q: np.ndarray) -> np.ndarray | None:
    """`q` with the TCP moved back along its approach axis (-z), as far as tracking reaches."""
    key = q.tobytes()
    if key not in context.retract_cache:
        s = context.settings
        T = context.robot.tcp_pose(q)
        line = track_line(
            context.robot,
            q,
            T,
            -T.rotation[:, 2],
            length=s.transit.retract_distance_m,
            spacing=s.candidates.waypoint_spacing_m * 2.0,
            max_joint_step=s.candidates.max_joint_step_rad,
        )
        moved = len(line.q_path) > 1
        context.retract_cache[key] = line.q_path[-1] if moved else None
    return context.retract_cache[key]


def _transit_pieces(
    context: _Context, transit: TransitPath, cut_id: str | None
) -> list[PlannedSegment]:
    """Timed segments of a transit.

    A straight transit is timed rest to rest (phase-synchronised ruckig). A polyline (via
    configurations or RRT) is timed three ways: edge by edge from rest to rest (the checked
    polyline itself), blended through its vertices by ruckig without stopping, and as one smooth
    toppra path through the resampled polyline. The blended and smooth motions leave the checked
    polyline near the corners, so they count only when free at every controller sample; the
    fastest is used.
    """
    limits, dt = context.limits, context.dt
    if transit.method == "straight":
        a, b = transit.waypoints
        return [PlannedSegment("transit", rest_to_rest(a, b, limits, dt=dt), cut_id, "ruckig")]
    method = transit.method
    options: list[tuple[float, list[PlannedSegment]]] = []
    edges = [rest_to_rest(a, b, limits, dt=dt) for a, b in itertools.pairwise(transit.waypoints)]
    options.append((_total(edges), _labelled(edges, cut_id, f"ruckig+{method}")))
    blended = through_waypoints(transit.waypoints, limits, dt=dt)
    if _total(blended) < options[0][0] and _free_at_samples(context, blended):
        options.append((_total(blended), _labelled(blended, cut_id, f"ruckig-blend+{method}")))
    t = context.settings.transit
    smooth = time_path(
        _resample_polyline(transit.waypoints, step=t.spline_waypoint_step_rad),
        limits,
        dt=dt,
        margin=context.settings.timing.path_limit_margin,
        gridpoints=context.settings.timing.toppra_gridpoints,
    )
    if smooth.duration < min(o[0] for o in options) and _free_at_samples(context, [smooth]):
        options.append((smooth.duration, _labelled([smooth], cut_id, f"toppra+{method}")))
    return min(options, key=lambda option: option[0])[1]


def _total(segments: Sequence[TimedSegment]) -> float:
    return float(sum(segment.duration for segment in segments))


def _labelled(
    segments: Sequence[TimedSegment], cut_id: str | None, method: str
) -> list[PlannedSegment]:
    return [PlannedSegment("transit", segment, cut_id, method) for segment in segments]


def _free_at_samples(context: _Context, segments: Sequence[TimedSegment]) -> bool:
    """Whether timed segments are collision-free at every controller sample (and between)."""
    probes = []
    for segment in segments:
        samples = max(2, int(np.ceil(segment.duration / context.dt)) + 1)
        probes.append(segment.evaluate(np.linspace(0.0, segment.duration, samples))[0])
    return context.transit.is_free(np.vstack(probes))


def _resample_polyline(waypoints: np.ndarray, *, step: float) -> np.ndarray:
    """Points along the polyline no further apart than `step` [rad] (vertices kept)."""
    points = [waypoints[0]]
    for a, b in itertools.pairwise(waypoints):
        count = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        points.extend(a + (b - a) * f for f in np.linspace(0.0, 1.0, count + 1)[1:])
    return np.array(points)


def _finish(
    context: _Context,
    plan: _Attempt,
    skipped: list[SkippedCut],
    replans: int,
    retries: int,
    started: float,
    targets: Sequence[CutTarget],
) -> CutPlan:
    if plan.trajectory is None:
        raise PlanningError("internal: a plan without a trajectory passed")
    skipped = skipped + [SkippedCut(k, v) for k, v in plan.dominated.items()]
    events = {e.cut_id: e.t for e in plan.trajectory.events if e.kind == "shear_close"}
    cuts = [
        PlannedCut(tc.target, c, events[tc.target.id], tc.search.to_dict()) for tc, c in plan.cuts
    ]
    notes = [] if targets else ["no cut targets were given: the plan holds the start pose"]
    statistics = PlanStatistics(
        stage_times=dict(context.stage_times),
        planning_time=time.perf_counter() - started,
        execution_time=plan.trajectory.duration,
        ordering_method=plan.ordering.method,
        ordering_cost=plan.ordering.cost,
        naive_cost=plan.naive_cost,
        optimal_cost=plan.optimal_cost,
        transit_methods=dict(plan.transit_methods),
        replans=replans,
        candidate_retries=retries,
        collision_checks=context.checker.checks,
    )
    gate = plan.gate
    if not isinstance(gate, GateReport) or not gate.passed:
        raise PlanningError("internal: the safety gate did not pass")
    return CutPlan(
        robot_name=context.robot.name,
        cuts=cuts,
        skipped=skipped,
        trajectory=plan.trajectory,
        gate=gate,
        statistics=statistics,
        notes=notes,
    )

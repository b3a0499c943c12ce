"""Cut candidates: the ways one target can be cut, found by one search over its cut region.

The search walks the target's `SearchGrid` (`region_search`: cut position along the region x
approach azimuth about the local cane axis x blade tilt x roll flip, cheapest sample first) and
spends the expensive checks only where the cheap ones pass:

1. reach (`reach.WristReach`): a pose whose last joint lies beyond the arm's chain is "out of
   reach", with no inverse kinematics;
2. the shear alone (`CollisionChecker.tool_contacts`: the shear and the last link held at the
   cut pose and along its approach line, against the vine with the exception zone of that cut
   point), and between its open jaws at the cut (`CollisionChecker.throat_contacts`: nothing
   but the target cane may lie in the throat, or it would be cut too): a hit rules the pose out
   for every arm configuration ("shear collision at the cut" / "something else between the
   jaws" / "shear collision on the approach"; what was hit at the cut is counted in the
   report's `blocked_by`). They are checked a chunk of samples at a time (2, 4, 8, ...
   samples);
3. inverse kinematics, exact at the sample's pose (`QPInverseKinematics.solve_branches`, up to
   `branches` distinct branches; "IK failed" when none), at most `max_ik_poses` samples per
   target. On a UR arm the closed form settles a pose with no solution at all in microseconds
   ("out of reach where the shear fits", "outside the joint limits"); such samples do not count
   as IK samples;
4. per branch, the approach line: the TCP tracked by differential IK from the cut back to the
   pre-cut pose `standoff_m` back along the approach ("approach line: ..." when it cannot be),
   then the whole robot at the cut (with the exception zone), at the pre-cut pose (whole scene)
   and along the densified approach path ("arm collision at the cut / at the pre-cut pose / on
   the approach"). The approach is that path reversed and the retreat is the path itself.

The search stops at `max_candidates` candidates, after `max_ik_poses` IK samples or after
`max_samples_checked` samples (counts, not seconds: the same search on every machine).
Candidates are ranked by their sample's cost (small tilt, near the nominal point, near the
requested approach), then by the distance of their pre-cut configuration from the seed; the
planner's ordering picks among them for short transits. Every target reports its search
(`SearchReport`: samples, tried, IK samples, rejections by reason, the best sample). A target
without candidates is lost to its deciding rejection (`deciding_rejection`): the most common one
among the samples that got furthest through these checks, since a sample the shear fits at but
the arm cannot reach says more of why the cut is lost than the many the shear did not fit at.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from prunebot.formats.cut_region import CutRegion
from prunebot.formats.targets import CutTarget
from prunebot.planning.cartesian_path import densify, track_line
from prunebot.planning.collision_world import CollisionChecker, Contact, ExceptionZone
from prunebot.planning.ik import IKSettings, QPInverseKinematics
from prunebot.planning.obstacle_set import ObstacleSet
from prunebot.planning.planning_settings import CandidateSettings
from prunebot.planning.reach import WristReach
from prunebot.planning.region_search import SearchGrid, SearchSample
from prunebot.robot.model import Robot

logger = logging.getLogger(__name__)

_FIRST_CHUNK = 2
"""Samples whose reach and shear are checked together at first (one batched call per cut
position); each further chunk is twice as large, up to `_MAX_CHUNK`: a free cut costs two
samples' checks, a crowded one few calls."""
_MAX_CHUNK = 512

_STRETCH_STEP_M = 0.002
"""Spacing [m] of the points along another target's valid interval tested against the throat."""

IK_BUDGET_STOP = "IK budget"
"""`SearchReport.stopped` when `max_ik_poses` samples were solved without enough candidates."""
SAMPLE_BUDGET_STOP = "sample budget"
"""`SearchReport.stopped` when `max_samples_checked` samples were checked without enough."""
BUDGET_STOPS = (IK_BUDGET_STOP, SAMPLE_BUDGET_STOP)
"""The stops on a budget: a target without candidates then was not searched through."""

OUT_OF_REACH = "out of reach"
"""The rejection of a sample the reach bound puts beyond the arm (no shear check, no IK)."""
OUT_OF_REACH_WHERE_THE_SHEAR_FITS = "out of reach where the shear fits"
"""The rejection of a sample the shear fits at that the closed-form IK has no solution for."""

REJECTION_STAGES: tuple[tuple[str, ...], ...] = (
    (OUT_OF_REACH,),
    ("shear collision at the cut",),
    ("something else between the jaws",),
    ("shear collision on the approach",),
    (OUT_OF_REACH_WHERE_THE_SHEAR_FITS, "outside the joint limits"),
    ("IK failed",),
    (
        "arm collision at the cut",
        "approach line",
        "arm collision at the pre-cut pose",
        "arm collision on the approach",
    ),
)
"""The rejections in the order a sample meets their checks (a reason starting with one of a
stage's names is of that stage; an unknown reason counts as the last stage)."""

_BLOCKED_AT_THE_CUT = ("shear collision at the cut", "something else between the jaws")
"""Rejections whose obstacle the search names (`SearchReport.blocked_by`)."""


@dataclass(frozen=True)
class CutCandidate:
    """One way to make a cut.

    Attributes:
        target_id: the target it cuts.
        T_base_cut: the cut pose realised (forward kinematics of `q_cut`).
        q_cut: configuration at the cut, shape (nq,).
        q_precut: configuration at the pre-cut pose, shape (nq,).
        approach_path: configurations from the pre-cut to the cut, shape (K, nq).
        approach_distance: TCP distance [m] from the pre-cut along the approach, shape (K,).
        sample: the search sample it realises (position, azimuth, blade tilt, roll flip).
        zone: the exception zone at its cut point (jaws vs the target cane).
        branch: index of the IK branch within its sample.

    """

    target_id: str
    T_base_cut: pin.SE3
    q_cut: np.ndarray
    q_precut: np.ndarray
    approach_path: np.ndarray
    approach_distance: np.ndarray
    sample: SearchSample
    zone: ExceptionZone
    branch: int

    @property
    def roll_flipped(self) -> bool:
        """The cut is made with the shear turned by pi about its approach axis."""
        return self.sample.roll_flipped

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready summary (no dense path)."""
        return {
            "target_id": self.target_id,
            "q_cut": [float(v) for v in self.q_cut],
            "q_precut": [float(v) for v in self.q_precut],
            "roll_flipped": self.roll_flipped,
            "branch": self.branch,
            "sample": self.sample.to_dict(),
            "T_base_cut": [[float(v) for v in row] for row in self.T_base_cut.homogeneous],
        }


@dataclass(frozen=True)
class SearchReport:
    """What one target's search did.

    Attributes:
        samples: samples in the target's grid.
        tried: samples given a verdict before the search stopped.
        ik_samples: samples inverse kinematics was run on.
        rejections: rejected samples (reach, shear, IK) and branches (approach line, arm), by
            reason.
        best: the best candidate's sample, None without candidates.
        stopped: why the search ended (`enough candidates`, `IK budget`, `sample budget`,
            `all samples tried`).
        blocked_by: what the shear hit at the cut (`cane 4`, `trellis`, ...), by samples
            rejected there, most first.

    """

    samples: int
    tried: int
    ik_samples: int
    rejections: dict[str, int]
    best: SearchSample | None
    stopped: str
    blocked_by: dict[str, int] = field(default_factory=dict)

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready record (plan.json's `search` of a planned or skipped cut)."""
        return {
            "samples": self.samples,
            "tried": self.tried,
            "ik_samples": self.ik_samples,
            "rejections": dict(self.rejections),
            "best": None if self.best is None else self.best.to_dict(),
            "stopped": self.stopped,
            "blocked_by": dict(self.blocked_by),
        }


@dataclass(frozen=True)
class TargetCandidates:
    """The candidates of one target, or why there are none.

    Attributes:
        target: the target.
        zone: the exception zone at its nominal point (each candidate carries its own).
        candidates: checked candidates, best first.
        search: what the search tried and rejected.

    """

    target: CutTarget
    zone: ExceptionZone
    candidates: list[CutCandidate]
    search: SearchReport

    @property
    def rejections(self) -> dict[str, int]:
        """Rejected samples and branches, by reason."""
        return self.search.rejections

    @property
    def reason(self) -> str | None:
        """Why the target cannot be cut; None when it has a candidate.

        `no valid candidate; deciding rejection: R (N of M rejections got this far)`, with what
        the shear hit when R is at the cut, and the most common rejection when it is another.
        """
        if self.candidates:
            return None
        if not self.rejections:
            return "unreachable: no IK solution"
        deciding = deciding_rejection(self.rejections)
        stage = _stage_of(deciding)
        far = sum(n for r, n in self.rejections.items() if _stage_of(r) == stage)
        counts = f"{far} of {sum(self.rejections.values())} rejections got this far"
        if deciding in _BLOCKED_AT_THE_CUT and self.search.blocked_by:
            counts = f"mostly with {next(iter(self.search.blocked_by))}; {counts}"
        reason = f"no valid candidate; deciding rejection: {deciding} ({counts})"
        common = Counter(self.rejections).most_common(1)[0][0]
        if common != deciding:
            reason += f"; most common rejection: {common}"
        return reason


def deciding_rejection(rejections: dict[str, int]) -> str:
    """The most common rejection among those of the furthest stage (`REJECTION_STAGES`).

    Raises:
        ValueError: `rejections` is empty.

    """
    if not rejections:
        raise ValueError("no rejections to decide from")
    furthest = max(_stage_of(r) for r in rejections)
    kept = {r: n for r, n in rejections.items() if _stage_of(r) == furthest}
    return max(kept, key=lambda r: (kept[r], r))


def _stage_of(rejection: str) -> int:
    """The index of `rejection`'s stage in `REJECTION_STAGES` (unknown: the last)."""
    for index, names in enumerate(REJECTION_STAGES):
        if any(rejection == n or rejection.startswith(f"{n}:") for n in names):
            return index
    return len(REJECTION_STAGES) - 1


@dataclass
class _Search:
    """The running state of one target's search."""

    target: CutTarget
    grid: SearchGrid
    q_seed: np.ndarray
    zones: dict[float, ExceptionZone] = field(default_factory=dict)
    tool_scenes: dict[float, ObstacleSet] = field(default_factory=dict)
    rejections: Counter[str] = field(default_factory=Counter)
    blocked_by: Counter[str] = field(default_factory=Counter)
    candidates: list[CutCandidate] = field(default_factory=list)
    tried: int = 0
    ik_samples: int = 0


class CandidateGenerator:
    """Builds the candidates of each target for one robot and one collision checker."""

    def __init__(
        self,
        robot: Robot,
        checker: CollisionChecker,
        settings: CandidateSettings,
        *,
        exception_radius: float,
        check_step: float,
        ik_settings: IKSettings | None = None,
        targets: Sequence[CutTarget] = (),
    ) -> None:
        """Prepare the IK solver; `check_step` [rad] is the dense collision-check step.

        `targets` are all the plan's cuts: a cane caught in the throat inside the valid
        interval of its own cut, `region_end_margin_m` clear of its ends as the search keeps
        its own cuts, is cut correctly too, and does not block a sample.
        """
        self.robot = robot
        self._stretches: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
        for other in targets:
            stretch = _valid_stretch(other.cut_region, settings.region_end_margin_m)
            if other.cane_id is not None and stretch is not None:
                self._stretches.setdefault(other.cane_id, []).append(stretch)
        self.checker = checker
        self.settings = settings
        self.exception_radius = exception_radius
        self.check_step = check_step
        update = {
            "allow_roll_flip": False,
            "approach_cone_deg": 0.0,
            "time_budget_s": settings.ik_time_budget_s,
            "random_seed": settings.random_seed,
        }
        base = ik_settings or IKSettings()
        self._ik = QPInverseKinematics(robot, base.model_copy(update=update))
        self._reach = WristReach(robot)
        self._roll_flip = settings.roll_flip and robot.roll_symmetric

    def for_target(self, target: CutTarget, q_seed: np.ndarray) -> TargetCandidates:
        """The checked candidates of `target` (up to `max_candidates`), with its search report."""
        grid = SearchGrid(target, self.settings, roll_flip=self._roll_flip)
        search = _Search(target, grid, q_seed)
        samples = grid.samples
        stopped, start, size = "", 0, _FIRST_CHUNK
        while not stopped and start < len(samples):
            stopped = self._run_chunk(search, samples[start : start + size])
            start, size = start + size, min(2 * size, _MAX_CHUNK)
            stopped = stopped or self._stop_reason(search)
        stopped = stopped or "all samples tried"
        ranked = sorted(
            search.candidates,
            key=lambda c: (c.sample.cost, float(np.linalg.norm(c.q_precut - q_seed))),
        )
        kept = ranked[: self.settings.max_candidates]
        report = SearchReport(
            samples=len(samples),
            tried=search.tried,
            ik_samples=search.ik_samples,
            rejections=dict(search.rejections),
            best=kept[0].sample if kept else None,
            stopped=stopped,
            blocked_by=dict(search.blocked_by.most_common()),
        )
        logger.debug("%s: %d candidates; search %s", target.id, len(kept), report.to_dict())
        nominal = self._zone(search, grid.region.nominal_m)
        return TargetCandidates(target, nominal, kept, report)

    # -- the search -----------------------------------------------------------------------------

    def _run_chunk(self, search: _Search, chunk: list[SearchSample]) -> str:
        """Check `chunk` in order; the reason the search stops, or "" to go on."""
        poses = [search.grid.pose(sample) for sample in chunk]
        free = self._shear_free(search, chunk, poses)
        for sample, T_base_cut, verdict in zip(chunk, poses, free, strict=True):
            stopped = self._stop_reason(search)
            if stopped:
                return stopped
            search.tried += 1
            if verdict:
                search.rejections[verdict] += 1
                continue
            self._solve(search, sample, T_base_cut)
        return ""

    def _stop_reason(self, search: _Search) -> str:
        """Why the search ends now (enough candidates, a budget spent), or "" to go on."""
        s = self.settings
        if len(search.candidates) >= s.max_candidates:
            return "enough candidates"
        if search.ik_samples >= s.max_ik_poses:
            return IK_BUDGET_STOP
        if search.tried >= s.max_samples_checked:
            return SAMPLE_BUDGET_STOP
        return ""

    def _shear_free(
        self, search: _Search, chunk: list[SearchSample], poses: list[pin.SE3]
    ) -> list[str]:
        """Per sample, "" when in reach and the shear fits at the cut and on its line, else why.

        Reach first (all at once), then the cut poses in reach, the throat of those that fit
        and the approach lines of those clear, one batched `tool_contacts` call per cut
        position (its exception zone, the pieces within the tool's reach there).
        """
        rotations = np.array([T.rotation for T in poses])
        translations = np.array([T.translation for T in poses])
        reachable = self._reach.within(rotations, translations)
        verdicts = ["" if ok else OUT_OF_REACH for ok in reachable]
        by_position: dict[float, list[int]] = {}
        for i, sample in enumerate(chunk):
            if not verdicts[i]:
                by_position.setdefault(sample.position_m, []).append(i)
        for position, members in by_position.items():
            zone = self._zone(search, position)
            scene = self._tool_scene(search, chunk[members[0]])
            contacts = self.checker.tool_contacts([poses[i] for i in members], zone, scene)
            fitting = []
            for i, contact in zip(members, contacts, strict=True):
                if contact is not None:
                    verdicts[i] = "shear collision at the cut"
                    search.blocked_by[contact.obstacle_label] += 1
                else:
                    fitting.append(i)
            clear = self._throat_clear(search, fitting, poses, zone, verdicts)
            if not clear:
                continue
            lines = [self._line(poses[i]) for i in clear]
            line_contacts = self.checker.tool_contacts(
                [T for line in lines for T in line], zone, scene
            )
            offsets = np.cumsum([0] + [len(line) for line in lines])
            for k, i in enumerate(clear):
                if any(c is not None for c in line_contacts[offsets[k] : offsets[k + 1]]):
                    verdicts[i] = "shear collision on the approach"
        return verdicts

    def _throat_clear(
        self,
        search: _Search,
        members: list[int],
        poses: list[pin.SE3],
        zone: ExceptionZone,
        verdicts: list[str],
    ) -> list[int]:
        """`members` with nothing but the target cane between the open jaws; the others' verdict.

        Anything else in the throat (a second cane of the spur, a node, a wire) would be cut
        with the target: a wrong cut, never a candidate.
        """
        if not members:
            return members
        found = self.checker.throat_contacts([poses[i] for i in members], zone)
        clear = []
        for i, contacts in zip(members, found, strict=True):
            blocking = [c for c in contacts if not self._cut_too(c, search.target, poses[i])]
            if not blocking:
                clear.append(i)
                continue
            verdicts[i] = "something else between the jaws"
            search.blocked_by[blocking[0].obstacle_label] += 1
        return clear

    def _cut_too(self, contact: Contact, target: CutTarget, T_base_cut: pin.SE3) -> bool:
        """Whether `contact` in the throat is another target's cane cut inside that target's region.

        Two canes of one spur side by side may both be cut by one closing, each inside its own
        valid interval: both cuts are then correct. The other cane must cross the blade plane
        within the throat at a point of its valid interval `region_end_margin_m` clear of the
        interval's ends (the margin the search keeps for its own cuts).
        """
        cane = contact.other_cane_id
        if cane is None or cane == target.cane_id:
            return False
        for points, radii in self._stretches.get(cane, ()):
            points_tcp = (points - T_base_cut.translation) @ T_base_cut.rotation
            if self.checker.throat.is_crossed_by(points_tcp, radii):
                return True
        return False

    def _solve(self, search: _Search, sample: SearchSample, T_base_cut: pin.SE3) -> None:
        """IK branches of one sample the shear fits at, each checked into a candidate or not."""
        branches = self._ik.solve_branches(
            T_base_cut, search.q_seed, n_solutions=self.settings.branches
        )
        if branches.proven:
            # The closed form shows in microseconds that no configuration exists: not a search.
            search.rejections[_proven_reason(branches.reason)] += 1
            return
        search.ik_samples += 1
        if not branches.solutions:
            search.rejections["IK failed"] += 1
            return
        zone = self._zone(search, sample.position_m)
        for index, solution in enumerate(branches.solutions):
            q_cut = self.robot.nearest_equivalent(solution.q, search.q_seed)
            candidate, reason = self._candidate(search.target, zone, q_cut, sample, index)
            if candidate is None:
                search.rejections[reason] += 1
            else:
                search.candidates.append(candidate)

    def _tool_scene(self, search: _Search, sample: SearchSample) -> ObstacleSet:
        """The pieces the tool can reach at the sample's cut point or on its approach line."""
        position = sample.position_m
        if position not in search.tool_scenes:
            point = search.grid.region.point_at(position)
            search.tool_scenes[position] = self.checker.tool_scene(point, self.settings.standoff_m)
        return search.tool_scenes[position]

    def _zone(self, search: _Search, position_m: float) -> ExceptionZone:
        """The exception zone at the region's point `position_m` (cached per position)."""
        if position_m not in search.zones:
            target = search.target
            search.zones[position_m] = self.checker.exception_zone(
                target_id=target.id,
                p_base_cut=search.grid.region.point_at(position_m),
                radius=self.exception_radius,
                cane_id=target.cane_id,
            )
        return search.zones[position_m]

    def _line(self, T_base_cut: pin.SE3) -> list[pin.SE3]:
        """TCP poses of the approach line, `waypoint_spacing_m` to `standoff_m` back along -z."""
        s = self.settings
        z = T_base_cut.rotation[:, 2]
        count = max(1, int(np.ceil(s.standoff_m / s.waypoint_spacing_m)))
        return [
            pin.SE3(T_base_cut.rotation, T_base_cut.translation - d * z)
            for d in np.linspace(0.0, s.standoff_m, count + 1)[1:]
        ]

    def _candidate(
        self,
        target: CutTarget,
        zone: ExceptionZone,
        q_cut: np.ndarray,
        sample: SearchSample,
        branch: int,
    ) -> tuple[CutCandidate | None, str]:
        """The candidate of one IK branch, or the reason it fails the arm's checks."""
        s = self.settings
        T_real = self.robot.tcp_pose(q_cut)
        if self.checker.in_collision(q_cut, zone):
            return None, "arm collision at the cut"
        line = track_line(
            self.robot,
            q_cut,
            T_real,
            -T_real.rotation[:, 2],
            length=s.standoff_m,
            spacing=s.waypoint_spacing_m,
            max_joint_step=s.max_joint_step_rad,
        )
        if not line.success:
            return None, f"approach line: {line.reason}"
        q_precut = line.q_path[-1]
        if self.checker.in_collision(q_precut):
            return None, "arm collision at the pre-cut pose"
        dense = densify(line.q_path, max_step=self.check_step)
        hit = self.checker.path_contact(dense, zone)
        if hit is not None:
            logger.debug("%s: approach collides (%s)", target.id, hit[1])
            return None, "arm collision on the approach"
        candidate = CutCandidate(
            target_id=target.id,
            T_base_cut=T_real,
            q_cut=q_cut.copy(),
            q_precut=q_precut.copy(),
            approach_path=line.q_path[::-1].copy(),
            approach_distance=(s.standoff_m - line.distance)[::-1].copy(),
            sample=sample,
            zone=zone,
            branch=branch,
        )
        return candidate, ""


def _proven_reason(reason: str | None) -> str:
    """The rejection of a sample the closed form has no solution for (`IKBranches.proven`)."""
    if reason is not None and reason.startswith("outside the joint limits"):
        return "outside the joint limits"
    return OUT_OF_REACH_WHERE_THE_SHEAR_FITS


def _valid_stretch(region: CutRegion, margin_m: float) -> tuple[np.ndarray, np.ndarray] | None:
    """Points [m] (K, 3) `_STRETCH_STEP_M` apart along a region's valid interval and radii (K,).

    The interval is taken `margin_m` inside its ends. None for a region of zero length, or one
    the margins leave empty.
    """
    lo, hi = region.interval_m
    lo, hi = lo + margin_m, hi - margin_m
    if hi <= lo:
        return None
    s = np.linspace(lo, hi, max(2, int(np.ceil((hi - lo) / _STRETCH_STEP_M)) + 1))
    points = np.array([region.point_at(v) for v in s])
    radii = np.array([region.radius_at(v) for v in s])
    return points, radii

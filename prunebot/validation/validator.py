"""`Validator`: replay a plan in PyBullet against a scene and judge it; the one assembler.

Steps: load and cross-check the inputs (plan, scene, robot), build the `ReplayWorld`, replay every
trajectory sample kinematically (clearance and contacts at each; at each shear-close event, what
lies between the jaws, judged as a grower would: `throat`, `cut_rules`, `cut_verdict`), check the
joint limits and, optionally, execute the trajectory dynamically through `PyBulletController`
and replay what the arm did. The plan passes with no wrong cut, no forbidden contact and the
limits kept; a cut passes when its verdict is `correct`.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from prunebot.closing import Closing
from prunebot.errors import NotFoundError, RobotMismatchError
from prunebot.formats.plan_folder import LoadedPlan, PlanCut, load_plan
from prunebot.geometry import distance_to_polyline
from prunebot.native_output import quiet_native_stderr
from prunebot.progress import ProgressCallback, no_progress
from prunebot.resources import resolve_robot_file
from prunebot.robot.model import Robot
from prunebot.validation.clearance import ActiveCut, ClearanceMonitor, ClearanceResult
from prunebot.validation.controller import ExecutionRecord, execute
from prunebot.validation.cut_checks import (
    CutMatch,
    jaw_ray_hits,
    match_cut,
    roll_error_rad,
    squareness_error_rad,
)
from prunebot.validation.cut_rules import scene_cut_rules
from prunebot.validation.cut_verdict import CutJudgement, judge_closing
from prunebot.validation.limits import check_limits
from prunebot.validation.perceived_scene import perceived_scene
from prunebot.validation.pybullet_controller import PyBulletController
from prunebot.validation.replay import ReplayWorld
from prunebot.validation.report import (
    ClearanceSummary,
    CutResult,
    DynamicSummary,
    LimitSummary,
    SeveredPart,
    ValidationReport,
    VerdictCounts,
)
from prunebot.validation.scene_input import ReferenceCut, ValidationScene, load_scene
from prunebot.validation.settings import ValidationSettings
from prunebot.validation.throat import Throat, between_jaws, scene_items

with quiet_native_stderr():  # PyBullet prints its build time on stderr when imported
    import pybullet as p

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ValidationInputs:
    """A plan, the scene it is judged against and the robot, checked to belong together."""

    plan: LoadedPlan
    scene: ValidationScene
    robot: Robot
    robot_dir: Path


def load_inputs(
    plan_dir: Path, scene_dir: Path, *, robot: str | Path | None = None
) -> ValidationInputs:
    """Read a plan folder and a scene folder; RobotMismatchError when they are for other robots."""
    plan = load_plan(plan_dir)
    scene = load_scene(scene_dir)
    return inputs_for(plan, scene, robot=robot)


def load_perceived_inputs(plan_dir: Path, *, robot: str | Path | None = None) -> ValidationInputs:
    """Read a plan folder and the vine perceived in it (obstacles.json, targets.json).

    See `perceived_scene`; PlanFolderError when the plan was not made with perceived obstacles.
    """
    plan = load_plan(plan_dir)
    return inputs_for(plan, perceived_scene(plan_dir), robot=robot)


def inputs_for(
    plan: LoadedPlan, scene: ValidationScene, *, robot: str | Path | None = None
) -> ValidationInputs:
    """Cross-check a loaded plan and scene and load the robot (the plan's unless `robot`)."""
    if scene.robot_name is not None and scene.robot_name != plan.robot_name:
        raise RobotMismatchError(
            f"the plan in {plan.folder} is for robot {plan.robot_name!r}, the scene "
            f"{scene.name} for {scene.robot_name!r}; plan for the scene's robot"
        )
    try:
        robot_file = resolve_robot_file(robot if robot is not None else plan.robot_name)
    except NotFoundError as exc:
        raise RobotMismatchError(
            f"the plan is for robot {plan.robot_name!r}, which is not shipped; pass its "
            f"description file with --robot ({exc})"
        ) from exc
    model = Robot.from_yaml(robot_file)
    if model.name != plan.robot_name:
        raise RobotMismatchError(
            f"the plan in {plan.folder} is for robot {plan.robot_name!r}, not {model.name!r} "
            f"({robot_file})"
        )
    if tuple(model.joint_names) != plan.joint_names:
        raise RobotMismatchError(
            f"the plan's joints {list(plan.joint_names)} differ from {model.name}'s "
            f"{model.joint_names}"
        )
    return ValidationInputs(plan, scene, model, robot_file.resolve().parent)


@dataclass
class ReplayResult:
    """One replay of joint samples: the cut checks, clearance and TCP positions (N, 3) [m]."""

    cuts: list[CutResult]
    clearance: ClearanceResult
    tcp_positions_base: np.ndarray


class Validator(Closing):
    """Validates plans against one scene and robot, reusing one PyBullet world.

    Args:
        inputs: the plan, scene and robot.
        settings: tolerances and options.

    """

    def __init__(self, inputs: ValidationInputs, settings: ValidationSettings) -> None:
        self.inputs = inputs
        self.settings = settings
        started = time.perf_counter()
        self.world = ReplayWorld(
            inputs.scene,
            inputs.robot,
            robot_dir=inputs.robot_dir,
            tool_roll_offset_rad=settings.tool_roll_offset_rad,
        )
        self.items, self.meshes = scene_items(inputs.scene)
        self.rules = scene_cut_rules(inputs.scene, settings.cut)
        self.throat = Throat.from_settings(settings.cut)
        self.build_time = time.perf_counter() - started
        plan = inputs.plan
        self.matches = {
            cut.id: match_cut(
                cut,
                inputs.scene.reference_cuts,
                max_distance_m=settings.cut.match_distance_m,
                by_cane=settings.cut.match_by == "cane",
            )
            for cut in plan.cuts
        }

    def close(self) -> None:
        """Free the PyBullet world."""
        self.world.close()

    # --- the verdict ----------------------------------------------------------------------------

    def validate(
        self,
        *,
        tool_roll_offset_rad: float | None = None,
        dynamic: bool = False,
        progress: ProgressCallback = no_progress,
        stride: int = 1,
    ) -> ValidationReport:
        """Replay the plan (and optionally execute it) and return the report.

        `tool_roll_offset_rad` overrides the settings' offset; `stride` > 1 checks clearance on
        every stride-th sample only (see `replay`).
        """
        plan = self.inputs.plan
        offset = (
            self.settings.tool_roll_offset_rad
            if tool_roll_offset_rad is None
            else tool_roll_offset_rad
        )
        self.world.set_tool_roll_offset(offset_rad=offset)
        timings = {"world": self.build_time}
        started = time.perf_counter()
        replayed = self.replay(plan.q, progress=progress, stage="replay", stride=stride)
        timings["replay"] = time.perf_counter() - started
        started = time.perf_counter()
        limits = self._limits()
        timings["limits"] = time.perf_counter() - started
        summary = _clearance_summary(replayed.clearance, self.settings)
        dynamic_summary = None
        if dynamic:
            started = time.perf_counter()
            dynamic_summary = self._dynamic(replayed, progress=progress)
            timings["dynamic"] = time.perf_counter() - started
        reasons = _plan_reasons(replayed.cuts, summary, limits, dynamic_summary)
        return ValidationReport(
            plan_dir=str(plan.folder),
            scene=self.inputs.scene.name,
            scene_source=self.inputs.scene.source,
            robot=self.inputs.robot.name,
            tool_roll_offset_rad=offset,
            rate_hz=plan.rate_hz,
            duration_s=plan.duration,
            samples=len(plan.t),
            cuts=replayed.cuts,
            verdicts=VerdictCounts.of(replayed.cuts),
            skipped_by_planner=dict(plan.skipped),
            clearance=summary,
            limits=limits,
            dynamic=dynamic_summary,
            passed=not reasons,
            reasons=reasons,
            timings_s=timings,
        )

    # --- replay ---------------------------------------------------------------------------------

    def replay(
        self,
        q: np.ndarray,
        *,
        progress: ProgressCallback = no_progress,
        stage: str = "replay",
        stride: int = 1,
    ) -> ReplayResult:
        """Pose the robot at rows of q (N, nq) and check clearance and the cuts.

        Every `stride`-th sample is checked, plus each shear-close sample and the last one (a
        stride above 1 is for quick sweeps; the verdict of `validate` uses every sample).
        """
        plan = self.inputs.plan
        spans = plan.span_of_sample()
        cut_samples: dict[int, list[PlanCut]] = {}
        for cut in plan.cuts:
            cut_samples.setdefault(plan.sample_at(cut.t_shear_close), []).append(cut)
        checked = set(range(0, len(q), max(1, stride))) | set(cut_samples) | {len(q) - 1}
        cuts_by_id = {cut.id: cut for cut in plan.cuts}
        monitor = ClearanceMonitor(self.world, self.settings.clearance, n_samples=len(q))
        tcp = np.zeros((len(q), 3))
        cut_poses: dict[str, np.ndarray] = {}
        kinds = set(self.settings.clearance.contact_kinds)
        for i, q_i in enumerate(q):
            if i not in checked:
                continue
            self.world.set_configuration(q_i)
            T_base_tcp = self.world.tcp_pose()
            tcp[i] = T_base_tcp[:3, 3]
            span = spans[i]
            active = None
            if span is not None and span.kind in kinds and span.cut_id in cuts_by_id:
                active = self._active(cuts_by_id[span.cut_id])
            monitor.observe(i, float(plan.t[i]), active)
            for cut in cut_samples.get(i, []):
                cut_poses[cut.id] = T_base_tcp
            if i % 50 == 0 or i == len(q) - 1:
                progress(stage, i + 1, len(q))
        clearance = monitor.result()
        results = [self._cut_result(cut, cut_poses[cut.id], clearance) for cut in plan.cuts]
        return ReplayResult(results, clearance, tcp)

    def _active(self, cut: PlanCut) -> ActiveCut:
        match = self.matches[cut.id]
        if match.reference is None:
            return ActiveCut(cut.id, cut.cane_id, cut.p_base_target)
        return ActiveCut(cut.id, match.reference.cane_id, match.reference.p_base)

    def _cut_result(
        self, cut: PlanCut, T_base_tcp: np.ndarray, clearance: ClearanceResult
    ) -> CutResult:
        settings = self.settings.cut
        match = self.matches[cut.id]
        forbidden = [
            f"contact: {c.robot_link} with {c.body} at {c.t_start:.2f}-{c.t_end:.2f} s "
            f"({1000 * c.min_distance_m:.1f} mm)"
            for c in clearance.forbidden_contacts
            if c.cut_id == cut.id
        ]
        reference = match.reference
        intended = self._intended_cane(cut, match)
        judgement = judge_closing(
            between_jaws(T_base_tcp, self.items, self.meshes, self.throat),
            self.rules,
            intended_cane_id=intended,
            T_base_tcp=T_base_tcp,
            squareness_tolerance_rad=settings.squareness_tolerance_rad,
            tangent_base=self._squareness_tangent(reference),
        )
        crossing = None if judgement.intended is None else judgement.intended.crossing_tcp
        hits, rays = 0, 0
        if intended is not None and self.inputs.scene.centreline(intended) is not None:
            depth = None if crossing is None else float(crossing[2])
            hits, rays = self._ray_hits(T_base_tcp, intended, crossing_z_m=depth)
        verdict = "wrong" if forbidden else judgement.verdict
        reasons = [*judgement.reasons, *forbidden]
        if reference is None and verdict != "correct":
            reasons.append(_no_reference(match))
        figures = self._figures(T_base_tcp, reference, intended)
        return CutResult(
            cut_id=cut.id,
            cane_id=cut.cane_id,
            t_shear_close=cut.t_shear_close,
            matched_by=match.by,
            reference_cane_id=None if reference is None else reference.cane_id,
            match_distance_m=match.distance_m if math.isfinite(match.distance_m) else None,
            **figures,
            jaw_crossing_tcp_m=None if crossing is None else _triple(crossing),
            between_jaws=judgement.intended is not None and judgement.intended.fully_inside,
            jaw_ray_hits=hits,
            jaw_rays=rays,
            forbidden_contacts=forbidden,
            verdict=verdict,
            severed=_severed(judgement),
            passed=verdict == "correct",
            reasons=reasons,
        )

    def _squareness_tangent(self, reference: ReferenceCut | None) -> np.ndarray | None:
        """What the blades must be square to (None: the cane where the blades cross it).

        On a perceived scene: the target's measured cane tangent, perception's estimate at the
        cut (its reconstructed tube is a coarse fit).
        """
        if reference is None or self.inputs.scene.source != "perceived":
            return None
        return reference.tangent_base

    def _intended_cane(self, cut: PlanCut, match: CutMatch) -> str | None:
        """The cane the cut is meant for: the matched reference's, else the plan's own.

        The plan's own only when it names the scene's canes (`match_by: cane`).
        """
        if match.reference is not None:
            return match.reference.cane_id
        if self.settings.cut.match_by == "cane" and cut.cane_id in self.rules:
            return cut.cane_id
        return None

    def _figures(
        self, T_base_tcp: np.ndarray, reference: ReferenceCut | None, cane_id: str | None
    ) -> dict[str, float | None]:
        """Position, centre-line offset, roll and squareness against the reference cut."""
        centreline = None if cane_id is None else self.inputs.scene.centreline(cane_id)
        offset = (
            None
            if centreline is None
            else float(distance_to_polyline(T_base_tcp[:3, 3], centreline.points_base)[0])
        )
        if reference is None:
            return {
                "position_error_m": None,
                "centreline_offset_m": offset,
                "roll_error_rad": None,
                "squareness_error_rad": None,
            }
        symmetric = self.inputs.robot.roll_symmetric
        return {
            "position_error_m": float(np.linalg.norm(T_base_tcp[:3, 3] - reference.p_base)),
            "centreline_offset_m": offset,
            "roll_error_rad": roll_error_rad(
                T_base_tcp, reference.tangent_base, symmetric=symmetric
            ),
            "squareness_error_rad": squareness_error_rad(T_base_tcp, reference.tangent_base),
        }

    def _ray_hits(
        self, T_base_tcp: np.ndarray, cane_id: str, *, crossing_z_m: float | None
    ) -> tuple[int, int]:
        """Rays across the jaws against the cane and its nodes, with the shear out of the way."""
        world = self.world
        bodies = {b for b, info in world.bodies.items() if info.cane_id == cane_id}
        p.resetBasePositionAndOrientation(
            world.shear, [0.0, 0.0, 1.0e3], [0.0, 0.0, 0.0, 1.0], physicsClientId=world.client
        )
        try:
            return jaw_ray_hits(
                T_base_tcp,
                bodies,
                self.settings.cut,
                client=world.client,
                crossing_z_m=crossing_z_m,
            )
        finally:
            world.attach_shear()

    # --- limits and dynamics --------------------------------------------------------------------

    def _limits(self) -> LimitSummary:
        plan = self.inputs.plan
        check = check_limits(
            joint_names=plan.joint_names,
            t=plan.t,
            q=plan.q,
            qd=plan.qd,
            qdd=plan.qdd,
            limits=self.inputs.robot.limits,
            settings=self.settings.limits,
        )
        return LimitSummary(
            joints=list(check.joints), violations=list(check.violations), passed=check.passed
        )

    def execute(self, *, progress: ProgressCallback = no_progress) -> ExecutionRecord:
        """Stream the plan through `PyBulletController` and record what the arm did."""
        plan = self.inputs.plan
        controller = PyBulletController(
            self.inputs.robot,
            robot_dir=self.inputs.robot_dir,
            rate_hz=plan.rate_hz,
            substeps=self.settings.dynamic.substeps,
        )
        try:
            return execute(
                controller,
                t=plan.t,
                q=plan.q,
                qd=plan.qd,
                progress=lambda d, n: progress("execute", d, n),
            )
        finally:
            controller.close()

    def _dynamic(self, commanded: ReplayResult, *, progress: ProgressCallback) -> DynamicSummary:
        record = self.execute(progress=progress)
        executed = self.replay(record.q_measured, progress=progress, stage="replay executed")
        tcp_error = np.linalg.norm(
            executed.tcp_positions_base - commanded.tcp_positions_base, axis=1
        )
        reasons = []
        worst = float(record.max_tracking_error.max())
        limit = self.settings.dynamic.max_tracking_error_rad
        if not (worst <= limit):
            reasons.append(
                f"tracking error {math.degrees(worst):.2f} deg over {math.degrees(limit):.2f}"
            )
        reasons += [
            f"executed cut {c.cut_id}: {'; '.join(c.reasons)}"
            for c in executed.cuts
            if c.verdict == "wrong"
        ]
        forbidden = executed.clearance.forbidden_contacts
        reasons += [
            f"executed motion: {c.robot_link} with {c.body} at {c.t_start:.2f} s"
            for c in forbidden
            if c.cut_id is None
        ]
        return DynamicSummary(
            controller=record.controller,
            max_tracking_error_rad=[float(v) for v in record.max_tracking_error],
            rms_tracking_error_rad=[float(v) for v in record.rms_tracking_error],
            max_tcp_error_m=float(tcp_error.max()) if len(tcp_error) else 0.0,
            cuts=executed.cuts,
            min_clearance_m=executed.clearance.min_clearance_m,
            forbidden_contacts=len(forbidden),
            passed=not reasons,
            reasons=reasons,
        )


def _triple(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _no_reference(match: CutMatch) -> str:
    if not math.isfinite(match.distance_m):
        return "no reference cut at all"
    return f"no reference cut within reach: the nearest is {1000 * match.distance_m:.0f} mm away"


def _severed(judgement: CutJudgement) -> list[SeveredPart]:
    return [
        SeveredPart(label=s.label, cane_id=s.cane_id, judged=s.judged, text=s.text)
        for s in judgement.severed
    ]


def _clearance_summary(result: ClearanceResult, settings: ValidationSettings) -> ClearanceSummary:
    contacts = list(result.contacts)
    return ClearanceSummary(
        min_clearance_m=result.min_clearance_m,
        min_clearance_t=result.min_clearance_t,
        min_clearance_body=result.min_clearance_body,
        min_clearance_link=result.min_clearance_link,
        query_distance_m=settings.clearance.query_distance_m,
        contacts=contacts,
        passed=not result.forbidden_contacts,
    )


def _plan_reasons(
    cuts: list[CutResult],
    clearance: ClearanceSummary,
    limits: LimitSummary,
    dynamic: DynamicSummary | None,
) -> list[str]:
    reasons = [f"cut {c.cut_id}: {'; '.join(c.reasons)}" for c in cuts if c.verdict == "wrong"]
    reasons += [
        f"contact in {'transit' if c.cut_id is None else 'cut ' + c.cut_id}: {c.robot_link} with "
        f"{c.body} at {c.t_start:.2f}-{c.t_end:.2f} s ({1000 * c.min_distance_m:.1f} mm)"
        for c in clearance.contacts
        if not c.allowed and c.cut_id is None
    ]
    reasons += [f"limits: {v}" for v in limits.violations]
    if dynamic is not None and not dynamic.passed:
        reasons += [f"dynamic: {r}" for r in dynamic.reasons]
    return reasons


def validate_folders(
    plan_dir: Path,
    scene_dir: Path | None,
    *,
    settings: ValidationSettings,
    robot: str | Path | None = None,
    dynamic: bool = False,
    progress: ProgressCallback = no_progress,
) -> ValidationReport:
    """Validate the plan in `plan_dir` against the scene in `scene_dir` (no media).

    `scene_dir` None: against the vine perceived in the plan folder (`load_perceived_inputs`).
    """
    inputs = (
        load_perceived_inputs(plan_dir, robot=robot)
        if scene_dir is None
        else load_inputs(plan_dir, scene_dir, robot=robot)
    )
    with Validator(inputs, settings) as validator:
        return validator.validate(dynamic=dynamic, progress=progress)

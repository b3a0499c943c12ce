"""What the 3-D view of a plan shows, as plain objects: meshes, frames, lines, labels, a timeline.

`load_view_content` reads a plan folder (plan.json, the trajectory, targets.json and
obstacles.json when present), optionally a scene folder (the true vine) and a validation report,
and returns a `ViewContent`:
- the robot: one `RobotLink` per visual geometry of the arm and the shear (vertices in the
  geometry's own frame) and, on the `Timeline`, each geometry's pose at every trajectory sample
  (base frame), so the view only indexes arrays while it plays;
- the vine as the planner saw it (`source = "planned"`: the vine perceived in the plan folder,
  meshed as the validator meshes it) and the true vine of the scene (`source = "true"`: its
  instance meshes and trellis, labelled `cane 7`, `node 31`, `cordon 0`, `trellis` as the
  validation report names the bodies it touches);
- every cut target (`CutMark`): the cut region's centre line and valid interval, the planned
  cut pose, the TCP path of the approach and of the retreat, the validation verdict (`correct`,
  `wrong`, `missed`, `redundant`; `skipped` for a target the planner left out; `unvalidated`
  without a report) with its reasons;
- the contacts and near misses of the report (`ContactMark`), each with its time interval.

Nothing here starts a server: `prunebot.viewer.server` puts the content into the browser.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import coal
import numpy as np
import pinocchio as pin

from prunebot.errors import (
    NotFoundError,
    PlanFolderError,
    RobotMismatchError,
    SceneFolderError,
    TargetFileError,
)
from prunebot.formats.json_files import read_json
from prunebot.formats.plan_folder import LoadedPlan, load_plan
from prunebot.formats.scene_folder import SimScene
from prunebot.formats.targets import CutTarget, load_targets, targets_from_data
from prunebot.resources import resolve_robot_file
from prunebot.robot.model import Robot
from prunebot.sim.meshes import TriMesh, box_mesh, tube_mesh
from prunebot.sim.vine_model import Tube
from prunebot.validation.perceived_scene import PERCEIVED_FILES, perceived_scene
from prunebot.validation.report import ContactRecord, CutResult, ValidationReport

RGB = tuple[int, int, int]

VERDICT_COLOURS: dict[str, RGB] = {
    "correct": (40, 170, 60),
    "wrong": (220, 40, 40),
    "missed": (240, 150, 20),
    "redundant": (60, 120, 220),
    "skipped": (150, 150, 150),
    "unvalidated": (230, 200, 30),
}
"""Colour of a cut target by its verdict (`skipped`: the planner left it out)."""

PLANNED_WOOD_RGB: RGB = (150, 105, 60)
TRUE_WOOD_RGB: RGB = (95, 70, 45)
TRELLIS_RGB: RGB = (120, 130, 140)
CONTACT_RGB: RGB = (255, 0, 200)
"""Colour of a robot link and a vine piece while they are in contact (or nearly)."""
NEAR_MISS_RGB: RGB = (255, 140, 220)

NEAR_MISS_M = 0.01
"""Clearance [m] under which the closest approach of the motion counts as a near miss."""

Verdict = Literal["correct", "wrong", "missed", "redundant", "skipped", "unvalidated"]
VineSource = Literal["planned", "true"]


@dataclass(frozen=True, eq=False)
class MeshPiece:
    """A piece of the vine or trellis, base frame.

    Attributes:
        label: what the validation report calls it (`cane 7`, `node 31`, `cordon 0`, `trellis`).
        source: `planned` (what the planner saw) or `true` (the scene's vine).
        vertices_m: shape (V, 3) [m], base frame.
        faces: shape (F, 3), vertex indices.
        colour: RGB 0-255.

    """

    label: str
    source: VineSource
    vertices_m: np.ndarray
    faces: np.ndarray
    colour: RGB


@dataclass(frozen=True, eq=False)
class RobotLink:
    """One visual geometry of the robot, in its own frame.

    Attributes:
        name: the geometry's name (unique; e.g. `wrist_3_link_0`).
        link: the link it belongs to, as the validation report names robot links.
        vertices_m: shape (V, 3) [m], geometry frame.
        faces: shape (F, 3).
        colour: RGB 0-255.

    """

    name: str
    link: str
    vertices_m: np.ndarray
    faces: np.ndarray
    colour: RGB


@dataclass(frozen=True, eq=False)
class CutMark:
    """A cut target as the view shows it.

    Attributes:
        cut_id, cane_id: the target and its cane.
        verdict: see the module docstring; `colour` follows it.
        reasons: why (the report's reasons, what lies between the jaws, or the planner's reason
            for skipping it).
        T_base_cut: the planned cut pose (a skipped target: the requested one), shape (4, 4).
        region_m: the cut region's centre line, shape (K, 3) [m] (K = 1: a point).
        interval_m: the valid stretch of it, shape (M, 2 <= M, 3) [m], or None (zero length).
        approach_m, retreat_m: the TCP path of the approach and the retreat, shape (L, 3) [m],
            None for a skipped target.
        t_shear_close_s: when the shear closes [s] (None: skipped).

    """

    cut_id: str
    cane_id: str
    verdict: Verdict
    reasons: tuple[str, ...]
    T_base_cut: np.ndarray
    region_m: np.ndarray
    interval_m: np.ndarray | None
    approach_m: np.ndarray | None
    retreat_m: np.ndarray | None
    t_shear_close_s: float | None

    @property
    def colour(self) -> RGB:
        """The verdict's colour."""
        return VERDICT_COLOURS[self.verdict]


@dataclass(frozen=True)
class ContactMark:
    """A contact (or near miss) of a robot link with a vine or trellis body, from the report.

    Attributes:
        robot_link: the link, e.g. `shear_body`.
        body: the vine or trellis body, e.g. `cordon 2`.
        t_start_s, t_end_s: the interval [s].
        min_distance_m: the least distance in it [m] (negative: penetration).
        kind: `contact` (touching) or `near miss` (the motion's closest approach, not touching).
        allowed: the validator allows it (the target cane between the jaws).

    """

    robot_link: str
    body: str
    t_start_s: float
    t_end_s: float
    min_distance_m: float
    kind: Literal["contact", "near miss"]
    allowed: bool

    @property
    def text(self) -> str:
        """One line: what touches what, when, how deep."""
        rule = "allowed" if self.allowed else "forbidden"
        what = f"{self.kind} ({rule})" if self.kind == "contact" else self.kind
        return (
            f"{what}: {self.robot_link} with {self.body} at {self.t_start_s:.2f}-"
            f"{self.t_end_s:.2f} s ({self.min_distance_m * 1000:+.1f} mm)"
        )

    def active_at(self, t_s: float, *, margin_s: float = 0.0) -> bool:
        """Whether time `t_s` [s] lies in the interval (widened by `margin_s` on each side)."""
        return self.t_start_s - margin_s <= t_s <= self.t_end_s + margin_s


@dataclass(frozen=True, eq=False)
class Timeline:
    """The trajectory as the view plays it.

    Attributes:
        t_s: sample times [s], shape (N,).
        q: joint positions [rad], shape (N, nq).
        link_poses: geometry name -> its pose at every sample, shape (N, 4, 4), base frame.
        events: (time [s], label) of each shear event, in time order.

    """

    t_s: np.ndarray
    q: np.ndarray
    link_poses: dict[str, np.ndarray]
    events: tuple[tuple[float, str], ...]

    @property
    def duration_s(self) -> float:
        """The trajectory's length [s] (its last sample time)."""
        return float(self.t_s[-1])

    def index_at(self, t_s: float) -> int:
        """The index of the last sample at or before `t_s` [s] (clamped to the trajectory)."""
        index = int(np.searchsorted(self.t_s, t_s, side="right")) - 1
        return int(np.clip(index, 0, len(self.t_s) - 1))


@dataclass(frozen=True, eq=False)
class ViewContent:
    """Everything the view of one plan shows.

    Attributes:
        title: one line naming the plan (and the scene and report when given).
        robot_name: the robot of the plan.
        links: the robot's visual geometry.
        vine: the vine pieces, planned and true.
        cuts: the cut targets: the plan's cuts in execution order, then the skipped ones.
        contacts: the contacts and near misses of the report.
        timeline: the trajectory and the geometry poses along it.
        notes: what is missing from the view and why (no perceived vine, no report).

    """

    title: str
    robot_name: str
    links: tuple[RobotLink, ...]
    vine: tuple[MeshPiece, ...]
    cuts: tuple[CutMark, ...]
    contacts: tuple[ContactMark, ...]
    timeline: Timeline
    notes: tuple[str, ...]

    def vine_of(self, source: VineSource) -> tuple[MeshPiece, ...]:
        """The vine pieces of one source."""
        return tuple(p for p in self.vine if p.source == source)

    @property
    def planned_cuts(self) -> tuple[CutMark, ...]:
        """The cuts of the plan (not the skipped targets)."""
        return tuple(c for c in self.cuts if c.verdict != "skipped")


# --- loading ------------------------------------------------------------------------------------


def load_view_content(
    plan_dir: Path,
    *,
    scene_dir: Path | None = None,
    perceived: bool = False,
    report_path: Path | None = None,
    robot: str | Path | None = None,
) -> ViewContent:
    """Read what the view of `plan_dir` shows.

    Args:
        plan_dir: the plan folder.
        scene_dir: a scene folder whose true vine is shown beside the planned one.
        perceived: the vine perceived in the plan folder must be there (PlanFolderError if not);
            without it, a plan folder with no perceived vine shows the robot and cuts only.
        report_path: a validation report.json (verdicts, contacts); None: none shown.
        robot: the robot name or description file (default: the plan's robot).

    """
    plan = load_plan(plan_dir)
    model = load_plan_robot(plan, robot)
    report = None if report_path is None else ValidationReport.load(report_path)
    if report is not None and report.robot != plan.robot_name:
        raise RobotMismatchError(
            f"the report {report_path} is for robot {report.robot!r}, the plan for "
            f"{plan.robot_name!r}: give the report of this plan"
        )
    notes: list[str] = []
    vine = list(planned_vine(plan_dir, required=perceived, notes=notes))
    if scene_dir is not None:
        vine += true_vine(scene_dir, robot_name=plan.robot_name)
    if report is None:
        notes.append("no validation report: cuts are shown unvalidated")
    return ViewContent(
        title=_title(plan_dir, scene_dir, report_path),
        robot_name=plan.robot_name,
        links=robot_links(model),
        vine=tuple(vine),
        cuts=cut_marks(plan, model, _targets_of(plan_dir), report),
        contacts=() if report is None else contact_marks(report),
        timeline=timeline(plan, model),
        notes=tuple(notes),
    )


def load_plan_robot(plan: LoadedPlan, robot: str | Path | None = None) -> Robot:
    """The robot the plan is for (or `robot`); RobotMismatchError when it does not fit."""
    try:
        robot_file = resolve_robot_file(robot if robot is not None else plan.robot_name)
    except NotFoundError as exc:
        raise RobotMismatchError(
            f"the plan is for robot {plan.robot_name!r}, which is not shipped; pass its "
            f"description file with --robot ({exc})"
        ) from exc
    model = Robot.from_yaml(robot_file)
    if tuple(model.joint_names) != plan.joint_names:
        raise RobotMismatchError(
            f"the plan's joints {list(plan.joint_names)} differ from {model.name}'s "
            f"{model.joint_names}"
        )
    return model


def _title(plan_dir: Path, scene_dir: Path | None, report_path: Path | None) -> str:
    parts = [f"plan {plan_dir}"]
    if scene_dir is not None:
        parts.append(f"scene {scene_dir}")
    if report_path is not None:
        parts.append(f"report {report_path}")
    return ", ".join(parts)


def _targets_of(plan_dir: Path) -> dict[str, CutTarget]:
    """The targets of the plan folder: targets.json, else the targets plan.json's cuts carry."""
    path = plan_dir / "targets.json"
    try:
        if path.is_file():
            targets = load_targets(path)
        else:
            data = read_json(plan_dir / "plan.json", what="plan file", error=PlanFolderError)
            records = [c["target"] for c in data["cuts"]]
            targets = targets_from_data(records, source=str(plan_dir / "plan.json"))
    except TargetFileError as exc:
        raise PlanFolderError(str(exc)) from exc
    return {t.id: t for t in targets}


# --- the robot ----------------------------------------------------------------------------------


def robot_links(robot: Robot) -> tuple[RobotLink, ...]:
    """The visual geometry of the arm and the shear, each in its own frame.

    Meshes, boxes, cylinders and spheres are drawn; other primitives are left out.
    """
    links = []
    for geometry in robot.visual_model.geometryObjects:
        mesh = _geometry_mesh(geometry.geometry)
        if mesh is None:
            continue
        colour = np.clip(np.asarray(geometry.meshColor[:3]) * 255.0, 0, 255)
        links.append(
            RobotLink(
                name=str(geometry.name),
                link=str(robot.model.frames[geometry.parentFrame].name),
                vertices_m=mesh[0],
                faces=mesh[1],
                colour=(int(colour[0]), int(colour[1]), int(colour[2])),
            )
        )
    return tuple(links)


def _geometry_mesh(shape: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """Vertices (V, 3) and faces (F, 3) of a coal geometry in its own frame, None if unknown."""
    if isinstance(shape, coal.BVHModelBase):
        vertices = np.asarray(shape.vertices(), dtype=float).reshape(-1, 3)
        triangles = (shape.tri_indices(i) for i in range(shape.num_tris))
        faces = np.array([[t[0], t[1], t[2]] for t in triangles], dtype=np.int64)
        return vertices, faces
    if isinstance(shape, coal.Box):
        box = box_mesh(centre=np.zeros(3), size=2.0 * np.asarray(shape.halfSide))
        return box.vertices, box.faces
    if isinstance(shape, coal.Cylinder):
        half_m = float(shape.halfLength)
        return _tube(np.array([[0.0, 0.0, -half_m], [0.0, 0.0, half_m]]), float(shape.radius))
    if isinstance(shape, coal.Sphere):
        return _sphere(float(shape.radius))
    return None


def _tube(points_m: np.ndarray, radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    mesh = tube_mesh(
        Tube(points_m, np.full(len(points_m), radius_m)), sides=16, max_ring_spacing_m=1.0
    )
    return mesh.vertices, mesh.faces


def _sphere(radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    """A coarse sphere: a latitude-longitude grid of 8 x 12 quads."""
    theta = np.linspace(0.0, np.pi, 9)
    phi = np.linspace(0.0, 2.0 * np.pi, 12, endpoint=False)
    vertices = np.array(
        [[np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)] for t in theta for p in phi]
    )
    faces = []
    for i in range(len(theta) - 1):
        for j in range(len(phi)):
            a, b = i * len(phi) + j, i * len(phi) + (j + 1) % len(phi)
            c, d = a + len(phi), b + len(phi)
            faces += [[a, c, b], [b, c, d]]
    return radius_m * vertices, np.array(faces, dtype=np.int64)


def geometry_poses(robot: Robot, q: np.ndarray) -> dict[str, np.ndarray]:
    """Geometry name -> T_base_geometry (4, 4) of every visual geometry at configuration `q`."""
    data = robot.model.createData()
    visual_data = pin.GeometryData(robot.visual_model)
    pin.forwardKinematics(robot.model, data, robot.check_configuration(q))
    pin.updateGeometryPlacements(robot.model, data, robot.visual_model, visual_data)
    T_base_world = robot.T_world_base.inverse()
    return {
        str(geometry.name): np.asarray((T_base_world * placement).homogeneous)
        for geometry, placement in zip(
            robot.visual_model.geometryObjects, visual_data.oMg, strict=True
        )
    }


def timeline(plan: LoadedPlan, robot: Robot) -> Timeline:
    """The plan's samples with every visual geometry's pose at each, and the shear events."""
    names = [str(g.name) for g in robot.visual_model.geometryObjects]
    poses = {name: np.empty((len(plan.t), 4, 4)) for name in names}
    for i, q in enumerate(plan.q):
        for name, pose in geometry_poses(robot, q).items():
            poses[name][i] = pose
    events = tuple(
        (e.t, f"{'close' if e.kind == 'shear_close' else 'open'} {e.cut_id}") for e in plan.events
    )
    return Timeline(t_s=plan.t.copy(), q=plan.q.copy(), link_poses=poses, events=events)


# --- the vine -----------------------------------------------------------------------------------


def planned_vine(
    plan_dir: Path, *, required: bool, notes: list[str] | None = None
) -> tuple[MeshPiece, ...]:
    """The vine perceived in the plan folder (obstacles.json, targets.json), meshed as validated.

    Empty (with a note appended to `notes`) when the folder has none and it is not `required`.
    """
    missing = [name for name in PERCEIVED_FILES if not (plan_dir / name).is_file()]
    if missing and not required:
        if notes is not None:
            notes.append(
                f"no perceived vine in the plan folder (no {' or '.join(missing)}): the plan "
                "was made from known obstacles"
            )
        return ()
    scene = perceived_scene(plan_dir)
    meshes = scene.settings.meshes
    pieces = [
        _piece(
            f"cane {cane.id}",
            "planned",
            tube_mesh(
                cane.tube, sides=meshes.tube_sides, max_ring_spacing_m=meshes.max_ring_spacing_m
            ),
            PLANNED_WOOD_RGB,
        )
        for cane in scene.vine.canes
    ]
    pieces += [
        _piece(
            o.label,
            "planned",
            o.mesh,
            TRELLIS_RGB if o.kind == "trellis" else PLANNED_WOOD_RGB,
        )
        for o in scene.obstacles
    ]
    return tuple(pieces)


def true_vine(scene_dir: Path, *, robot_name: str | None = None) -> tuple[MeshPiece, ...]:
    """The scene's vine and trellis meshes in the base frame, labelled as the report labels them.

    RobotMismatchError when the scene was made for another robot than `robot_name`.
    """
    scene = SimScene.load(scene_dir)
    if robot_name is not None and scene.robot_name != robot_name:
        raise RobotMismatchError(
            f"the scene {scene_dir} is for robot {scene.robot_name!r}, the plan for "
            f"{robot_name!r}: give the scene the plan was made for"
        )
    kinds = _instance_kinds(scene)
    pieces = []
    for instance, path in sorted(scene.vine_meshes.items()):
        vertices, faces = scene.mesh_base(path)
        label = f"{kinds.get(instance, 'vine')} {instance}"
        pieces.append(MeshPiece(label, "true", vertices, faces, TRUE_WOOD_RGB))
    if scene.trellis_mesh is not None:
        vertices, faces = scene.mesh_base(scene.trellis_mesh)
        pieces.append(MeshPiece("trellis", "true", vertices, faces, TRELLIS_RGB))
    return tuple(pieces)


def _instance_kinds(scene: SimScene) -> dict[int, str]:
    """Instance id -> `cordon`, `cane` or `node`, from scene.json's vine document."""
    kinds: dict[int, str] = {}
    try:
        for kind, key in (("cordon", "cordons"), ("cane", "canes"), ("node", "nodes")):
            entries = scene.vine_document.get(key, [])
            for entry in entries if isinstance(entries, list) else []:
                kinds[int(entry["id"])] = kind
    except (KeyError, TypeError, ValueError) as exc:
        raise SceneFolderError(
            f"{scene.scene_json}: malformed vine ({type(exc).__name__}: {exc})"
        ) from exc
    return kinds


def _piece(label: str, source: VineSource, mesh: TriMesh, colour: RGB) -> MeshPiece:
    return MeshPiece(label, source, mesh.vertices, mesh.faces, colour)


_TRELLIS_WORDS = ("post", "wire", "wires", "pot", "trellis")


def pieces_touched(vine: Sequence[MeshPiece], body: str) -> tuple[MeshPiece, ...]:
    """The pieces a report's body name means: those labelled so, else the trellis.

    A post or a wire of a scene whose trellis is one mesh is that mesh.
    """
    exact = tuple(p for p in vine if p.label == body)
    if exact:
        return exact
    if body.split(" ")[0] in _TRELLIS_WORDS:
        return tuple(p for p in vine if p.label == "trellis")
    return ()


# --- cuts and contacts --------------------------------------------------------------------------


def cut_marks(
    plan: LoadedPlan,
    robot: Robot,
    targets: dict[str, CutTarget],
    report: ValidationReport | None,
) -> tuple[CutMark, ...]:
    """The plan's cuts (execution order), then the targets it skipped, with their verdicts."""
    results = {} if report is None else {c.cut_id: c for c in report.cuts}
    marks = []
    for cut in plan.cuts:
        target = targets.get(cut.id)
        verdict, reasons = _verdict(results.get(cut.id), report is not None)
        region, interval = _region_lines(target, cut.T_base_target)
        marks.append(
            CutMark(
                cut_id=cut.id,
                cane_id=cut.cane_id,
                verdict=verdict,
                reasons=reasons,
                T_base_cut=np.array(cut.T_base_planned),
                region_m=region,
                interval_m=interval,
                approach_m=_tcp_path(plan, robot, cut.id, "approach"),
                retreat_m=_tcp_path(plan, robot, cut.id, "retreat"),
                t_shear_close_s=cut.t_shear_close,
            )
        )
    for target_id, reason in plan.skipped.items():
        target = targets.get(target_id)
        if target is None:
            continue
        region, interval = _region_lines(target, target.T_base_cut.homogeneous)
        marks.append(
            CutMark(
                cut_id=target_id,
                cane_id=target.cane_id,
                verdict="skipped",
                reasons=(f"skipped by the planner: {reason}",),
                T_base_cut=np.array(target.T_base_cut.homogeneous),
                region_m=region,
                interval_m=interval,
                approach_m=None,
                retreat_m=None,
                t_shear_close_s=None,
            )
        )
    return tuple(marks)


def _verdict(result: CutResult | None, validated: bool) -> tuple[Verdict, tuple[str, ...]]:
    if not validated:
        return "unvalidated", ("no validation report",)
    if result is None:
        return "unvalidated", ("not in the validation report",)
    verdict: Verdict = result.verdict  # type: ignore[assignment]
    if verdict not in VERDICT_COLOURS:
        verdict = "wrong"
    reasons = tuple(result.reasons) + tuple(f"{s.judged}: {s.text}" for s in result.severed)
    return verdict, reasons or (result.verdict,)


def _region_lines(
    target: CutTarget | None, T_base_cut: np.ndarray
) -> tuple[np.ndarray, np.ndarray | None]:
    """The region's centre line (K, 3) and its valid stretch (M, 3) or None (zero length)."""
    if target is None:
        return np.asarray(T_base_cut)[:3, 3].reshape(1, 3), None
    region = target.cut_region
    lo, hi = region.interval_m
    if hi - lo <= 0.0:
        return region.centre_line_base.copy(), None
    s = region.arc_lengths_m
    inside = [region.point_at(lo)] + [
        region.centre_line_base[k] for k in range(len(s)) if lo < s[k] < hi
    ]
    return region.centre_line_base.copy(), np.array([*inside, region.point_at(hi)])


def _tcp_path(plan: LoadedPlan, robot: Robot, cut_id: str, kind: str) -> np.ndarray | None:
    """The TCP positions (L, 3) [m] over the cut's segment of `kind`, None if it has none."""
    spans = [s for s in plan.segments if s.kind == kind and s.cut_id == cut_id]
    if not spans:
        return None
    start, end = spans[0].t_start, spans[-1].t_end
    indices = np.flatnonzero((plan.t >= start - 1e-9) & (plan.t <= end + 1e-9))
    if len(indices) < 2:
        return None
    return np.array([robot.tcp_pose(plan.q[i]).translation for i in indices])


def contact_marks(report: ValidationReport) -> tuple[ContactMark, ...]:
    """The report's contacts, and its closest approach when that is a near miss."""
    marks = [_contact(c) for c in report.clearance.contacts]
    clearance = report.clearance
    near = (
        clearance.min_clearance_t is not None
        and clearance.min_clearance_body is not None
        and clearance.min_clearance_link is not None
        and 0.0 < clearance.min_clearance_m < NEAR_MISS_M
    )
    if near:
        t = float(clearance.min_clearance_t or 0.0)
        marks.append(
            ContactMark(
                robot_link=str(clearance.min_clearance_link),
                body=str(clearance.min_clearance_body),
                t_start_s=t,
                t_end_s=t,
                min_distance_m=clearance.min_clearance_m,
                kind="near miss",
                allowed=False,
            )
        )
    return tuple(sorted(marks, key=lambda m: m.t_start_s))


def _contact(record: ContactRecord) -> ContactMark:
    return ContactMark(
        robot_link=record.robot_link,
        body=record.body,
        t_start_s=record.t_start,
        t_end_s=record.t_end,
        min_distance_m=record.min_distance_m,
        kind="contact" if record.min_distance_m <= 0.0 else "near miss",
        allowed=record.allowed,
    )

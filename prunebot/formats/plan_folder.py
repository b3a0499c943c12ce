"""A plan folder as files: plan.json plus the sampled trajectory (trajectory.npz or .csv).

`prunebot plan` writes them (`prunebot.planning.exports`, plan.json from `CutPlan.to_dict`); the
validator reads them here and never imports the planner, so any plan written in this format, by
prunebot or by hand, can be checked. The segment and shear-event types are shared by both.

plan.json, schema tag `schema: "prunebot.plan/1"` (`PLAN_SCHEMA`; a file without `schema` is read
as this version, any other tag is refused). Fields read:
- `robot`: the robot description's name; `joint_names`: the joint order of the trajectory;
  `rate_hz`: the sample rate [Hz];
- `cuts` (execution order): `target` (`id`, `cane_id`, `T_base_cut` 4x4: the cut asked for, in
  the targets.json format), `candidate` (`T_base_cut` 4x4: the pose planned, `roll_flipped`) and
  `t_shear_close` [s];
- `segments` (time order): `kind` (`SEGMENT_KINDS`), `t_start`, `t_end` [s], `cut_id` (or null),
  `method` (how it was made; optional, default empty);
- `events` (time order): `kind` (`EVENT_KINDS`), `t` [s], `cut_id`;
- `skipped` (optional): `target_id`, `reason`.
- `sha256` (optional; written since plan folders record it): file name -> SHA-256 (64 lowercase
  hex digits) of every file written with plan.json (trajectory.npz, trajectory.csv,
  trajectory_ros2.yaml, program.urscript). A recorded file that is present must match it (a
  half-copied or mixed folder is refused) and the trajectory file read must be recorded; a
  plan.json without `sha256` (older folders) is read unchecked.
Also written, not read here: `version` (1), `gate`, `statistics`, `notes`.

trajectory.npz: arrays `t` (N,) [s], `q`, `qd`, `qdd` (N, nq) [rad, rad/s, rad/s^2],
`joint_names` (nq,), `rate_hz`. trajectory.csv (read when there is no .npz): the header
`csv_header(joint_names)`, then one row per sample: t, every joint's q, then qd, then qdd.

Nothing read is trusted (`prunebot.formats.plan_checks`): N >= 2 finite samples at strictly
increasing times, every array (N, nq) and finite, `rate_hz` in [1, 10000], poses rigid, cut ids
unique, every time of a cut, segment or event finite and within the trajectory. `load_plan`
raises `PlanFolderError` on one line naming the file (and the field) that is missing, malformed
or does not match; a trajectory.npz that is not a zip of arrays is "not a readable numpy
archive".
"""

from __future__ import annotations

import hashlib
import io
import re
import zipfile
import zlib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np

from prunebot.errors import PlanFolderError, format_names
from prunebot.formats.json_files import read_json
from prunebot.formats.plan_checks import (
    check_order,
    check_pose,
    check_rate,
    check_samples,
    check_time,
    check_unique,
)
from prunebot.text_files import read_text

PLAN_SCHEMA = "prunebot.plan/1"
"""The plan.json schema tag written and read (a file without one is read as this version)."""

SegmentKind = Literal["transit", "approach", "cut", "retreat"]
EventKind = Literal["shear_close", "shear_open"]
SEGMENT_KINDS: tuple[str, ...] = get_args(SegmentKind)
EVENT_KINDS: tuple[str, ...] = get_args(EventKind)


@dataclass(frozen=True)
class SegmentSpan:
    """Where a segment lies in the trajectory: kind, [t_start, t_end] [s], its cut and method.

    `cut_id` is the cut it serves (a transit: the cut it leads to; the final return: the last
    cut); `method` says how it was made (`ruckig`, `ruckig+via`, `toppra`, `hold`, ...).
    """

    kind: SegmentKind
    t_start: float
    t_end: float
    cut_id: str | None
    method: str = ""


@dataclass(frozen=True)
class ShearEvent:
    """A shear command (`shear_close`, `shear_open`) at time `t` [s] from the trajectory start."""

    kind: EventKind
    t: float
    cut_id: str


def csv_header(joint_names: Iterable[str]) -> list[str]:
    """The column names of trajectory.csv: t, q_<joint>..., qd_<joint>..., qdd_<joint>...."""
    names = list(joint_names)
    return [
        "t",
        *(f"q_{n}" for n in names),
        *(f"qd_{n}" for n in names),
        *(f"qdd_{n}" for n in names),
    ]


@dataclass(frozen=True)
class PlanCut:
    """One cut of the plan.

    Attributes:
        id: the target id.
        cane_id: the cane the planner was told to cut.
        T_base_target: the requested cut pose, shape (4, 4).
        T_base_planned: the pose the planner realised (roll variant, tilt), shape (4, 4).
        roll_flipped: the planner turned the shear by pi about the approach axis.
        t_shear_close: when the shear closes [s].

    """

    id: str
    cane_id: str
    T_base_target: np.ndarray
    T_base_planned: np.ndarray
    roll_flipped: bool
    t_shear_close: float

    @property
    def p_base_target(self) -> np.ndarray:
        """The requested cut point [m], shape (3,)."""
        return np.asarray(self.T_base_target[:3, 3])


@dataclass(frozen=True)
class LoadedPlan:
    """A plan as read from its folder.

    Attributes:
        folder: where it was read from.
        robot_name: the robot it was planned for.
        joint_names: joint order of the columns of q, qd, qdd.
        t: sample times [s], shape (N,).
        q, qd, qdd: positions [rad], velocities [rad/s], accelerations [rad/s^2], shape (N, nq).
        rate_hz: controller rate [Hz].
        cuts: cuts in execution order.
        segments: segments in time order.
        events: shear events in time order.
        skipped: target id -> reason, for the targets the planner left out.

    """

    folder: Path
    robot_name: str
    joint_names: tuple[str, ...]
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    rate_hz: float
    cuts: tuple[PlanCut, ...]
    segments: tuple[SegmentSpan, ...]
    events: tuple[ShearEvent, ...]
    skipped: dict[str, str]

    @property
    def duration(self) -> float:
        """Trajectory length [s]."""
        return float(self.t[-1]) if len(self.t) else 0.0

    def sample_at(self, t: float) -> int:
        """The index of the sample nearest to time `t` [s] (by the sample times, not the rate)."""
        right = int(np.clip(np.searchsorted(self.t, t), 1, len(self.t) - 1))
        left = right - 1
        return left if t - self.t[left] <= self.t[right] - t else right

    def span_of_sample(self) -> list[SegmentSpan | None]:
        """The segment each sample belongs to (a boundary sample goes to the later segment)."""
        starts = np.array([s.t_start for s in self.segments])
        if not len(starts):
            return [None] * len(self.t)
        index = np.clip(np.searchsorted(starts, self.t + 1e-9, side="right") - 1, 0, None)
        return [self.segments[i] for i in index]


def load_plan(folder: Path) -> LoadedPlan:
    """Read plan.json and trajectory.npz (or .csv) from `folder`; PlanFolderError names the file.

    The files plan.json records a digest of (`sha256`) must match it; every value is checked
    (`prunebot.formats.plan_checks`) before the plan is returned.
    """
    if not folder.is_dir():
        raise PlanFolderError(f"plan folder {folder} does not exist or is not a folder")
    path = folder / "plan.json"
    if not path.is_file():
        present = sorted(p.name for p in folder.iterdir())
        raise PlanFolderError(
            f"{folder} has no plan.json (write one with `prunebot plan`); "
            f"it holds: {format_names(present)}"
        )
    data = read_json(path, what="plan file", error=PlanFolderError)
    check_plan_schema(data, path=path)
    digests = recorded_digests(data, path=path)
    check_digests(folder, digests)
    try:
        return _plan_from_data(data, folder, digests)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise PlanFolderError(f"{path}: malformed plan ({type(exc).__name__}: {exc})") from exc


def check_plan_schema(data: Any, *, path: Path) -> None:
    """PlanFolderError unless `data` is a plan.json object of `PLAN_SCHEMA` (or has no tag)."""
    if not isinstance(data, dict):
        raise PlanFolderError(f"{path}: expected a plan.json object, got {type(data).__name__}")
    tag = data.get("schema", PLAN_SCHEMA)
    if tag != PLAN_SCHEMA:
        raise PlanFolderError(
            f"{path}: unknown plan schema {tag!r}; this reader understands {PLAN_SCHEMA!r} "
            "(or a plan.json without a schema tag)"
        )


def plan_robot_name(folder: Path) -> str | None:
    """The robot of `folder`/plan.json; None when there is no plan.json (`load_plan` says so)."""
    path = folder / "plan.json"
    if not path.is_file():
        return None
    data = read_json(path, what="plan file", error=PlanFolderError)
    check_plan_schema(data, path=path)
    robot = data.get("robot")
    return None if robot is None else str(robot)


# --- digests ------------------------------------------------------------------------------------


def file_sha256(path: Path) -> str:
    """The SHA-256 of the file's bytes, as 64 lowercase hex digits."""
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def recorded_digests(data: dict[str, Any], *, path: Path) -> dict[str, str] | None:
    """plan.json's `sha256` (file name -> hex digest); None for a plan.json without one."""
    recorded = data.get("sha256")
    if recorded is None:
        return None
    if not isinstance(recorded, dict):
        raise PlanFolderError(f"{path}: sha256 is not an object of file name -> hex digest")
    for name, value in recorded.items():
        if name in ("", ".", "..") or Path(name).name != name or "\\" in name:
            raise PlanFolderError(f"{path}: sha256 names {name!r}, not a file of the plan folder")
        if not (isinstance(value, str) and _HEX_DIGEST.fullmatch(value)):
            raise PlanFolderError(f"{path}: sha256.{name} is {value!r}; expected 64 hex digits")
    return dict(recorded)


def check_digests(folder: Path, digests: dict[str, str] | None) -> None:
    """PlanFolderError naming the first file of `folder` whose SHA-256 differs from its record.

    Files recorded but absent are not refused here (the trajectory read must be recorded:
    `load_plan`); an old plan.json without digests passes.
    """
    for name, expected in (digests or {}).items():
        file = folder / name
        if file.is_file() and file_sha256(file) != expected:
            raise PlanFolderError(
                f"{file} does not match plan.json's sha256: the folder is half-copied or "
                "mixed; copy the whole plan folder again or plan again"
            )


_HEX_DIGEST = re.compile(r"[0-9a-f]{64}")


# --- plan.json ----------------------------------------------------------------------------------


def _plan_from_data(
    data: dict[str, Any], folder: Path, digests: dict[str, str] | None
) -> LoadedPlan:
    path = folder / "plan.json"
    joint_names = tuple(str(n) for n in data["joint_names"])
    rate_hz = check_rate(data["rate_hz"], path=path)
    t, q, qd, qdd = _trajectory(folder, joint_names, digests)
    cuts = tuple(_cut(c, i, path, t) for i, c in enumerate(data["cuts"]))
    check_unique([c.id for c in cuts], path=path, field="cuts[{i}].target.id")
    check_order([c.t_shear_close for c in cuts], path=path, field="cuts", strict=True)
    segments = tuple(_segment(s, i, path, t) for i, s in enumerate(data["segments"]))
    check_order([s.t_start for s in segments], path=path, field="segments")
    events = tuple(
        ShearEvent(
            _kind(e["kind"], EVENT_KINDS),
            check_time(e["t"], path=path, field=f"events[{i}].t", t=t),
            str(e["cut_id"]),
        )
        for i, e in enumerate(data["events"])
    )
    check_order([e.t for e in events], path=path, field="events")
    skipped = {str(s["target_id"]): str(s["reason"]) for s in data.get("skipped", [])}
    return LoadedPlan(
        folder=folder,
        robot_name=str(data["robot"]),
        joint_names=joint_names,
        t=t,
        q=q,
        qd=qd,
        qdd=qdd,
        rate_hz=rate_hz,
        cuts=cuts,
        segments=segments,
        events=events,
        skipped=skipped,
    )


def _cut(record: dict[str, Any], i: int, path: Path, t: np.ndarray) -> PlanCut:
    field = f"cuts[{i}]"
    return PlanCut(
        id=str(record["target"]["id"]),
        cane_id=str(record["target"]["cane_id"]),
        T_base_target=check_pose(
            record["target"]["T_base_cut"], path=path, field=f"{field}.target.T_base_cut"
        ),
        T_base_planned=check_pose(
            record["candidate"]["T_base_cut"], path=path, field=f"{field}.candidate.T_base_cut"
        ),
        roll_flipped=bool(record["candidate"]["roll_flipped"]),
        t_shear_close=check_time(
            record["t_shear_close"], path=path, field=f"{field}.t_shear_close", t=t
        ),
    )


def _segment(record: dict[str, Any], i: int, path: Path, t: np.ndarray) -> SegmentSpan:
    field = f"segments[{i}]"
    t_start = check_time(record["t_start"], path=path, field=f"{field}.t_start", t=t)
    t_end = check_time(record["t_end"], path=path, field=f"{field}.t_end", t=t)
    if not (t_start <= t_end):
        raise PlanFolderError(
            f"{path}: {field} ends at {t_end:g} s, before it starts at {t_start:g} s"
        )
    cut_id = record.get("cut_id")
    return SegmentSpan(
        _kind(record["kind"], SEGMENT_KINDS),
        t_start,
        t_end,
        None if cut_id is None else str(cut_id),
        str(record.get("method", "")),
    )


def _kind(value: Any, kinds: tuple[str, ...]) -> Any:
    if value not in kinds:
        raise ValueError(f"kind {value!r} is not one of {', '.join(kinds)}")
    return value


# --- the trajectory file ------------------------------------------------------------------------


Samples = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _trajectory(
    folder: Path, joint_names: tuple[str, ...], digests: dict[str, str] | None
) -> Samples:
    """t, q, qd, qdd of trajectory.npz (else .csv), checked (`plan_checks.check_samples`)."""
    npz, csv = folder / "trajectory.npz", folder / "trajectory.csv"
    if npz.is_file():
        source, samples = npz, _read_npz(npz, joint_names)
    elif csv.is_file():
        source, samples = csv, _read_csv(csv, joint_names)
    else:
        raise PlanFolderError(f"{folder} has neither trajectory.npz nor trajectory.csv")
    if digests is not None and source.name not in digests:
        raise PlanFolderError(
            f"{source} is not among the files plan.json's sha256 records "
            f"({format_names(sorted(digests))}): the folder is mixed; plan again"
        )
    t, q, qd, qdd = samples
    check_samples(source, joint_names, t, {"q": q, "qd": qd, "qdd": qdd})
    return samples


def _read_npz(npz: Path, joint_names: tuple[str, ...]) -> Samples:
    try:
        with np.load(npz) as arrays:
            missing = [k for k in ("t", "q", "qd", "qdd", "joint_names") if k not in arrays]
            if missing:
                raise PlanFolderError(f"{npz}: has no array {', '.join(missing)}")
            names = tuple(str(v) for v in np.atleast_1d(arrays["joint_names"]))
            raw = {k: arrays[k] for k in ("t", "q", "qd", "qdd")}
    except (OSError, EOFError, ValueError, zipfile.BadZipFile, zlib.error) as exc:
        raise PlanFolderError(
            f"{npz}: not a readable numpy archive ({type(exc).__name__}: {exc}); "
            "write it again with `prunebot plan`"
        ) from exc
    if names != joint_names:
        raise PlanFolderError(f"{npz}: joint names {names} differ from plan.json's")
    not_real = [f"{k} ({a.dtype})" for k, a in raw.items() if a.dtype.kind not in "fiu"]
    if not_real:
        raise PlanFolderError(
            f"{npz}: {', '.join(not_real)} not real numbers; expected float arrays t, q, qd, qdd"
        )
    try:
        t, q, qd, qdd = (np.asarray(raw[k], dtype=float) for k in ("t", "q", "qd", "qdd"))
    except (TypeError, ValueError) as exc:
        raise PlanFolderError(f"{npz}: the arrays t, q, qd, qdd are not all numeric") from exc
    return t, q, qd, qdd


def _read_csv(csv: Path, joint_names: tuple[str, ...]) -> Samples:
    text = read_text(csv, what="trajectory file", error=PlanFolderError, kind="CSV")
    lines = text.splitlines()
    header = lines[0].strip().split(",") if lines else []
    expected = csv_header(joint_names)
    if header != expected:
        column = next(
            (i for i, (a, b) in enumerate(zip(header, expected, strict=False)) if a != b),
            min(len(header), len(expected)),
        )
        found = header[column] if column < len(header) else "(none)"
        wanted = expected[column] if column < len(expected) else "(none)"
        raise PlanFolderError(
            f"{csv}: header column {column + 1} is {found!r}, expected {wanted!r} "
            "(the header `csv_header` writes for plan.json's joints)"
        )
    if not any(line.strip() for line in lines[1:]):
        raise PlanFolderError(f"{csv}: has no samples after its header")
    try:
        table = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise PlanFolderError(f"{csv}: not a table of numbers ({exc})") from exc
    n = len(joint_names)
    if table.shape[1] != 1 + 3 * n:
        raise PlanFolderError(f"{csv}: expected {1 + 3 * n} columns, got {table.shape[1]}")
    return (
        table[:, 0],
        table[:, 1 : 1 + n],
        table[:, 1 + n : 1 + 2 * n],
        table[:, 1 + 2 * n :],
    )

"""A plan folder as the validator reads it: plan.json plus the sampled trajectory.

The validator never imports the planner's objects: it reads the files `prunebot plan` writes
(plan.json and trajectory.npz, or trajectory.csv when there is no .npz), so any plan written in
that format, by prunebot or by hand, can be checked.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from prunebot.errors import PlanFolderError, format_names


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
class PlanSpan:
    """A segment of the trajectory: kind, [t_start, t_end] [s] and the cut it serves."""

    kind: str
    t_start: float
    t_end: float
    cut_id: str | None


@dataclass(frozen=True)
class PlanEvent:
    """A shear command (`shear_close`, `shear_open`) at time `t` [s]."""

    kind: str
    t: float
    cut_id: str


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
    segments: tuple[PlanSpan, ...]
    events: tuple[PlanEvent, ...]
    skipped: dict[str, str]

    @property
    def duration(self) -> float:
        """Trajectory length [s]."""
        return float(self.t[-1]) if len(self.t) else 0.0

    def sample_at(self, t: float) -> int:
        """The index of the sample nearest to time `t` [s]."""
        return int(np.clip(round(t * self.rate_hz), 0, len(self.t) - 1))

    def span_of_sample(self) -> list[PlanSpan | None]:
        """The segment each sample belongs to (a boundary sample goes to the later segment)."""
        starts = np.array([s.t_start for s in self.segments])
        if not len(starts):
            return [None] * len(self.t)
        index = np.clip(np.searchsorted(starts, self.t + 1e-9, side="right") - 1, 0, None)
        return [self.segments[i] for i in index]


def load_plan(folder: Path) -> LoadedPlan:
    """Read plan.json and trajectory.npz (or .csv) from `folder`; PlanFolderError names the file."""
    if not folder.is_dir():
        raise PlanFolderError(f"plan folder {folder} does not exist or is not a folder")
    path = folder / "plan.json"
    if not path.is_file():
        present = sorted(p.name for p in folder.iterdir())
        raise PlanFolderError(
            f"{folder} has no plan.json (write one with `prunebot plan`); "
            f"it holds: {format_names(present)}"
        )
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise PlanFolderError(f"{path}: not valid JSON: {exc}") from exc
    try:
        return _plan_from_data(data, folder)
    except (KeyError, TypeError, ValueError) as exc:
        raise PlanFolderError(f"{path}: malformed plan ({type(exc).__name__}: {exc})") from exc


def _plan_from_data(data: Any, folder: Path) -> LoadedPlan:
    if not isinstance(data, dict):
        raise TypeError(f"expected an object, got {type(data).__name__}")
    joint_names = tuple(str(n) for n in data["joint_names"])
    t, q, qd, qdd = _trajectory(folder, joint_names)
    cuts = tuple(
        PlanCut(
            id=str(c["target"]["id"]),
            cane_id=str(c["target"]["cane_id"]),
            T_base_target=_matrix(c["target"]["T_base_cut"]),
            T_base_planned=_matrix(c["candidate"]["T_base_cut"]),
            roll_flipped=bool(c["candidate"]["roll_flipped"]),
            t_shear_close=float(c["t_shear_close"]),
        )
        for c in data["cuts"]
    )
    segments = tuple(
        PlanSpan(str(s["kind"]), float(s["t_start"]), float(s["t_end"]), s.get("cut_id"))
        for s in data["segments"]
    )
    events = tuple(
        PlanEvent(str(e["kind"]), float(e["t"]), str(e["cut_id"])) for e in data["events"]
    )
    skipped = {str(s["target_id"]): str(s["reason"]) for s in data.get("skipped", [])}
    return LoadedPlan(
        folder=folder,
        robot_name=str(data["robot"]),
        joint_names=joint_names,
        t=t,
        q=q,
        qd=qd,
        qdd=qdd,
        rate_hz=float(data["rate_hz"]),
        cuts=cuts,
        segments=segments,
        events=events,
        skipped=skipped,
    )


def _matrix(rows: Any) -> np.ndarray:
    matrix = np.asarray(rows, dtype=float)
    if matrix.shape != (4, 4) or not np.all(np.isfinite(matrix)):
        raise ValueError(f"expected a finite 4x4 pose, got shape {matrix.shape}")
    return matrix


def _trajectory(
    folder: Path, joint_names: tuple[str, ...]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    npz, csv = folder / "trajectory.npz", folder / "trajectory.csv"
    n = len(joint_names)
    if npz.is_file():
        with np.load(npz) as arrays:
            names = tuple(str(v) for v in arrays["joint_names"])
            if names != joint_names:
                raise PlanFolderError(f"{npz}: joint names {names} differ from plan.json's")
            t, q, qd, qdd = (np.asarray(arrays[k], dtype=float) for k in ("t", "q", "qd", "qdd"))
    elif csv.is_file():
        table = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
        if table.shape[1] != 1 + 3 * n:
            raise PlanFolderError(f"{csv}: expected {1 + 3 * n} columns, got {table.shape[1]}")
        t, q, qd, qdd = (
            table[:, 0],
            table[:, 1 : 1 + n],
            table[:, 1 + n : 1 + 2 * n],
            table[:, 1 + 2 * n :],
        )
    else:
        raise PlanFolderError(f"{folder} has neither trajectory.npz nor trajectory.csv")
    if q.ndim != 2 or q.shape[1] != n or not (len(t) == len(q) == len(qd) == len(qdd)):
        raise PlanFolderError(f"{folder}: trajectory arrays do not match {n} joints")
    if len(t) < 1 or not np.all(np.isfinite(q)):
        raise PlanFolderError(f"{folder}: the trajectory is empty or not finite")
    return t, q, qd, qdd

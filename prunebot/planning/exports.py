"""Plan exports for controllers and tools, from a small registry of writers.

- `plan.json`: the plan (`CutPlan.to_dict`) and `sha256`: the SHA-256 of every other file
  written with it (written last, so it describes the files beside it).
- `trajectory.csv`: a header row, then t, every joint's q, qd, qdd (columns `q_<joint>`,
  `qd_<joint>`, `qdd_<joint>`), one row per sample.
- `trajectory.npz`: arrays t, q, qd, qdd, joint_names (at the rate given, default the plan's).
- `trajectory_ros2.yaml`: a trajectory_msgs/JointTrajectory message (header, joint_names, points
  with positions, velocities, accelerations, time_from_start {sec, nanosec}) for a
  joint_trajectory_controller. A comment at its top states that the arm must be at the first
  point (every joint within `START_TOLERANCE_RAD`) before it is sent: the controller does not
  check it (`prunebot check-start` checks a recorded joint state).
- `program.urscript`: a URScript program that first compares the arm's joints
  (`get_actual_joint_positions()`) with the plan's first configuration and, when any joint is
  more than `START_TOLERANCE_RAD` off, shows a popup and halts; else it moves to the start
  (movej), plays the samples with one servoj per 8 ms sample (125 Hz) and sets a tool digital
  output for the shear events; UR arms only.

The formats of plan.json, trajectory.npz and trajectory.csv are those `prunebot.formats.plan_folder`
reads. Every file is written whole or not at all (a temporary file renamed over it:
`prunebot.formats.atomic_write`); plan.json is strict JSON, so a NaN in the plan is an
`OutputValueError` naming the field. Writers never overwrite an input file: `write_exports`
refuses a path that is one of `inputs`.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

import numpy as np
import yaml

from prunebot.errors import ExportError, NotFoundError
from prunebot.formats.atomic_write import atomic_file, write_text_atomic
from prunebot.formats.json_files import refuse_non_finite, write_json
from prunebot.formats.output_paths import check_output_folder, refuse_input_overwrite
from prunebot.formats.plan_folder import csv_header, file_sha256
from prunebot.formats.start_check import START_TOLERANCE_RAD
from prunebot.planning.cut_plan import CutPlan
from prunebot.planning.trajectory import JointTrajectory

UR_RATE_HZ = 125.0
"""The UR controller's servoj rate [Hz]."""

SHEAR_DIGITAL_OUTPUT = 0
"""UR tool digital output that closes the shear (True) and opens it (False)."""


def write_plan_json(plan: CutPlan, path: Path, *, sha256: Mapping[str, str] | None = None) -> None:
    """plan.json, with `sha256` (file name -> hex digest) of the files written beside it."""
    data = plan.to_dict()
    if sha256:
        data["sha256"] = dict(sha256)
    write_json(path, data, indent=2)


def write_csv(plan: CutPlan, path: Path) -> None:
    """trajectory.csv at the plan's rate."""
    trajectory = plan.trajectory
    table = np.column_stack((trajectory.t, trajectory.q, trajectory.qd, trajectory.qdd))
    header = ",".join(csv_header(trajectory.joint_names))
    text = io.StringIO()
    np.savetxt(text, table, delimiter=",", header=header, comments="", fmt="%.9g")
    write_text_atomic(path, text.getvalue())


def write_npz(plan: CutPlan, path: Path, *, rate_hz: float | None = None) -> None:
    """trajectory.npz, resampled at `rate_hz` when given."""
    trajectory = plan.trajectory if rate_hz is None else plan.trajectory.resampled(rate_hz)
    with atomic_file(path) as handle:
        np.savez(
            handle,
            t=trajectory.t,
            q=trajectory.q,
            qd=trajectory.qd,
            qdd=trajectory.qdd,
            joint_names=np.array(trajectory.joint_names),
            rate_hz=np.array(trajectory.rate_hz),
        )


def ros2_message(trajectory: JointTrajectory) -> dict[str, object]:
    """A trajectory_msgs/JointTrajectory as plain data."""
    points = []
    for i, t in enumerate(trajectory.t):
        sec = int(np.floor(t + 1e-12))
        nanosec = min(round((t - sec) * 1e9), 999_999_999)
        points.append(
            {
                "positions": [float(v) for v in trajectory.q[i]],
                "velocities": [float(v) for v in trajectory.qd[i]],
                "accelerations": [float(v) for v in trajectory.qdd[i]],
                "effort": [],
                "time_from_start": {"sec": sec, "nanosec": nanosec},
            }
        )
    return {
        "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
        "joint_names": list(trajectory.joint_names),
        "points": points,
    }


def ros2_start_comment(trajectory: JointTrajectory) -> str:
    """The comment at the top of trajectory_ros2.yaml: the start the arm must be at."""
    start = ", ".join(f"{v:.6f}" for v in trajectory.q[0])
    return (
        "# Before sending this trajectory, check that the arm is at its first point: every joint\n"
        f"# within {START_TOLERANCE_RAD} rad of positions [{start}]\n"
        "# (joint_trajectory_controller does not check it; program.urscript halts otherwise).\n"
        "# Check a recorded /joint_states: prunebot check-start PLAN_DIR --joint-state FILE\n"
    )


def write_ros2_yaml(plan: CutPlan, path: Path) -> None:
    """trajectory_ros2.yaml, its start requirement in a comment at the top."""
    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml when available: faster
    text = yaml.dump(ros2_message(plan.trajectory), Dumper=dumper, sort_keys=False)
    write_text_atomic(path, ros2_start_comment(plan.trajectory) + text)


def urscript_start_check(q_start: np.ndarray, *, tolerance_rad: float) -> list[str]:
    """URScript lines: halt (textmsg, popup) unless every joint is near `q_start`, then movej.

    "Near": |actual - start| <= `tolerance_rad` [rad], written so that a NaN reading halts too.
    """
    if not (0.0 < tolerance_rad < np.pi):
        raise ExportError(f"the start tolerance is {tolerance_rad} rad; expected one in (0, pi)")
    message = (
        f"The arm is not at the plan's start: a joint is more than {tolerance_rad} rad off. "
        "Move it to the plan's start configuration and run the program again."
    )
    return [
        f"  start_q = [{_joints(q_start)}]",
        "  actual_q = get_actual_joint_positions()",
        "  joint = 0",
        f"  while joint < {len(q_start)}:",
        f"    if not (norm(actual_q[joint] - start_q[joint]) <= {tolerance_rad}):",
        '      textmsg("prunebot: not at the plan start, joint index ", joint)',
        f'      popup("{message}", "prunebot", error=True, blocking=True)',
        "      halt",
        "    end",
        "    joint = joint + 1",
        "  end",
        "  movej(start_q, a=1.0, v=0.5)",
    ]


def urscript_program(plan: CutPlan, *, start_tolerance_rad: float = START_TOLERANCE_RAD) -> str:
    """A URScript program: the start check, one servoj per 125 Hz sample, shear events.

    The program halts unless every joint is within `start_tolerance_rad` of the plan's first
    configuration (`urscript_start_check`).
    """
    if not plan.robot_name.lower().startswith("ur"):
        raise ExportError(
            f"URScript is for Universal Robots arms only; this plan is for {plan.robot_name!r}"
        )
    trajectory = plan.trajectory
    if abs(trajectory.rate_hz - UR_RATE_HZ) > 1e-9:
        trajectory = trajectory.resampled(UR_RATE_HZ)
    dt = 1.0 / UR_RATE_HZ
    events: dict[int, list[str]] = {}
    for event in trajectory.events:
        state = "True" if event.kind == "shear_close" else "False"
        sample = round(event.t / dt)
        events.setdefault(sample, []).append(
            f"  set_tool_digital_out({SHEAR_DIGITAL_OUTPUT}, {state})"
            f"  # {event.kind} {event.cut_id}"
        )
    lines = [
        "def prunebot_cut_plan():",
        *urscript_start_check(trajectory.q[0], tolerance_rad=start_tolerance_rad),
    ]
    for i, q in enumerate(trajectory.q):
        lines += events.get(i, [])
        lines.append(f"  servoj([{_joints(q)}], t={dt:.3f}, lookahead_time=0.1, gain=300)")
    lines += ["  stopj(2.0)", "end", "prunebot_cut_plan()", ""]
    return "\n".join(lines)


def write_urscript(plan: CutPlan, path: Path) -> None:
    """program.urscript."""
    write_text_atomic(path, urscript_program(plan))


def _joints(q: np.ndarray) -> str:
    return ", ".join(f"{v:.6f}" for v in q)


EXPORTERS: dict[str, tuple[str, Callable[[CutPlan, Path], None]]] = {
    "json": ("plan.json", write_plan_json),
    "csv": ("trajectory.csv", write_csv),
    "npz": ("trajectory.npz", write_npz),
    "ros2": ("trajectory_ros2.yaml", write_ros2_yaml),
    "urscript": ("program.urscript", write_urscript),
}
"""Export formats by name: (file name, writer)."""


def default_formats(robot_name: str) -> list[str]:
    """Every format that applies to the robot (URScript for UR arms only)."""
    return [f for f in EXPORTERS if f != "urscript" or robot_name.lower().startswith("ur")]


def write_exports(
    plan: CutPlan, out_dir: Path, formats: Iterable[str], *, inputs: Iterable[Path] = ()
) -> dict[str, Path]:
    """Write the named formats into `out_dir`; InputOverwriteError over one of the `inputs`.

    plan.json (`json`) is written last, with the SHA-256 of every other file written here.
    Nothing is written when a format is unknown, a path is an input or the plan holds a value
    plan.json cannot (OutputValueError naming the field).
    """
    protected = list(inputs)
    names = list(formats)
    check_output_folder(out_dir)
    for name in names:
        if name not in EXPORTERS:
            raise NotFoundError("export format", name, EXPORTERS)
        refuse_input_overwrite([out_dir / EXPORTERS[name][0]], protected)
    if "json" in names:
        refuse_non_finite(plan.to_dict(), path=out_dir / "plan.json")
    out_dir.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    for name in (n for n in names if n != "json"):
        file_name, writer = EXPORTERS[name]
        writer(plan, out_dir / file_name)
        written[name] = out_dir / file_name
    if "json" in names:
        digests = {path.name: file_sha256(path) for path in written.values()}
        write_plan_json(plan, out_dir / "plan.json", sha256=digests)
        written = {"json": out_dir / "plan.json", **written}
    return {name: written[name] for name in names}

"""The value checks a plan folder passes before anything uses it: nothing read is trusted.

`prunebot.formats.plan_folder.load_plan` runs them on what it read; each failure is a
`PlanFolderError` on one line naming the file and the field (`plan.json: cuts[2].t_shear_close
is nan; ...`). Comparisons are written so that NaN fails them (`not (x <= limit)`).

- the sample times `t`: shape (N,), N >= 2, finite, strictly increasing;
- `q`, `qd`, `qdd`: shape (N, nq), finite;
- `rate_hz`: a number in [`MIN_RATE_HZ`, `MAX_RATE_HZ`];
- poses (4x4): finite, last row (0, 0, 0, 1), the rotation orthonormal with determinant +1
  within `POSE_TOLERANCE`;
- times of cuts, segments and events: finite and within the trajectory (`time_slack`);
  segments and events in time order, a segment's start not after its end, cuts in execution
  order (each shear closing after the one before);
- cut ids unique.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from prunebot.errors import PlanFolderError

MIN_RATE_HZ = 1.0
"""The lowest sample rate accepted [Hz]."""

MAX_RATE_HZ = 10_000.0
"""The highest sample rate accepted [Hz]."""

POSE_TOLERANCE = 1e-6
"""Largest deviation of a pose's rotation from orthonormal (|R^T R - I|, |det R - 1|) and of
its last row from (0, 0, 0, 1)."""


def finite_number(value: Any, *, path: Path, field: str, unit: str = "") -> float:
    """`value` as a float; PlanFolderError unless it is a finite number (not a bool or text)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise PlanFolderError(f"{path}: {field} is {value!r}; expected a number{_in(unit)}")
    number = float(value)
    if not np.isfinite(number):
        raise PlanFolderError(f"{path}: {field} is {number}; expected a finite number{_in(unit)}")
    return number


def check_rate(value: Any, *, path: Path) -> float:
    """The sample rate [Hz]: a finite number in [MIN_RATE_HZ, MAX_RATE_HZ]."""
    rate = finite_number(value, path=path, field="rate_hz", unit="Hz")
    if not (MIN_RATE_HZ <= rate <= MAX_RATE_HZ):
        raise PlanFolderError(
            f"{path}: rate_hz is {rate:g}; expected a sample rate in "
            f"[{MIN_RATE_HZ:g}, {MAX_RATE_HZ:g}] Hz"
        )
    return rate


def check_samples(
    path: Path, joint_names: Sequence[str], t: np.ndarray, arrays: dict[str, np.ndarray]
) -> None:
    """Times (N,) finite and strictly increasing, N >= 2; each of `arrays` (N, nq) finite."""
    if t.ndim != 1 or len(t) < 2:
        raise PlanFolderError(f"{path}: t has shape {t.shape}; expected (N,) with N >= 2 samples")
    _check_finite(path, "t", t, joint_names)
    steps = np.diff(t)
    if not np.all(steps > 0.0):
        i = int(np.flatnonzero(~(steps > 0.0))[0])
        raise PlanFolderError(
            f"{path}: t is not strictly increasing (sample {i + 1} at {t[i + 1]:g} s after "
            f"{t[i]:g} s)"
        )
    expected = (len(t), len(joint_names))
    for name, values in arrays.items():
        if values.shape != expected:
            raise PlanFolderError(
                f"{path}: {name} has shape {values.shape}; expected {expected} "
                f"({len(t)} samples, {len(joint_names)} joints)"
            )
        _check_finite(path, name, values, joint_names)


def check_pose(rows: Any, *, path: Path, field: str) -> np.ndarray:
    """A 4x4 pose: finite, last row (0, 0, 0, 1), rotation orthonormal with det +1."""
    try:
        matrix = np.asarray(rows, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PlanFolderError(f"{path}: {field} is not a 4x4 matrix of numbers") from exc
    if matrix.shape != (4, 4):
        raise PlanFolderError(f"{path}: {field} has shape {matrix.shape}; expected 4x4")
    if not np.all(np.isfinite(matrix)):
        raise PlanFolderError(f"{path}: {field} holds NaN or infinity; expected a finite pose")
    last_row = np.max(np.abs(matrix[3] - [0.0, 0.0, 0.0, 1.0]))
    if not (last_row <= POSE_TOLERANCE):
        raise PlanFolderError(
            f"{path}: {field} has last row {matrix[3].tolist()}; expected 0 0 0 1"
        )
    rotation = matrix[:3, :3]
    with np.errstate(over="ignore", invalid="ignore"):  # entries near 1e308: inf, which fails
        deviation = max(
            float(np.max(np.abs(rotation.T @ rotation - np.eye(3)))),
            abs(float(np.linalg.det(rotation)) - 1.0),
        )
    if not (deviation <= POSE_TOLERANCE):
        raise PlanFolderError(
            f"{path}: {field} is not a rigid pose: its rotation is off orthonormal by "
            f"{deviation:.2g} (tolerance {POSE_TOLERANCE:g})"
        )
    return matrix


def time_slack(t: np.ndarray) -> float:
    """How far [s] a time may lie outside [t[0], t[-1]]: one sample period.

    The last sample falls within half a period of the motion's end.
    """
    return float(t[-1] - t[0]) / (len(t) - 1)


def check_time(value: Any, *, path: Path, field: str, t: np.ndarray) -> float:
    """A finite time [s] within the trajectory's span (give or take `time_slack`)."""
    time = finite_number(value, path=path, field=field, unit="s")
    slack = time_slack(t)
    if not (t[0] - slack <= time <= t[-1] + slack):
        raise PlanFolderError(
            f"{path}: {field} is {time:g} s, outside the trajectory's [{t[0]:g}, {t[-1]:g}] s"
        )
    return time


def check_order(times: Sequence[float], *, path: Path, field: str, strict: bool = False) -> None:
    """PlanFolderError unless `times` never decrease (`strict`: always increase)."""
    for i in range(1, len(times)):
        later = times[i] > times[i - 1] if strict else times[i] >= times[i - 1]
        if not later:
            raise PlanFolderError(
                f"{path}: {field}[{i}] at {times[i]:g} s comes before {field}[{i - 1}] at "
                f"{times[i - 1]:g} s; expected them in time order"
            )


def check_unique(ids: Sequence[str], *, path: Path, field: str) -> None:
    """PlanFolderError naming the first id of `ids` that appears twice."""
    seen: set[str] = set()
    for i, value in enumerate(ids):
        if value in seen:
            raise PlanFolderError(
                f"{path}: {field.format(i=i)} {value!r} appears more than once; cut ids are unique"
            )
        seen.add(value)


def _check_finite(path: Path, name: str, values: np.ndarray, joint_names: Sequence[str]) -> None:
    bad = ~np.isfinite(values)
    if not bad.any():
        return
    where = np.argwhere(bad)[0]
    joint = f", joint {joint_names[int(where[1])]}" if len(where) > 1 else ""
    raise PlanFolderError(
        f"{path}: {name} holds {values[tuple(where)]} (sample {int(where[0])}{joint}); "
        "expected finite values"
    )


def _in(unit: str) -> str:
    return f" [{unit}]" if unit else ""

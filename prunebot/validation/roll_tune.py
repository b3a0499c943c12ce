"""Tool roll alignment: sweep a roll offset over a plan, or fit it from measured blade angles.

The roll offset is the angle [rad] the real shear is turned about its TCP z axis (the approach
axis) against its model. `sweep_roll_offsets` replays a plan with the shear turned by each
offset and reports the roll errors and how many cuts still validate. `fit_roll_offset` fits the
offset from pairs of commanded and measured blade angles (measured = commanded + offset), robust
to wrap-around (angles differ modulo 360 deg, or 180 deg for a roll-symmetric shear) and to
outliers (median-based rejection, then a circular mean of the inliers).

Measured CSV (`--fit`): a header row with at least `commanded_deg` and `measured_deg` (blade
angle about the approach axis, degrees, any wrap within +-`MAX_BLADE_ANGLE_DEG`); an optional
`cut_id` column is carried along; other columns are ignored. Empty lines and lines starting with
`#` are skipped.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml

from prunebot.errors import AssetNotFoundError, InvalidInputError, MeasurementFileError
from prunebot.formats.json_files import write_json
from prunebot.geometry import rotation_z
from prunebot.robot.model import Robot
from prunebot.text_files import read_text
from prunebot.validation.validator import Validator

MAX_BLADE_ANGLE_DEG = 3600.0
"""Largest |angle| [deg] a measured CSV may hold (ten turns: any wrap, but never a huge number)."""


@dataclass(frozen=True)
class RollSweepRow:
    """One offset of a sweep.

    Attributes:
        offset_rad: the tool roll offset tried [rad].
        roll_errors_rad: per cut (plan order), the signed roll error (None: no reference cut).
        mean_abs_roll_error_rad: mean |roll error| over the cuts with a reference.
        max_abs_roll_error_rad: largest |roll error|.
        cuts_passed: cuts that validate at this offset.
        plan_passed: the whole plan validates.

    """

    offset_rad: float
    roll_errors_rad: tuple[float | None, ...]
    mean_abs_roll_error_rad: float
    max_abs_roll_error_rad: float
    cuts_passed: int
    plan_passed: bool


@dataclass(frozen=True)
class RollSweep:
    """A sweep: cut ids (plan order), rows in offset order and the chosen offset [rad]."""

    cut_ids: tuple[str, ...]
    rows: tuple[RollSweepRow, ...]

    @property
    def best(self) -> RollSweepRow:
        """Most cuts validating, then the smallest mean roll error, then the smallest |offset|."""
        return min(
            self.rows,
            key=lambda r: (-r.cuts_passed, round(r.mean_abs_roll_error_rad, 9), abs(r.offset_rad)),
        )


def offsets_deg(*, start_deg: float, stop_deg: float, step_deg: float) -> list[float]:
    """start, start + step, ... up to stop inclusive [deg]."""
    if step_deg <= 0 or stop_deg < start_deg:
        raise InvalidInputError(
            f"need --step > 0 and a range low <= high, got {start_deg} {stop_deg} step {step_deg}"
        )
    count = math.floor((stop_deg - start_deg) / step_deg + 1e-9) + 1
    return [start_deg + k * step_deg for k in range(count)]


def sweep_roll_offsets(
    validator: Validator,
    offsets_rad: Sequence[float],
    *,
    stride: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> RollSweep:
    """Validate the validator's plan with the shear turned by each offset."""
    rows = []
    for k, offset in enumerate(offsets_rad):
        report = validator.validate(tool_roll_offset_rad=float(offset), stride=stride)
        errors = tuple(c.roll_error_rad for c in report.cuts)
        known = np.abs([e for e in errors if e is not None])
        rows.append(
            RollSweepRow(
                offset_rad=float(offset),
                roll_errors_rad=errors,
                mean_abs_roll_error_rad=float(known.mean()) if len(known) else 0.0,
                max_abs_roll_error_rad=float(known.max()) if len(known) else 0.0,
                cuts_passed=report.cuts_passed,
                plan_passed=report.passed,
            )
        )
        if progress is not None:
            progress(k + 1, len(offsets_rad))
    validator.world.set_tool_roll_offset(offset_rad=validator.settings.tool_roll_offset_rad)
    cut_ids = tuple(c.id for c in validator.inputs.plan.cuts)
    return RollSweep(cut_ids, tuple(rows))


def save_sweep(sweep: RollSweep, path: Path) -> Path:
    """Write the sweep as JSON (roll_sweep.json): `cut_ids` and one object per row [rad]."""
    data = {"cut_ids": list(sweep.cut_ids), "rows": [asdict(r) for r in sweep.rows]}
    write_json(path, data, indent=2, end="\n")
    return path


def plot_sweep(sweep: RollSweep, path: Path) -> Path:
    """Mean and max |roll error| and the cuts validating, against the offset (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    offsets = [math.degrees(r.offset_rad) for r in sweep.rows]
    figure, axis = plt.subplots(figsize=(8, 4.5))
    axis.plot(
        offsets,
        [math.degrees(r.mean_abs_roll_error_rad) for r in sweep.rows],
        "o-",
        label="mean |roll error|",
    )
    axis.plot(
        offsets,
        [math.degrees(r.max_abs_roll_error_rad) for r in sweep.rows],
        "s--",
        label="max |roll error|",
    )
    axis.set_xlabel("tool roll offset [deg]")
    axis.set_ylabel("roll error [deg]")
    axis.grid(alpha=0.3)
    twin = axis.twinx()
    twin.bar(
        offsets,
        [r.cuts_passed for r in sweep.rows],
        width=0.6 * _step(offsets),
        alpha=0.25,
        color="green",
        label="cuts validating",
    )
    twin.set_ylabel(f"cuts validating (of {len(sweep.cut_ids)})")
    twin.set_ylim(0, max(1, len(sweep.cut_ids)) * 1.1)
    lines, labels = axis.get_legend_handles_labels()
    bars, bar_labels = twin.get_legend_handles_labels()
    axis.legend(lines + bars, labels + bar_labels, loc="upper center", fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path


def _step(values: list[float]) -> float:
    return float(np.min(np.diff(values))) if len(values) > 1 else 1.0


@dataclass(frozen=True)
class BladeAngleSample:
    """One measurement: commanded and measured blade angles [rad] and an optional cut id."""

    commanded_rad: float
    measured_rad: float
    cut_id: str | None = None


@dataclass(frozen=True)
class RollFit:
    """The fitted offset.

    Attributes:
        offset_rad: measured - commanded, wrapped to the symmetry period [rad].
        period_rad: pi for a roll-symmetric shear, else 2 pi.
        residuals_rad: per sample, the wrapped residual after the fit.
        inliers: per sample, kept by the outlier rejection.
        rms_residual_rad: RMS residual of the inliers.

    """

    offset_rad: float
    period_rad: float
    residuals_rad: tuple[float, ...]
    inliers: tuple[bool, ...]
    rms_residual_rad: float

    @property
    def n_inliers(self) -> int:
        """Samples kept."""
        return sum(self.inliers)


def read_blade_angles(path: Path) -> list[BladeAngleSample]:
    """Read a measured CSV (see the module docstring); MeasurementFileError names row and column."""
    if not path.is_file():
        raise AssetNotFoundError(f"measurement file {path} does not exist")
    text = read_text(path, what="measurement file", error=MeasurementFileError, kind="CSV")
    lines = [
        line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")
    ]
    try:
        return _samples(path, csv.DictReader(lines))
    except csv.Error as exc:  # a field over the csv module's limit, a stray NUL
        raise MeasurementFileError(f"{path}: not a readable CSV file ({exc})") from None


def _samples(path: Path, reader: csv.DictReader[str]) -> list[BladeAngleSample]:
    """The rows of a measured CSV as samples (see `read_blade_angles`)."""
    columns = [c.strip() for c in reader.fieldnames or []]
    reader.fieldnames = columns
    missing = [c for c in ("commanded_deg", "measured_deg") if c not in columns]
    if missing:
        raise MeasurementFileError(
            f"{path}: missing columns {missing}; the header has {columns}; expected "
            "commanded_deg, measured_deg and optionally cut_id"
        )
    samples = []
    for row_number, row in enumerate(reader, start=2):
        values = []
        for column in ("commanded_deg", "measured_deg"):
            try:
                value = float(row[column])
            except (TypeError, ValueError):
                raise MeasurementFileError(
                    f"{path}: row {row_number}, column {column}: not a number: {row[column]!r}"
                ) from None
            if not abs(value) <= MAX_BLADE_ANGLE_DEG:  # NaN fails too
                raise MeasurementFileError(
                    f"{path}: row {row_number}, column {column}: {value}; expected an angle "
                    f"within +-{MAX_BLADE_ANGLE_DEG:g} deg"
                )
            values.append(math.radians(value))
        cut_id = (row.get("cut_id") or "").strip() or None
        samples.append(BladeAngleSample(values[0], values[1], cut_id))
    if not samples:
        raise MeasurementFileError(f"{path}: no measurements")
    return samples


def _circular_mean(angles: np.ndarray, *, period_rad: float) -> float:
    k = 2.0 * math.pi / period_rad
    mean = math.atan2(float(np.mean(np.sin(k * angles))), float(np.mean(np.cos(k * angles))))
    return mean / k


def _wrap(angles: np.ndarray, *, period_rad: float) -> np.ndarray:
    wrapped: np.ndarray = (angles + period_rad / 2.0) % period_rad - period_rad / 2.0
    return wrapped


def fit_roll_offset(
    samples: Sequence[BladeAngleSample],
    *,
    symmetric: bool,
    min_threshold_rad: float = math.radians(1.0),
) -> RollFit:
    """The offset measured - commanded, robust to wrap-around, symmetry and outliers.

    A first circular mean of the wrapped differences is moved to their median, then refined
    twice: samples whose residual exceeds max(3 x 1.4826 x MAD, `min_threshold_rad`) are left
    out and the circular mean of the rest is taken.
    """
    if not samples:
        raise InvalidInputError("no blade-angle samples to fit")
    period = math.pi if symmetric else 2.0 * math.pi
    differences = np.array([s.measured_rad - s.commanded_rad for s in samples])
    keep = np.ones(len(differences), dtype=bool)
    offset = _circular_mean(differences, period_rad=period)
    for _ in range(2):
        residuals = _wrap(differences - offset, period_rad=period)
        offset += float(np.median(residuals[keep]))
        residuals = _wrap(differences - offset, period_rad=period)
        mad = float(np.median(np.abs(residuals[keep])))
        threshold = max(3.0 * 1.4826 * mad, min_threshold_rad)
        keep = np.abs(residuals) <= threshold
        if not keep.any():
            keep = np.ones(len(differences), dtype=bool)
        offset = _circular_mean(differences[keep], period_rad=period)
    residuals = _wrap(differences - offset, period_rad=period)
    offset = float(_wrap(np.array([offset]), period_rad=period)[0])
    return RollFit(
        offset_rad=offset,
        period_rad=period,
        residuals_rad=tuple(float(r) for r in residuals),
        inliers=tuple(bool(k) for k in keep),
        rms_residual_rad=float(np.sqrt(np.mean(residuals[keep] ** 2))),
    )


def corrected_mount(robot: Robot, *, offset_rad: float) -> tuple[list[float], list[float]]:
    """The robot description's tool mount (xyz [m], rpy [rad]) with the shear turned about TCP z."""
    T_flange_mount = robot.spec.tool.mount.se3().homogeneous
    T_mount_tcp = np.linalg.inv(T_flange_mount) @ robot.T_flange_tcp.homogeneous
    T = T_flange_mount @ T_mount_tcp @ rotation_z(offset_rad) @ np.linalg.inv(T_mount_tcp)
    rpy = pin.rpy.matrixToRpy(T[:3, :3])
    return [round(float(v), 6) for v in T[:3, 3]], [round(float(v), 6) for v in rpy]


def offset_yaml(robot: Robot, *, offset_rad: float, source: str) -> str:
    """YAML to add: the offset for config/validation.yaml and the corrected tool mount."""
    xyz, rpy = corrected_mount(robot, offset_rad=offset_rad)
    header = (
        f"# Tool roll offset of {robot.name} from {source}: the real shear is turned by\n"
        f"# {math.degrees(offset_rad):+.2f} deg about its TCP z (approach) axis against its "
        "model.\n"
        "# Validate with the offset: put `tool_roll_offset_rad` under `validation:` in a copy of\n"
        "# config/validation.yaml. Correct the planning model: replace `tool.mount` in a copy of\n"
        "# the robot description with the mount below.\n"
    )
    body = {
        "tool_roll_offset_rad": round(offset_rad, 6),
        "tool_roll_offset_deg": round(math.degrees(offset_rad), 4),
        "tool": {"mount": {"xyz": xyz, "rpy": rpy}},
    }
    return header + yaml.safe_dump(body, sort_keys=False, default_flow_style=None)

"""Unit checks of the geometry, limits, roll fit and controller pieces (no PyBullet world)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from prunebot.errors import InvalidInputError, MeasurementFileError
from prunebot.formats.plan_folder import PlanCut
from prunebot.geometry import rotation_z
from prunebot.robot.model import JointLimits
from prunebot.validation.controller import ControllerState, execute
from prunebot.validation.cut_checks import (
    blade_plane_crossing,
    match_cut,
    roll_error_rad,
    squareness_error_rad,
)
from prunebot.validation.limits import check_limits
from prunebot.validation.roll_tune import (
    BladeAngleSample,
    fit_roll_offset,
    offsets_deg,
    read_blade_angles,
)
from prunebot.validation.scene_input import ReferenceCut
from prunebot.validation.settings import LimitCheckSettings


def test_roll_error_about_the_approach_axis_and_its_symmetry() -> None:
    T = np.eye(4)
    tangent = (rotation_z(math.radians(30.0)) @ np.array([0.0, 1.0, 0.0, 0.0]))[:3]
    assert math.degrees(roll_error_rad(T, tangent, symmetric=True)) == pytest.approx(30.0)
    assert math.degrees(roll_error_rad(T, -tangent, symmetric=True)) == pytest.approx(30.0)
    assert math.degrees(roll_error_rad(T, -tangent, symmetric=False)) == pytest.approx(-150.0)
    leaning = np.array([0.0, 1.0, 1.0]) / math.sqrt(2.0)
    assert roll_error_rad(T, leaning, symmetric=True) == pytest.approx(0.0)
    assert math.degrees(squareness_error_rad(T, leaning)) == pytest.approx(45.0)


def test_blade_plane_crossing_interpolates_and_picks_the_nearest() -> None:
    points = np.array(
        [[0.004, -0.02, 0.01], [0.004, 0.02, 0.01], [0.5, 0.06, 0.0], [0.5, -0.1, 0.0]]
    )
    crossing = blade_plane_crossing(points)
    assert crossing is not None
    np.testing.assert_allclose(crossing, [0.004, 0.0, 0.01])
    assert blade_plane_crossing(np.array([[0.0, 0.01, 0.0], [0.0, 0.02, 0.0]])) is None


def test_cuts_match_by_cane_then_by_distance() -> None:
    T = np.eye(4)
    T[:3, 3] = [0.5, 0.0, 0.3]
    cut = PlanCut("a", "7", T, T, False, 1.0)
    near_other = ReferenceCut("3", np.array([0.5, 0.01, 0.3]), np.array([0.0, 1.0, 0.0]), 0.004)
    far_same = ReferenceCut("7", np.array([0.5, 0.03, 0.3]), np.array([0.0, 1.0, 0.0]), 0.004)
    assert match_cut(cut, [near_other, far_same], max_distance_m=0.05).by == "cane"
    assert match_cut(cut, [near_other], max_distance_m=0.05).by == "distance"
    assert match_cut(cut, [near_other], max_distance_m=0.005).reference is None
    by_distance = match_cut(cut, [near_other, far_same], max_distance_m=0.05, by_cane=False)
    assert by_distance.reference is near_other


def _limits() -> JointLimits:
    ones = np.ones(2)
    return JointLimits(-3 * ones, 3 * ones, 1.0 * ones, 2.0 * ones, 50.0 * ones)


def test_limits_are_checked_on_the_samples_and_on_finite_differences() -> None:
    t = np.arange(0, 2.0, 0.01)
    q = np.column_stack((0.5 * np.sin(t), 0.2 * t))
    qd = np.column_stack((0.5 * np.cos(t), 0.2 + 0 * t))
    qdd = np.column_stack((-0.5 * np.sin(t), 0 * t))
    kwargs = {
        "joint_names": ("a", "b"),
        "t": t,
        "limits": _limits(),
        "settings": LimitCheckSettings(),
    }
    assert check_limits(q=q, qd=qd, qdd=qdd, **kwargs).passed  # type: ignore[arg-type]
    fast = check_limits(q=3 * q, qd=qd, qdd=qdd, **kwargs)  # type: ignore[arg-type]
    assert not fast.passed and any("finite differences" in v for v in fast.violations)
    out = check_limits(q=q + 2.9, qd=qd, qdd=qdd, **kwargs)  # type: ignore[arg-type]
    assert any("position" in v for v in out.violations)


@pytest.mark.parametrize("array", ["q", "qd", "qdd"])
def test_a_nan_sample_is_a_limit_violation_never_a_pass(array: str) -> None:
    """A NaN compares false both ways: the checks are written so that false fails."""
    t = np.arange(0, 2.0, 0.01)
    samples = {
        "q": np.column_stack((0.5 * np.sin(t), 0.2 * t)),
        "qd": np.column_stack((0.5 * np.cos(t), 0.2 + 0 * t)),
        "qdd": np.column_stack((-0.5 * np.sin(t), 0 * t)),
    }
    samples[array] = np.full_like(samples[array], np.nan)
    check = check_limits(
        joint_names=("a", "b"), t=t, limits=_limits(), settings=LimitCheckSettings(), **samples
    )
    assert not check.passed
    assert any("nan" in v for v in check.violations)


@pytest.mark.parametrize("symmetric", [True, False])
def test_roll_fit_is_robust_to_wrap_symmetry_and_outliers(symmetric: bool) -> None:
    rng = np.random.default_rng(2)
    commanded = rng.uniform(-math.pi, math.pi, 30)
    offset = math.radians(20.0)
    measured = commanded + offset + rng.normal(0, math.radians(0.3), 30)
    measured += 2 * math.pi * rng.integers(-2, 3, 30)
    if symmetric:
        measured[::3] += math.pi  # the blade read from its other side
    measured[:3] = rng.uniform(-math.pi, math.pi, 3)  # outliers
    samples = [BladeAngleSample(c, m) for c, m in zip(commanded, measured, strict=True)]
    fit = fit_roll_offset(samples, symmetric=symmetric)
    assert math.degrees(fit.offset_rad) == pytest.approx(20.0, abs=0.3)
    assert fit.n_inliers >= 26 and math.degrees(fit.rms_residual_rad) < 1.0


def test_measured_csv_is_read_and_bad_rows_are_named(tmp_path: Path) -> None:
    good = tmp_path / "m.csv"
    good.write_text("# blade angles\ncut_id,commanded_deg,measured_deg\na,10,30\n\nb,170,-170\n")
    samples = read_blade_angles(good)
    assert [s.cut_id for s in samples] == ["a", "b"]
    assert math.degrees(samples[1].measured_rad) == pytest.approx(-170.0)
    bad = tmp_path / "bad.csv"
    bad.write_text("commanded_deg,measured_deg\n1,2\n3,x\n")
    with pytest.raises(MeasurementFileError, match="row 3, column measured_deg"):
        read_blade_angles(bad)
    (tmp_path / "cols.csv").write_text("commanded,measured\n1,2\n")
    with pytest.raises(MeasurementFileError, match="missing columns"):
        read_blade_angles(tmp_path / "cols.csv")


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("commanded_deg,measured_deg\n1," + "9" * 200_000 + "\n", "not a readable CSV file"),
        ("commanded_deg,measured_deg\n1,1e308\n", "1e+308; expected an angle within +-3600"),
        ("commanded_deg,measured_deg\nnan,1\n", "nan; expected an angle within"),
    ],
)
def test_a_measured_csv_beyond_the_csv_module_or_the_angle_range_is_refused(
    tmp_path: Path, text: str, fragment: str
) -> None:
    path = tmp_path / "m.csv"
    path.write_text(text)
    with pytest.raises(MeasurementFileError, match="m.csv: ") as info:
        read_blade_angles(path)
    assert fragment in str(info.value)


def test_offsets_cover_the_range_inclusive() -> None:
    assert offsets_deg(start_deg=-30, stop_deg=30, step_deg=5)[::6] == [-30, 0, 30]
    with pytest.raises(InvalidInputError):
        offsets_deg(start_deg=0, stop_deg=10, step_deg=0)


class _Recorder:
    """A fake controller that follows the setpoints exactly one period late."""

    name = "recorder"
    rate_hz = 100.0
    joint_names = ("a",)

    def __init__(self) -> None:
        self.q = np.zeros(1)
        self.stopped = False

    def _state(self, q_cmd: np.ndarray) -> ControllerState:
        return ControllerState(0.0, self.q.copy(), np.zeros(1), q_cmd, not self.stopped)

    def start(self, q_start: np.ndarray) -> ControllerState:
        self.q = q_start.copy()
        return self._state(q_start)

    def stream(self, q: np.ndarray, qd: np.ndarray) -> ControllerState:
        state = self._state(q)
        self.q = q.copy()
        return state

    def stop(self) -> ControllerState:
        self.stopped = True
        return self._state(self.q)

    def state(self) -> ControllerState:
        return self._state(self.q)


def test_execute_streams_every_sample_and_records_the_lag() -> None:
    t = np.arange(5) / 100.0
    q = np.arange(5.0).reshape(-1, 1)
    controller = _Recorder()
    record = execute(controller, t=t, q=q, qd=np.zeros_like(q))
    assert controller.stopped
    np.testing.assert_allclose(record.tracking_error[1:], 1.0)
    with pytest.raises(InvalidInputError, match="resample"):
        execute(_Recorder(), t=t * 2, q=q, qd=np.zeros_like(q))


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    offset_deg=st.floats(-80.0, 80.0),
    symmetric=st.booleans(),
)
def test_a_roll_offset_adds_to_the_roll_error(
    seed: int, offset_deg: float, symmetric: bool
) -> None:
    rng = np.random.default_rng(seed)
    R, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    R *= np.sign(np.linalg.det(R))
    T = np.eye(4)
    T[:3, :3] = R
    tangent = rng.normal(size=3)
    assume(abs(tangent @ R[:, 2]) < 0.9 * np.linalg.norm(tangent))
    period = math.pi if symmetric else 2 * math.pi
    before = roll_error_rad(T, tangent, symmetric=symmetric)
    after = roll_error_rad(T @ rotation_z(math.radians(offset_deg)), tangent, symmetric=symmetric)
    difference = (after - before + math.radians(offset_deg) + period / 2) % period - period / 2
    assert abs(difference) < 1e-9
    assert -period / 2 <= before < period / 2

"""Typed settings of the cut planner (config/planning.yaml). SI units: m, rad, s, Hz."""

from __future__ import annotations

import math
from typing import ClassVar

from pydantic import Field, field_validator

from prunebot.localisation.localise import LocalisationSettings
from prunebot.localisation.occupancy import OccupancySettings
from prunebot.localisation.perceived_vine import PerceivedVineSettings
from prunebot.localisation.view_fusion import ViewFusionSettings
from prunebot.planning.ik import IKSettings
from prunebot.planning.scan_views import ScanSettings
from prunebot.planning.timing import Limits
from prunebot.planning.unexplained_surface import UnexplainedSurfaceSettings
from prunebot.robot.model import JointLimits
from prunebot.settings import RateHz, Settings, SpacingM, StepDeg, StepRad, TimeBudgetS, Tolerance


class CandidateSettings(Settings):
    """How each cut is searched for and approached: the region search, stand-off, dwell, speed cap.

    The search (`prunebot.planning.region_search`) samples the cut position along the target's
    region, the approach azimuth about the local cane axis, the blade tilt and the roll flip;
    samples are tried in order of their cost (the three `*_cost_*` scales: a sample that far from
    the nominal point, from square or from the requested approach costs 1 each).
    """

    renamed_keys: ClassVar[dict[str, str]] = {
        "standoff": "standoff_m",
        "dwell": "dwell_s",
        "approach_speed": "approach_speed_m_s",
        "waypoint_spacing": "waypoint_spacing_m",
        "max_joint_step": "max_joint_step_rad",
        "ik_time_budget": "ik_time_budget_s",
        "approach_swing_deg": "azimuth_step_deg",
        "approach_cone_deg": "max_blade_tilt_deg",
        "search_time_budget_s": "max_samples_checked",
    }

    standoff_m: float = Field(default=0.12, gt=0, description="Pre-cut distance back along z [m].")
    dwell_s: float = Field(default=0.3, ge=0, description="Time the shear needs at the cut [s].")
    approach_speed_m_s: float = Field(
        default=0.25, gt=0, description="TCP speed cap near vine [m/s]."
    )
    waypoint_spacing_m: SpacingM = Field(default=0.01, description="Line waypoint step [m].")
    max_joint_step_rad: float = Field(
        default=0.2, gt=0, description="Largest joint change between line waypoints [rad]."
    )
    roll_flip: bool = Field(default=True, description="Try roll + pi on a symmetric shear.")
    region_spacing_m: SpacingM = Field(
        default=0.01, description="Cut positions along the region, this far apart [m]."
    )
    region_end_margin_m: float = Field(
        default=0.005,
        ge=0,
        description="Cut positions stay this far inside the interval's ends [m] (jaw width).",
    )
    azimuth_step_deg: StepDeg = Field(
        default=15.0,
        le=180,
        description="Approach azimuths about the cane axis, this far apart [deg].",
    )
    max_azimuth_deg: float = Field(
        default=180.0,
        ge=0,
        le=180,
        description="Largest azimuth from the requested approach (180: the full circle) [deg].",
    )
    tilt_step_deg: StepDeg = Field(
        default=9.0, description="Blade tilts from square, this far apart [deg]."
    )
    max_blade_tilt_deg: float = Field(
        default=18.0, ge=0, lt=60, description="Largest blade tilt from square to the cane [deg]."
    )
    position_cost_m: float = Field(
        default=0.01, gt=0, description="Distance from the nominal point that costs 1 [m]."
    )
    tilt_cost_deg: float = Field(default=10.0, gt=0, description="Blade tilt that costs 1 [deg].")
    azimuth_cost_deg: float = Field(
        default=90.0, gt=0, description="Azimuth from the requested approach that costs 1 [deg]."
    )
    branches: int = Field(default=2, ge=1, description="IK branches per sample.")
    max_candidates: int = Field(default=4, ge=1, description="Candidates kept per cut.")
    max_ik_poses: int = Field(
        default=32, ge=1, description="Samples the shear fits at that IK is run on, per cut."
    )
    ik_time_budget_s: TimeBudgetS = Field(default=0.01, description="Per sample's IK [s].")
    max_samples_checked: int = Field(
        default=4000,
        ge=1,
        le=1_000_000,
        description="Samples given a verdict per cut before its search stops (a count, so the "
        "search does the same work on every machine).",
    )
    random_seed: int = 0


class CollisionSettings(Settings):
    """The collision checker and the exception zone at the cut."""

    renamed_keys: ClassVar[dict[str, str]] = {
        "margin": "margin_m",
        "exception_radius": "exception_radius_m",
        "capsule_piece_length": "capsule_piece_length_m",
        "mesh_chunk_size": "mesh_chunk_size_m",
    }

    margin_m: float = Field(
        default=0.005, ge=0, le=1, description="Clearance counted as contact [m]."
    )
    exception_radius_m: float = Field(
        default=0.04,
        gt=0,
        le=1,
        description="Jaws may touch the target cane this close to the cut [m].",
    )
    jaw_geometries: tuple[str, ...] = ("shear_blade", "shear_anvil")
    throat_opening_m: float = Field(
        default=0.030,
        gt=0,
        le=0.5,
        description="Width of the open jaws across the closing direction [m] (the cut's throat).",
    )
    throat_thickness_m: float = Field(
        default=0.004,
        gt=0,
        le=0.5,
        description="Thickness of the throat along the cane [m], about the blade plane.",
    )
    throat_depth_m: tuple[float, float] = Field(
        default=(-0.015, 0.025),
        description="The throat along the approach axis, from-to in the TCP frame [m].",
    )

    @field_validator("throat_depth_m")
    @classmethod
    def _ordered_depth(cls, value: tuple[float, float]) -> tuple[float, float]:
        if not value[0] < value[1] <= value[0] + 0.5:
            raise ValueError(f"must be [from, to] with from < to, at most 0.5 m apart; got {value}")
        return value

    self_collision: bool = True
    convex_hulls: bool = Field(default=True, description="Check robot meshes as convex hulls.")
    capsule_piece_length_m: SpacingM = Field(
        default=0.02, description="Capsules are split into pieces this long [m] (>= 0.1 mm)."
    )
    mesh_chunk_size_m: SpacingM = Field(
        default=0.1, description="Meshes are split into chunks this size [m] (>= 0.1 mm)."
    )
    floor_z_m: float | None = Field(
        default=None,
        description=(
            "Height of the floor in the base frame [m], kept clear like the vine (None: a scene "
            "folder's ground when planning from one, else no floor)."
        ),
    )


class TransitSettings(Settings):
    """Joint-space transits between cuts."""

    renamed_keys: ClassVar[dict[str, str]] = {
        "rrt_time_budget": "rrt_max_checks",
        "rrt_time_budget_s": "rrt_max_checks",
        "simplify_time": "simplify_max_checks",
        "simplify_time_s": "simplify_max_checks",
        "rrt_range": "rrt_range_rad",
        "retract_distance": "retract_distance_m",
        "spline_waypoint_step": "spline_waypoint_step_rad",
    }

    check_step_deg: StepDeg = Field(
        default=1.0,
        le=90,
        description="Collision check every this much of the largest joint [deg] (0.01-90).",
    )
    rrt_max_checks: int = Field(
        default=3000,
        ge=1,
        le=10_000_000,
        description="Validity checks one RRTConnect run may spend (a count, not seconds).",
    )
    simplify_max_checks: int = Field(
        default=400,
        ge=0,
        le=10_000_000,
        description="Validity checks the simplification of an RRT path may spend.",
    )
    rrt_range_rad: float = Field(
        default=0.0, ge=0, le=2 * math.pi, description="RRT step [rad]; 0 = OMPL's default."
    )
    retract_distance_m: float = Field(
        default=0.15, ge=0, le=2, description="Back-off along -z tried before RRTConnect [m]."
    )
    rrt_attempts: int = Field(
        default=2,
        ge=1,
        description="RRTConnect runs before a transit fails (not found / collides).",
    )
    random_seed: int = Field(
        default=1, ge=1, description="Seed each RRTConnect run's own seed is made from."
    )
    spline_waypoint_step_rad: StepRad = Field(
        default=0.05,
        description="RRT polyline resampled every this many rad before timing (>= 0.01 deg).",
    )


class TimingSettings(Settings):
    """Time parameterisation and the controller rate."""

    controller_rate_hz: dict[str, RateHz] = Field(
        default_factory=lambda: {"ur5_shear": 125.0, "panda_shear": 1000.0},
        description="Sample rate per robot name [Hz] (1-10000).",
    )
    default_rate_hz: RateHz = Field(default=125.0, description="Sample rate of others [Hz].")
    velocity_scale: float = Field(default=1.0, gt=0, le=1, description="Fraction of limits.")
    acceleration_scale: float = Field(default=1.0, gt=0, le=1)
    jerk_scale: float = Field(default=1.0, gt=0, le=1)
    path_limit_margin: float = Field(
        default=0.95, gt=0, le=1, description="toppra segments use this fraction of the limits."
    )
    toppra_gridpoints: int = Field(default=100, ge=10, le=100_000)

    def rate_for(self, robot_name: str) -> float:
        """The controller sample rate [Hz] for `robot_name`."""
        return self.controller_rate_hz.get(robot_name, self.default_rate_hz)

    def limits(self, robot_limits: JointLimits) -> Limits:
        """The robot's joint limits times the velocity, acceleration and jerk scales."""
        return Limits.of(
            robot_limits,
            velocity=self.velocity_scale,
            acceleration=self.acceleration_scale,
            jerk=self.jerk_scale,
        )


class GateSettings(Settings):
    """The safety gate's tolerances (see `safety_gate`)."""

    renamed_keys: ClassVar[dict[str, str]] = {
        "position_tolerance": "position_tolerance_rad",
    }

    position_tolerance_rad: Tolerance = Field(default=1e-6, description="Beyond limits [rad].")
    relative_tolerance: Tolerance = Field(
        default=1e-6, description="Relative slack on velocity and acceleration limits."
    )
    jerk_tolerance: Tolerance = Field(
        default=0.02, description="Relative slack on the finite-difference jerk."
    )
    continuity_tolerance: Tolerance = Field(default=1e-6, description="Joint jump [rad, rad/s].")
    max_replans: int = Field(
        default=5, ge=0, description="Cuts dropped (every candidate failed) before the plan fails."
    )


class OrderingSettings(Settings):
    """How the cuts are ordered."""

    renamed_keys: ClassVar[dict[str, str]] = {
        "local_search_time": "local_search_time_s",
    }

    policy: str = Field(default="optimal", description="optimal, bottom-up, top-down, ...")
    exact_max_cuts: int = Field(default=8, ge=1, le=12, description="Held-Karp up to this many.")
    local_search_time_s: TimeBudgetS = Field(default=0.05, description="2-opt/or-opt budget [s].")


class PlanningSettings(Settings):
    """Every setting of `plan_cuts` (config/planning.yaml, section `planning`)."""

    settings_file = "planning.yaml"
    settings_section = "planning"

    return_home: bool = Field(default=True, description="End the plan at the start pose.")
    candidates: CandidateSettings = CandidateSettings()
    collision: CollisionSettings = CollisionSettings()
    transit: TransitSettings = TransitSettings()
    timing: TimingSettings = TimingSettings()
    gate: GateSettings = GateSettings()
    ordering: OrderingSettings = OrderingSettings()
    ik: IKSettings = IKSettings()
    localisation: LocalisationSettings = LocalisationSettings()
    perceived_vine: PerceivedVineSettings = PerceivedVineSettings()
    occupancy: OccupancySettings = OccupancySettings()
    unexplained_surface: UnexplainedSurfaceSettings = UnexplainedSurfaceSettings()
    view_fusion: ViewFusionSettings = ViewFusionSettings()
    scan: ScanSettings = ScanSettings()

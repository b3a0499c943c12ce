"""Validator settings (config/validation.yaml) as typed, frozen objects. SI units throughout."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from prunebot.settings import Settings

SegmentKindName = Literal["transit", "approach", "cut", "retreat"]


class CutCheckSettings(Settings):
    """The throat, the cut regions and the tolerances of the judgement at the shear-close event."""

    match_distance_m: float = Field(default=0.05, gt=0)
    match_by: Literal["cane", "distance"] = "cane"
    squareness_tolerance_rad: float = Field(default=0.349, gt=0, le=1.5708)
    jaw_opening_m: float = Field(default=0.030, gt=0)
    jaw_depth_m: tuple[float, float] = (-0.015, 0.025)
    jaw_rays: int = Field(default=21, ge=1)
    bud_clearance_m: float = Field(default=0.01, ge=0)
    upper_clearance_m: float = Field(default=0.005, ge=0)
    point_target_half_length_m: float = Field(default=0.01, ge=0)

    @model_validator(mode="after")
    def _check_depth(self) -> CutCheckSettings:
        if not self.jaw_depth_m[0] < self.jaw_depth_m[1]:
            raise ValueError(f"jaw_depth_m must be [low, high] with low < high: {self.jaw_depth_m}")
        return self


MAX_QUERY_DISTANCE_M = 0.25
"""Largest clearance query distance [m]: beyond it every sample finds most of the vine (minutes)."""


class ClearanceSettings(Settings):
    """What counts as a contact during the replay."""

    min_clearance_m: float = Field(default=0.002, ge=0)
    query_distance_m: float = Field(default=0.05, gt=0, le=MAX_QUERY_DISTANCE_M)
    contact_zone_radius_m: float = Field(default=0.04, gt=0)
    contact_kinds: tuple[SegmentKindName, ...] = ("approach", "cut", "retreat")
    include_ground: bool = True

    @model_validator(mode="after")
    def _check_query(self) -> ClearanceSettings:
        if self.query_distance_m <= self.min_clearance_m:
            raise ValueError("query_distance_m must exceed min_clearance_m")
        return self


class LimitCheckSettings(Settings):
    """Tolerances of the joint-limit checks."""

    position_tolerance_rad: float = Field(default=1e-6, ge=0)
    relative_tolerance: float = Field(default=1e-3, ge=0)
    finite_difference_tolerance: float = Field(default=0.05, ge=0)


class DynamicSettings(Settings):
    """Dynamic execution in PyBullet (position-controlled joints)."""

    substeps: int = Field(default=4, ge=1)
    max_tracking_error_rad: float = Field(default=0.02, gt=0)


class ValidationSettings(Settings):
    """Every validator setting (config/validation.yaml, section `validation`)."""

    settings_file = "validation.yaml"
    settings_section = "validation"

    cut: CutCheckSettings = CutCheckSettings()
    clearance: ClearanceSettings = ClearanceSettings()
    limits: LimitCheckSettings = LimitCheckSettings()
    dynamic: DynamicSettings = DynamicSettings()
    tool_roll_offset_rad: float = 0.0

    def with_roll_offset(self, *, offset_rad: float) -> ValidationSettings:
        """The same settings with another tool roll offset [rad]."""
        return self.model_copy(update={"tool_roll_offset_rad": float(offset_rad)})

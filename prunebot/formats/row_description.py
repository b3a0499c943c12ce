"""The row description: a block's trellis as a grower measures it once (YAML, config/row.yaml).

Wires (2.5 mm) are nearly invisible to a depth camera, and posts and trunks are fixed
infrastructure that often stands outside the camera's view, so the planner takes them from this
description rather than from perception
(`prunebot.planning.trellis_obstacles`). The shipped config/row.yaml describes the simulator's
default trellis (`prunebot.sim.vine_settings.TrellisSettings`).

Row frame: origin on the ground on the row line, y along the row, z up, x across the row (the
lateral offset); a scene folder gives it in the robot base frame (`T_base_row`), a real capture
gives it in a row pose file (`RowPose`).

File format, `version: 1`, every length in metres:
- `row`: `start_m`, `end_m`: the row's extent along its line (row frame y), start < end, each
  within `MAX_ROW_COORDINATE_M`;
- `wires` (list, default none): `name` (unique), `height_m` (above the ground, > 0),
  `lateral_m` (row frame x), `diameter_m` (> 0, at most `MAX_WIRE_DIAMETER_M`); each runs the
  whole row;
- `posts` (optional): `spacing_m` (>= `MIN_POST_SPACING_M`), `first_m` (the first post's
  position along the row, inside the extent), `width_m` (side of the square cross-section),
  `height_m` (above the ground), `lateral_m` (default 0); posts stand at first_m + k spacing_m
  up to `row.end_m`;
- `trunks` (list, default none): the vines' trunks as surveyed once (they stand for decades,
  like the posts), each a vertical cylinder from the ground that holds the trunk, its lean
  included: `along_m` (row frame y, inside the extent), `lateral_m` (default 0), `diameter_m`
  (> 0, at most `MAX_TRUNK_DIAMETER_M`) and `height_m` (its top above the ground: where the
  trunk turns into the cordon arms, below the spurs). The cordon arms and the canes are
  perceived, not described.
Unknown keys, numbers that are not finite and values out of range are errors naming the key
(`prunebot.settings`): `load_row_description` raises `ConfigError` in one line.

Row pose file (`RowPose`, `version: 1`): `T_base_row` with `xyz` [m] and `rpy` [rad], as
`scene.T_base_row` in config/sim.yaml.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from prunebot.geometry import Pose
from prunebot.settings import MAX_SCENE_EXTENT_M, Settings, load_settings

MAX_ROW_COORDINATE_M = 5000.0
"""Largest distance of a row end from the row frame's origin along the row [m]."""

MAX_WIRE_DIAMETER_M = 0.05
"""Largest wire diameter [m] (trellis wire is 2-4 mm; a rope or cable stays well below)."""

MAX_TRUNK_DIAMETER_M = 0.5
"""Largest trunk cylinder diameter [m] (an old vine's trunk is 5-15 cm thick)."""

MIN_POST_SPACING_M = 0.1
"""Smallest post spacing [m] (`prunebot.sim.vine_settings.MIN_LAYOUT_SPACING_M`)."""

HeightM = Annotated[float, Field(gt=0.0, le=MAX_SCENE_EXTENT_M)]
LateralM = Annotated[float, Field(ge=-MAX_SCENE_EXTENT_M, le=MAX_SCENE_EXTENT_M)]
RowCoordinateM = Annotated[float, Field(ge=-MAX_ROW_COORDINATE_M, le=MAX_ROW_COORDINATE_M)]


class RowExtent(Settings):
    """The row's extent along its line [m] (row frame y)."""

    start_m: RowCoordinateM
    end_m: RowCoordinateM

    @model_validator(mode="after")
    def _ordered(self) -> RowExtent:
        if self.start_m >= self.end_m:
            raise ValueError(f"start_m ({self.start_m}) must be less than end_m ({self.end_m})")
        return self


class WireLine(Settings):
    """One wire along the whole row: height above the ground, lateral offset, diameter [m]."""

    name: Annotated[str, Field(min_length=1, max_length=64)]
    height_m: HeightM
    lateral_m: LateralM = 0.0
    diameter_m: Annotated[float, Field(gt=0.0, le=MAX_WIRE_DIAMETER_M)]


class PostRow(Settings):
    """Posts every `spacing_m` from `first_m` along the row; square `width_m`, `height_m` [m]."""

    spacing_m: Annotated[float, Field(ge=MIN_POST_SPACING_M, le=MAX_ROW_COORDINATE_M)]
    first_m: RowCoordinateM
    width_m: Annotated[float, Field(gt=0.0, le=MAX_SCENE_EXTENT_M)]
    height_m: HeightM
    lateral_m: LateralM = 0.0


class Trunk(Settings):
    """One vine's trunk: a vertical cylinder from the ground to `height_m` [m], row frame."""

    along_m: RowCoordinateM
    lateral_m: LateralM = 0.0
    diameter_m: Annotated[float, Field(gt=0.0, le=MAX_TRUNK_DIAMETER_M)]
    height_m: HeightM


class RowDescription(Settings):
    """A row's trellis in the row frame (see the module docstring for the file format)."""

    settings_file = "row.yaml"

    version: Literal[1] = 1
    row: RowExtent
    wires: tuple[WireLine, ...] = ()
    posts: PostRow | None = None
    trunks: tuple[Trunk, ...] = ()

    @model_validator(mode="after")
    def _check(self) -> RowDescription:
        names = [w.name for w in self.wires]
        repeated = sorted({n for n in names if names.count(n) > 1})
        if repeated:
            raise ValueError(f"wire name {repeated[0]!r} is given more than once")
        if self.posts is not None and not (
            self.row.start_m <= self.posts.first_m <= self.row.end_m
        ):
            raise ValueError(
                f"posts.first_m ({self.posts.first_m}) must lie within the row, "
                f"[{self.row.start_m}, {self.row.end_m}]"
            )
        for k, trunk in enumerate(self.trunks):
            if not self.row.start_m <= trunk.along_m <= self.row.end_m:
                raise ValueError(
                    f"trunks[{k}].along_m ({trunk.along_m}) must lie within the row, "
                    f"[{self.row.start_m}, {self.row.end_m}]"
                )
        return self

    def post_indices(self, low_m: float, high_m: float) -> range:
        """The indices k of the posts (at first_m + k spacing_m) within [low_m, high_m] [m]."""
        if self.posts is None:
            return range(0)
        low, high = max(low_m, self.posts.first_m), min(high_m, self.row.end_m)
        if low > high:
            return range(0)
        first, spacing = self.posts.first_m, self.posts.spacing_m
        k_low = math.ceil((low - first) / spacing - 1e-9)
        k_high = math.floor((high - first) / spacing + 1e-9)
        return range(max(k_low, 0), k_high + 1)

    def post_position_m(self, k: int) -> float:
        """The k-th post's position along the row [m] (row frame y)."""
        if self.posts is None:
            raise ValueError("the row has no posts")
        return self.posts.first_m + k * self.posts.spacing_m


class RowPose(Settings):
    """A row pose file: the row frame in the robot base frame."""

    version: Literal[1] = 1
    T_base_row: Pose


def load_row_description(path: Path | None = None) -> RowDescription:
    """A row description file (the shipped config/row.yaml when None); ConfigError if bad."""
    return load_settings(RowDescription, path)


def load_row_pose(path: Path) -> np.ndarray:
    """The row frame in the base frame, shape (4, 4), from a row pose file; ConfigError if bad."""
    return load_settings(RowPose, path).T_base_row.matrix()

"""`CutTarget`: one cut to make, as the localisation stage hands it to the planner.

A target holds the cut pose in the robot base frame (TCP convention of `prunebot.cut_frame`: z =
approach into the vine, y = cane axis, x = blade closing), the cane it cuts, that cane's ancestry
in the plant graph (used to skip cuts whose wood an earlier, lower cut removes), the cane radius
and the image pixel when known.

File format (targets.json): a JSON list of objects (or an object with a `targets` list). Each has
`id`, `cane_id`, and either `T_base_cut` (a 4x4 row-major matrix) or `position` + `approach` +
`cane_tangent` (3-vectors, turned into a pose by `cut_pose`). Optional: `ancestor_ids` (cane ids
from the parent cane to the root, nearest first), `position_on_cane` [m] (arc length of the cut
from the cane base), `branch_positions` (ancestor cane id -> arc length [m] along that cane where
this target's lineage branches off), `cane_radius` [m], `pixel` [x, y] and `region` (the stretch of
cane the cut may go through: `prunebot.formats.cut_region`; without it the region has zero length,
at the pose). Every number must be finite (NaN and infinity are errors naming the field), and every
point of a target (its cut point, its region's centre line) must lie within `max_extent_m` of the
base frame's origin on each axis (default `MAX_SCENE_EXTENT_M`, 20 m).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from pydantic import BaseModel, ConfigDict, ValidationError

from prunebot.cut_frame import cut_pose
from prunebot.errors import InvalidInputError, TargetFileError
from prunebot.formats.cut_region import CutRegion, region_from_record
from prunebot.formats.json_files import read_json, write_json
from prunebot.settings import MAX_SCENE_EXTENT_M, describe_validation_error

DEFAULT_CANE_RADIUS = 0.004
"""Cane radius [m] when the localisation does not measure it (8 mm canes, typical near the base)."""


@dataclass(frozen=True)
class CutTarget:
    """A cut to make.

    Attributes:
        id: unique name of the cut.
        T_base_cut: cut pose of the TCP in the base frame (SE3).
        cane_id: the cane the cut goes through.
        ancestor_ids: cane ids from the parent cane to the root, nearest first.
        position_on_cane: arc length [m] of the cut from the cane base, when known.
        branch_positions: for an ancestor cane id, the arc length [m] along it where this cane's
            lineage branches off, when known.
        cane_radius: cane radius at the cut [m].
        pixel: (x, y) image pixel of the pruning point, when known.
        cane_tangent_base: the measured cane direction at the cut, shape (3,), when known (the
            pose's y axis is its part normal to the approach).
        region: where along the cane the cut is valid (its nominal point is the pose's origin),
            when known; see `cut_region`.

    """

    id: str
    T_base_cut: pin.SE3
    cane_id: str
    ancestor_ids: tuple[str, ...] = ()
    position_on_cane: float | None = None
    branch_positions: dict[str, float] = field(default_factory=dict)
    cane_radius: float = DEFAULT_CANE_RADIUS
    pixel: tuple[float, float] | None = None
    cane_tangent_base: np.ndarray | None = None
    region: CutRegion | None = None

    @property
    def cut_region(self) -> CutRegion:
        """The region the cut may go through: `region`, else zero length at the cut point."""
        if self.region is not None:
            return self.region
        return CutRegion.at_point(self.p_base_cut, radius_m=self.cane_radius)

    @property
    def p_base_cut(self) -> np.ndarray:
        """The cut point in the base frame [m], shape (3,)."""
        return np.array(self.T_base_cut.translation)

    @property
    def approach_base(self) -> np.ndarray:
        """The approach direction (TCP +z) in the base frame, unit, shape (3,)."""
        return np.array(self.T_base_cut.rotation[:, 2])

    @property
    def cane_axis_base(self) -> np.ndarray:
        """The cane direction at the cut, unit, shape (3,): measured, else the pose's y axis."""
        if self.cane_tangent_base is None:
            return np.array(self.T_base_cut.rotation[:, 1])
        tangent = np.asarray(self.cane_tangent_base, dtype=float)
        return np.asarray(tangent / float(np.linalg.norm(tangent)))

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready record in the targets.json format."""
        return {
            "id": self.id,
            "cane_id": self.cane_id,
            "T_base_cut": [[float(v) for v in row] for row in self.T_base_cut.homogeneous],
            "ancestor_ids": list(self.ancestor_ids),
            "position_on_cane": self.position_on_cane,
            "branch_positions": dict(self.branch_positions),
            "cane_radius": self.cane_radius,
            "pixel": list(self.pixel) if self.pixel is not None else None,
            "cane_tangent": (
                [float(v) for v in self.cane_tangent_base]
                if self.cane_tangent_base is not None
                else None
            ),
            "region": self.region.to_dict() if self.region is not None else None,
        }


class _TargetRecord(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    id: str
    cane_id: str
    T_base_cut: list[list[float]] | None = None
    position: list[float] | None = None
    approach: list[float] | None = None
    cane_tangent: list[float] | None = None
    ancestor_ids: list[str] = []
    position_on_cane: float | None = None
    branch_positions: dict[str, float] = {}
    cane_radius: float = DEFAULT_CANE_RADIUS
    pixel: list[float] | None = None
    region: dict[str, Any] | None = None


def targets_from_data(
    data: Any, *, source: str = "targets", max_extent_m: float = MAX_SCENE_EXTENT_M
) -> list[CutTarget]:
    """Cut targets from parsed JSON (a list of records or an object with `targets`).

    Every point of a target must lie within `max_extent_m` [m] of the base origin on each axis.
    """
    if isinstance(data, dict) and "targets" in data:
        data = data["targets"]
    if not isinstance(data, list):
        raise TargetFileError(
            f"{source}: expected a list of cut targets, got {type(data).__name__}"
        )
    targets = [_target_from_record(item, where=f"{source}[{i}]") for i, item in enumerate(data)]
    for i, target in enumerate(targets):
        check_target_extent(target, max_extent_m=max_extent_m, where=f"{source}[{i}]")
    check_unique_ids(targets, source=source)
    return targets


def load_targets(path: Path, *, max_extent_m: float = MAX_SCENE_EXTENT_M) -> list[CutTarget]:
    """Read a targets.json file; TargetFileError names the entry and field that is wrong."""
    data = read_json(path, what="cut targets file", error=TargetFileError)
    return targets_from_data(data, source=str(path), max_extent_m=max_extent_m)


def check_target_extent(target: CutTarget, *, max_extent_m: float, where: str) -> None:
    """TargetFileError when a point of `target` lies over `max_extent_m` [m] from the base."""
    parts = {"the cut point": target.p_base_cut.reshape(1, 3)}
    if target.region is not None:
        parts["region.centre_line"] = target.region.centre_line_base
    for name, points in parts.items():
        reach_m = float(np.abs(points).max())
        if reach_m > max_extent_m:
            raise TargetFileError(
                f"{where} (id {target.id!r}): {name} lies {reach_m:g} m from the base frame's "
                f"origin, over the limit of {max_extent_m:g} m"
            )


def save_targets(targets: Sequence[CutTarget], path: Path) -> None:
    """Write targets as a targets.json list."""
    write_json(path, [t.to_dict() for t in targets], indent=2)


def check_unique_ids(targets: Sequence[CutTarget], *, source: str = "targets") -> None:
    """TargetFileError when two targets share an id."""
    seen: set[str] = set()
    for target in targets:
        if target.id in seen:
            raise TargetFileError(f"{source}: cut target id {target.id!r} appears twice")
        seen.add(target.id)


def _target_from_record(item: Any, *, where: str) -> CutTarget:
    if not isinstance(item, dict):
        raise TargetFileError(f"{where}: expected an object, got {type(item).__name__}")
    try:
        record = _TargetRecord.model_validate(item)
    except ValidationError as exc:
        raise TargetFileError(f"{where}: {describe_validation_error(exc, _TargetRecord)}") from exc
    where = f"{where} (id {record.id!r})"
    if not math.isfinite(record.cane_radius) or record.cane_radius <= 0.0:
        raise TargetFileError(f"{where}: cane_radius must be positive, got {record.cane_radius}")
    pixel = None
    if record.pixel is not None:
        if len(record.pixel) != 2:
            raise TargetFileError(f"{where}: pixel must be [x, y], got {record.pixel}")
        pixel = (float(record.pixel[0]), float(record.pixel[1]))
    return CutTarget(
        id=record.id,
        T_base_cut=_pose(record, where=where),
        cane_id=record.cane_id,
        ancestor_ids=tuple(record.ancestor_ids),
        position_on_cane=record.position_on_cane,
        branch_positions=dict(record.branch_positions),
        cane_radius=record.cane_radius,
        pixel=pixel,
        cane_tangent_base=_tangent(record, where=where),
        region=(None if record.region is None else region_from_record(record.region, where=where)),
    )


def _tangent(record: _TargetRecord, *, where: str) -> np.ndarray | None:
    if record.cane_tangent is None:
        return None
    tangent = np.asarray(record.cane_tangent, dtype=float)
    if tangent.shape != (3,) or not np.all(np.isfinite(tangent)) or not np.any(tangent):
        raise TargetFileError(f"{where}: cane_tangent must be 3 finite numbers, not all zero")
    return tangent


def _pose(record: _TargetRecord, *, where: str) -> pin.SE3:
    vectors = (record.position, record.approach, record.cane_tangent)
    if record.T_base_cut is not None:
        if record.position is not None or record.approach is not None:
            raise TargetFileError(
                f"{where}: give either T_base_cut (and optionally cane_tangent) or "
                "position/approach/cane_tangent, not both"
            )
        return pose_from_matrix(record.T_base_cut, where=where)
    if any(v is None for v in vectors):
        raise TargetFileError(
            f"{where}: missing pose: give T_base_cut (4x4) or position, approach and cane_tangent"
        )
    try:
        return cut_pose(np.array(vectors[0]), np.array(vectors[1]), np.array(vectors[2]))
    except InvalidInputError as exc:
        raise TargetFileError(f"{where}: {exc}") from exc


def pose_from_matrix(rows: Sequence[Sequence[float]], *, where: str) -> pin.SE3:
    """A 4x4 row-major homogeneous matrix as SE3; TargetFileError if it is not a rigid pose."""
    try:
        matrix = np.asarray(rows, dtype=float)
    except ValueError:  # rows of different lengths
        matrix = np.empty((0, 0))
    if matrix.shape != (4, 4) or not np.all(np.isfinite(matrix)):
        raise TargetFileError(f"{where}: T_base_cut must be a finite 4x4 matrix")
    rotation = matrix[:3, :3]
    if (
        np.abs(rotation).max() > 1.0 + 1e-6  # not a rotation (and no overflow below)
        or not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6)
        or np.linalg.det(rotation) < 0
        or not np.allclose(matrix[3], [0.0, 0.0, 0.0, 1.0])
    ):
        raise TargetFileError(
            f"{where}: T_base_cut is not a rigid transform (rotation + [0 0 0 1])"
        )
    return pin.SE3(rotation, matrix[:3, 3])

"""Occupancy with unknown space: what one or more depth images leave unseen inside the vine.

One view sees part of the vine: a cane that leaves the image, or hides behind a nearer cane, is
not among the reconstructed canes. This module keeps a voxel map of a bounded volume around the
vine, the envelope, in which every voxel is in one of three states:

- FREE: every ray of the view through the voxel ends beyond it (the camera saw through it);
- OCCUPIED: a measured surface point lies in it;
- UNKNOWN: neither; inside the envelope, unknown space is treated like occupied space (MoveIt's
  safe use of octomap's unknown cells), so the planner keeps out of what no camera has seen.

Outside the envelope nothing is recorded (`OccupancyMap.state_at` answers FREE there): the
robot's side of the row, the sky and the rows behind are left to the other obstacles.

The envelope is a box in its own frame, voxels axis-aligned in it:
- with a row frame (a scene folder's `T_base_row`: x across the row, y along it, z up from the
  ground) it is the row frame: |x| <= `lateral_half_m`, 0 <= z <= `height_m`, and y within
  `along_row_half_m` of the robot base's position along the row (`envelope_from_row`);
- otherwise it is the base frame's bounding box of the perceived vine's 3-D points grown by
  `margin_m` on every side (`envelope_from_points`).

Seeing free space (`build_occupancy`): each voxel is projected into each view; its footprint
is the pixels whose centre rays fall inside the bounding rectangle of its 8 projected corners.
The voxel is seen FREE when the footprint lies inside the image, at least `min_valid_fraction`
of its pixels have depth, and every one of those depths lies beyond the voxel's far corner by
`free_margin_m`. So a voxel partly in the shadow of a thin cane stays unknown (every ray through
it must pass it, not just one), and a voxel that reaches out of the image stays unknown. Pixels
without depth (NaN: holes, 0 in a PNG) carve nothing and veto nothing; a footprint made mostly
of holes is not seen. For speed the depths are first reduced to their minimum over blocks of
`pixel_stride` x `pixel_stride` pixels, and a footprint's minimum is read from that block image
eroded by a window no smaller than the footprint (a superset: only ever more conservative).
Surface points (every `pixel_stride`-th pixel on both axes, back-projected) mark their voxels
OCCUPIED. Several views fuse: OCCUPIED in any view wins, then FREE in any view, else UNKNOWN.
`EmptySpace` asks the same free-space test of any cubes, without a map or an envelope (the
stretches of cane a scan view guessed, `prunebot.localisation.view_fusion`); `LookedAt` asks
whether an image's rays reached points at all (the wood another station saw).

The planner's collision pieces are made from the map by `prunebot.planning.occupancy_obstacles`;
`voxels_near` picks the voxels near the cuts that it keeps apart (exemptible at a cut) and
`refined_blocked` re-tests those voxels split into smaller cells.

Limits: the envelope may hold at most `max_voxels` voxels (`OccupancyLimitError` otherwise,
raised before anything is allocated).

Settings (`OccupancySettings`, `planning.occupancy` in config/planning.yaml): `enabled` (off by
default), `voxel_m` (0.02 m), `pixel_stride` (2 px), `min_valid_fraction` (0.5),
`free_margin_m` (5 mm), `max_voxels` (2 000 000), `near_cut_subdivision` (4) and
`near_cut_margin_m` (2 cm) for the space near the cuts, and `envelope`: `lateral_half_m` (0.25 m),
`height_m` (2 m), `along_row_half_m` (1 m), `margin_m` (0.15 m).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import IntEnum

import cv2
import numpy as np
from pydantic import Field
from scipy.spatial import cKDTree

from prunebot.camera import CameraModel, check_transform, invert_transform
from prunebot.errors import InvalidInputError
from prunebot.localisation.depth_image import DepthImage, check_depth_fits
from prunebot.settings import Settings

logger = logging.getLogger(__name__)

MIN_VOXEL_M = 0.005
"""Smallest voxel side [m]."""

MAX_VOXEL_M = 0.5
"""Largest voxel side [m]."""

_NEAREST_Z_M = 1e-3
"""A voxel whose near side is closer to the camera plane than this [m] is never seen."""


class OccupancyLimitError(InvalidInputError):
    """An occupancy map that would hold more voxels than its limit (envelope and voxel size)."""


class VoxelState(IntEnum):
    """What a voxel of the map is known to be."""

    FREE = 0
    OCCUPIED = 1
    UNKNOWN = 2


class EnvelopeSettings(Settings):
    """The volume the map covers (see the module docstring)."""

    lateral_half_m: float = Field(
        default=0.25, gt=0, le=5, description="Half width across the row (row frame |x|) [m]."
    )
    height_m: float = Field(
        default=2.0, gt=0, le=10, description="Height above the ground (row frame z) [m]."
    )
    along_row_half_m: float = Field(
        default=1.0,
        gt=0,
        le=10,
        description="Half length along the row about the robot base's position (row y) [m].",
    )
    margin_m: float = Field(
        default=0.15,
        ge=0,
        le=5,
        description="Without a row frame: the perceived vine's bounding box grown by this [m].",
    )


class OccupancySettings(Settings):
    """The occupancy map of unseen space and its use as obstacles (see the module docstring)."""

    enabled: bool = Field(
        default=False, description="Add the map's occupied and unknown voxels to the obstacles."
    )
    voxel_m: float = Field(
        default=0.02, ge=MIN_VOXEL_M, le=MAX_VOXEL_M, description="Voxel side [m]."
    )
    pixel_stride: int = Field(
        default=2, ge=1, le=16, description="Depth pixels pooled in blocks this wide [px]."
    )
    min_valid_fraction: float = Field(
        default=0.5,
        gt=0,
        le=1,
        description="Fraction of a voxel's footprint pixels that must have depth to see it free.",
    )
    free_margin_m: float = Field(
        default=0.005,
        ge=0,
        le=1,
        description="A free voxel's far side lies this far in front of every depth [m].",
    )
    max_voxels: int = Field(
        default=2_000_000, ge=1, le=50_000_000, description="Most voxels of the envelope."
    )
    near_cut_subdivision: int = Field(
        default=4,
        ge=1,
        le=8,
        description="Voxels near a cut are split this many ways a side (finer there).",
    )
    near_cut_margin_m: float = Field(
        default=0.02,
        ge=0,
        le=0.5,
        description="Near a cut: within the exception radius plus this [m] of its region.",
    )
    envelope: EnvelopeSettings = EnvelopeSettings()


@dataclass(frozen=True, eq=False)
class Envelope:
    """A box in its own frame: the volume an occupancy map covers.

    Attributes:
        T_base_envelope: the envelope frame in the base frame, shape (4, 4).
        lo, hi: the box's corners in the envelope frame [m], shape (3,) each.

    """

    T_base_envelope: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "T_base_envelope", check_transform(self.T_base_envelope))
        lo = np.asarray(self.lo, dtype=float).reshape(-1)
        hi = np.asarray(self.hi, dtype=float).reshape(-1)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite(np.r_[lo, hi])):
            raise InvalidInputError(f"envelope corners must be 3 finite numbers: {lo}, {hi}")
        if np.any(hi <= lo):
            raise InvalidInputError(f"envelope upper corner {hi} must lie above {lo}")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)

    def to_envelope(self, p_base: np.ndarray) -> np.ndarray:
        """Base-frame points (n, 3) in the envelope frame."""
        R, t = self.T_base_envelope[:3, :3], self.T_base_envelope[:3, 3]
        return np.asarray((np.asarray(p_base, dtype=float).reshape(-1, 3) - t) @ R)

    def to_base(self, p_envelope: np.ndarray) -> np.ndarray:
        """Envelope-frame points (n, 3) in the base frame."""
        R, t = self.T_base_envelope[:3, :3], self.T_base_envelope[:3, 3]
        return np.asarray(np.asarray(p_envelope, dtype=float).reshape(-1, 3) @ R.T + t)


def envelope_from_row(
    T_base_row: np.ndarray, settings: EnvelopeSettings, *, p_base_station: np.ndarray | None = None
) -> Envelope:
    """The row's envelope: across, up and along the row about the base's row position.

    `p_base_station` is where along the row the envelope is centred (default: the base origin).
    """
    T = check_transform(T_base_row)
    station = np.zeros(3) if p_base_station is None else np.asarray(p_base_station, dtype=float)
    y_row = float((station - T[:3, 3]) @ T[:3, 1])
    lateral, along = settings.lateral_half_m, settings.along_row_half_m
    return Envelope(
        T,
        np.array([-lateral, y_row - along, 0.0]),
        np.array([lateral, y_row + along, settings.height_m]),
    )


def envelope_from_points(points_base: np.ndarray, settings: EnvelopeSettings) -> Envelope:
    """The base-frame bounding box of `points_base` (n, 3) grown by `settings.margin_m`."""
    points = np.asarray(points_base, dtype=float).reshape(-1, 3)
    points = points[np.all(np.isfinite(points), axis=1)]
    if len(points) == 0:
        raise InvalidInputError("an envelope needs at least one finite point of the vine")
    margin = max(settings.margin_m, MIN_VOXEL_M)
    return Envelope(np.eye(4), points.min(axis=0) - margin, points.max(axis=0) + margin)


def vine_envelope(
    settings: EnvelopeSettings,
    *,
    T_base_row: np.ndarray | None = None,
    points_base: np.ndarray | None = None,
) -> Envelope | None:
    """The row's envelope when the row frame is known, else the points' box; None without both."""
    if T_base_row is not None:
        return envelope_from_row(T_base_row, settings)
    if points_base is None:
        return None
    points = np.asarray(points_base, dtype=float).reshape(-1, 3)
    if not np.any(np.all(np.isfinite(points), axis=1)):
        return None
    return envelope_from_points(points, settings)


@dataclass(frozen=True, eq=False)
class OccupancyMap:
    """Voxel states over an envelope.

    Attributes:
        envelope: the volume covered.
        voxel_m: the voxel side [m].
        state: a `VoxelState` per voxel, shape (nx, ny, nz), uint8; voxel (i, j, k) spans
            `envelope.lo + voxel_m * (i, j, k)` to one voxel beyond, in the envelope frame.
        views: the depth images [m] and cameras it was built from (`refined_blocked`).
        settings: the settings it was built with.

    """

    envelope: Envelope
    voxel_m: float
    state: np.ndarray
    views: tuple[tuple[DepthImage, CameraModel], ...] = ()
    settings: OccupancySettings = field(default_factory=OccupancySettings)

    @property
    def blocked(self) -> np.ndarray:
        """Occupied or unknown voxels, shape (nx, ny, nz) bool."""
        return np.asarray(self.state != VoxelState.FREE)

    def counts(self) -> dict[str, int]:
        """How many voxels are in each state."""
        return {s.name.lower(): int(np.count_nonzero(self.state == s)) for s in VoxelState}

    def centres_envelope(self, index: np.ndarray) -> np.ndarray:
        """Centres [m] of the voxels at integer `index` (n, 3), envelope frame."""
        return np.asarray(self.envelope.lo + (np.asarray(index) + 0.5) * self.voxel_m)

    def state_at(self, p_base: np.ndarray) -> np.ndarray:
        """The state of the voxel holding each base-frame point (n, 3); FREE outside the map."""
        index = self.index_of(self.envelope.to_envelope(p_base))
        inside = np.all((index >= 0) & (index < np.array(self.state.shape)), axis=1)
        found = np.full(len(index), VoxelState.FREE, dtype=np.uint8)
        i, j, k = index[inside].T
        found[inside] = self.state[i, j, k]
        return found

    def index_of(self, p_envelope: np.ndarray) -> np.ndarray:
        """Integer voxel index (n, 3) of envelope-frame points (n, 3), inside the map or not."""
        index: np.ndarray = np.floor((p_envelope - self.envelope.lo) / self.voxel_m).astype(int)
        return index


def grid_shape(envelope: Envelope, voxel_m: float, max_voxels: int) -> tuple[int, int, int]:
    """Voxels along each envelope axis; OccupancyLimitError over `max_voxels` in all."""
    if not (MIN_VOXEL_M <= voxel_m <= MAX_VOXEL_M):
        raise InvalidInputError(f"voxel side must lie in [{MIN_VOXEL_M}, {MAX_VOXEL_M}] m")
    size = envelope.hi - envelope.lo
    shape = tuple(max(1, math.ceil(float(s) / voxel_m - 1e-9)) for s in size)
    total = math.prod(shape)
    if total > max_voxels:
        raise OccupancyLimitError(
            f"an occupancy map of {size[0]:.3g} x {size[1]:.3g} x {size[2]:.3g} m at "
            f"{voxel_m:g} m voxels would hold {total} voxels, over the limit of {max_voxels} "
            "(raise voxel_m or max_voxels, or shrink the envelope)"
        )
    return shape[0], shape[1], shape[2]


def build_occupancy(
    views: Sequence[tuple[DepthImage, CameraModel]],
    envelope: Envelope,
    settings: OccupancySettings | None = None,
) -> OccupancyMap:
    """The occupancy map of `envelope` seen by `views` (depth [m], camera with its base pose)."""
    settings = settings or OccupancySettings()
    shape = grid_shape(envelope, settings.voxel_m, settings.max_voxels)
    empty = OccupancyMap(envelope, settings.voxel_m, np.zeros(shape, dtype=np.uint8))
    index = np.indices(shape).reshape(3, -1).T
    centres = empty.centres_envelope(index)
    free = np.zeros(len(index), dtype=bool)
    occupied = np.zeros(shape, dtype=bool)
    for depth_m, camera in views:
        check_depth_fits(depth_m, camera, source="occupancy depth")
        tables = _DepthTables(depth_m, settings.pixel_stride)
        free |= _seen_free(
            tables, camera, envelope.T_base_envelope, centres, settings.voxel_m, settings
        )
        _mark_surface(occupied, empty, depth_m, camera, settings.pixel_stride)
    state = np.where(free, VoxelState.FREE, VoxelState.UNKNOWN).astype(np.uint8).reshape(shape)
    state[occupied] = VoxelState.OCCUPIED
    built = OccupancyMap(envelope, settings.voxel_m, state, tuple(views), settings)
    logger.debug("occupancy map %s: %s", shape, built.counts())
    return built


def refined_blocked(
    occupancy: OccupancyMap, index: np.ndarray, factor: int
) -> tuple[np.ndarray, np.ndarray]:
    """The blocked sub-voxels of the voxels at `index` (n, 3), each split `factor` ways a side.

    Sub-voxel (a, b, c) spans `envelope.lo + (a, b, c) * voxel_m / factor` to one sub-voxel
    beyond; it is blocked unless a view of the map sees it free (the test of
    `build_occupancy`; a surface point makes a sub-voxel not free). Returns their indices in
    sub-voxel units (m, 3) and, for each, the row of `index` it splits (m,).
    """
    if factor < 1:
        raise InvalidInputError(f"the subdivision factor must be at least 1, got {factor}")
    offsets = np.indices((factor, factor, factor)).reshape(3, -1).T
    parents = np.asarray(index, dtype=np.int64).reshape(-1, 3)
    sub = (parents[:, None, :] * factor + offsets[None]).reshape(-1, 3)
    rows = np.repeat(np.arange(len(parents)), len(offsets))
    side_m = occupancy.voxel_m / factor
    centres = occupancy.envelope.lo + (sub + 0.5) * side_m
    free = np.zeros(len(sub), dtype=bool)
    T = occupancy.envelope.T_base_envelope
    for depth_m, camera in occupancy.views:
        tables = _DepthTables(depth_m, occupancy.settings.pixel_stride)
        free |= _seen_free(tables, camera, T, centres, side_m, occupancy.settings)
    return sub[~free], rows[~free]


class EmptySpace:
    """Where depth images saw empty space, asked of cubes again and again (no map, no envelope).

    The test is `build_occupancy`'s: a cube (axis-aligned in the base frame) is seen free when,
    in some view, its footprint lies inside the image, at least `min_valid_fraction` of its
    pixels have depth and every one of those depths lies beyond its far corner by
    `free_margin_m`; so it holds no surface that view saw. Each image's pooled depths, valid-pixel
    sums and erosions are made once, so many small queries stay cheap.
    """

    def __init__(
        self,
        views: Sequence[tuple[DepthImage, CameraModel]],
        settings: OccupancySettings | None = None,
    ) -> None:
        self.settings = settings or OccupancySettings()
        self._views = []
        for depth_m, camera in views:
            check_depth_fits(depth_m, camera, source="free-space depth")
            self._views.append((_DepthTables(depth_m, self.settings.pixel_stride), camera))

    def cubes_seen_free(self, centres_base: np.ndarray, side_m: float) -> np.ndarray:
        """Which cubes (centres (N, 3) in the base frame, side `side_m` [m]) a view saw free."""
        centres = np.asarray(centres_base, dtype=float).reshape(-1, 3)
        free = np.zeros(len(centres), dtype=bool)
        for tables, camera in self._views:
            free |= _seen_free(tables, camera, np.eye(4), centres, side_m, self.settings)
        return free


class LookedAt:
    """Where depth images looked: the points some image's rays reached, asked of many points.

    A point (with a radius: a sample of a cane's centre line) was looked at by a view when it
    projects into the image, the pixel there has depth, and that depth lies no nearer than the
    point's near side less `margin_m`: the view saw the wood there, or empty space through it,
    and neither a hole nor nearer wood hid it. Wood seen from elsewhere (another station of the
    platform) that lies where this station's images looked is theirs to show
    (`prunebot.localisation.view_fusion`).
    """

    def __init__(self, views: Sequence[tuple[DepthImage, CameraModel]], margin_m: float) -> None:
        for depth_m, camera in views:
            check_depth_fits(depth_m, camera, source="looked-at depth")
        self._views = list(views)
        self.margin_m = margin_m

    def points_looked_at(self, points_base: np.ndarray, radius_m: float) -> np.ndarray:
        """Which points (N, 3) [m], base frame, with radius `radius_m` [m] a view looked at."""
        points = np.asarray(points_base, dtype=float).reshape(-1, 3)
        looked = np.zeros(len(points), dtype=bool)
        for depth_m, camera in self._views:
            pixels, z = camera.project(points)
            rows = np.flatnonzero((z > _NEAREST_Z_M) & camera.in_image(pixels))
            u = np.clip(np.rint(pixels[rows, 0]).astype(int), 0, camera.width - 1)
            v = np.clip(np.rint(pixels[rows, 1]).astype(int), 0, camera.height - 1)
            depth = depth_m[v, u]
            reached = np.isfinite(depth) & (depth >= z[rows] - radius_m - self.margin_m)
            looked[rows[reached]] = True
        return looked


def _seen_free(
    tables: _DepthTables,
    camera: CameraModel,
    T_base_frame: np.ndarray,
    centres_frame: np.ndarray,
    voxel_m: float,
    settings: OccupancySettings,
) -> np.ndarray:
    """Which voxels the view sees free: centres (N, 3) in a frame, axis-aligned, side `voxel_m`."""
    T_camera_envelope = camera.T_camera_base @ T_base_frame
    R, t = T_camera_envelope[:3, :3], T_camera_envelope[:3, 3]
    free = np.zeros(len(centres_frame), dtype=bool)
    # A voxel's projection holds its centre's: a centre off the image is a voxel not seen whole.
    centres = centres_frame @ R.T + t
    ahead = centres[:, 2] > _NEAREST_Z_M
    rows = np.flatnonzero(ahead)
    on_image = camera.in_image(camera.project_camera(centres[rows]))
    rows = rows[on_image]
    signs = np.array(np.meshgrid([-1.0, 1.0], [-1.0, 1.0], [-1.0, 1.0])).reshape(3, -1).T
    corners = centres[rows][:, None, :] + (voxel_m / 2.0 * signs) @ R.T
    z = corners[:, :, 2]
    z_far = z.max(axis=1)
    seen = z.min(axis=1) > _NEAREST_Z_M
    z = np.where(seen[:, None], z, 1.0)
    u = camera.cx + camera.fx * corners[:, :, 0] / z
    v = camera.cy + camera.fy * corners[:, :, 1] / z
    # The pixel centres inside the corners' bounding rectangle: the rays through the voxel.
    u0, u1 = np.ceil(u.min(axis=1)), np.floor(u.max(axis=1))
    v0, v1 = np.ceil(v.min(axis=1)), np.floor(v.max(axis=1))
    seen &= (u0 >= 0) & (u1 <= camera.width - 1) & (v0 >= 0) & (v1 <= camera.height - 1)
    seen &= (u0 <= u1) & (v0 <= v1)
    rows, z_far = rows[seen], z_far[seen]
    u0, u1, v0, v1 = (a[seen].astype(np.int64) for a in (u0, u1, v0, v1))
    counts = tables.valid_pixels(u0, u1, v0, v1)
    pixels = (u1 - u0 + 1) * (v1 - v0 + 1)
    enough = (counts > 0) & (counts >= settings.min_valid_fraction * pixels)
    nearest = tables.footprint_minimum(u0, u1, v0, v1)
    free[rows] = enough & (z_far + settings.free_margin_m < nearest)
    return free


class _DepthTables:
    """One depth image made ready for footprint queries: valid-pixel sums, pooled minima."""

    def __init__(self, depth_m: DepthImage, stride: int) -> None:
        finite = np.isfinite(depth_m)
        self._valid = np.zeros((finite.shape[0] + 1, finite.shape[1] + 1), dtype=np.int64)
        self._valid[1:, 1:] = np.cumsum(np.cumsum(finite, axis=0), axis=1)
        self._stride = stride
        self._blocks = _block_minimum(depth_m, stride)
        self._ladder = _window_ladder(max(self._blocks.shape))
        self._eroded: dict[tuple[int, int], np.ndarray] = {}

    def valid_pixels(
        self, u0: np.ndarray, u1: np.ndarray, v0: np.ndarray, v1: np.ndarray
    ) -> np.ndarray:
        """How many pixels with depth each rectangle [u0, u1] x [v0, v1] (inclusive) holds."""
        table = self._valid
        total: np.ndarray = (
            table[v1 + 1, u1 + 1] - table[v0, u1 + 1] - table[v1 + 1, u0] + table[v0, u0]
        )
        return total

    def footprint_minimum(
        self, u0: np.ndarray, u1: np.ndarray, v0: np.ndarray, v1: np.ndarray
    ) -> np.ndarray:
        """The smallest depth [m] over (at least) each rectangle of pixels; inf where all are holes.

        Depths are pooled by their minimum over `stride`-pixel blocks; each rectangle's blocks are
        covered by a window around their middle block, whose half sides (in blocks) come from a
        ladder growing by about sqrt(2) (0, 1, 2, 3, 4, 6, 8, 12, ...), and the window's minimum
        is read from the block image eroded by it (one erosion per window size, kept).
        """
        stride, ladder = self._stride, self._ladder
        b_u0, b_u1, b_v0, b_v1 = u0 // stride, u1 // stride, v0 // stride, v1 // stride
        mid_u, mid_v = (b_u0 + b_u1) // 2, (b_v0 + b_v1) // 2
        step_u = np.searchsorted(ladder, b_u1 - mid_u)
        step_v = np.searchsorted(ladder, b_v1 - mid_v)
        nearest = np.full(len(u0), np.inf)
        pairs, which = np.unique(np.column_stack((step_u, step_v)), axis=0, return_inverse=True)
        for n, (step_x, step_y) in enumerate(pairs.tolist()):
            rows = np.flatnonzero(which.reshape(-1) == n)
            nearest[rows] = self._erosion(int(ladder[step_x]), int(ladder[step_y]))[
                mid_v[rows], mid_u[rows]
            ]
        return nearest

    def _erosion(self, half_x: int, half_y: int) -> np.ndarray:
        key = (half_x, half_y)
        if key not in self._eroded:
            self._eroded[key] = _erode(self._blocks, half_x, half_y)
        return self._eroded[key]


def _window_ladder(largest: int) -> np.ndarray:
    """Window half sides [blocks] 0, 1, 2, 3, 4, 6, 8, 12, ... up to at least `largest`."""
    ladder = [0]
    while ladder[-1] < largest:
        ladder.append(max(ladder[-1] + 1, math.ceil(ladder[-1] * math.sqrt(2.0))))
    return np.array(ladder, dtype=np.int64)


def _block_minimum(depth_m: DepthImage, stride: int) -> np.ndarray:
    """Minimum depth over `stride` x `stride` pixel blocks (holes as inf), float32."""
    filled = np.where(np.isfinite(depth_m), depth_m, np.inf).astype(np.float32)
    height, width = filled.shape
    rows, cols = -(-height // stride), -(-width // stride)
    padded = np.full((rows * stride, cols * stride), np.inf, dtype=np.float32)
    padded[:height, :width] = filled
    pooled: np.ndarray = padded.reshape(rows, stride, cols, stride).min(axis=(1, 3))
    return pooled


def _erode(image: np.ndarray, half_x: int, half_y: int) -> np.ndarray:
    """The minimum over a (2 half_x + 1) x (2 half_y + 1) window around each pixel (inf beyond)."""
    if half_x == 0 and half_y == 0:
        return image
    kernel = np.ones((2 * half_y + 1, 2 * half_x + 1), dtype=np.uint8)
    eroded: np.ndarray = cv2.erode(
        image, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=float("inf")
    )
    return eroded


def _mark_surface(
    occupied: np.ndarray,
    grid: OccupancyMap,
    depth_m: DepthImage,
    camera: CameraModel,
    stride: int,
) -> None:
    """Set `occupied` at the voxels holding the view's surface points (every `stride`-th px)."""
    envelope = grid.envelope
    T_envelope_camera = invert_transform(envelope.T_base_envelope) @ camera.T_base_camera
    corners = np.array(np.meshgrid(*zip(envelope.lo, envelope.hi, strict=True))).reshape(3, -1).T
    deepest = float(np.max(camera.to_camera(envelope.to_base(corners))[:, 2]))
    sampled = depth_m[::stride, ::stride]
    with np.errstate(invalid="ignore"):
        rows, cols = np.nonzero(sampled <= deepest)  # NaN (holes) compare false
    if len(rows) == 0:
        return
    xy = np.column_stack((cols * stride, rows * stride)).astype(float)
    p_camera = camera.back_project_camera(xy, sampled[rows, cols])
    p_envelope = p_camera @ T_envelope_camera[:3, :3].T + T_envelope_camera[:3, 3]
    index = grid.index_of(p_envelope)
    inside = np.all((index >= 0) & (index < np.array(occupied.shape)), axis=1)
    i, j, k = index[inside].T
    occupied[i, j, k] = True


def voxels_near(
    occupancy: OccupancyMap,
    points_base: np.ndarray,
    radius_m: float,
    groups: np.ndarray | None = None,
) -> np.ndarray:
    """Per voxel, the group of the nearest point it may come within `radius_m` of; -1 if none.

    Only blocked voxels are labelled. A voxel is near a point of `points_base` (n, 3) [m] when
    its centre lies within `radius_m` plus half its diagonal of it; `groups` (n,) labels the
    points (default: all 0). Returns an int array of the map's shape.
    """
    points = np.asarray(points_base, dtype=float).reshape(-1, 3)
    labels = np.zeros(len(points), dtype=np.int64) if groups is None else np.asarray(groups)
    near = np.full(occupancy.state.shape, -1, dtype=np.int64)
    index = np.argwhere(occupancy.blocked)
    if len(index) == 0 or len(points) == 0:
        return near
    reach = radius_m + occupancy.voxel_m * math.sqrt(3.0) / 2.0
    local = occupancy.envelope.to_envelope(points)
    centres = occupancy.centres_envelope(index)
    box = np.all((centres >= local.min(axis=0) - reach) & (centres <= local.max(axis=0) + reach), 1)
    index, centres = index[box], centres[box]
    distance, nearest = cKDTree(local).query(centres, k=1, distance_upper_bound=reach)
    close = distance <= reach
    i, j, k = index[close].T
    near[i, j, k] = labels[nearest[close]]
    return near

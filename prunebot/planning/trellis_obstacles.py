"""The trellis as obstacles: a row description's wires, posts and trunks in the robot base frame.

`trellis_obstacles(row, T_base_row)` places the wires (capsules of the wire's radius, split into
pieces of `piece_length_m`), the posts (boxes standing on the ground) and the vines' trunks
(vertical capsules of the trunk cylinder's radius, from the ground to its top) of a
`prunebot.formats.row_description.RowDescription` in the base frame, keeping only what lies
within `crop_radius_m` of the base origin (by default `TRELLIS_CROP_RADIUS_M`, beyond any arm's
reach), so a 100 m row costs as few pieces as a 6 m one. Every piece is non-exemptible (the
shear's jaws never get an exception zone on the trellis) and named for what it is, so a
contact or a blocked search sample reads `wire` or `post` (`collision_world.Contact`):
`wire/<name>/<i>`, `post/<k>` (k counts the posts from the row's first), `trunk/<k>/<i>` (k: the
description's k-th trunk).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from prunebot.camera import check_transform, invert_transform
from prunebot.errors import InvalidInputError
from prunebot.formats.row_description import RowDescription, Trunk, WireLine
from prunebot.planning.vine_obstacles import (
    ObstaclePiece,
    VineObstacles,
    box_piece,
    capsule_pieces,
)

TRELLIS_CROP_RADIUS_M = 3.0
"""Default radius [m] around the base origin within which the trellis is kept."""

TRELLIS_PIECE_LENGTH_M = 0.1
"""Default length [m] of the capsule pieces a wire is split into."""


@dataclass(frozen=True)
class TrellisObstacles:
    """The trellis pieces near the robot and what they hold.

    Attributes:
        obstacles: the pieces, base frame.
        wires: the names of the wires kept (a wire wholly outside the crop is left out).
        posts: the indices of the posts kept.
        trunks: the indices of the description's trunks kept.

    """

    obstacles: VineObstacles
    wires: tuple[str, ...]
    posts: tuple[int, ...]
    trunks: tuple[int, ...] = ()


def trellis_obstacles(
    row: RowDescription,
    T_base_row: np.ndarray,
    *,
    crop_radius_m: float = TRELLIS_CROP_RADIUS_M,
    piece_length_m: float = TRELLIS_PIECE_LENGTH_M,
) -> TrellisObstacles:
    """The wires, posts and trunks of `row` within `crop_radius_m` [m] of the base, base frame.

    Args:
        row: the row description (row frame).
        T_base_row: the row frame in the base frame, shape (4, 4), rigid.
        crop_radius_m: keep the parts of wires, the posts and the trunks this close to the base
            origin [m].
        piece_length_m: longest capsule piece of a wire or a trunk [m].

    Raises:
        InvalidInputError: `T_base_row` is not a rigid transform, or a length is not positive.

    """
    if not (crop_radius_m > 0 and math.isfinite(crop_radius_m)):
        raise InvalidInputError(f"crop_radius_m must be positive, got {crop_radius_m}")
    T = check_transform(T_base_row)
    base_row = invert_transform(T)[:3, 3]  # the base origin in the row frame
    pieces: list[ObstaclePiece] = []
    wires: list[str] = []
    for wire in row.wires:
        span = _wire_span(wire, row, base_row, crop_radius_m)
        if span is None:
            continue
        a, b = (_to_base(T, np.array([wire.lateral_m, y, wire.height_m])) for y in span)
        pieces += capsule_pieces(
            a,
            b,
            radius=wire.diameter_m / 2.0,
            max_length=piece_length_m,
            name=f"wire/{wire.name}",
            exemptible=False,
        )
        wires.append(wire.name)
    posts = _near_posts(row, base_row, crop_radius_m)
    pieces += [_post_piece(row, T, k) for k in posts]
    trunks = [k for k, t in enumerate(row.trunks) if _near_trunk(t, base_row, crop_radius_m)]
    for k in trunks:
        pieces += _trunk_pieces(row.trunks[k], T, f"trunk/{k}", piece_length_m)
    return TrellisObstacles(VineObstacles(tuple(pieces)), tuple(wires), tuple(posts), tuple(trunks))


def _to_base(T_base_row: np.ndarray, p_row: np.ndarray) -> np.ndarray:
    result: np.ndarray = T_base_row[:3, :3] @ p_row + T_base_row[:3, 3]
    return result


def _wire_span(
    wire: WireLine, row: RowDescription, base_row: np.ndarray, radius_m: float
) -> tuple[float, float] | None:
    """The interval of the wire (row frame y [m]) within `radius_m` of the base, if any."""
    across = math.hypot(base_row[0] - wire.lateral_m, base_row[2] - wire.height_m)
    if across >= radius_m:
        return None
    half = math.sqrt(radius_m**2 - across**2)
    low = max(row.row.start_m, float(base_row[1]) - half)
    high = min(row.row.end_m, float(base_row[1]) + half)
    return (low, high) if high > low else None


def _near_posts(row: RowDescription, base_row: np.ndarray, radius_m: float) -> list[int]:
    """The posts whose axis (ground to top) passes within `radius_m` of the base [m]."""
    if row.posts is None:
        return []
    posts = row.posts
    reach = radius_m + posts.width_m / math.sqrt(2.0)
    candidates = row.post_indices(float(base_row[1]) - reach, float(base_row[1]) + reach)
    near = []
    for k in candidates:
        dz = max(0.0, -base_row[2], base_row[2] - posts.height_m)  # to the axis segment
        dy = base_row[1] - row.post_position_m(k)
        if math.sqrt((base_row[0] - posts.lateral_m) ** 2 + dy**2 + dz**2) <= reach:
            near.append(k)
    return near


def _post_piece(row: RowDescription, T_base_row: np.ndarray, k: int) -> ObstaclePiece:
    if row.posts is None:
        raise InvalidInputError("internal: a post of a row without posts")
    posts = row.posts
    centre_row = np.array([posts.lateral_m, row.post_position_m(k), posts.height_m / 2.0])
    return box_piece(
        _to_base(T_base_row, centre_row),
        np.array([posts.width_m, posts.width_m, posts.height_m]),
        rotation=T_base_row[:3, :3],
        name=f"post/{k}",
    )


def _near_trunk(trunk: Trunk, base_row: np.ndarray, radius_m: float) -> bool:
    """Whether the trunk's axis (ground to top) passes within `radius_m` of the base [m]."""
    dz = max(0.0, -base_row[2], base_row[2] - trunk.height_m)
    dx, dy = base_row[0] - trunk.lateral_m, base_row[1] - trunk.along_m
    return math.sqrt(dx**2 + dy**2 + dz**2) <= radius_m + trunk.diameter_m / 2.0


def _trunk_pieces(
    trunk: Trunk, T_base_row: np.ndarray, name: str, piece_length_m: float
) -> list[ObstaclePiece]:
    """The trunk as a vertical capsule whose caps stay between the ground and its top."""
    radius = trunk.diameter_m / 2.0
    low = min(radius, trunk.height_m / 2.0)
    high = max(trunk.height_m - radius, low + 1e-3)
    foot, top = (
        _to_base(T_base_row, np.array([trunk.lateral_m, trunk.along_m, z])) for z in (low, high)
    )
    return capsule_pieces(
        foot, top, radius=radius, max_length=piece_length_m, name=name, exemptible=False
    )

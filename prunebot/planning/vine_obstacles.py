"""Vine and trellis obstacles: coal collision geometry in the robot base frame, split into pieces.

Obstacles are kept as many small pieces (short capsules, boxes, spatial chunks of a triangle mesh),
each with its world axis-aligned bounding box, so that the collision checker can cull far pieces
cheaply and can exempt the few pieces next to a cut (see `collision_world`). Pieces of the vine are
`exemptible` (the target cane near the cut may touch the shear's jaws); trellis pieces never are.

Sources:
- a triangle mesh file (OBJ, STL, PLY, anything assimp reads through coal's mesh loader);
- a description file (JSON or YAML, `version: 1`) with two groups, `vine` and `trellis`, each
  holding `canes` (polylines with a radius and a cane id), `capsules` (a, b, radius, optional
  cane_id), `boxes` (center, size, optional rpy) and `meshes` (path relative to the file, scale).
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import coal
import numpy as np
import pinocchio as pin
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from prunebot.errors import AssetNotFoundError, InvalidInputError, ObstacleFileError
from prunebot.settings import describe_validation_error

logger = logging.getLogger(__name__)

MESH_SUFFIXES = frozenset({".obj", ".stl", ".ply", ".dae", ".off"})
"""File suffixes read as triangle meshes; .json/.yaml/.yml are read as descriptions."""


@dataclass(frozen=True)
class ObstaclePiece:
    """One piece of obstacle geometry, fixed in the base frame.

    Attributes:
        name: unique name (`vine/c3/7`, `trellis/box/0`, ...).
        geometry: the coal geometry.
        T_base_piece: its placement in the base frame.
        aabb_min: world bounding box lower corner [m], shape (3,).
        aabb_max: world bounding box upper corner [m], shape (3,).
        exemptible: a vine piece (may be exempted near a cut); False for the trellis.
        cane_id: the cane it belongs to, when known.
        vertices: for mesh chunks, the triangle vertices (V, 3) [m]; None for primitives.
        faces: for mesh chunks, the triangles (F, 3) as vertex indices; None for primitives.
        segment: for capsules, the axis end points (2, 3) [m]; None otherwise.
        radius: for capsules, the radius [m]; 0 otherwise.

    """

    name: str
    geometry: Any
    T_base_piece: pin.SE3
    aabb_min: np.ndarray
    aabb_max: np.ndarray
    exemptible: bool
    cane_id: str | None = None
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None
    segment: np.ndarray | None = None
    radius: float = 0.0

    def distance_to_point(self, p_base: np.ndarray) -> float:
        """A lower bound of the distance [m] from `p_base` to the piece (exact for capsules)."""
        if self.segment is not None:
            return max(0.0, _point_segment_distance(p_base, self.segment) - self.radius)
        gap = np.maximum(np.maximum(self.aabb_min - p_base, p_base - self.aabb_max), 0.0)
        return float(np.linalg.norm(gap))


@dataclass(frozen=True)
class VineObstacles:
    """Every obstacle piece of a scene (vine and trellis), in the base frame."""

    pieces: tuple[ObstaclePiece, ...] = ()

    def __len__(self) -> int:
        """Number of pieces."""
        return len(self.pieces)

    def merged(self, other: VineObstacles) -> VineObstacles:
        """Both scenes' pieces together."""
        return VineObstacles(self.pieces + other.pieces)

    @classmethod
    def from_file(
        cls, path: Path, *, piece_length: float = 0.02, chunk_size: float = 0.1
    ) -> VineObstacles:
        """Read a mesh file (vine wood) or a description file (JSON/YAML)."""
        if not path.is_file():
            raise AssetNotFoundError(f"obstacle file {path} does not exist")
        suffix = path.suffix.lower()
        if suffix in MESH_SUFFIXES:
            vertices, faces = load_mesh_triangles(path)
            return cls(tuple(mesh_pieces(vertices, faces, chunk_size=chunk_size, prefix="vine")))
        if suffix in {".json", ".yaml", ".yml"}:
            return _from_description(path, piece_length=piece_length, chunk_size=chunk_size)
        raise ObstacleFileError(
            f"{path}: unknown obstacle file type {suffix!r}; expected a mesh "
            f"({', '.join(sorted(MESH_SUFFIXES))}) or a description (.json, .yaml)"
        )


def load_mesh_triangles(path: Path, *, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) [m] and faces (F, 3) of a mesh file read with coal's mesh loader."""
    try:
        bvh = coal.MeshLoader().load(str(path), scale * np.ones(3))
    except ValueError as exc:
        message = " ".join(str(exc).splitlines()[-2:])
        raise ObstacleFileError(f"{path}: could not read the mesh: {message}") from exc
    if bvh.num_tris == 0:
        raise ObstacleFileError(f"{path}: the mesh has no triangles")
    vertices = np.asarray(bvh.vertices(), dtype=float).reshape(-1, 3)
    triangles = (bvh.tri_indices(i) for i in range(bvh.num_tris))
    faces = np.array([[t[0], t[1], t[2]] for t in triangles], dtype=np.int64)
    return vertices, faces


def mesh_pieces(
    vertices: np.ndarray,
    faces: np.ndarray,
    *,
    chunk_size: float,
    prefix: str,
    exemptible: bool = True,
    cane_id: str | None = None,
) -> list[ObstaclePiece]:
    """Split a triangle mesh into chunks of about `chunk_size` [m] (by triangle centroid)."""
    if chunk_size <= 0:
        raise InvalidInputError(f"chunk_size must be positive, got {chunk_size}")
    centroids = vertices[faces].mean(axis=1)
    cells = np.floor(centroids / chunk_size).astype(np.int64)
    _, labels = np.unique(cells, axis=0, return_inverse=True)
    pieces = []
    for label in range(int(labels.max()) + 1):
        chunk_faces = faces[labels.reshape(-1) == label]
        used, local = np.unique(chunk_faces, return_inverse=True)
        pieces.append(
            mesh_piece(
                vertices[used],
                local.reshape(-1, 3),
                name=f"{prefix}/mesh/{label}",
                exemptible=exemptible,
                cane_id=cane_id,
            )
        )
    return pieces


def mesh_piece(
    vertices: np.ndarray,
    faces: np.ndarray,
    *,
    name: str,
    exemptible: bool,
    cane_id: str | None = None,
) -> ObstaclePiece:
    """One triangle soup as a coal BVH piece (vertices in the base frame)."""
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(faces), len(vertices))
    bvh.addVertices(np.ascontiguousarray(vertices, dtype=float))
    bvh.addTriangles(np.ascontiguousarray(faces, dtype=np.int64))
    bvh.endModel()
    return ObstaclePiece(
        name=name,
        geometry=bvh,
        T_base_piece=pin.SE3.Identity(),
        aabb_min=vertices.min(axis=0),
        aabb_max=vertices.max(axis=0),
        exemptible=exemptible,
        cane_id=cane_id,
        vertices=vertices,
        faces=faces,
    )


def capsule_pieces(
    a: np.ndarray,
    b: np.ndarray,
    *,
    radius: float,
    max_length: float,
    name: str,
    exemptible: bool,
    cane_id: str | None = None,
) -> list[ObstaclePiece]:
    """A capsule from `a` to `b` [m] split into capsules no longer than `max_length` [m]."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    length = float(np.linalg.norm(b - a))
    if radius <= 0 or not np.isfinite(length):
        raise InvalidInputError(f"{name}: a capsule needs a positive radius and finite ends")
    count = max(1, int(np.ceil(length / max_length)))
    ends = a + np.linspace(0.0, 1.0, count + 1)[:, None] * (b - a)
    return [
        _capsule(ends[i], ends[i + 1], radius, f"{name}/{i}", exemptible, cane_id)
        for i in range(count)
    ]


def box_piece(
    center: np.ndarray,
    size: np.ndarray,
    *,
    rotation: np.ndarray | None = None,
    name: str,
    exemptible: bool = False,
) -> ObstaclePiece:
    """A box of full side lengths `size` [m] centred at `center` [m], axes `rotation`."""
    R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    size = np.asarray(size, dtype=float)
    if size.shape != (3,) or np.any(size <= 0):
        raise InvalidInputError(f"{name}: box size must be 3 positive lengths, got {size}")
    half = np.abs(R) @ (size / 2.0)
    center = np.asarray(center, dtype=float)
    return ObstaclePiece(
        name=name,
        geometry=coal.Box(*size),
        T_base_piece=pin.SE3(R, center),
        aabb_min=center - half,
        aabb_max=center + half,
        exemptible=exemptible,
    )


def cane_pieces(
    points: Sequence[Sequence[float]],
    *,
    radius: float,
    cane_id: str,
    max_length: float,
    exemptible: bool = True,
    prefix: str = "vine",
) -> list[ObstaclePiece]:
    """A cane polyline of `radius` [m] as short capsules labelled with `cane_id`."""
    array = np.asarray(points, dtype=float)
    if array.ndim != 2 or array.shape[1] != 3 or len(array) < 2:
        raise InvalidInputError(f"cane {cane_id!r}: needs at least two 3-D points")
    pieces: list[ObstaclePiece] = []
    for i in range(len(array) - 1):
        pieces += capsule_pieces(
            array[i],
            array[i + 1],
            radius=radius,
            max_length=max_length,
            name=f"{prefix}/{cane_id}/{i}",
            exemptible=exemptible,
            cane_id=cane_id,
        )
    return pieces


def cylinder_mesh(
    a: np.ndarray, b: np.ndarray, *, radius: float, sides: int = 8, ring_spacing: float = 0.02
) -> tuple[np.ndarray, np.ndarray]:
    """A closed prism around segment a-b circumscribing a cylinder of `radius` [m].

    Rings every `ring_spacing` [m] along the axis keep the triangles small, as in a scanned mesh.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    length = float(np.linalg.norm(b - a))
    axis = (b - a) / length
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    outer = radius / np.cos(np.pi / sides)
    angles = 2.0 * np.pi * np.arange(sides) / sides
    ring = outer * (np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * v)
    n_rings = max(2, int(np.ceil(length / ring_spacing)) + 1)
    centres = a + np.linspace(0.0, 1.0, n_rings)[:, None] * (b - a)
    vertices = np.vstack([c + ring for c in centres] + [a[None], b[None]])
    cap_a, cap_b = n_rings * sides, n_rings * sides + 1
    faces = []
    for r in range(n_rings - 1):
        lo, hi = r * sides, (r + 1) * sides
        for i in range(sides):
            j = (i + 1) % sides
            faces += [[lo + i, lo + j, hi + i], [lo + j, hi + j, hi + i]]
    top = (n_rings - 1) * sides
    for i in range(sides):
        j = (i + 1) % sides
        faces += [[cap_a, j, i], [cap_b, top + i, top + j]]
    return vertices, np.array(faces, dtype=np.int64)


def write_obj(path: Path, meshes: Iterable[tuple[np.ndarray, np.ndarray]]) -> None:
    """Write triangle meshes (vertices, faces) into one Wavefront OBJ file."""
    lines: list[str] = []
    offset = 1
    for vertices, faces in meshes:
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
        lines += [f"f {i + offset} {j + offset} {k + offset}" for i, j, k in faces]
        offset += len(vertices)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


# -- description files ---------------------------------------------------------------------------


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class _Cane(_Strict):
    id: str
    radius: float = Field(gt=0)
    points: list[list[float]]


class _Capsule(_Strict):
    a: list[float]
    b: list[float]
    radius: float = Field(gt=0)
    cane_id: str | None = None


class _Box(_Strict):
    center: list[float]
    size: list[float]
    rpy: list[float] = [0.0, 0.0, 0.0]


class _Mesh(_Strict):
    path: str
    scale: float = Field(default=1.0, gt=0)


class _Group(_Strict):
    canes: list[_Cane] = []
    capsules: list[_Capsule] = []
    boxes: list[_Box] = []
    meshes: list[_Mesh] = []


class _Description(_Strict):
    version: Literal[1]
    vine: _Group = _Group()
    trellis: _Group = _Group()


def _from_description(path: Path, *, piece_length: float, chunk_size: float) -> VineObstacles:
    text = path.read_text(encoding="utf-8")
    try:
        data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        raise ObstacleFileError(f"{path}: cannot parse: {exc}") from exc
    return obstacles_from_description(
        data,
        folder=path.parent,
        piece_length=piece_length,
        chunk_size=chunk_size,
        source=str(path),
    )


def obstacles_from_description(
    data: Any,
    *,
    folder: Path,
    piece_length: float = 0.02,
    chunk_size: float = 0.1,
    source: str = "obstacle description",
) -> VineObstacles:
    """Obstacles from a parsed description (see the module docstring); meshes relative to folder."""
    try:
        description = _Description.model_validate(data)
    except ValidationError as exc:
        raise ObstacleFileError(
            f"{source}: {describe_validation_error(exc, _Description)}"
        ) from exc
    pieces: list[ObstaclePiece] = []
    for role, group in (("vine", description.vine), ("trellis", description.trellis)):
        try:
            pieces += _group_pieces(
                group,
                role=role,
                folder=folder,
                piece_length=piece_length,
                chunk_size=chunk_size,
            )
        except InvalidInputError as exc:
            raise ObstacleFileError(f"{source}: {role}: {exc}") from exc
    logger.debug("%s: %d obstacle pieces", source, len(pieces))
    return VineObstacles(tuple(pieces))


def _group_pieces(
    group: _Group, *, role: str, folder: Path, piece_length: float, chunk_size: float
) -> list[ObstaclePiece]:
    exemptible = role == "vine"
    pieces: list[ObstaclePiece] = []
    for cane in group.canes:
        pieces += cane_pieces(
            cane.points,
            radius=cane.radius,
            cane_id=cane.id,
            max_length=piece_length,
            exemptible=exemptible,
            prefix=role,
        )
    for i, capsule in enumerate(group.capsules):
        pieces += capsule_pieces(
            _vector3(capsule.a, f"capsules[{i}].a"),
            _vector3(capsule.b, f"capsules[{i}].b"),
            radius=capsule.radius,
            max_length=piece_length,
            name=f"{role}/capsule/{i}",
            exemptible=exemptible,
            cane_id=capsule.cane_id,
        )
    for i, box in enumerate(group.boxes):
        rotation = pin.rpy.rpyToMatrix(*_vector3(box.rpy, f"boxes[{i}].rpy"))
        pieces.append(
            box_piece(
                _vector3(box.center, f"boxes[{i}].center"),
                _vector3(box.size, f"boxes[{i}].size"),
                rotation=rotation,
                name=f"{role}/box/{i}",
                exemptible=exemptible,
            )
        )
    for i, mesh in enumerate(group.meshes):
        mesh_path = folder / mesh.path
        if not mesh_path.is_file():
            raise AssetNotFoundError(f"meshes[{i}]: mesh file {mesh_path} does not exist")
        vertices, faces = load_mesh_triangles(mesh_path, scale=mesh.scale)
        pieces += mesh_pieces(
            vertices, faces, chunk_size=chunk_size, prefix=f"{role}/{i}", exemptible=exemptible
        )
    return pieces


def _vector3(values: Sequence[float], what: str) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise InvalidInputError(f"{what} must be 3 finite numbers, got {list(values)}")
    return array


_Z = np.array([0.0, 0.0, 1.0])


def _capsule(
    a: np.ndarray, b: np.ndarray, radius: float, name: str, exemptible: bool, cane_id: str | None
) -> ObstaclePiece:
    axis = b - a
    length = float(np.linalg.norm(axis))
    rotation = _rotation_z_to(axis / length) if length > 0 else np.eye(3)
    return ObstaclePiece(
        name=name,
        geometry=coal.Capsule(radius, length),
        T_base_piece=pin.SE3(rotation, (a + b) / 2.0),
        aabb_min=np.minimum(a, b) - radius,
        aabb_max=np.maximum(a, b) + radius,
        exemptible=exemptible,
        cane_id=cane_id,
        segment=np.vstack((a, b)),
        radius=radius,
    )


def _rotation_z_to(direction: np.ndarray) -> np.ndarray:
    """A rotation whose z axis is the unit `direction` (the shortest turn from the base z)."""
    rotation: np.ndarray = pin.Quaternion.FromTwoVectors(_Z, direction).matrix()
    return rotation


def _point_segment_distance(p: np.ndarray, segment: np.ndarray) -> float:
    a, b = segment
    ab = b - a
    denominator = float(ab @ ab)
    t = 0.0 if denominator == 0.0 else float(np.clip((p - a) @ ab / denominator, 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))

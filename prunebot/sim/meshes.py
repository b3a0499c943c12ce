"""Watertight triangle meshes of the vine organs and the trellis, and their OBJ form.

A `TriMesh` keeps positions and texture coordinates apart (as OBJ does): vertices are shared by
every face that touches them, so a closed surface has each edge in exactly two faces, while a
texture seam may still give one position two (u, v). Faces are counter-clockwise seen from
outside (normals point out).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from prunebot.errors import InvalidInputError
from prunebot.sim.vine_model import FloatArray, Node, Post, Tube, Wire, arc_lengths

IntArray = NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class TriMesh:
    """A triangle mesh.

    Attributes:
        vertices: positions, shape (n, 3) [m].
        faces: vertex indices per triangle, shape (m, 3), counter-clockwise from outside.
        uvs: texture coordinates, shape (t, 2).
        face_uvs: uv indices per triangle corner, shape (m, 3).

    """

    vertices: FloatArray
    faces: IntArray
    uvs: FloatArray
    face_uvs: IntArray

    @property
    def n_faces(self) -> int:
        """Number of triangles."""
        return int(self.faces.shape[0])

    def transformed(self, T: FloatArray) -> TriMesh:
        """The mesh moved by a rigid transform, shape (4, 4)."""
        vertices = self.vertices @ T[:3, :3].T + T[:3, 3]
        return TriMesh(vertices, self.faces, self.uvs, self.face_uvs)

    def signed_volume(self) -> float:
        """Enclosed volume [m^3]: positive when the faces point outwards."""
        a, b, c = (self.vertices[self.faces[:, k]] for k in range(3))
        return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)

    def flipped(self) -> TriMesh:
        """The same surface with every face turned over."""
        return TriMesh(self.vertices, self.faces[:, ::-1], self.uvs, self.face_uvs[:, ::-1])

    def to_obj(self, *, name: str = "mesh") -> str:
        """Wavefront OBJ text: `v`, `vt`, then `f v/vt` (1-based), fixed precision."""
        lines = [f"# prunebot.sim mesh {name}", f"o {name}"]
        lines += [f"v {x:.7f} {y:.7f} {z:.7f}" for x, y, z in self.vertices]
        lines += [f"vt {u:.6f} {v:.6f}" for u, v in self.uvs]
        corners = np.stack((self.faces + 1, self.face_uvs + 1), axis=2)
        lines += ["f " + " ".join(f"{v}/{t}" for v, t in face) for face in corners.tolist()]
        return "\n".join(lines) + "\n"

    def write_obj(self, path: Path, *, name: str = "mesh") -> None:
        """Write the mesh as an OBJ file."""
        path.write_text(self.to_obj(name=name), encoding="utf-8")

    def write_render_obj(self, path: Path) -> None:
        """Write `render_arrays` as OBJ (`v`, `vt`, `vn`, `f v/vt/vn`; 9 significant digits).

        What a renderer loads from a file: one uv and one smooth normal per vertex.
        """
        vertices, indices, uvs, normals = self.render_arrays()
        corners = np.repeat(indices.reshape(-1, 3) + 1, 3, axis=1)
        faces = ("f %d/%d/%d %d/%d/%d %d/%d/%d\n" * len(corners)) % tuple(corners.ravel().tolist())
        text = _obj_rows("v", vertices) + _obj_rows("vt", uvs) + _obj_rows("vn", normals) + faces
        path.write_text(text, encoding="ascii")

    def write_stl(self, path: Path) -> None:
        """Write the triangles as a binary STL file (normals left zero: loaders recompute)."""
        record = np.dtype([("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])
        data = np.zeros(self.n_faces, dtype=record)
        data["corners"] = self.vertices[self.faces]
        with path.open("wb") as out:
            out.write(b"prunebot vine mesh".ljust(80, b" "))
            out.write(np.uint32(self.n_faces).tobytes())
            out.write(data.tobytes())

    def vertex_normals(self) -> FloatArray:
        """Area-weighted unit normals per vertex, shape (n, 3)."""
        a, b, c = (self.vertices[self.faces[:, k]] for k in range(3))
        face_normals = np.cross(b - a, c - a)
        normals = np.zeros_like(self.vertices)
        for k in range(3):
            np.add.at(normals, self.faces[:, k], face_normals)
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        return np.asarray(normals / np.maximum(length, 1e-12), dtype=np.float64)

    def render_arrays(self) -> tuple[FloatArray, IntArray, FloatArray, FloatArray]:
        """Per-corner-unique arrays for a renderer: vertices, flat indices, uvs, normals.

        A renderer wants one uv per vertex, so each distinct (position, uv) pair becomes a
        vertex of its own; normals are still those of the shared position (smooth across
        texture seams).
        """
        n_uv = max(int(self.uvs.shape[0]), 1)
        keys = self.faces.ravel() * n_uv + self.face_uvs.ravel()
        unique, inverse = np.unique(keys, return_inverse=True)
        vertex, uv = unique // n_uv, unique % n_uv
        normals = self.vertex_normals()
        return (
            self.vertices[vertex],
            inverse.reshape(-1).astype(np.int64),
            self.uvs[uv],
            normals[vertex],
        )


def _obj_rows(tag: str, values: FloatArray) -> str:
    """OBJ lines `tag x y [z]` for each row of `values` (9 significant digits)."""
    rows = np.asarray(values, dtype=float)
    line = tag + " %.9g" * rows.shape[1] + "\n"
    text: str = (line * len(rows)) % tuple(rows.ravel().tolist())
    return text


def concatenate(meshes: Sequence[TriMesh]) -> TriMesh:
    """One mesh holding several (each stays a closed surface of its own)."""
    if not meshes:
        raise InvalidInputError("nothing to concatenate")
    v_offset = np.cumsum([0] + [m.vertices.shape[0] for m in meshes])[:-1]
    t_offset = np.cumsum([0] + [m.uvs.shape[0] for m in meshes])[:-1]
    return TriMesh(
        np.concatenate([m.vertices for m in meshes]),
        np.concatenate([m.faces + o for m, o in zip(meshes, v_offset, strict=True)]),
        np.concatenate([m.uvs for m in meshes]),
        np.concatenate([m.face_uvs + o for m, o in zip(meshes, t_offset, strict=True)]),
    )


@dataclass(frozen=True)
class WatertightReport:
    """Edge statistics of a mesh.

    Attributes:
        n_edges: distinct undirected edges.
        open_edges: edges in only one face.
        overused_edges: edges in more than two faces.
        inconsistent_edges: edges two faces traverse in the same direction.

    """

    n_edges: int
    open_edges: int
    overused_edges: int
    inconsistent_edges: int

    @property
    def watertight(self) -> bool:
        """Every edge in exactly two faces, traversed once each way."""
        return self.open_edges == 0 and self.overused_edges == 0 and self.inconsistent_edges == 0


def check_watertight(faces: IntArray) -> WatertightReport:
    """Count open, over-used and inconsistently oriented edges of a triangle list."""
    f = np.asarray(faces, dtype=np.int64)
    directed = np.concatenate((f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]))
    undirected = np.sort(directed, axis=1)
    _, counts = np.unique(undirected, axis=0, return_counts=True)
    directed_unique, directed_counts = np.unique(directed, axis=0, return_counts=True)
    reversed_edges = directed_unique[:, ::-1]
    has_reverse = _rows_in(reversed_edges, directed_unique)
    return WatertightReport(
        n_edges=int(counts.size),
        open_edges=int(np.count_nonzero(counts == 1)),
        overused_edges=int(np.count_nonzero(counts > 2)),
        inconsistent_edges=int(np.count_nonzero(directed_counts > 1))
        + int(np.count_nonzero(~has_reverse & (directed_counts == 1)))
        - int(np.count_nonzero(counts == 1)),
    )


def _rows_in(rows: IntArray, table: IntArray) -> NDArray[np.bool_]:
    width = int(max(rows.max(initial=0), table.max(initial=0))) + 1
    keys = rows[:, 0] * width + rows[:, 1]
    table_keys = np.sort(table[:, 0] * width + table[:, 1])
    found = np.searchsorted(table_keys, keys)
    found = np.clip(found, 0, max(table_keys.size - 1, 0))
    return np.asarray(table_keys[found] == keys) if table_keys.size else np.zeros(len(rows), bool)


# --- builders ----------------------------------------------------------------------------------


def _perpendicular(t: FloatArray) -> FloatArray:
    helper = np.array([1.0, 0.0, 0.0]) if abs(t[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    n = helper - np.dot(helper, t) * t
    return np.asarray(n / np.linalg.norm(n), dtype=np.float64)


def _resample(tube: Tube, max_spacing: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    s = arc_lengths(tube.points)
    length = float(s[-1])
    rings = max(2, math.ceil(length / max_spacing) + 1)
    s_new = np.linspace(0.0, length, rings)
    points = np.stack([np.interp(s_new, s, tube.points[:, k]) for k in range(3)], axis=1)
    return points, np.interp(s_new, s, tube.radii), s_new


def _transport_frames(points: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Tangents and parallel-transported normals and binormals along a polyline."""
    d = np.diff(points, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    tangents = np.empty_like(points)
    tangents[0], tangents[-1] = d[0], d[-1]
    if len(points) > 2:
        mid = d[:-1] + d[1:]
        norms = np.linalg.norm(mid, axis=1, keepdims=True)
        tangents[1:-1] = np.where(norms > 1e-9, mid / np.maximum(norms, 1e-12), d[1:])
    normals = np.empty_like(points)
    normals[0] = _perpendicular(tangents[0])
    for i in range(1, len(points)):
        n = normals[i - 1] - np.dot(normals[i - 1], tangents[i]) * tangents[i]
        norm = np.linalg.norm(n)
        normals[i] = n / norm if norm > 1e-9 else _perpendicular(tangents[i])
    return tangents, normals, np.cross(tangents, normals)


def tube_mesh(tube: Tube, *, sides: int, max_ring_spacing_m: float) -> TriMesh:
    """A closed tube around the centreline: rings of `sides` vertices and two flat caps.

    Texture: u goes once around the tube, v runs along it at the same scale (one unit of v per
    circumference at the mean radius), so the bark texture is not stretched.
    """
    if sides < 3:
        raise InvalidInputError(f"a tube needs at least 3 sides, got {sides}")
    points, radii, s = _resample(tube, max_ring_spacing_m)
    _, normals, binormals = _transport_frames(points)
    theta = 2.0 * math.pi * np.arange(sides) / sides
    ring = np.cos(theta)[None, :, None] * normals[:, None, :] + (
        np.sin(theta)[None, :, None] * binormals[:, None, :]
    )
    rings = points[:, None, :] + radii[:, None, None] * ring
    n_rings = len(points)
    vertices = np.concatenate((rings.reshape(-1, 3), points[[0, -1]]))
    start_centre, end_centre = n_rings * sides, n_rings * sides + 1

    grid_i, grid_j = np.meshgrid(np.arange(n_rings - 1), np.arange(sides), indexing="ij")
    i, j = grid_i.ravel(), grid_j.ravel()
    a, b = i * sides + j, i * sides + (j + 1) % sides
    c, d = (i + 1) * sides + (j + 1) % sides, (i + 1) * sides + j
    side_faces = np.concatenate((np.stack((a, b, c), 1), np.stack((a, c, d), 1)))
    k = np.arange(sides)
    start_cap = np.stack((np.full(sides, start_centre), (k + 1) % sides, k), 1)
    last = (n_rings - 1) * sides
    end_cap = np.stack((np.full(sides, end_centre), last + k, last + (k + 1) % sides), 1)
    faces = np.concatenate((side_faces, start_cap, end_cap)).astype(np.int64)

    circumference = 2.0 * math.pi * float(np.mean(radii))
    u = np.arange(sides + 1) / sides
    v = s / circumference
    uvs = np.stack(np.meshgrid(u, v, indexing="xy"), axis=-1).reshape(-1, 2)  # (ring, u)
    ua, ub = i * (sides + 1) + j, i * (sides + 1) + j + 1
    uc, ud = (i + 1) * (sides + 1) + j + 1, (i + 1) * (sides + 1) + j
    side_uvs = np.concatenate((np.stack((ua, ub, uc), 1), np.stack((ua, uc, ud), 1)))
    centre_uv = len(uvs)
    uvs = np.concatenate((uvs, [[0.5, 0.0]]))
    start_uv = np.stack((np.full(sides, centre_uv), k + 1, k), 1)
    lu = (n_rings - 1) * (sides + 1)
    end_uv = np.stack((np.full(sides, centre_uv), lu + k, lu + k + 1), 1)
    face_uvs = np.concatenate((side_uvs, start_uv, end_uv)).astype(np.int64)
    return _outward(TriMesh(vertices, faces, uvs, face_uvs))


def node_mesh(node: Node, *, rings: int, sides: int) -> TriMesh:
    """The node swelling: an ellipsoid around the cane axis with a bud bump on one side."""
    t = node.tangent / np.linalg.norm(node.tangent)
    e1 = node.bud_direction - np.dot(node.bud_direction, t) * t
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(t, e1)
    half_length = node.length_m / 2.0
    phi = math.pi * np.arange(1, rings) / rings  # polar angle from +t
    theta = 2.0 * math.pi * np.arange(sides) / sides
    P, Th = np.meshgrid(phi, theta, indexing="ij")
    bump = node.bud_height_m * np.clip(np.cos(Th), 0.0, None) ** 6 * np.sin(P) ** 6
    radial = node.radius_m * np.sin(P) + bump
    axial = half_length * np.cos(P) + 0.5 * bump  # the bud points a little up the cane
    body = (
        node.position
        + axial[..., None] * t
        + radial[..., None] * (np.cos(Th)[..., None] * e1 + np.sin(Th)[..., None] * e2)
    ).reshape(-1, 3)
    vertices = np.concatenate(
        (body, [node.position + half_length * t, node.position - half_length * t])
    )
    n_body = body.shape[0]
    top, bottom = n_body, n_body + 1
    faces = []
    k = np.arange(sides)
    faces.append(np.stack((np.full(sides, top), k, (k + 1) % sides), 1))
    for r in range(rings - 2):
        a, b = r * sides + k, r * sides + (k + 1) % sides
        c, d = (r + 1) * sides + (k + 1) % sides, (r + 1) * sides + k
        faces += [np.stack((a, d, c), 1), np.stack((a, c, b), 1)]
    last = (rings - 2) * sides
    faces.append(np.stack((np.full(sides, bottom), last + (k + 1) % sides, last + k), 1))
    face_array = np.concatenate(faces).astype(np.int64)
    u = (np.arange(vertices.shape[0]) % sides) / sides
    v = np.concatenate((np.repeat(phi / math.pi, sides), [0.0, 1.0]))
    uvs = np.stack((u, v), axis=1)
    return _outward(TriMesh(vertices, face_array, uvs, face_array.copy()))


def box_mesh(*, centre: FloatArray, size: FloatArray, uv_scale_m: float = 0.0) -> TriMesh:
    """An axis-aligned box; each face textured on its own (u, v repeat every `uv_scale_m`)."""
    c, half = np.asarray(centre, dtype=np.float64), np.asarray(size, dtype=np.float64) / 2.0
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    vertices = c + corners * half
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces: list[list[int]] = []
    face_uvs: list[list[int]] = []
    uvs: list[list[float]] = []
    for q in quads:
        base = len(uvs)
        extent = vertices[list(q)]
        span = np.ptp(extent, axis=0)
        axes = np.argsort(span)[::-1][:2]
        scale = uv_scale_m if uv_scale_m > 0 else max(float(span[axes[0]]), 1e-9)
        for corner in q:
            p = vertices[corner] - vertices[q[0]]
            uvs.append([abs(p[axes[0]]) / scale, abs(p[axes[1]]) / scale])
        faces += [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]
        face_uvs += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return _outward(
        TriMesh(vertices, np.array(faces, np.int64), np.array(uvs), np.array(face_uvs, np.int64))
    )


def post_mesh(post: Post) -> TriMesh:
    """A square timber post standing on the ground."""
    return box_mesh(
        centre=np.array([post.x_m, post.y_m, post.height_m / 2.0]),
        size=np.array([post.width_m, post.width_m, post.height_m]),
        uv_scale_m=0.3,
    )


def wire_mesh(wire: Wire, *, sides: int = 6) -> TriMesh:
    """A straight wire as a thin tube."""
    points = np.array([[wire.x_m, wire.y0_m, wire.z_m], [wire.x_m, wire.y1_m, wire.z_m]])
    tube = Tube(points, np.full(2, wire.diameter_m / 2.0))
    return tube_mesh(tube, sides=sides, max_ring_spacing_m=0.1)


def _outward(mesh: TriMesh) -> TriMesh:
    return mesh.flipped() if mesh.signed_volume() < 0 else mesh

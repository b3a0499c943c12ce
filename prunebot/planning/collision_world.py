"""`CollisionChecker`: the robot + shear against the vine and trellis, and against itself, on coal.

The robot's collision geometries are placed along a whole path at once (`geometry_placements`:
batched forward kinematics of Pinocchio's model). The broad phase is numpy: the obstacle pieces
(`vine_obstacles`, packed by `obstacle_set`) whose bounding spheres meet a geometry's bounding
sphere, then whose spheres come within the clearance margin of the geometry's oriented bounding
box. Coal tests the surviving pairs, and non-adjacent robot links against each other (links on the
same joint or on a parent/child joint pair are skipped, and so are pairs already in contact at the
home configuration, as a fixed allowed-collision list).

`tool_collisions` checks the shear alone (the geometries rigid with the TCP) at TCP poses, with no
arm configuration: what rules a cut pose out before any inverse kinematics.

A contact closer than `margin` counts as a collision (coal's security margin).

Exception zone: during the approach, the cut and the retreat of one target, the shear's jaws may
touch the target cane near the cut. `exception_zone(...)` builds the obstacle set the jaws are
checked against for that cut: exemptible vine pieces within `radius` of the cut point (and on the
target cane when pieces carry a cane id) are removed; mesh chunks lose the triangles whose bounding
sphere lies within the radius (a triangle larger than the radius is never exempted, so coarse
meshes err on the side of a collision). Every other robot geometry is still checked against the
whole scene.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING

import coal
import numpy as np
import pinocchio as pin

from prunebot.errors import InvalidInputError
from prunebot.planning.geometry_placements import GeometryPlacements
from prunebot.planning.obstacle_set import ObstacleSet
from prunebot.planning.vine_obstacles import ObstaclePiece, VineObstacles, mesh_piece
from prunebot.robot.model import Robot

if TYPE_CHECKING:
    from prunebot.planning.planning_settings import CollisionSettings

logger = logging.getLogger(__name__)

DEFAULT_JAW_GEOMETRIES = ("shear_blade", "shear_anvil")
"""Name prefixes of the robot geometries the exception zone applies to (the shear's jaws)."""

_SELF = 2
"""The test kind of a robot-robot pair (kinds 0 and 1: the scene, the exception zone's set)."""
_NO_TESTS = np.zeros((0, 4), dtype=np.int64)


@dataclass(frozen=True)
class ExceptionZone:
    """Where a cut lets the jaws touch the target cane.

    Attributes:
        target_id: the cut it belongs to.
        p_base_cut: the cut point [m], shape (3,).
        radius: the zone's radius [m].
        cane_id: the target cane (pieces of other canes are never exempt).
        jaw_obstacles: what the jaws are checked against inside this zone.
        exempt: names of the pieces exempted (whole or in part).

    """

    target_id: str
    p_base_cut: np.ndarray
    radius: float
    cane_id: str | None
    jaw_obstacles: ObstacleSet
    exempt: tuple[str, ...]


@dataclass(frozen=True)
class Throat:
    """The space between the open jaws, in the TCP frame: what a closing cuts.

    A box about the blade plane (y = 0): |x| <= `opening_m` / 2 across the closing direction,
    |y| <= `thickness_m` / 2 and z in `depth_m` along the approach. The validator judges a cut
    by the same rectangle in the plane (`cut.jaw_opening_m`, `cut.jaw_depth_m`); the thickness
    is a margin about it.

    """

    opening_m: float = 0.030
    thickness_m: float = 0.004
    depth_m: tuple[float, float] = (-0.015, 0.025)

    def is_crossed_by(self, points_tcp: np.ndarray, radii_m: np.ndarray) -> bool:
        """Whether a centre line (TCP frame, (K, 3)) of these radii (K,) is cut by a closing.

        It must cross the blade plane inside the throat's rectangle: between two of its points,
        where y changes sign, within the opening and the depth (each grown by the radius there).
        A line that only comes near the plane, or crosses it beyond its last point, is not cut.
        """
        y = points_tcp[:, 1]
        z0, z1 = self.depth_m
        for k in np.flatnonzero(y[:-1] * y[1:] <= 0.0):
            span = y[k] - y[k + 1]
            t = 0.5 if span == 0.0 else float(y[k] / span)
            crossing = points_tcp[k] + t * (points_tcp[k + 1] - points_tcp[k])
            radius = float(radii_m[k] + t * (radii_m[k + 1] - radii_m[k]))
            if abs(crossing[0]) <= self.opening_m / 2.0 + radius and (
                z0 - radius <= crossing[2] <= z1 + radius
            ):
                return True
        return False

    def box(self) -> tuple[coal.Box, np.ndarray]:
        """The coal box and its centre in the TCP frame [m], shape (3,)."""
        z0, z1 = self.depth_m
        box = coal.Box(self.opening_m, self.thickness_m, z1 - z0)
        return box, np.array([0.0, 0.0, (z0 + z1) / 2.0])


@dataclass(frozen=True)
class Contact:
    """A collision found by the checker: the robot geometry and what it touches."""

    robot_geometry: str
    other: str
    other_cane_id: str | None = None

    def __str__(self) -> str:
        """`robot part <-> obstacle`."""
        return f"{self.robot_geometry} <-> {self.other}"

    @property
    def obstacle_label(self) -> str:
        """What was hit, as a grower names it: `cane 4`, else the piece's group (`trellis`)."""
        if self.other_cane_id is not None:
            return f"cane {self.other_cane_id}"
        return self.other.split("/")[0]


class CollisionChecker:
    """Collision and distance queries of one robot in one scene. One instance per thread."""

    def __init__(
        self,
        robot: Robot,
        obstacles: VineObstacles | None = None,
        *,
        margin: float = 0.005,
        jaw_geometries: tuple[str, ...] = DEFAULT_JAW_GEOMETRIES,
        self_collision: bool = True,
        convex_hulls: bool = True,
        throat: Throat | None = None,
    ) -> None:
        """Prepare the checker; `margin` [m] is the clearance below which a contact counts.

        `throat` is the jaws' opening (`throat_contacts`; default `Throat()`).

        With `convex_hulls`, each robot mesh is replaced by its convex hull against the scene: a
        superset of the mesh (so no collision is missed) that coal tests much faster than the
        triangle mesh. The robot against itself is always checked on the meshes: the hulls of
        two links folded towards each other overlap where the links do not.
        """
        if margin < 0:
            raise InvalidInputError(f"margin must be >= 0, got {margin}")
        self.robot = robot
        self.obstacles = obstacles or VineObstacles()
        self.margin = margin
        self.checks = 0
        self._placements = GeometryPlacements(robot)
        objects = robot.collision_model.geometryObjects
        self._meshes = [obj.geometry for obj in objects]
        self._geometries = [_convex_hull(g) if convex_hulls else g for g in self._meshes]
        self._names = [obj.name for obj in objects]
        self._local_centre, self._local_half = _local_boxes(self._geometries)
        self._is_jaw = np.array([name.startswith(jaw_geometries) for name in self._names])
        self._obstacles = ObstacleSet.of(self.obstacles.pieces, robot.T_world_base)
        self._request = coal.CollisionRequest()
        self._request.security_margin = margin
        self._result = coal.CollisionResult()
        pairs = self._allowed_self_pairs() if self_collision else []
        self._self_pairs = np.array(pairs, dtype=np.int64).reshape(-1, 2)
        self._tool_radius = self._tcp_reach()
        self.throat = throat or Throat()
        self._throat, self._throat_centre = self.throat.box()
        self._throat_radius = float(np.linalg.norm(self._throat.halfSide))
        self._exact = coal.CollisionRequest()  # no margin: the throat is the jaws' opening

    # -- queries --------------------------------------------------------------------------------

    @classmethod
    def from_settings(
        cls, robot: Robot, obstacles: VineObstacles, settings: CollisionSettings
    ) -> CollisionChecker:
        """A checker with the margin, jaws, self-collision and hull choice of `settings`."""
        return cls(
            robot,
            obstacles,
            margin=settings.margin_m,
            jaw_geometries=settings.jaw_geometries,
            self_collision=settings.self_collision,
            convex_hulls=settings.convex_hulls,
        )

    def in_collision(self, q: np.ndarray, zone: ExceptionZone | None = None) -> bool:
        """Whether configuration `q` collides (with the scene or with itself)."""
        return self.contact(q, zone) is not None

    def contact(self, q: np.ndarray, zone: ExceptionZone | None = None) -> Contact | None:
        """The first collision found at `q`, or None when `q` is collision-free."""
        found = self.path_contact(np.asarray(q, dtype=float)[None, :], zone)
        return None if found is None else found[1]

    def path_contact(
        self, path: np.ndarray, zone: ExceptionZone | None = None
    ) -> tuple[int, Contact] | None:
        """The first configuration of `path` (K, nq) in collision, with its contact; None if free.

        The whole path is placed and culled together (batched numpy kinematics and bounding
        volumes), then coal tests the surviving pairs in the order of the path.
        """
        path = np.asarray(path, dtype=float).reshape(-1, self.robot.nq)
        self.checks += len(path)
        rotations, translations = self._placements.along(path)
        scenes = self._scene_rows(zone)
        found = self._contacts(rotations, translations, scenes, with_self=True, first_only=True)
        return found[0] if found else None

    def tool_collisions(
        self, T_base_tcp: list[pin.SE3], zone: ExceptionZone | None = None
    ) -> np.ndarray:
        """Whether the geometries rigid with the TCP hit the scene at each TCP pose, (K,) bool.

        See `tool_contacts`.
        """
        return np.array([c is not None for c in self.tool_contacts(T_base_tcp, zone)], dtype=bool)

    def tool_scene(self, p_base: np.ndarray, reach_m: float) -> ObstacleSet:
        """The pieces the tool can touch with its TCP within `reach_m` [m] of `p_base` [m].

        The geometries rigid with the TCP lie within a fixed distance of it (their bounding
        spheres, the margin included); pieces whose bounding sphere lies farther from the point
        than that plus `reach_m` cannot meet them. `tool_contacts` given this set finds the
        same contacts as with the whole scene, over fewer pieces.
        """
        scene = self._obstacles
        p_world = self.robot.T_world_base.act(np.asarray(p_base, dtype=float))
        gap = np.linalg.norm(scene.centre - p_world, axis=1) - scene.bounding_radius
        return scene.subset(np.flatnonzero(gap <= self._tool_radius + reach_m))

    def tool_contacts(
        self,
        T_base_tcp: list[pin.SE3],
        zone: ExceptionZone | None = None,
        scene: ObstacleSet | None = None,
    ) -> list[Contact | None]:
        """The first contact of the geometries rigid with the TCP at each TCP pose, or None.

        Only the tool and the last link are placed (`GeometryPlacements.at_tcp`), with no arm
        configuration: a collision here is one at every configuration holding the TCP at that
        pose, so it rules a pose out before any inverse kinematics. Self-collision is not
        checked (that needs the arm). `scene` (`tool_scene` around the poses) stands in for
        the whole scene of the geometries other than the jaws.
        """
        world = [self.robot.T_world_base * T for T in T_base_tcp]
        rotations, translations = self._placements.at_tcp(
            np.array([T.rotation for T in world]).reshape(-1, 3, 3),
            np.array([T.translation for T in world]).reshape(-1, 3),
        )
        rigid = self._placements.rigid_with_tcp
        scenes = [(s, rows[np.isin(rows, rigid)]) for s, rows in self._scene_rows(zone)]
        if scene is not None:
            scenes[0] = (scene, scenes[0][1])
        found: list[Contact | None] = [None] * len(world)
        for k, contact in self._contacts(
            rotations, translations, scenes, with_self=False, first_only=False
        ):
            found[k] = contact
        return found

    def throat_contacts(
        self, T_base_tcp: list[pin.SE3], zone: ExceptionZone
    ) -> list[list[Contact]]:
        """What lies between the open jaws (`Throat`) at each TCP pose besides the target cane.

        The throat is tested against the jaws' obstacles of `zone`, the scene without the
        target cane near its cut: whatever is found there (another cane, a node, the cordon, a
        wire) would be cut too. Every piece found is listed, as a contact of the robot
        geometry `throat`.
        """
        scene = zone.jaw_obstacles
        found: list[list[Contact]] = [[] for _ in T_base_tcp]
        if not scene.pieces or not T_base_tcp:
            return found
        placements = [self.robot.T_world_base * T for T in T_base_tcp]
        centres = np.array([T.act(self._throat_centre) for T in placements])
        radii = np.full(len(centres), self._throat_radius)
        query, piece = scene.near(centres, radii)
        for k, j in zip(query.tolist(), piece.tolist(), strict=True):
            placed = coal.Transform3s(placements[k].rotation, centres[k])
            self._result.clear()
            other = scene.pieces[j]
            if coal.collide(
                self._throat, placed, other.geometry, scene.transforms[j], self._exact, self._result
            ):
                found[k].append(Contact("throat", other.name, other.cane_id))
        return found

    def min_distance(self, q: np.ndarray, zone: ExceptionZone | None = None) -> float:
        """Smallest distance [m] between the robot and the scene at `q` (negative: penetration).

        Pieces whose bounding boxes are more than 0.5 m from a robot geometry's contribute that
        box gap as a lower bound; inf for an empty scene.
        """
        rotations, translations, placements = self._placed_at(q)
        lo, hi = self._world_boxes(rotations, translations)
        best = np.inf
        request, result = coal.DistanceRequest(), coal.DistanceResult()
        for scene, rows in self._scene_rows(zone):
            if not scene.pieces:
                continue
            for row in rows:
                gap = _box_gap(lo[row], hi[row], scene.aabb_min, scene.aabb_max)
                near = np.flatnonzero(gap < 0.5)
                if len(near) < len(gap):
                    best = min(best, float(np.min(np.delete(gap, near))))
                for k in near:
                    result.clear()
                    coal.distance(
                        self._geometries[row],
                        placements[row],
                        scene.pieces[k].geometry,
                        scene.transforms[k],
                        request,
                        result,
                    )
                    best = min(best, float(result.min_distance))
        return float(best)

    def exception_zone(
        self, *, target_id: str, p_base_cut: np.ndarray, radius: float, cane_id: str | None
    ) -> ExceptionZone:
        """The exception zone of a cut: the jaws' obstacle set with the cut's neighbourhood out."""
        scene = self._obstacles
        p_world = self.robot.T_world_base.act(np.asarray(p_base_cut, dtype=float))
        reach = np.linalg.norm(scene.centre - p_world, axis=1) - scene.bounding_radius
        keep = np.ones(len(scene.pieces), dtype=bool)
        cropped: list[ObstaclePiece] = []
        exempt: list[str] = []
        for index in np.flatnonzero(reach < radius):
            piece = scene.pieces[int(index)]
            if not _may_exempt(piece, p_base_cut, radius, cane_id):
                continue
            keep[index] = False
            exempt.append(piece.name)
            if piece.faces is not None:
                kept_part = _crop_mesh(piece, p_base_cut, radius)
                if kept_part is not None:
                    cropped.append(kept_part)
        jaw_obstacles = scene.subset(np.flatnonzero(keep), tuple(cropped))
        return ExceptionZone(
            target_id=target_id,
            p_base_cut=np.asarray(p_base_cut, dtype=float),
            radius=radius,
            cane_id=cane_id,
            jaw_obstacles=jaw_obstacles,
            exempt=tuple(exempt),
        )

    # -- internals ------------------------------------------------------------------------------

    def _tcp_reach(self) -> float:
        """Farthest reach [m] of a geometry rigid with the TCP from it (bounding sphere, margin)."""
        rows = self._placements.rigid_with_tcp
        if len(rows) == 0:
            return 0.0
        rotations, translations = self._placements.at_tcp(np.eye(3)[None], np.zeros((1, 3)))
        centres = np.einsum("gab,gb->ga", rotations[0, rows], self._local_centre[rows])
        centres += translations[0, rows]
        spans = np.linalg.norm(centres, axis=1) + np.linalg.norm(self._local_half[rows], axis=1)
        return float(np.max(spans)) + self.margin

    def _placed_at(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[coal.Transform3s]]:
        """Rotations (G, 3, 3), translations (G, 3) and coal placements of the geometries at q."""
        rotations, translations = self._placements.along(q)
        transforms = [
            coal.Transform3s(R, t) for R, t in zip(rotations[0], translations[0], strict=True)
        ]
        return rotations[0], translations[0], transforms

    def _world_boxes(
        self, rotations: np.ndarray, translations: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """World bounding boxes of the robot geometries, inflated by the margin, (G, 3) each."""
        count = len(rotations) // len(self._geometries)
        local_centre = np.tile(self._local_centre, (count, 1))[:, :, None]
        local_half = np.tile(self._local_half, (count, 1))[:, :, None]
        centre = np.matmul(rotations, local_centre)[:, :, 0] + translations
        half = np.matmul(np.abs(rotations), local_half)[:, :, 0] + self.margin
        return centre - half, centre + half

    def _contacts(
        self,
        rotations: np.ndarray,
        translations: np.ndarray,
        scenes: list[tuple[ObstacleSet, np.ndarray]],
        *,
        with_self: bool,
        first_only: bool,
    ) -> list[tuple[int, Contact]]:
        """Contacts among placements (K, G): the first one, or the first of each configuration.

        The pairs that survive the cull are tested with coal in path order; `with_self` also
        tests the robot against itself (placements of the whole arm).
        """
        found = [
            self._scene_candidates(rotations, translations, scene, rows, kind)
            for kind, (scene, rows) in enumerate(scenes)
        ]
        if with_self:
            found.append(self._self_candidates(rotations, translations))
        tests = np.concatenate(found)
        tests = tests[np.lexsort(tests.T[::-1])]  # by configuration, then kind, i, j
        placed: dict[tuple[int, int], coal.Transform3s] = {}

        def transform(k: int, i: int) -> coal.Transform3s:
            if (k, i) not in placed:
                placed[k, i] = coal.Transform3s(rotations[k, i], translations[k, i])
            return placed[k, i]

        contacts: list[tuple[int, Contact]] = []
        for k, kind, i, j in tests.tolist():
            if contacts and contacts[-1][0] == k:
                continue
            if kind == _SELF:
                hit, other = self._self_collide(i, j, transform(k, i), transform(k, j))
                cane_id = None
            else:
                scene = scenes[kind][0]
                piece = scene.pieces[j]
                hit = self._collide(
                    self._geometries[i], transform(k, i), piece.geometry, scene.transforms[j]
                )
                other = piece.name
                cane_id = piece.cane_id
            if hit:
                contacts.append((k, Contact(self._names[i], other, cane_id)))
                if first_only:
                    break
        return contacts

    def _scene_rows(self, zone: ExceptionZone | None) -> list[tuple[ObstacleSet, np.ndarray]]:
        """Which robot geometries are checked against which obstacle set."""
        all_rows = np.arange(len(self._geometries))
        if zone is None:
            return [(self._obstacles, all_rows)]
        return [
            (self._obstacles, all_rows[~self._is_jaw]),
            (zone.jaw_obstacles, all_rows[self._is_jaw]),
        ]

    def _scene_candidates(
        self,
        rotations: np.ndarray,
        translations: np.ndarray,
        scene: ObstacleSet,
        rows: np.ndarray,
        kind: int,
    ) -> np.ndarray:
        """(k, kind, geometry, piece) rows (M, 4) whose piece's bounding sphere meets the box.

        `rotations` (K, G, 3, 3) and `translations` (K, G, 3) place the robot geometries; only the
        geometries in `rows` are tested against `scene`.
        """
        if not scene.pieces or len(rows) == 0:
            return _NO_TESTS
        R = rotations[:, rows].reshape(-1, 3, 3)
        t = translations[:, rows].reshape(-1, 3)
        local_centre = np.tile(self._local_centre[rows], (len(rotations), 1))
        local_half = np.tile(self._local_half[rows], (len(rotations), 1))
        centres = np.matmul(R, local_centre[:, :, None])[:, :, 0] + t
        radii = np.linalg.norm(local_half, axis=1) + self.margin
        query, piece = scene.near(centres, radii)
        if len(query) == 0:
            return _NO_TESTS
        offset = (scene.centre[piece] - t[query])[:, None, :]
        local = np.matmul(offset, R[query])[:, 0, :] - local_centre[query]
        outside = np.maximum(np.abs(local) - local_half[query], 0.0)
        gap = np.sqrt((outside * outside).sum(axis=1)) - scene.bounding_radius[piece]
        close = gap <= self.margin
        k, g = np.divmod(query[close], len(rows))
        return np.column_stack((k, np.full_like(k, kind), rows[g], piece[close]))

    def _self_candidates(self, rotations: np.ndarray, translations: np.ndarray) -> np.ndarray:
        """(k, SELF, i, j) rows (M, 4): robot pairs whose world boxes overlap at configuration k."""
        if len(self._self_pairs) == 0:
            return _NO_TESTS
        K, G = rotations.shape[:2]
        lo, hi = self._world_boxes(rotations.reshape(-1, 3, 3), translations.reshape(-1, 3))
        lo, hi = lo.reshape(K, G, 3), hi.reshape(K, G, 3)
        first, second = self._self_pairs[:, 0], self._self_pairs[:, 1]
        overlap = np.all(lo[:, first] <= hi[:, second], axis=2) & np.all(
            lo[:, second] <= hi[:, first], axis=2
        )
        ks, ps = np.nonzero(overlap)
        return np.column_stack((ks, np.full_like(ks, _SELF), first[ps], second[ps]))

    def _collide(self, g1: object, T1: object, g2: object, T2: object) -> bool:
        self._result.clear()
        return bool(coal.collide(g1, T1, g2, T2, self._request, self._result))

    def _self_collide(self, i: int, j: int, T_i: object, T_j: object) -> tuple[bool, str]:
        """Whether robot geometries i and j touch: their hulls first, then their meshes.

        A hull holds its mesh, so hulls apart means meshes apart; only hulls that meet are
        tested on the meshes (slower, exact).
        """
        if not self._collide(self._geometries[i], T_i, self._geometries[j], T_j):
            return False, self._names[j]
        return self._collide(self._meshes[i], T_i, self._meshes[j], T_j), self._names[j]

    def _allowed_self_pairs(self) -> list[tuple[int, int]]:
        """Non-adjacent robot geometry pairs that are not already in contact at home."""
        objects = self.robot.collision_model.geometryObjects
        parents = self.robot.model.parents
        pairs = []
        for i in range(len(objects)):
            for j in range(i + 1, len(objects)):
                a, b = objects[i].parentJoint, objects[j].parentJoint
                if a == b or parents[a] == b or parents[b] == a:
                    continue
                pairs.append((i, j))
        _, _, placements = self._placed_at(self.robot.q_home)
        allowed = []
        for i, j in pairs:
            if self._collide(self._meshes[i], placements[i], self._meshes[j], placements[j]):
                logger.info(
                    "%s and %s touch at home: their contact is not checked",
                    self._names[i],
                    self._names[j],
                )
                continue
            allowed.append((i, j))
        return allowed


def _convex_hull(geometry: object) -> object:
    """The convex hull of a BVH mesh (computed by qhull); other shapes unchanged.

    Not `buildConvexRepresentation`: that wraps the mesh's own vertices and triangles as a
    `Convex` without making them convex, and GJK's support search over a non-convex polytope's
    neighbour graph can stop at a local extreme and miss a collision (a UR5 forearm 3 mm inside
    a cane was reported 7.5 mm clear).
    """
    if not isinstance(geometry, coal.BVHModelBase):
        return geometry
    geometry.buildConvexHull(True, "Qt")
    return geometry.convex


def _local_boxes(geometries: list[object]) -> tuple[np.ndarray, np.ndarray]:
    """Centre and half extents of each geometry's local bounding box, shapes (G, 3)."""
    centres, halves = [], []
    for geometry in geometries:
        geometry.computeLocalAABB()  # type: ignore[attr-defined]
        box = geometry.aabb_local  # type: ignore[attr-defined]
        lo, hi = np.array(box.min_), np.array(box.max_)
        centres.append((lo + hi) / 2.0)
        halves.append((hi - lo) / 2.0)
    return np.array(centres), np.array(halves)


def _box_gap(lo: np.ndarray, hi: np.ndarray, lows: np.ndarray, highs: np.ndarray) -> np.ndarray:
    """Distances [m] between one box and many boxes (0 where they overlap), shape (M,)."""
    gap = np.maximum(np.maximum(lows - hi, lo - highs), 0.0)
    distances: np.ndarray = np.linalg.norm(gap, axis=1)
    return distances


def _may_exempt(
    piece: ObstaclePiece, p_base_cut: np.ndarray, radius: float, cane_id: str | None
) -> bool:
    if not piece.exemptible:
        return False
    if piece.cane_id is not None and cane_id is not None and piece.cane_id != cane_id:
        return False
    return piece.distance_to_point(p_base_cut) < radius


def _crop_mesh(piece: ObstaclePiece, p_base_cut: np.ndarray, radius: float) -> ObstaclePiece | None:
    """The mesh chunk without the triangles whose bounding sphere lies within `radius`."""
    if piece.vertices is None or piece.faces is None:
        return None
    corners = piece.vertices[piece.faces]
    centroid = corners.mean(axis=1)
    spread = np.max(np.linalg.norm(corners - centroid[:, None, :], axis=2), axis=1)
    inside = (np.linalg.norm(centroid - p_base_cut, axis=1) + spread < radius) & (spread < radius)
    if not np.any(inside):
        return piece
    faces = piece.faces[~inside]
    if len(faces) == 0:
        return None
    return mesh_piece(
        piece.vertices,
        faces,
        name=f"{piece.name}/cropped",
        exemptible=False,
        cane_id=piece.cane_id,
    )

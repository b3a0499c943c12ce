"""The PyBullet world of one vine.

Ground, sky, trellis, the vine (one static body per instance), rows behind it, and optionally
the robot (arm URDF + pruning shear) at a configuration.

Every vine organ is a static concave triangle mesh (`GEOM_FORCE_CONCAVE_TRIMESH`), so collision
queries see its real surface, not a convex hull. The world's frame is the robot base frame; the
vine row stands at `T_base_row`. Meshes are surfaces: a probe entirely inside a thick cordon
touches nothing, so collision queries take a probe radius.
"""

from __future__ import annotations

import logging
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from prunebot.closing import Closing
from prunebot.errors import AssetNotFoundError, DependencyError, InvalidInputError, PrunebotError
from prunebot.geometry import quaternion_xyzw
from prunebot.native_output import quiet_native_stderr
from prunebot.resources import robots_dir
from prunebot.robot.model import Robot
from prunebot.robot.urdf_packages import package_file
from prunebot.sim.growth import grow_vine
from prunebot.sim.meshes import (
    TriMesh,
    box_mesh,
    concatenate,
    node_mesh,
    post_mesh,
    tube_mesh,
    wire_mesh,
)
from prunebot.sim.textures import write_textures
from prunebot.sim.vine_model import FloatArray, Tube, VineModel
from prunebot.sim.vine_settings import MeshSettings, PotSettings, SceneSettings, SimSettings

with quiet_native_stderr():  # PyBullet prints its build time on stderr when imported
    import pybullet as p

logger = logging.getLogger(__name__)


WIRE_RGBA = (0.55, 0.56, 0.58, 1.0)
"""Colour of the trellis wires."""


class DisplayError(PrunebotError):
    """The PyBullet GUI was asked for where no display exists."""


@dataclass(frozen=True, eq=False)
class InstanceMeshes:
    """The vine as meshes (row frame): one mesh per instance, plus the trellis.

    Attributes:
        instances: instance id -> (category name, mesh).
        posts: one mesh per post.
        wires: all wires in one mesh (None for a vine without wires).

    """

    instances: dict[int, tuple[str, TriMesh]]
    posts: tuple[TriMesh, ...]
    wires: TriMesh | None


def build_meshes(vine: VineModel, settings: MeshSettings) -> InstanceMeshes:
    """Tessellate every organ and the trellis."""
    spacing = settings.max_ring_spacing_m
    out: dict[int, tuple[str, TriMesh]] = {}
    for cordon in vine.cordons:
        parts = [tube_mesh(cordon.tube, sides=settings.cordon_sides, max_ring_spacing_m=spacing)]
        parts += [
            tube_mesh(spur, sides=settings.tube_sides, max_ring_spacing_m=spacing)
            for spur in cordon.spurs
        ]
        out[cordon.id] = ("cordon", concatenate(parts))
    for cane in vine.canes:
        mesh = tube_mesh(cane.tube, sides=settings.tube_sides, max_ring_spacing_m=spacing)
        out[cane.id] = ("cane", mesh)
    for node in vine.nodes:
        out[node.id] = (
            "node",
            node_mesh(node, rings=settings.node_rings, sides=settings.node_sides),
        )
    posts = tuple(post_mesh(post) for post in vine.trellis.posts)
    wires = concatenate([wire_mesh(w) for w in vine.trellis.wires]) if vine.trellis.wires else None
    return InstanceMeshes(out, posts, wires)


def pot_mesh(pot: PotSettings) -> TriMesh:
    """The pot (row frame): a closed, tapered cylinder standing on the ground at the origin."""
    axis = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, pot.height_m]])
    radii = np.array([pot.bottom_diameter_m, pot.top_diameter_m]) / 2.0
    return tube_mesh(Tube(axis, radii), sides=32, max_ring_spacing_m=pot.height_m)


def plain_backdrop_mesh(scene: SceneSettings) -> TriMesh:
    """A flat panel (row frame) `backdrop_distance_m` behind the vine: 6 m wide, 3 m tall."""
    return box_mesh(
        centre=np.array([scene.backdrop_distance_m + 0.05, 0.0, 1.5]),
        size=np.array([0.1, 6.0, 3.0]),
    )


def fixed_structure_meshes(vine: VineModel, scene: SceneSettings) -> list[TriMesh]:
    """The target row's posts, its wires (one mesh) and the pot, row frame, in that order."""
    structures = [post_mesh(post) for post in vine.trellis.posts]
    if vine.trellis.wires:
        structures.append(concatenate([wire_mesh(w) for w in vine.trellis.wires]))
    return structures + ([] if scene.pot is None else [pot_mesh(scene.pot)])


def with_planar_uvs(
    mesh: TriMesh, *, origin: FloatArray, u_axis: FloatArray, v_axis: FloatArray
) -> TriMesh:
    """The mesh with every corner's uv = ((p - origin) . u_axis, (p - origin) . v_axis)."""
    uvs = np.zeros((mesh.faces.size, 2))
    corners = mesh.vertices[mesh.faces.ravel()] - origin
    uvs[:, 0] = corners @ u_axis
    uvs[:, 1] = corners @ v_axis
    face_uvs = np.arange(mesh.faces.size, dtype=np.int64).reshape(-1, 3)
    return TriMesh(mesh.vertices, mesh.faces, uvs, face_uvs)


@dataclass
class WorldBodies:
    """PyBullet body ids of what the world holds.

    Attributes:
        instance_of_body: vine body id -> instance id.
        body_of_instance: instance id -> vine body id.
        robot: the arm's body (None without a robot).
        shear: the shear's body (None without a robot).
        background: ground, sky (or plain backdrop), trellis, pot and the other rows.
        ground: the ground's body (None without a ground).
        posts: the target row's posts, one body each.
        wires: the target row's wires, one body (None without wires).
        pot: the pot's body (None without a pot).
        static: static meshes added with `VineWorld.add_static_mesh`.

    """

    instance_of_body: dict[int, int] = field(default_factory=dict)
    body_of_instance: dict[int, int] = field(default_factory=dict)
    robot: int | None = None
    shear: int | None = None
    background: list[int] = field(default_factory=list)
    ground: int | None = None
    posts: list[int] = field(default_factory=list)
    wires: int | None = None
    pot: int | None = None
    static: list[int] = field(default_factory=list)


class VineWorld(Closing):
    """A PyBullet world holding one vine; close it (or use `with`) to free the connection.

    Args:
        vine: the vine (row frame).
        settings: all sim settings (scene, meshes, render textures).
        robot: the robot to place, or None.
        q: the robot configuration, shape (nq,) (home when None).
        robot_dir: the folder of the robot description (tool URDF paths are relative to it;
            the shipped robots/ when None).
        gui: open the PyBullet GUI instead of the headless DIRECT mode.
        texture_seed: seed of the procedural textures (default: the vine's seed).
        ground: build the ground (a vine known only from a camera has no known ground).

    """

    def __init__(
        self,
        vine: VineModel,
        settings: SimSettings,
        *,
        robot: Robot | None = None,
        q: FloatArray | None = None,
        robot_dir: Path | None = None,
        gui: bool = False,
        texture_seed: int | None = None,
        ground: bool = True,
    ) -> None:
        self.vine = vine
        self.settings = settings
        self.robot = robot
        self.robot_dir = robot_dir if robot_dir is not None else robots_dir()
        self.T_base_row = settings.scene.T_base_row.matrix()
        self.meshes = build_meshes(vine, settings.meshes)
        self.client = _connect(gui=gui)
        self.bodies = WorldBodies()
        self._tmp = tempfile.TemporaryDirectory(prefix="prunebot-sim-")
        self._mesh_count = 0
        try:
            seed = vine.seed if texture_seed is None else texture_seed
            size = settings.render.texture_size_px
            paths = write_textures(Path(self._tmp.name), size=size, seed=seed % 2**32)
            self._textures = {
                name: p.loadTexture(str(path), physicsClientId=self.client)
                for name, path in paths.items()
            }
            self._build_background(ground=ground)
            self._build_vine()
            if robot is not None:
                self._build_robot(robot, robot.q_home if q is None else q)
        except BaseException:
            self.close()
            raise

    # --- life cycle -----------------------------------------------------------------------------

    def close(self) -> None:
        """Disconnect from PyBullet and delete the texture files."""
        if self.client >= 0 and p.isConnected(physicsClientId=self.client):
            p.disconnect(physicsClientId=self.client)
        self.client = -1
        self._tmp.cleanup()

    def hide_robot(self) -> None:
        """Make the arm and the shear invisible to the camera (they still collide)."""
        for body in (self.bodies.robot, self.bodies.shear):
            if body is None:
                continue
            for link in range(-1, p.getNumJoints(body, physicsClientId=self.client)):
                p.changeVisualShape(body, link, rgbaColor=[0, 0, 0, 0], physicsClientId=self.client)

    def add_static_mesh(
        self, mesh: TriMesh, *, rgba: tuple[float, float, float, float], texture: str | None = None
    ) -> int:
        """Add a static concave mesh given in the base frame; its body id (in `bodies.static`)."""
        body = self._add_mesh(mesh, texture=texture, rgba=rgba, T=np.eye(4))
        self.bodies.static.append(body)
        return body

    # --- queries --------------------------------------------------------------------------------

    def collides(self, p_base: FloatArray, *, radius_m: float) -> list[int]:
        """Instance ids whose surface lies within `radius_m` of the point `p_base` [m]."""
        if radius_m <= 0:
            raise InvalidInputError(f"probe radius must be positive, got {radius_m}")
        shape = p.createCollisionShape(p.GEOM_SPHERE, radius=radius_m, physicsClientId=self.client)
        probe = p.createMultiBody(
            0,
            shape,
            -1,
            [float(v) for v in np.asarray(p_base).reshape(3)],
            physicsClientId=self.client,
        )
        try:
            hits = []
            for body, instance in self.bodies.instance_of_body.items():
                contacts = p.getClosestPoints(probe, body, 0.0, physicsClientId=self.client)
                if contacts:
                    hits.append(instance)
            return sorted(hits)
        finally:
            p.removeBody(probe, physicsClientId=self.client)

    # --- building -------------------------------------------------------------------------------

    def _add_mesh(
        self,
        mesh: TriMesh,
        *,
        texture: str | None,
        rgba: tuple[float, float, float, float],
        T: FloatArray,
    ) -> int:
        # Through OBJ files: PyBullet never frees vertex lists passed to it from Python (about
        # 80 MB a scene), but frees a mesh it loaded from a file (file caching is off).
        visual_file, collision_file = self._mesh_files(mesh)
        visual = p.createVisualShape(
            p.GEOM_MESH,
            fileName=str(visual_file),
            rgbaColor=list(rgba),
            physicsClientId=self.client,
        )
        collision = p.createCollisionShape(
            p.GEOM_MESH,
            fileName=str(collision_file),
            flags=p.GEOM_FORCE_CONCAVE_TRIMESH,
            physicsClientId=self.client,
        )
        body = p.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=collision,
            baseVisualShapeIndex=visual,
            basePosition=T[:3, 3].tolist(),
            baseOrientation=quaternion_xyzw(T[:3, :3]),
            physicsClientId=self.client,
        )
        if texture is not None:
            p.changeVisualShape(
                body, -1, textureUniqueId=self._textures[texture], physicsClientId=self.client
            )
        return int(body)

    def _mesh_files(self, mesh: TriMesh) -> tuple[Path, Path]:
        """The mesh in the world's folder: OBJ with uvs and normals, and a binary STL."""
        self._mesh_count += 1
        folder = Path(self._tmp.name)
        visual = folder / f"mesh_{self._mesh_count}.obj"
        collision = folder / f"mesh_{self._mesh_count}.stl"
        mesh.write_render_obj(visual)
        mesh.write_stl(collision)
        return visual, collision

    def _build_vine(self) -> None:
        white = (1.0, 1.0, 1.0, 1.0)
        for instance_id, (category, mesh) in self.meshes.instances.items():
            body = self._add_mesh(mesh, texture=category, rgba=white, T=self.T_base_row)
            self.bodies.instance_of_body[body] = instance_id
            self.bodies.body_of_instance[instance_id] = body

    def _build_background(self, *, ground: bool) -> None:
        scene = self.settings.scene
        white = (1.0, 1.0, 1.0, 1.0)
        T = self.T_base_row
        sky_x = 0.8 * self.settings.camera.far_m
        width, height = 5.0 * sky_x, 1.2 * sky_x
        add = self.bodies.background.append
        if ground:
            soil = box_mesh(
                centre=np.array([0.0, 0.0, -0.05]),
                size=np.array([2.0 * sky_x, width, 0.1]),
                uv_scale_m=1.5,
            )
            self.bodies.ground = self._add_mesh(soil, texture="soil", rgba=white, T=T)
            add(self.bodies.ground)
        if scene.backdrop == "plain":
            add(
                self._add_mesh(
                    plain_backdrop_mesh(scene), texture=None, rgba=(*scene.backdrop_rgb, 1.0), T=T
                )
            )
        else:
            backdrop = box_mesh(
                centre=np.array([sky_x, 0.0, height / 2.0 - 2.0]),
                size=np.array([1.0, width, height]),
            )
            backdrop = with_planar_uvs(
                backdrop,
                origin=np.array([0.0, -width / 2.0, height - 2.0]),
                u_axis=np.array([0.0, 1.0 / width, 0.0]),
                v_axis=np.array([0.0, 0.0, -1.0 / height]),
            )
            add(self._add_mesh(backdrop, texture="sky", rgba=white, T=T))
        if scene.pot is not None:
            self.bodies.pot = self._add_mesh(
                pot_mesh(scene.pot), texture=None, rgba=(*scene.pot.rgb, 1.0), T=T
            )
            add(self.bodies.pot)
        for post in self.meshes.posts:
            self.bodies.posts.append(self._add_mesh(post, texture="post", rgba=white, T=T))
            add(self.bodies.posts[-1])
        if self.meshes.wires is not None:
            self.bodies.wires = self._add_mesh(self.meshes.wires, texture=None, rgba=WIRE_RGBA, T=T)
            add(self.bodies.wires)
        for row in range(1, scene.other_rows + 1):
            self._build_other_row(row)

    def _build_other_row(self, row: int) -> None:
        """A row behind the target one: vines (no nodes, coarse meshes), posts and wires."""
        scene = self.settings.scene
        growth = self.settings.vine
        coarse = MeshSettings(tube_sides=5, cordon_sides=7, max_ring_spacing_m=0.05)
        offset = np.eye(4)
        offset[0, 3] = row * scene.row_spacing_m
        offset[1, 3] = (row * 0.37) % scene.vine_spacing_m
        T = self.T_base_row @ offset
        cordons, canes = [], []
        count = int(growth.trellis.row_length_m / scene.vine_spacing_m)
        for k in range(count):
            y = (k - (count - 1) / 2.0) * scene.vine_spacing_m
            seed = (self.vine.seed * 7919 + row * 104729 + k) % 2**63
            vine = grow_vine(growth, seed=seed, with_nodes=False)
            shift = np.eye(4)
            shift[1, 3] = y
            for cordon in vine.cordons:
                cordons.append(
                    tube_mesh(cordon.tube, sides=7, max_ring_spacing_m=0.05).transformed(shift)
                )
            for cane in vine.canes:
                canes.append(
                    tube_mesh(
                        cane.tube, sides=coarse.tube_sides, max_ring_spacing_m=0.05
                    ).transformed(shift)
                )
        white = (1.0, 1.0, 1.0, 1.0)
        add = self.bodies.background.append
        if cordons:
            add(self._add_mesh(concatenate(cordons), texture="cordon", rgba=white, T=T))
        if canes:
            add(self._add_mesh(concatenate(canes), texture="cane", rgba=white, T=T))
        for post in self.meshes.posts:
            add(self._add_mesh(post, texture="post", rgba=white, T=T))
        if self.meshes.wires is not None:
            add(self._add_mesh(self.meshes.wires, texture=None, rgba=WIRE_RGBA, T=T))

    def _build_robot(self, robot: Robot, q: FloatArray) -> None:
        q = robot.check_configuration(q)
        spec = robot.spec
        urdf = (
            package_file(spec.arm.package, spec.arm.urdf)
            if spec.arm.package
            else self.robot_dir / spec.arm.urdf
        )
        T_world_base = robot.T_world_base.homogeneous
        T_base_root = np.linalg.inv(T_world_base)
        body = p.loadURDF(
            str(urdf),
            basePosition=T_base_root[:3, 3].tolist(),
            baseOrientation=quaternion_xyzw(T_base_root[:3, :3]),
            useFixedBase=True,
            physicsClientId=self.client,
        )
        joints = _joint_table(body, self.client)
        missing = [n for n in robot.joint_names if n not in joints]
        if missing:
            raise InvalidInputError(f"joints {missing} of {robot.name} are not in {urdf}")
        for name, value in zip(robot.joint_names, q, strict=True):
            p.resetJointState(body, joints[name][0], float(value), physicsClientId=self.client)
        _hide_beyond(body, spec.arm.flange_frame, self.client)
        T_base_mount = robot.frame_pose(q, robot.flange_frame_id).homogeneous @ (
            spec.tool.mount.se3().homogeneous
        )
        tool_urdf = self.robot_dir / spec.tool.urdf
        if not tool_urdf.is_file():
            raise AssetNotFoundError(f"tool URDF {tool_urdf} does not exist")
        shear = p.loadURDF(
            str(tool_urdf),
            basePosition=T_base_mount[:3, 3].tolist(),
            baseOrientation=quaternion_xyzw(T_base_mount[:3, :3]),
            useFixedBase=True,
            physicsClientId=self.client,
        )
        self.bodies.robot, self.bodies.shear = int(body), int(shear)


def _connect(*, gui: bool) -> int:
    if gui and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise DisplayError(
            "the PyBullet GUI needs a display, and neither DISPLAY nor WAYLAND_DISPLAY is set; "
            "run headless (the default) or from a desktop session"
        )
    client = int(p.connect(p.GUI if gui else p.DIRECT))
    if client < 0:
        raise DependencyError("PyBullet could not start a physics server")
    # PyBullet caches every mesh file it loads for the life of the process, across clients and
    # disconnects; each world writes its own mesh files, so the cache would only grow (by about
    # 80 MB a scene).
    p.setPhysicsEngineParameter(enableFileCaching=0, physicsClientId=client)
    return client


def _joint_table(body: int, client: int) -> dict[str, tuple[int, int, str]]:
    """Joint name -> (index, parent link index, child link name)."""
    table = {}
    for index in range(p.getNumJoints(body, physicsClientId=client)):
        info = p.getJointInfo(body, index, physicsClientId=client)
        table[info[1].decode()] = (index, int(info[16]), info[12].decode())
    return table


def _hide_beyond(body: int, flange_link: str, client: int) -> None:
    """Hide and stop colliding the links below the flange (the Panda's hand and fingers)."""
    links = {}
    parents = {}
    for index, parent, child in _joint_table(body, client).values():
        links[child] = index
        parents[index] = parent
    if flange_link not in links:
        return
    flange = links[flange_link]
    for link in parents:
        ancestor = parents[link]
        while ancestor not in (-1, flange):
            ancestor = parents[ancestor]
        if ancestor == flange:
            p.changeVisualShape(body, link, rgbaColor=[0, 0, 0, 0], physicsClientId=client)
            p.setCollisionFilterGroupMask(body, link, 0, 0, physicsClientId=client)


def world_info(world: VineWorld) -> dict[str, Any]:
    """A summary for logs: body counts and triangles."""
    triangles = sum(mesh.n_faces for _, mesh in world.meshes.instances.values())
    return {"instances": len(world.bodies.instance_of_body), "vine_triangles": triangles}

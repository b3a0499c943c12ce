"""`ReplayWorld`: the PyBullet world of a scene with the robot, posed kinematically.

The world is `prunebot.sim.scene.VineWorld` (static concave vine meshes, trellis, arm URDF and the
shear URDF). Poses come from PyBullet's own forward kinematics: the arm joints are set with
`resetJointState`, the shear body is placed at the flange link's pose times the robot
description's mount transform, and the TCP is the shear URDF's TCP link. Nothing here uses the
planner's Pinocchio/coal models, so a kinematic or collision mistake of the planner shows up.

A tool roll offset turns the shear about its TCP z axis (the approach axis) against its model,
as a mis-mounted real shear would be.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from prunebot.closing import Closing
from prunebot.errors import RobotMismatchError
from prunebot.geometry import matrix_from_quaternion, quaternion_xyzw, rotation_z
from prunebot.native_output import quiet_native_stderr
from prunebot.robot.model import Robot
from prunebot.sim.scene import WIRE_RGBA, VineWorld
from prunebot.validation.scene_input import ValidationScene

with quiet_native_stderr():  # PyBullet prints its build time on stderr when imported
    import pybullet as p

logger = logging.getLogger(__name__)

_WOOD_RGBA = (0.45, 0.32, 0.2, 1.0)
"""Colour of a scene's static wood (`ValidationScene.obstacles` of the vine)."""


@dataclass(frozen=True)
class BodyInfo:
    """What a PyBullet body of the world is.

    Attributes:
        kind: cane, node, cordon, trellis, ground, or vine (a scene's static wood of no cane).
        instance_id: the vine instance id as a string (None for the trellis and ground).
        label: a readable name, e.g. `cane 7`.
        cane_id: for a cane its id, for a node the cane it sits on (None otherwise).

    """

    kind: str
    instance_id: str | None
    label: str
    cane_id: str | None = None


class ReplayWorld(Closing):
    """A scene + robot in PyBullet (headless); close it or use `with`.

    Args:
        scene: the vine to build.
        robot: the robot (its description gives the URDFs, joint order and mount).
        robot_dir: the folder of the robot description (tool URDF paths are relative to it).
        tool_roll_offset_rad: the shear turned about TCP z by this angle [rad].

    """

    def __init__(
        self,
        scene: ValidationScene,
        robot: Robot,
        *,
        robot_dir: Path,
        tool_roll_offset_rad: float = 0.0,
    ) -> None:
        self.scene = scene
        self.robot = robot
        settings = scene.world_settings()
        self.world = VineWorld(
            scene.vine, settings, robot=robot, robot_dir=robot_dir, ground=scene.ground
        )
        try:
            self.client = self.world.client
            arm, shear = self.world.bodies.robot, self.world.bodies.shear
            if arm is None or shear is None:
                raise RobotMismatchError("the world was built without the robot")
            self.arm, self.shear = arm, shear
            self.joint_indices = self._joint_indices()
            self.flange_link = self._link_index(self.arm, robot.spec.arm.flange_frame)
            self.tcp_link = self._link_index(self.shear, robot.spec.tool.tcp_frame)
            self.T_flange_mount = robot.spec.tool.mount.se3().homogeneous
            self.T_mount_tcp = self._shear_tcp_offset()
            self.tool_roll_offset_rad = 0.0
            self.set_tool_roll_offset(offset_rad=tool_roll_offset_rad)
            self.bodies = {**self._classify_bodies(), **self._add_scene_obstacles()}
        except BaseException:
            self.world.close()
            raise

    # --- life cycle -----------------------------------------------------------------------------

    def close(self) -> None:
        """Free the PyBullet connection."""
        self.world.close()

    # --- posing ---------------------------------------------------------------------------------

    def set_tool_roll_offset(self, *, offset_rad: float) -> None:
        """Turn the shear about its TCP z axis by `offset_rad` [rad] from now on."""
        self.tool_roll_offset_rad = float(offset_rad)
        self._T_flange_shear = (
            self.T_flange_mount
            @ self.T_mount_tcp
            @ rotation_z(self.tool_roll_offset_rad)
            @ np.linalg.inv(self.T_mount_tcp)
        )

    def set_configuration(self, q: np.ndarray) -> None:
        """Pose the arm at `q` [rad], shape (nq,), and carry the shear with its flange."""
        for index, value in zip(self.joint_indices, q, strict=True):
            p.resetJointState(self.arm, index, float(value), physicsClientId=self.client)
        self.attach_shear()

    def attach_shear(self) -> None:
        """Place the shear body at the flange's current pose (after the arm moved)."""
        T_base_shear = self.flange_pose() @ self._T_flange_shear
        p.resetBasePositionAndOrientation(
            self.shear,
            T_base_shear[:3, 3].tolist(),
            quaternion_xyzw(T_base_shear[:3, :3]),
            physicsClientId=self.client,
        )

    def flange_pose(self) -> np.ndarray:
        """T_base_flange from PyBullet's forward kinematics, shape (4, 4)."""
        state = p.getLinkState(
            self.arm, self.flange_link, computeForwardKinematics=True, physicsClientId=self.client
        )
        return matrix_from_quaternion(state[4], state[5])

    def tcp_pose(self) -> np.ndarray:
        """T_base_tcp of the (possibly roll-offset) shear, shape (4, 4)."""
        state = p.getLinkState(
            self.shear, self.tcp_link, computeForwardKinematics=True, physicsClientId=self.client
        )
        return matrix_from_quaternion(state[4], state[5])

    def joint_positions(self) -> np.ndarray:
        """The arm's joint positions [rad], shape (nq,)."""
        states = p.getJointStates(self.arm, self.joint_indices, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    # --- building -------------------------------------------------------------------------------

    def _joint_table(self, body: int) -> dict[str, tuple[int, str]]:
        table = {}
        for index in range(p.getNumJoints(body, physicsClientId=self.client)):
            info = p.getJointInfo(body, index, physicsClientId=self.client)
            table[info[1].decode()] = (index, info[12].decode())
        return table

    def _joint_indices(self) -> list[int]:
        table = self._joint_table(self.arm)
        missing = [n for n in self.robot.joint_names if n not in table]
        if missing:
            raise RobotMismatchError(f"joints {missing} of {self.robot.name} are not in its URDF")
        return [table[n][0] for n in self.robot.joint_names]

    def _link_index(self, body: int, link_name: str) -> int:
        for index, child in self._joint_table(body).values():
            if child == link_name:
                return index
        base = p.getBodyInfo(body, physicsClientId=self.client)[0].decode()
        if base == link_name:
            return -1
        raise RobotMismatchError(f"link {link_name!r} is not in the PyBullet model of body {body}")

    def _shear_tcp_offset(self) -> np.ndarray:
        """T_mount_tcp: the TCP link in the shear's base frame, from PyBullet."""
        p.resetBasePositionAndOrientation(
            self.shear, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], physicsClientId=self.client
        )
        return self.tcp_pose()

    def _classify_bodies(self) -> dict[int, BodyInfo]:
        bodies: dict[int, BodyInfo] = {}
        categories = {i: c for i, (c, _) in self.world.meshes.instances.items()}
        cane_of_node = {node.id: str(node.cane_id) for node in self.scene.vine.nodes}
        for body, instance in self.world.bodies.instance_of_body.items():
            kind = categories[instance]
            cane = str(instance) if kind == "cane" else cane_of_node.get(instance)
            bodies[body] = BodyInfo(kind, str(instance), f"{kind} {instance}", cane)
        built = self.world.bodies
        if built.ground is not None:
            bodies[built.ground] = BodyInfo("ground", None, "ground")
        for k, body in enumerate(built.posts):
            bodies[body] = BodyInfo("trellis", None, f"post {k}")
        if built.wires is not None:
            bodies[built.wires] = BodyInfo("trellis", None, "wires")
        if built.pot is not None:
            bodies[built.pot] = BodyInfo("trellis", None, "pot")
        return bodies

    def _add_scene_obstacles(self) -> dict[int, BodyInfo]:
        """The scene's static meshes beyond the vine model (a perceived scene's trellis)."""
        bodies: dict[int, BodyInfo] = {}
        for obstacle in self.scene.obstacles:
            rgba = WIRE_RGBA if obstacle.kind == "trellis" else _WOOD_RGBA
            body = self.world.add_static_mesh(obstacle.mesh, rgba=rgba)
            bodies[body] = BodyInfo(obstacle.kind, None, obstacle.label, obstacle.cane_id)
        return bodies

"""`PyBulletController`: the arm in PyBullet under joint position control, streamed like a driver.

The arm URDF is loaded on its own headless PyBullet client with gravity. Each setpoint goes to
POSITION_CONTROL motors whose force and speed are capped at the URDF's effort and velocity limits;
the physics then runs `substeps` steps per control period. What comes back is the measured joint
state, as a real driver would report it. The shear's mass is not modelled (its URDF has none).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from prunebot.errors import DependencyError, RobotMismatchError
from prunebot.native_output import quiet_native_stderr
from prunebot.robot.model import Robot
from prunebot.robot.urdf_packages import package_file
from prunebot.validation.controller import ControllerState

with quiet_native_stderr():  # PyBullet prints its build time on stderr when imported
    import pybullet as p

logger = logging.getLogger(__name__)


class PyBulletController:
    """A simulated arm that implements `JointStreamingController`.

    Args:
        robot: the robot (URDF and joint order from its description).
        robot_dir: the folder of the robot description.
        rate_hz: control rate [Hz].
        substeps: physics steps per control period.
        position_gain, velocity_gain: PyBullet's motor gains (error feedback weights).

    """

    def __init__(
        self,
        robot: Robot,
        *,
        robot_dir: Path,
        rate_hz: float,
        substeps: int = 4,
        position_gain: float = 0.3,
        velocity_gain: float = 1.0,
    ) -> None:
        self.name = f"pybullet-position-control({robot.name})"
        self.rate_hz = float(rate_hz)
        self.joint_names = tuple(robot.joint_names)
        self.substeps = int(substeps)
        self.position_gain = float(position_gain)
        self.velocity_gain = float(velocity_gain)
        self.client = int(p.connect(p.DIRECT))
        if self.client < 0:
            raise DependencyError("PyBullet could not start a physics server")
        try:
            spec = robot.spec
            urdf = (
                package_file(spec.arm.package, spec.arm.urdf)
                if spec.arm.package
                else robot_dir / spec.arm.urdf
            )
            self.body = int(p.loadURDF(str(urdf), useFixedBase=True, physicsClientId=self.client))
            self.indices, self.effort, self.max_velocity = self._joints(robot)
            p.setGravity(0.0, 0.0, -9.81, physicsClientId=self.client)
            p.setPhysicsEngineParameter(
                fixedTimeStep=1.0 / (self.rate_hz * self.substeps), physicsClientId=self.client
            )
        except BaseException:
            p.disconnect(physicsClientId=self.client)
            raise
        self._t = 0.0
        self._commanded = np.zeros(len(self.indices))
        self._running = False

    def close(self) -> None:
        """Disconnect the PyBullet client."""
        if self.client >= 0 and p.isConnected(physicsClientId=self.client):
            p.disconnect(physicsClientId=self.client)
        self.client = -1

    def _joints(self, robot: Robot) -> tuple[list[int], np.ndarray, np.ndarray]:
        table = {}
        for index in range(p.getNumJoints(self.body, physicsClientId=self.client)):
            info = p.getJointInfo(self.body, index, physicsClientId=self.client)
            table[info[1].decode()] = (index, float(info[10]), float(info[11]))
        missing = [n for n in robot.joint_names if n not in table]
        if missing:
            raise RobotMismatchError(f"joints {missing} of {robot.name} are not in its URDF")
        rows = [table[n] for n in robot.joint_names]
        effort = np.array([r[1] for r in rows])
        velocity = np.array([r[2] for r in rows])
        # A URDF without limits reads as 0: fall back to the description's velocity limit.
        velocity = np.where(velocity > 0, velocity, robot.limits.velocity)
        if np.any(effort <= 0):
            raise RobotMismatchError(f"{robot.name}'s URDF gives no effort limit for some joints")
        return [r[0] for r in rows], effort, velocity

    def start(self, q_start: np.ndarray) -> ControllerState:
        """Reset the simulated arm to `q_start` [rad] at rest and start streaming."""
        for index, value in zip(self.indices, q_start, strict=True):
            p.resetJointState(self.body, index, float(value), 0.0, physicsClientId=self.client)
        self._t = 0.0
        self._commanded = np.asarray(q_start, dtype=float).copy()
        self._running = True
        return self.state()

    def stream(self, q: np.ndarray, qd: np.ndarray) -> ControllerState:
        """Command (q, qd) for one control period and step the physics."""
        self._commanded = np.asarray(q, dtype=float).copy()
        for k, index in enumerate(self.indices):
            p.setJointMotorControl2(
                self.body,
                index,
                p.POSITION_CONTROL,
                targetPosition=float(q[k]),
                targetVelocity=float(qd[k]),
                force=float(self.effort[k]),
                maxVelocity=float(self.max_velocity[k]),
                positionGain=self.position_gain,
                velocityGain=self.velocity_gain,
                physicsClientId=self.client,
            )
        for _ in range(self.substeps):
            p.stepSimulation(physicsClientId=self.client)
        self._t += 1.0 / self.rate_hz
        return self.state()

    def stop(self) -> ControllerState:
        """Hold the measured position and stop streaming."""
        held = self.state().q
        for k, index in enumerate(self.indices):
            p.setJointMotorControl2(
                self.body,
                index,
                p.POSITION_CONTROL,
                targetPosition=float(held[k]),
                force=float(self.effort[k]),
                physicsClientId=self.client,
            )
        self._running = False
        return self.state()

    def state(self) -> ControllerState:
        """The measured joint state."""
        states = p.getJointStates(self.body, self.indices, physicsClientId=self.client)
        return ControllerState(
            t=self._t,
            q=np.array([s[0] for s in states]),
            qd=np.array([s[1] for s in states]),
            q_commanded=self._commanded.copy(),
            running=self._running,
        )

"""The controller interface: what a joint-trajectory streaming driver offers.

A real arm driver (UR RTDE servoj, Franka joint position control, a ROS 2 controller bridge)
implements `JointStreamingController`; `PyBulletController` implements it in simulation.
`execute` streams a sampled trajectory through any of them and records the tracking.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from prunebot.errors import InvalidInputError

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ControllerState:
    """What the controller reports.

    Attributes:
        t: time since `start` [s].
        q: measured joint positions [rad], shape (nq,).
        qd: measured joint velocities [rad/s], shape (nq,).
        q_commanded: the last setpoint [rad], shape (nq,).
        running: between `start` and `stop`.

    """

    t: float
    q: np.ndarray
    qd: np.ndarray
    q_commanded: np.ndarray
    running: bool

    @property
    def tracking_error(self) -> np.ndarray:
        """q_commanded - q [rad], shape (nq,)."""
        error: np.ndarray = self.q_commanded - self.q
        return error


class JointStreamingController(Protocol):
    """A controller that takes one joint setpoint per control period."""

    name: str
    rate_hz: float
    joint_names: tuple[str, ...]

    def start(self, q_start: np.ndarray) -> ControllerState:
        """Bring the arm to `q_start` [rad] (it must already be there on a real arm) and arm it."""
        ...

    def stream(self, q: np.ndarray, qd: np.ndarray) -> ControllerState:
        """Send the next setpoint (position [rad], velocity [rad/s]); returns one period later."""
        ...

    def stop(self) -> ControllerState:
        """Stop streaming and hold the current position."""
        ...

    def state(self) -> ControllerState:
        """The current state, without commanding anything."""
        ...


@dataclass(frozen=True)
class ExecutionRecord:
    """A streamed trajectory and what the arm did.

    Attributes:
        controller: the controller's name.
        t: sample times [s], shape (N,).
        q_commanded: setpoints [rad], shape (N, nq).
        q_measured: measured positions after each period [rad], shape (N, nq).
        qd_measured: measured velocities [rad/s], shape (N, nq).

    """

    controller: str
    t: np.ndarray
    q_commanded: np.ndarray
    q_measured: np.ndarray
    qd_measured: np.ndarray

    @property
    def tracking_error(self) -> np.ndarray:
        """q_commanded - q_measured [rad], shape (N, nq)."""
        error: np.ndarray = self.q_commanded - self.q_measured
        return error

    @property
    def max_tracking_error(self) -> np.ndarray:
        """Per joint, the largest |tracking error| [rad], shape (nq,)."""
        return np.asarray(np.max(np.abs(self.tracking_error), axis=0))

    @property
    def rms_tracking_error(self) -> np.ndarray:
        """Per joint, the RMS tracking error [rad], shape (nq,)."""
        return np.asarray(np.sqrt(np.mean(self.tracking_error**2, axis=0)))


def execute(
    controller: JointStreamingController,
    *,
    t: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    progress: Callable[[int, int], None] | None = None,
) -> ExecutionRecord:
    """Stream samples q, qd (N, nq) at the controller's rate and record the tracking."""
    if q.shape != qd.shape or q.ndim != 2 or len(t) != len(q):
        raise InvalidInputError(f"q {q.shape}, qd {qd.shape} and t {t.shape} do not match")
    if len(t) > 1 and abs((t[1] - t[0]) * controller.rate_hz - 1.0) > 1e-6:
        raise InvalidInputError(
            f"samples are {t[1] - t[0]:.6f} s apart; {controller.name} streams at "
            f"{controller.rate_hz} Hz (resample the plan at that rate)"
        )
    measured = np.zeros_like(q)
    velocities = np.zeros_like(q)
    first = controller.start(q[0])
    measured[0], velocities[0] = first.q, first.qd
    try:
        for i in range(1, len(t)):
            state = controller.stream(q[i], qd[i])
            measured[i], velocities[i] = state.q, state.qd
            if progress is not None and i % 100 == 0:
                progress(i, len(t))
    finally:
        controller.stop()
    logger.debug("streamed %d samples through %s", len(t), controller.name)
    return ExecutionRecord(controller.name, t.copy(), q.copy(), measured, velocities)

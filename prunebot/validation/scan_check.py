"""The scan's moves replayed in PyBullet against the scene, where no contact is allowed.

A station's scan (scan.json, `prunebot.planning.scan_views.ScanPlan.to_dict`) moves the camera
through its views and back, along the routes the planner checked against what it knew at the capture
(the trellis, the ground, the capture's depth surface); before it the arm came from its travel
configuration to the capture (scan.json's `arrival`, replayed first when that move was taken; the
arm leaves the same way). Here each route is replayed against the
scene's true vine and trellis meshes, like a plan (`ClearanceMonitor`, the validation's clearance
settings), its joint polyline sampled every `SAMPLE_STEP_RAD` of the largest joint motion. No
contact is allowed during a scan: nothing is being cut. A contact's `t_start`/`t_end` are fractions
of its move (0 at its start, 1 at the view), and its `cut_id` names the move (`scan:arrival`,
`scan:<view>`, `scan:back`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from prunebot.errors import PlanFolderError
from prunebot.formats.json_files import read_json
from prunebot.robot.model import Robot
from prunebot.validation.clearance import ClearanceMonitor
from prunebot.validation.replay import ReplayWorld
from prunebot.validation.report import ContactRecord
from prunebot.validation.scene_input import load_scene
from prunebot.validation.settings import ValidationSettings

ARRIVAL_MOVE = "arrival"
"""The move name (`scan:arrival`) of the arm's way from its travel to its capture configuration."""

SAMPLE_STEP_RAD = np.deg2rad(0.5)
"""Largest joint motion between two replayed samples of a scan move [rad]."""


@dataclass(frozen=True)
class ScanCheck:
    """The contacts of a scan's moves (none: the scan is clear of the vine)."""

    moves: list[str]
    contacts: list[ContactRecord] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        """No contact on any move."""
        return not self.contacts

    def reasons(self) -> list[str]:
        """One line per contact."""
        return [
            f"scan: contact on the move {_move_words(c.cut_id)}: {c.robot_link} with {c.body} "
            f"({c.min_distance_m * 1000:.1f} mm)"
            for c in self.contacts
        ]

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary (scan_report.json)."""
        return {
            "passed": self.passed,
            "moves": list(self.moves),
            "contacts": [c.model_dump() for c in self.contacts],
        }


def check_scan(scan_file: Path, scene_dir: Path, settings: ValidationSettings) -> ScanCheck:
    """Replay the moves of `scan_file` against the scene of `scene_dir` (module docstring)."""
    moves = _moves(scan_file)
    scene = load_scene(scene_dir)
    if scene.robot_name is None:
        raise PlanFolderError(f"{scene_dir}: the scene names no robot to replay the scan with")
    robot = Robot.load(scene.robot_name)
    world = ReplayWorld(scene, robot, robot_dir=robot.spec_dir)
    contacts: list[ContactRecord] = []
    try:
        for name, route in moves:
            samples = _densified(route)
            monitor = ClearanceMonitor(world, settings.clearance, n_samples=len(samples))
            for k, q in enumerate(samples):
                world.set_configuration(q)
                monitor.observe(k, k / max(len(samples) - 1, 1), None)
            for contact in monitor.result().forbidden_contacts:
                contacts.append(contact.model_copy(update={"cut_id": f"scan:{name}"}))
    finally:
        world.close()
    return ScanCheck([name for name, _ in moves], contacts)


def _moves(scan_file: Path) -> list[tuple[str, np.ndarray]]:
    data = read_json(scan_file, what="scan plan", error=PlanFolderError)
    try:
        moves = [(str(v["name"]), np.asarray(v["route"], dtype=float)) for v in data["views"]]
        arrival = data.get("arrival") or {}
        if arrival.get("route") is not None:
            moves.insert(0, (ARRIVAL_MOVE, np.asarray(arrival["route"], dtype=float)))
        if data.get("return_route") is not None:
            moves.append(("back", np.asarray(data["return_route"], dtype=float)))
    except (AttributeError, KeyError, TypeError, ValueError) as exc:
        raise PlanFolderError(f"{scan_file}: malformed scan plan ({exc})") from exc
    for name, route in moves:
        if route.ndim != 2 or len(route) < 2 or not np.all(np.isfinite(route)):
            raise PlanFolderError(f"{scan_file}: the route to {name} is not a joint polyline")
    return moves


def _densified(route: np.ndarray) -> np.ndarray:
    points = [route[:1]]
    for a, b in itertools.pairwise(route):
        count = max(1, int(np.ceil(float(np.max(np.abs(b - a))) / SAMPLE_STEP_RAD)))
        points.append(a + np.linspace(0.0, 1.0, count + 1)[1:, None] * (b - a))
    return np.vstack(points)


def _move_words(cut_id: str | None) -> str:
    name = (cut_id or "scan:?").removeprefix("scan:")
    if name == ARRIVAL_MOVE:
        return "from the travel pose to the capture"
    return "back to the capture" if name == "back" else f"to {name}"

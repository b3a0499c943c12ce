"""`ViewServer`: a `ViewContent` in the browser through a viser server, played along its timeline.

The scene (base frame, z up): the robot's visual geometry under `/robot`, the planned and the
true vine under `/vine/planned` and `/vine/true`, and each cut target under `/cuts/<id>` (its cut
frame, region, approach and retreat paths, a label). The side panel holds the plan's summary
(`cuts: N`, the verdict counts), a time slider with a mark at every shear close, play/pause and
speed, a switch per layer, one entry per cut (verdict and reasons, a button that jumps to its
shear close) and per contact (a button that jumps to it). While the time lies in a contact's
interval, the robot link and the vine piece it names are drawn in the contact colour.

The server binds `host:port` exactly: a port in use is an `InvalidInputError`, not another port.
"""

from __future__ import annotations

import logging
import socket
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser
import viser.transforms as vtf

from prunebot.errors import InvalidInputError
from prunebot.viewer.scene_content import (
    CONTACT_RGB,
    NEAR_MISS_RGB,
    RGB,
    CutMark,
    MeshPiece,
    ViewContent,
    pieces_touched,
)

FRAME_RATE_HZ = 30.0
"""How often the playing view advances [Hz]."""

SPEEDS = ("0.25", "0.5", "1", "2", "4")
"""Playback speeds offered (times real time)."""

CUT_AXES_M = 0.05
"""Length of the axes of a cut frame [m]."""

LINE_M = 0.003
"""Thickness of the region, approach and retreat lines [m]."""


def check_port(host: str, port: int) -> None:
    """InvalidInputError unless `port` is a TCP port number that `host` (IPv4) can listen on now."""
    if not 1 <= port <= 65535:
        raise InvalidInputError(f"--port must be a TCP port number in 1-65535, got {port}")
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
            # As the server binds: a port another server listens on is refused, one that a
            # closed connection left in TIME_WAIT is not.
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            probe.bind((host, port))
    except OSError as exc:
        raise InvalidInputError(
            f"cannot listen on {host}:{port} ({exc.strerror or exc}); the port is in use or the "
            "host is not an address of this machine: pass another --port or --host"
        ) from None


@dataclass
class _Playback:
    t_s: float = 0.0
    playing: bool = False
    speed: float = 1.0


class ViewServer:
    """Serve `content` on `host:port`; `serve_forever` plays it until stopped; `close` ends it."""

    def __init__(self, content: ViewContent, *, host: str = "127.0.0.1", port: int = 8080) -> None:
        """Start the server and build the scene (InvalidInputError when the port is taken)."""
        check_port(host, port)
        logging.getLogger("websockets").setLevel(logging.WARNING)  # a line per browser otherwise
        self.content = content
        self.host = host
        self.server = viser.ViserServer(host=host, port=port, label="prunebot view", verbose=False)
        if self.server.get_port() != port:  # taken between the check and the start
            self.server.stop()
            raise InvalidInputError(f"port {port} on {host} is in use: pass another --port")
        self.port = port
        self._state = _Playback()
        self._highlighted: set[int] = set()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        try:
            self._build()
        except BaseException:
            self.server.stop()
            raise

    @property
    def url(self) -> str:
        """Where a browser opens the view."""
        return f"http://{self.host}:{self.port}/"

    # --- life cycle -----------------------------------------------------------------------------

    def serve_forever(self) -> None:
        """Advance the playing view at `FRAME_RATE_HZ` until `stop` (or Ctrl+C in the caller)."""
        period_s = 1.0 / FRAME_RATE_HZ
        last = time.monotonic()
        while not self._stop.wait(period_s):
            now = time.monotonic()
            self._advance(now - last)
            last = now

    def stop(self) -> None:
        """Make `serve_forever` return."""
        self._stop.set()

    def close(self) -> None:
        """Stop the loop and the server."""
        self.stop()
        self.server.stop()

    def __enter__(self) -> ViewServer:
        """The server itself."""
        return self

    def __exit__(self, *_: object) -> None:
        """Close the server."""
        self.close()

    # --- playing --------------------------------------------------------------------------------

    def _advance(self, elapsed_s: float) -> None:
        with self._lock:
            if not self._state.playing:
                return
            t_s = self._state.t_s + elapsed_s * self._state.speed
            if t_s >= self.content.timeline.duration_s:
                t_s = self.content.timeline.duration_s
                self._state.playing = False
                self._play.label = "Play"
        self._set_slider(t_s)

    def show_time(self, t_s: float) -> None:
        """Pose the robot at time `t_s` [s] and highlight what is in contact then."""
        timeline = self.content.timeline
        i = timeline.index_at(t_s)
        with self._lock:
            self._state.t_s = float(t_s)
        touching = [c for c in self.content.contacts if c.active_at(t_s, margin_s=self._margin_s)]
        links = {c.robot_link: _contact_colour(c.kind) for c in touching}
        pieces: dict[int, RGB] = {}
        for contact in touching:
            for touched in pieces_touched(self.content.vine, contact.body):
                pieces[id(touched)] = _contact_colour(contact.kind)
        with self.server.atomic():
            for link in self.content.links:
                handle = self._links[link.name]
                handle.position = self._positions[link.name][i]
                handle.wxyz = self._rotations[link.name][i]
                handle.color = links.get(link.link, link.colour)
            for key in self._highlighted | set(pieces):
                piece, handle = self._pieces[key]
                handle.color = pieces.get(key, piece.colour)
            self._highlighted = set(pieces)
            self._now.content = self._now_text(t_s, touching)

    def _now_text(self, t_s: float, touching: Sequence[Any]) -> str:
        timeline = self.content.timeline
        lines = [f"t = {t_s:.2f} s of {timeline.duration_s:.2f} s"]
        lines += [f"- {c.text}" for c in touching]
        return "\n".join(lines)

    # --- building -------------------------------------------------------------------------------

    def _build(self) -> None:
        scene = self.server.scene
        scene.set_up_direction("+z")
        scene.add_grid("/grid", width=2.0, height=2.0, cell_size=0.1, position=(0.0, 0.0, 0.0))
        self._margin_s = 1.0 / max(_rate_hz(self.content.timeline.t_s), 1.0)
        self._add_robot()
        self._pieces: dict[int, tuple[MeshPiece, Any]] = {}
        for source in ("planned", "true"):
            scene.add_frame(f"/vine/{source}", show_axes=False)
            for k, piece in enumerate(self.content.vine_of(source)):
                handle = scene.add_mesh_simple(
                    f"/vine/{source}/{k}",
                    piece.vertices_m,
                    piece.faces,
                    color=piece.colour,
                    opacity=0.6 if source == "planned" and self._has_true_vine() else None,
                )
                self._pieces[id(piece)] = (piece, handle)
        scene.add_frame("/cuts", show_axes=False)
        for k, cut in enumerate(self.content.cuts):
            self._add_cut(f"/cuts/{k}", cut)
        self._add_gui()
        self._place_camera()
        self.show_time(0.0)

    def _has_true_vine(self) -> bool:
        return bool(self.content.vine_of("true"))

    def _add_robot(self) -> None:
        scene = self.server.scene
        scene.add_frame("/robot", show_axes=False)
        self._links: dict[str, Any] = {}
        self._positions: dict[str, np.ndarray] = {}
        self._rotations: dict[str, np.ndarray] = {}
        for link in self.content.links:
            poses = self.content.timeline.link_poses[link.name]
            self._positions[link.name] = poses[:, :3, 3].copy()
            self._rotations[link.name] = vtf.SO3.from_matrix(poses[:, :3, :3]).wxyz
            self._links[link.name] = scene.add_mesh_simple(
                f"/robot/{link.name}", link.vertices_m, link.faces, color=link.colour
            )

    def _add_cut(self, name: str, cut: CutMark) -> None:
        scene = self.server.scene
        colour = cut.colour
        T = cut.T_base_cut
        scene.add_frame(
            f"{name}/frame",
            axes_length=CUT_AXES_M,
            axes_radius=0.002,
            origin_color=colour,
            wxyz=vtf.SO3.from_matrix(T[:3, :3]).wxyz,
            position=T[:3, 3],
        )
        scene.add_label(f"{name}/label", f"{cut.cut_id}: {cut.verdict}", position=T[:3, 3])
        lines = {"region": (cut.region_m, (200, 200, 200), 0.5)}
        if cut.interval_m is not None:
            lines["interval"] = (cut.interval_m, colour, 2.0)
        if cut.approach_m is not None:
            lines["approach"] = (cut.approach_m, colour, 1.0)
        if cut.retreat_m is not None:
            lines["retreat"] = (cut.retreat_m, _lighter(colour), 1.0)
        for part, (points, line_colour, width) in lines.items():
            if len(points) >= 2:
                scene.add_line_segments(
                    f"{name}/{part}",
                    polyline_segments(points),
                    line_colour,
                    thickness=LINE_M * width,
                )

    def _add_gui(self) -> None:
        gui = self.server.gui
        content = self.content
        cuts = content.planned_cuts
        skipped = len(content.cuts) - len(cuts)
        counts = _verdict_counts(cuts)
        gui.add_markdown(f"cuts: {len(cuts)}")
        gui.add_markdown(
            f"{content.robot_name}; {counts}"
            + (f"; skipped by the planner: {skipped}" if skipped else "")
        )
        timeline = content.timeline
        step_s = 1.0 / max(_rate_hz(timeline.t_s), 1.0)
        marks = tuple(
            (round(t_s, 3), label.split(" ", 1)[1])
            for t_s, label in timeline.events
            if label.startswith("close")
        )
        self._time = gui.add_slider(
            "time [s]",
            min=0.0,
            max=round(timeline.duration_s, 3),
            step=step_s,
            initial_value=0.0,
            marks=marks or None,
        )
        self._time.on_update(lambda _: self.show_time(float(self._time.value)))
        self._play = gui.add_button("Play")
        self._play.on_click(lambda _: self._toggle_play())
        speed = gui.add_dropdown("speed", SPEEDS, initial_value="1")
        speed.on_update(lambda _: self._set_speed(float(speed.value)))
        self._now = gui.add_markdown("")
        with gui.add_folder("Layers"):
            self._switch("robot", "/robot")
            self._switch("planned vine", "/vine/planned", enabled=bool(content.vine_of("planned")))
            self._switch("true vine", "/vine/true", enabled=self._has_true_vine())
            self._switch("cut targets", "/cuts")
        with gui.add_folder("Cuts"):
            for cut in content.cuts:
                self._cut_entry(cut)
        if content.contacts:
            with gui.add_folder("Contacts"):
                for contact in content.contacts:
                    gui.add_markdown(contact.text)
                    self._jump_button(f"go to {contact.t_start_s:.2f} s", contact.t_start_s)
        for note in content.notes:
            gui.add_markdown(f"note: {note}")

    def _switch(self, label: str, node: str, *, enabled: bool = True) -> None:
        box = self.server.gui.add_checkbox(label, initial_value=enabled, disabled=not enabled)
        handle = self.server.scene.get_handle_by_name(node)

        def toggle(_: Any) -> None:
            if handle is not None:
                handle.visible = bool(box.value)

        box.on_update(toggle)

    def _cut_entry(self, cut: CutMark) -> None:
        gui = self.server.gui
        reasons = "\n".join(f"- {r}" for r in cut.reasons)
        gui.add_markdown(f"{cut.cut_id} (cane {cut.cane_id}): {cut.verdict}\n\n{reasons}")
        if cut.t_shear_close_s is not None:
            self._jump_button(f"go to {cut.cut_id}'s cut", cut.t_shear_close_s)

    def _jump_button(self, label: str, t_s: float) -> None:
        """A button that shows time `t_s` [s]."""

        def jump(_: Any) -> None:
            self.seek(t_s)

        self.server.gui.add_button(label).on_click(jump)

    def seek(self, t_s: float) -> None:
        """Pause and show time `t_s` [s] (the slider follows)."""
        with self._lock:
            self._state.playing = False
        self._play.label = "Play"
        self._set_slider(float(t_s))

    def _set_slider(self, t_s: float) -> None:
        """Move the time slider (its callback shows the time)."""
        self._time.value = t_s  # type: ignore[misc]  # viser's value setter, typed read-only

    def _toggle_play(self) -> None:
        with self._lock:
            state = self._state
            if not state.playing and state.t_s >= self.content.timeline.duration_s:
                state.t_s = 0.0
            state.playing = not state.playing
            playing = state.playing
        self._play.label = "Pause" if playing else "Play"

    def _set_speed(self, speed: float) -> None:
        with self._lock:
            self._state.speed = speed

    def _place_camera(self) -> None:
        """Look at the cut targets (else the robot's reach) from the robot's side, above."""
        points = [c.T_base_cut[:3, 3] for c in self.content.cuts]
        target = np.mean(points, axis=0) if points else np.array([0.4, 0.0, 0.4])
        camera = self.server.initial_camera
        camera.look_at = target
        camera.position = target + np.array([-0.9, -0.75, 0.5])
        camera.up = (0.0, 0.0, 1.0)


def polyline_segments(points_m: np.ndarray) -> np.ndarray:
    """The segments (K - 1, 2, 3) between consecutive points of a polyline (K, 3)."""
    points = np.asarray(points_m, dtype=float)
    return np.stack((points[:-1], points[1:]), axis=1)


def _rate_hz(t_s: np.ndarray) -> float:
    steps = np.diff(t_s)
    return float(1.0 / np.median(steps)) if len(steps) else 1.0


def _lighter(colour: RGB) -> RGB:
    r, g, b = (int(c + (255 - c) * 0.5) for c in colour)
    return (r, g, b)


def _contact_colour(kind: str) -> RGB:
    return CONTACT_RGB if kind == "contact" else NEAR_MISS_RGB


def _verdict_counts(cuts: Sequence[CutMark]) -> str:
    verdicts = [c.verdict for c in cuts]
    order = ("correct", "wrong", "missed", "redundant", "unvalidated")
    parts = [f"{verdicts.count(v)} {v}" for v in order if v in verdicts]
    return ", ".join(parts) if parts else "no cuts"

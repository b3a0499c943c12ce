"""The view served: scene nodes per robot link, vine piece and cut; time; contact colours."""

from __future__ import annotations

import socket
from pathlib import Path

import numpy as np
import pytest

from prunebot.errors import InvalidInputError
from prunebot.viewer.scene_content import CONTACT_RGB, ViewContent, load_view_content
from prunebot.viewer.server import ViewServer, check_port, polyline_segments


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@pytest.fixture(scope="module")
def content(blind_plan_dir: Path, scene_dir: Path, blind_report_path: Path) -> ViewContent:
    return load_view_content(blind_plan_dir, scene_dir=scene_dir, report_path=blind_report_path)


@pytest.fixture(scope="module")
def view(content: ViewContent):  # type: ignore[no-untyped-def]
    with ViewServer(content, host="127.0.0.1", port=free_port()) as server:
        yield server


def test_the_scene_holds_the_robot_the_vine_and_one_frame_per_cut(
    view: ViewServer, content: ViewContent
) -> None:
    scene = view.server.scene
    for link in content.links:
        assert scene.get_handle_by_name(f"/robot/{link.name}") is not None
    for source in ("planned", "true"):
        for k in range(len(content.vine_of(source))):
            assert scene.get_handle_by_name(f"/vine/{source}/{k}") is not None
    for k, cut in enumerate(content.cuts):
        frame = scene.get_handle_by_name(f"/cuts/{k}/frame")
        assert frame is not None
        np.testing.assert_allclose(frame.position, cut.T_base_cut[:3, 3], atol=1e-6)
        assert scene.get_handle_by_name(f"/cuts/{k}/approach") is not None
    assert scene.get_handle_by_name(f"/cuts/{len(content.cuts)}/frame") is None
    assert view.url == f"http://127.0.0.1:{view.port}/"


def test_showing_a_time_poses_the_robot_and_colours_the_contacts(
    view: ViewServer, content: ViewContent
) -> None:
    contact = content.contacts[0]
    t_s = 0.5 * (contact.t_start_s + contact.t_end_s)
    view.show_time(t_s)
    i = content.timeline.index_at(t_s)
    touched = {link.name for link in content.links if link.link == contact.robot_link}
    assert touched
    for link in content.links:
        handle = view.server.scene.get_handle_by_name(f"/robot/{link.name}")
        assert handle is not None
        np.testing.assert_allclose(
            handle.position, content.timeline.link_poses[link.name][i][:3, 3], atol=1e-6
        )
        if link.name in touched:
            assert tuple(handle.color) == CONTACT_RGB
    clear_s = next(
        t
        for t in content.timeline.t_s
        if not any(c.active_at(float(t), margin_s=0.1) for c in content.contacts)
    )
    view.show_time(float(clear_s))
    for link in content.links:
        handle = view.server.scene.get_handle_by_name(f"/robot/{link.name}")
        assert handle is not None and tuple(handle.color) == link.colour


def test_a_port_in_use_is_refused_not_moved(content: ViewContent) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = int(taken.getsockname()[1])
        with pytest.raises(InvalidInputError, match=f"127.0.0.1:{port}"):
            ViewServer(content, host="127.0.0.1", port=port)


@pytest.mark.parametrize("port", [0, -1, 65536])
def test_a_port_out_of_range_is_refused(port: int) -> None:
    with pytest.raises(InvalidInputError, match="1-65535"):
        check_port("127.0.0.1", port)


def test_a_polyline_becomes_its_segments() -> None:
    points = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    segments = polyline_segments(points)
    assert segments.shape == (2, 2, 3)
    np.testing.assert_allclose(segments[1], [[1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])

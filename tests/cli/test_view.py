"""`prunebot view`: bad input is one line and status 2; the page shows the plan in a browser."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from prunebot.cli import run
from prunebot.validation.report import ValidationReport
from prunebot.viewer.browser import find_chromium, screenshot

BROWSER_TIMEOUT_S = 30.0


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@pytest.fixture(scope="module")
def validation_dir(
    blind_report: ValidationReport, tmp_path_factory: pytest.TempPathFactory
) -> Path:
    folder = tmp_path_factory.mktemp("validation")
    blind_report.save(folder / "report.json")
    return folder


def one_error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")
    return err[0]


def test_a_missing_plan_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["view", str(tmp_path / "nowhere"), "--port", str(free_port())]) == 2
    assert "does not exist" in one_error_line(capsys)


@pytest.mark.parametrize("port", ["0", "70000"])
def test_a_bad_port(blind_plan_dir: Path, port: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["view", str(blind_plan_dir), "--port", port]) == 2
    assert "1-65535" in one_error_line(capsys)


def test_a_port_in_use(blind_plan_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert run(["view", str(blind_plan_dir), "--port", str(port)]) == 2
    assert f"cannot listen on 127.0.0.1:{port}" in one_error_line(capsys)


def test_scene_and_perceived_together(
    blind_plan_dir: Path, scene_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["view", str(blind_plan_dir), "--scene", str(scene_dir), "--perceived"]
    assert run(argv) == 2
    assert "not both" in one_error_line(capsys)


def test_a_validation_folder_without_a_report(
    blind_plan_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["view", str(blind_plan_dir), "--validation", str(tmp_path), "--port", str(free_port())]
    assert run(argv) == 2
    assert "no validation report" in one_error_line(capsys)


def _start_view(argv: list[str]) -> subprocess.Popen[str]:
    process = subprocess.Popen(
        [sys.executable, "-m", "prunebot.cli", "view", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    assert process.stdout is not None
    deadline = time.monotonic() + BROWSER_TIMEOUT_S
    printed = []
    while time.monotonic() < deadline:
        line = process.stdout.readline()
        if not line:
            break
        printed.append(line)
        if "press Ctrl+C to stop" in line:
            return process
    process.kill()
    raise AssertionError(f"prunebot view did not start: {''.join(printed)}")


@pytest.mark.skipif(
    find_chromium() is None,
    reason="Chromium is not installed (Debian package `chromium`; .ci/run installs it)",
)
def test_the_page_shows_the_plan_in_a_browser(
    blind_plan_dir: Path, scene_dir: Path, validation_dir: Path, tmp_path: Path
) -> None:
    port = free_port()
    argv = [str(blind_plan_dir), "--scene", str(scene_dir), "--port", str(port)]
    process = _start_view([*argv, "--validation", str(validation_dir)])
    try:
        shot = tmp_path / "view.png"
        cuts = len(json.loads((blind_plan_dir / "plan.json").read_text())["cuts"])
        text = screenshot(
            f"http://127.0.0.1:{port}/",
            shot,
            wait_for=f"cuts: {cuts}",
            timeout_s=BROWSER_TIMEOUT_S,
            settle_s=2.0,
        )
    finally:
        process.send_signal(signal.SIGINT)
        out, _ = process.communicate(timeout=20)
    assert f"cuts: {cuts}" in text and "wrong" in text
    assert process.returncode == 0 and "stopped" in out
    image = cv2.imread(str(shot))
    assert image is not None
    # The 3-D canvas (left of the side panel) is drawn: not one flat colour.
    canvas = image[:, : image.shape[1] * 2 // 3].astype(float)
    assert float(np.std(canvas)) > 5.0


def test_demo_view_refuses_a_port_in_use_before_the_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        monkeypatch.setattr("prunebot.cli.demo.VIEW_PORT", taken.getsockname()[1])
        assert run(["demo", "--out", str(tmp_path / "demo"), "--view"]) == 2
    assert "cannot listen on" in one_error_line(capsys)
    assert not (tmp_path / "demo").exists()


def test_the_report_defaults_to_the_plan_folders_validation(tmp_path: Path) -> None:
    from prunebot.cli.view import report_file

    assert report_file(tmp_path, None) is None
    (tmp_path / "validation").mkdir()
    (tmp_path / "validation" / "report.json").write_text("{}")
    assert report_file(tmp_path, None) == tmp_path / "validation" / "report.json"
    assert report_file(tmp_path, tmp_path / "validation") == tmp_path / "validation" / "report.json"

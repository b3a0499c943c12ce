"""A screenshot of a web page in headless Chromium, taken once the page shows a given text.

Chromium is started with a DevTools port (`--remote-debugging-port=0`); the page is driven over
the DevTools protocol (a websocket, through the `websockets` client viser depends on):
navigate, poll `document.body.innerText` until it holds the text awaited, let the 3-D scene draw
for a moment, close the page's notifications, capture a PNG. `find_chromium` says where the
browser is (None when it is not installed: Debian's package is `chromium`).

Run as `python -m prunebot.viewer.browser URL OUT.png [--wait-for TEXT]`.
"""

from __future__ import annotations

import argparse
import base64
import contextlib
import itertools
import json
import shutil
import subprocess
import tempfile
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from websockets.sync.client import connect
from websockets.sync.connection import Connection

from prunebot.errors import DependencyError, InvalidInputError

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome")
"""Executable names tried, in order."""

SETTLE_S = 5.0
"""How long the scene draws after the awaited text shows [s]."""

_CLOSE_NOTIFICATIONS = (
    "document.querySelectorAll('.mantine-Notification-closeButton').forEach(b => b.click())"
)


def find_chromium() -> str | None:
    """The path of a Chromium executable on PATH, None when there is none."""
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path is not None:
            return path
    return None


def screenshot(
    url: str,
    out: Path,
    *,
    wait_for: str | None = None,
    timeout_s: float = 30.0,
    width: int = 1280,
    height: int = 800,
    settle_s: float = SETTLE_S,
) -> str:
    """Load `url`, wait until its text holds `wait_for`, write a PNG to `out`; return the text.

    The page draws for `settle_s` [s] after the text shows, before the capture.

    Raises:
        DependencyError: Chromium is not installed.
        InvalidInputError: the page did not show `wait_for` within `timeout_s` [s].

    """
    chromium = find_chromium()
    if chromium is None:
        raise DependencyError(
            "Chromium is not installed (Debian: `apt-get install chromium`); it takes the "
            "screenshot"
        )
    deadline = time.monotonic() + timeout_s
    with _browser(chromium, width, height, deadline) as page:
        page.call("Page.enable")
        page.call("Page.navigate", url=url)
        text = _wait_for_text(page, wait_for, deadline)
        time.sleep(settle_s)
        page.call("Runtime.evaluate", expression=_CLOSE_NOTIFICATIONS)
        time.sleep(0.5)
        shot = page.call("Page.captureScreenshot", format="png")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(base64.b64decode(shot["data"]))
    return text


class _Page:
    """One DevTools session on a page: `call` sends a command and returns its result."""

    def __init__(self, socket: Connection) -> None:
        self.socket = socket
        self._ids = itertools.count(1)

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        message_id = next(self._ids)
        self.socket.send(json.dumps({"id": message_id, "method": method, "params": params}))
        while True:
            reply = json.loads(self.socket.recv(timeout=30.0))
            if reply.get("id") == message_id:
                if "error" in reply:
                    raise InvalidInputError(f"the browser refused {method}: {reply['error']}")
                result: dict[str, Any] = reply.get("result", {})
                return result


def _wait_for_text(page: _Page, wait_for: str | None, deadline: float) -> str:
    text = ""
    while True:
        result = page.call(
            "Runtime.evaluate",
            expression="document.body ? document.body.innerText : ''",
            returnByValue=True,
        )
        text = str(result.get("result", {}).get("value", ""))
        if (wait_for is None and text) or (wait_for is not None and wait_for in text):
            return text
        if time.monotonic() > deadline:
            shown = " ".join(text.split())[:200] or "(nothing)"
            raise InvalidInputError(
                f"the page did not show {wait_for!r} in time; it shows: {shown}"
            )
        time.sleep(0.25)


@contextlib.contextmanager
def _browser(chromium: str, width: int, height: int, deadline: float) -> Iterator[_Page]:
    with tempfile.TemporaryDirectory(prefix="prunebot-chromium-") as profile:
        process = subprocess.Popen(
            [
                chromium,
                "--headless",
                "--no-sandbox",
                "--no-first-run",
                "--disable-dev-shm-usage",
                "--remote-debugging-port=0",
                f"--user-data-dir={profile}",
                f"--window-size={width},{height}",
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            port = _devtools_port(Path(profile), process, deadline)
            with connect(_page_socket(port), max_size=None, open_timeout=10.0) as socket:
                yield _Page(socket)
        finally:
            process.terminate()
            try:
                process.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def _devtools_port(profile: Path, process: subprocess.Popen[bytes], deadline: float) -> int:
    """The DevTools port Chromium writes into its profile's DevToolsActivePort file."""
    marker = profile / "DevToolsActivePort"
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise DependencyError(f"Chromium exited at start (status {process.returncode})")
        if marker.is_file():
            lines = marker.read_text().splitlines()
            if lines and lines[0].strip().isdigit():
                return int(lines[0])
        time.sleep(0.1)
    raise DependencyError("Chromium did not open its DevTools port in time")


def _page_socket(port: int) -> str:
    """The DevTools websocket address of the browser's first page."""
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10.0) as reply:
        targets = json.loads(reply.read())
    pages = [t for t in targets if t.get("type") == "page"]
    if not pages:
        raise DependencyError("Chromium opened no page")
    return str(pages[0]["webSocketDebuggerUrl"])


def main(argv: list[str] | None = None) -> int:
    """Take one screenshot (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("url")
    parser.add_argument("out", type=Path)
    parser.add_argument("--wait-for", default=None, help="Text the page must show first.")
    parser.add_argument("--timeout", type=float, default=60.0, help="Seconds to wait at most.")
    parser.add_argument("--width", type=int, default=1280)
    parser.add_argument("--height", type=int, default=800)
    args = parser.parse_args(argv)
    screenshot(
        args.url,
        args.out,
        wait_for=args.wait_for,
        timeout_s=args.timeout,
        width=args.width,
        height=args.height,
    )
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

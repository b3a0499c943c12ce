"""A PNG of the view of a plan: served here, opened in headless Chromium, captured.

`python -m prunebot.viewer.snapshot PLAN_DIR --scene SCENE_DIR --validation DIR --out view.png`
shows the plan at its first shear close (the robot at the vine) and writes the screenshot;
`make view-screenshot` makes docs/images/view.png this way from a demo run.
"""

from __future__ import annotations

import argparse
import socket
import threading
from pathlib import Path

from prunebot.viewer.browser import screenshot
from prunebot.viewer.scene_content import load_view_content
from prunebot.viewer.server import ViewServer


def snapshot(
    plan_dir: Path,
    out: Path,
    *,
    scene_dir: Path | None = None,
    report_path: Path | None = None,
    width: int = 1400,
    height: int = 900,
    timeout_s: float = 120.0,
    settle_s: float = 15.0,
) -> None:
    """Serve the view of `plan_dir` on a free local port and write its screenshot to `out`.

    The page draws for `settle_s` [s] before the capture (a software renderer fades a large
    scene in slowly).
    """
    content = load_view_content(plan_dir, scene_dir=scene_dir, report_path=report_path)
    with ViewServer(content, host="127.0.0.1", port=_free_port()) as view:
        closes = [t for t, label in content.timeline.events if label.startswith("close")]
        view.seek(closes[0] if closes else 0.0)
        thread = threading.Thread(target=view.serve_forever, daemon=True)
        thread.start()
        screenshot(
            view.url,
            out,
            wait_for=f"cuts: {len(content.planned_cuts)}",
            timeout_s=timeout_s,
            width=width,
            height=height,
            settle_s=settle_s,
        )
        view.stop()
        thread.join()


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def main(argv: list[str] | None = None) -> int:
    """Write one screenshot (see the module docstring)."""
    parser = argparse.ArgumentParser(description="A PNG of the 3-D view of a plan.")
    parser.add_argument("plan_dir", type=Path)
    parser.add_argument("--scene", type=Path, default=None)
    parser.add_argument("--validation", type=Path, default=None, help="A report.json.")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    snapshot(args.plan_dir, args.out, scene_dir=args.scene, report_path=args.validation)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

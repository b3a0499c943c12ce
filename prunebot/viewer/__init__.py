"""The 3-D view of a plan in the browser.

- `scene_content`: what the view shows, as plain objects (`load_view_content` -> `ViewContent`:
  robot links and their poses along the `Timeline`, vine pieces, `CutMark`s, `ContactMark`s);
- `server`: `ViewServer`, the content in a viser server, played along its timeline;
- `browser`: a screenshot of a page in headless Chromium; `snapshot`: a PNG of a plan's view.
"""

from prunebot.lazy_exports import lazy_exports

__all__, __getattr__ = lazy_exports(
    __name__,
    {
        "ContactMark": "scene_content",
        "CutMark": "scene_content",
        "MeshPiece": "scene_content",
        "RobotLink": "scene_content",
        "Timeline": "scene_content",
        "ViewContent": "scene_content",
        "load_view_content": "scene_content",
        "ViewServer": "server",
        "check_port": "server",
        "screenshot": "browser",
        "snapshot": "snapshot",
    },
)

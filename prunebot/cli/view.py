"""`prunebot view`: a plan in 3-D in the browser (robot, vine, cut targets, verdicts, contacts)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from prunebot.errors import InvalidInputError, ValidationInputError

REPORT_NAME = "report.json"

VIEW_HOST = "127.0.0.1"
"""The address the view listens on unless told otherwise (this machine only)."""

VIEW_PORT = 8080
"""The view's default TCP port."""


def register(app: typer.Typer) -> None:
    """Add the `view` command to `app`."""
    app.command("view")(view_command)


def view_command(
    plan_dir: Annotated[Path, typer.Argument(help="Plan folder (`prunebot plan --out`).")],
    scene: Annotated[
        Path | None,
        typer.Option("--scene", help="Scene folder: show its true vine beside the planned one."),
    ] = None,
    perceived: Annotated[
        bool,
        typer.Option(
            "--perceived", help="Show the vine perceived in PLAN_DIR only (obstacles.json)."
        ),
    ] = False,
    validation: Annotated[
        Path | None,
        typer.Option(
            "--validation",
            help="Validation folder or report.json (default: PLAN_DIR/validation when present).",
        ),
    ] = None,
    robot: Annotated[
        str | None,
        typer.Option("--robot", "-r", help="Robot name or YAML (default: the plan's robot)."),
    ] = None,
    host: Annotated[str, typer.Option("--host", help="Address to listen on.")] = VIEW_HOST,
    port: Annotated[int, typer.Option("--port", help="TCP port to listen on.")] = VIEW_PORT,
) -> None:
    """Serve an interactive 3-D view of a plan in the browser until Ctrl+C.

    The robot plays the trajectory (time slider, play/pause, speed, shear closes marked); the
    vine the planner saw and, with --scene, the true vine are shown; every cut target has its
    region, cut frame, approach and retreat, coloured by its validation verdict.
    """
    serve_view(
        plan_dir,
        scene=scene,
        perceived=perceived,
        validation=validation,
        robot=robot,
        host=host,
        port=port,
    )


def serve_view(
    plan_dir: Path,
    *,
    scene: Path | None = None,
    perceived: bool = False,
    validation: Path | None = None,
    robot: str | None = None,
    host: str = VIEW_HOST,
    port: int = VIEW_PORT,
) -> None:
    """Load the view of `plan_dir`, print its URL and serve it until Ctrl+C."""
    if scene is not None and perceived:
        raise InvalidInputError(
            "give either --scene SCENE_DIR (the true vine beside the planned one) or "
            "--perceived (the planned vine only), not both"
        )
    from prunebot.viewer.scene_content import load_view_content
    from prunebot.viewer.server import ViewServer

    check_port(host, port)
    content = load_view_content(
        plan_dir,
        scene_dir=scene,
        perceived=perceived,
        report_path=report_file(plan_dir, validation),
        robot=robot,
    )
    with ViewServer(content, host=host, port=port) as view:
        typer.echo(f"prunebot view: {content.title}")
        typer.echo(f"open {view.url} in a browser; press Ctrl+C to stop")
        try:
            view.serve_forever()
        except KeyboardInterrupt:
            typer.echo("stopped")


def check_port(host: str, port: int) -> None:
    """InvalidInputError unless the view can listen on `host:port` (`prunebot.viewer.server`)."""
    from prunebot.viewer.server import check_port as check_view_port

    check_view_port(host, port)


def report_file(plan_dir: Path, validation: Path | None) -> Path | None:
    """The report.json to show: `validation` (a folder or the file), else PLAN_DIR/validation's.

    ValidationInputError when `validation` is given and holds no report.
    """
    if validation is None:
        default = plan_dir / "validation" / REPORT_NAME
        return default if default.is_file() else None
    path = validation / REPORT_NAME if validation.is_dir() else validation
    if not path.is_file():
        raise ValidationInputError(
            f"no validation report at {path} (write one with `prunebot validate PLAN_DIR "
            "--scene SCENE_DIR --out DIR`)"
        )
    return path

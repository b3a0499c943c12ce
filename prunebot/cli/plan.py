"""The `prunebot plan` command: cut targets (or an RGB-D capture) in, a validated plan out.

The options become a `prunebot.pipeline.plan.PlanRequest` (see that module for the input modes
and obstacle sources); `run_plan` reports its stages to `stage_bars`, one rich progress bar per
stage, and `print_plan_summary` prints what was perceived, planned and written.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TaskID, TextColumn, TimeElapsedColumn
from rich.table import Table

from prunebot.formats.output_paths import check_output_folder
from prunebot.formats.row_description import load_row_description, load_row_pose
from prunebot.perception.settings import PerceptionSettings
from prunebot.pipeline.plan import OBSTACLE_SOURCES, PlannedVine, PlanRequest, run_plan
from prunebot.planning.ordering import ORDER_POLICIES
from prunebot.planning.planning_settings import PlanningSettings
from prunebot.progress import ProgressCallback
from prunebot.robot.model import Robot
from prunebot.settings import load_settings


def register(app: typer.Typer) -> None:
    """Add the `plan` command to `app`."""
    app.command("plan")(plan_command)


def plan_command(
    out: Annotated[Path, typer.Option("--out", help="Output folder (created).")],
    targets: Annotated[
        Path | None, typer.Option("--targets", help="Cut targets (targets.json).")
    ] = None,
    scene: Annotated[
        Path | None, typer.Option("--scene", help="Simulated scene folder (prunebot sim generate).")
    ] = None,
    rgb: Annotated[Path | None, typer.Option("--rgb", help="Colour image.")] = None,
    depth: Annotated[
        Path | None, typer.Option("--depth", help="Depth image (.npy metres, 16-bit .png mm).")
    ] = None,
    camera: Annotated[Path | None, typer.Option("--camera", help="camera.yaml.")] = None,
    segmentation: Annotated[
        Path | None, typer.Option("--segmentation", help="Instances (COCO JSON).")
    ] = None,
    robot: Annotated[
        str | None,
        typer.Option("--robot", "-r", help="ur5, panda or a YAML (default ur5; scene's robot)."),
    ] = None,
    vine: Annotated[
        Path | None,
        typer.Option("--vine", help="Vine mesh (OBJ/STL/PLY) or obstacle description (JSON/YAML)."),
    ] = None,
    obstacles: Annotated[
        str | None,
        typer.Option("--obstacles", help=f"Collision scene: {', '.join(OBSTACLE_SOURCES)}."),
    ] = None,
    config: Annotated[Path | None, typer.Option("--config", help="Planning settings YAML.")] = None,
    perception_config: Annotated[
        Path | None, typer.Option("--perception-config", help="Perception settings YAML.")
    ] = None,
    order: Annotated[
        str | None,
        typer.Option("--order", help=f"Ordering policy: {', '.join(ORDER_POLICIES)}."),
    ] = None,
    row: Annotated[
        Path | None,
        typer.Option("--row", help="Row description YAML: the trellis (default config/row.yaml)."),
    ] = None,
    row_pose: Annotated[
        Path | None,
        typer.Option(
            "--row-pose", help="Row frame in the base frame, YAML (default: the scene's)."
        ),
    ] = None,
    trellis: Annotated[
        bool,
        typer.Option(
            "--trellis/--no-trellis",
            help="Add the row's wires and posts to perceived or --vine obstacles.",
        ),
    ] = True,
    view: Annotated[
        list[Path] | None,
        typer.Option(
            "--view",
            metavar="DIR",
            help="Further view folder (rgb.png, depth, camera.yaml, segmentation), repeatable: "
            "its canes join the perceived obstacles (default: the scene's scan views).",
        ),
    ] = None,
    scan_views: Annotated[
        bool,
        typer.Option("--scan-views/--no-scan-views", help="Use the scene's scan views."),
    ] = True,
) -> None:
    """Plan every cut: (perception, localisation,) candidates, order, transits, timing, gate.

    With --scene, --segmentation replaces the scene's instances.json (e.g. a detector's output).
    The trellis of --row joins the perceived or --vine obstacles where the row frame is known
    (the scene's, or --row-pose); the scene's meshes (--obstacles scene) hold it already.
    The canes of further views (the scene's scan views, or each --view) join the perceived
    obstacles where the capture did not see them.
    """
    started = time.perf_counter()
    check_output_folder(out, label="--out")
    settings = load_settings(PlanningSettings, config)
    request = PlanRequest(
        targets,
        vine,
        settings,
        scene=scene,
        rgb=rgb,
        depth=depth,
        camera=camera,
        segmentation=segmentation,
        obstacles=obstacles,
        perception=load_settings(PerceptionSettings, perception_config),
        robot=Robot.load(robot) if robot is not None else None,
        order=order,
        row=load_row_description(row) if trellis else None,
        row_pose=load_row_pose(row_pose) if row_pose is not None else None,
        trellis=trellis,
        views=tuple(view) if view else (None if scan_views else ()),
    )
    with stage_bars(Console(stderr=True)) as progress:
        planned = run_plan(request, out, progress=progress)
    print_plan_summary(Console(), planned, time.perf_counter() - started)


@contextlib.contextmanager
def stage_bars(console: Console, *, transient: bool = False) -> Iterator[ProgressCallback]:
    """A rich progress display with one bar per stage, driven by the `ProgressCallback` yielded.

    A stage gets its bar the first time it is reported; reported again, its bar is updated. On a
    console that is not a terminal (a log file) the bars are transient: nothing is left of them,
    so an error that follows stays the only line.
    """
    bar = Progress(
        TextColumn("{task.description:>16}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
        console=console,
        transient=transient or not console.is_terminal,
    )
    tasks: dict[str, TaskID] = {}

    def report(stage: str, done: int, total: int) -> None:
        if stage not in tasks:
            tasks[stage] = bar.add_task(stage, total=total)
        bar.update(tasks[stage], completed=done, total=total)

    with bar:
        yield report


def print_plan_summary(console: Console, planned: PlannedVine, wall: float) -> None:
    """What was perceived, planned and skipped, the stage times and the files written."""
    plan, inputs, written = planned.plan, planned.inputs, planned.written
    stats = plan.statistics
    if inputs.observed is not None:
        localised = inputs.observed.localisation
        selected = len(inputs.observed.perception.selection.selected)
        console.print(
            f"perception: {selected} cuts selected; localised {len(localised.targets)}, "
            f"{len(localised.failures)} without depth"
        )
        console.print(f"obstacles: {inputs.obstacle_source} ({len(inputs.obstacles)} pieces)")
        if localised.reason is not None:
            console.print(f"note: {localised.reason}")
        for failure in localised.failures:
            console.print(f"not localised: pruning point {failure.point_id}: {failure.reason}")
    console.print(
        f"[bold]{len(plan.cuts)} cuts planned[/bold], {len(plan.skipped)} skipped; "
        f"planning {stats.planning_time:.2f} s (command {wall:.2f} s); "
        f"execution {stats.execution_time:.2f} s ({plan.execution_time_per_cut:.2f} s per cut)"
    )
    for note in plan.notes:
        console.print(f"note: {note}")
    if plan.skipped:
        table = Table("skipped cut", "reason")
        for skipped in plan.skipped:
            table.add_row(skipped.target_id, skipped.reason)
        console.print(table)
    stages = ", ".join(f"{k} {v:.2f} s" for k, v in stats.stage_times.items())
    console.print(f"stages: {stages}")
    console.print(
        f"order ({stats.ordering_method}): transits {stats.ordering_cost:.2f} s "
        f"vs naive {stats.naive_cost:.2f} s"
        + (f", exact optimum {stats.optimal_cost:.2f} s" if stats.optimal_cost is not None else "")
    )
    for name, path in written.items():
        console.print(f"wrote {name}: {path}")

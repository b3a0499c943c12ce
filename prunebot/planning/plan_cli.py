"""The `prunebot plan` command: cut targets in, a validated, exported cut plan out.

Inputs are resolved by a small registry of input modes (`INPUT_MODES`): each mode reads its own
options into a `PlanInputs` (targets + obstacles). Today there is one, `targets` (a targets.json
file and an optional vine file); a scene folder or RGB-D images can be added later as new options
plus a new mode, without changing the existing options.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TaskID, TextColumn, TimeElapsedColumn
from rich.table import Table

from prunebot.errors import InvalidInputError
from prunebot.planning.cut_plan import CutPlan
from prunebot.planning.cut_target import CutTarget, load_targets
from prunebot.planning.exports import default_formats, write_exports
from prunebot.planning.ordering import ORDER_POLICIES
from prunebot.planning.planner import plan_cuts
from prunebot.planning.planning_settings import PlanningSettings
from prunebot.planning.robot import Robot
from prunebot.planning.vine_obstacles import VineObstacles
from prunebot.resources import config_dir


@dataclass(frozen=True)
class PlanRequest:
    """The command's options, as given."""

    targets: Path | None
    vine: Path | None
    settings: PlanningSettings


@dataclass(frozen=True)
class PlanInputs:
    """What the planner needs, whatever the input mode."""

    targets: list[CutTarget]
    obstacles: VineObstacles
    files: list[Path] = field(default_factory=list)


def _targets_mode(request: PlanRequest) -> PlanInputs:
    if request.targets is None:
        raise InvalidInputError("give --targets targets.json")
    c = request.settings.collision
    obstacles = VineObstacles()
    files = [request.targets]
    if request.vine is not None:
        obstacles = VineObstacles.from_file(
            request.vine, piece_length=c.capsule_piece_length, chunk_size=c.mesh_chunk_size
        )
        files.append(request.vine)
    return PlanInputs(load_targets(request.targets), obstacles, files)


INPUT_MODES: dict[str, Callable[[PlanRequest], PlanInputs]] = {"targets": _targets_mode}
"""Input modes by name: each turns the command's options into planner inputs."""


def register(app: typer.Typer) -> None:
    """Add the `plan` command to `app`."""
    app.command("plan")(plan_command)


def plan_command(
    out: Annotated[Path, typer.Option("--out", help="Output folder (created).")],
    targets: Annotated[
        Path | None, typer.Option("--targets", help="Cut targets (targets.json).")
    ] = None,
    robot: Annotated[str, typer.Option("--robot", "-r", help="ur5, panda or a YAML.")] = "ur5",
    vine: Annotated[
        Path | None,
        typer.Option("--vine", help="Vine mesh (OBJ/STL/PLY) or obstacle description (JSON/YAML)."),
    ] = None,
    config: Annotated[Path | None, typer.Option("--config", help="Planning settings YAML.")] = None,
    order: Annotated[
        str | None,
        typer.Option("--order", help=f"Ordering policy: {', '.join(ORDER_POLICIES)}."),
    ] = None,
) -> None:
    """Plan every cut: candidates, order, transits, timing, safety gate; write the exports."""
    started = time.perf_counter()
    settings = PlanningSettings.from_yaml(config or config_dir() / "planning.yaml")
    inputs = INPUT_MODES["targets"](PlanRequest(targets, vine, settings))
    model = Robot.load(robot)
    console = Console(stderr=True)
    with _StageProgress(console) as (bar, tasks):

        def report(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(stage, total=total)
            bar.update(tasks[stage], completed=done, total=total)

        plan = plan_cuts(
            inputs.targets, model, inputs.obstacles, settings, order_policy=order, progress=report
        )
    written = write_exports(plan, out, default_formats(model.name), inputs=inputs.files)
    _summary(Console(), plan, written, time.perf_counter() - started)


class _StageProgress:
    """A rich progress display with one bar per stage."""

    def __init__(self, console: Console) -> None:
        self.bar = Progress(
            TextColumn("{task.description:>16}"),
            BarColumn(),
            TextColumn("{task.completed}/{task.total}"),
            TimeElapsedColumn(),
            console=console,
            transient=False,
        )
        self.tasks: dict[str, TaskID] = {}

    def __enter__(self) -> tuple[Progress, dict[str, TaskID]]:
        self.bar.start()
        return self.bar, self.tasks

    def __exit__(self, *exc: object) -> None:
        self.bar.stop()


def _summary(console: Console, plan: CutPlan, written: dict[str, Path], wall: float) -> None:
    stats = plan.statistics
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

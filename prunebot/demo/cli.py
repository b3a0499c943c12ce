"""`prunebot demo`: the whole stack on one simulated vine."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from prunebot.demo.pipeline import DemoSummary, demo_sim_settings, load_demo_options, run_demo
from prunebot.errors import InvalidInputError, OutputPathError


def register(app: typer.Typer) -> None:
    """Add the `demo` command to `app`."""
    app.command("demo")(demo_command)


def demo_command(
    seed: Annotated[int, typer.Option("--seed", "-s", help="Vine seed (integer >= 0).")] = 0,
    robot: Annotated[
        str, typer.Option("--robot", "-r", help="ur5, panda or a robot YAML.")
    ] = "ur5",
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("out/demo"),
    weights: Annotated[
        Path | None,
        typer.Option("--weights", help="Mask R-CNN weights (default: degraded instances)."),
    ] = None,
    config: Annotated[
        Path | None, typer.Option("--config", help="Demo settings (default config/demo.yaml).")
    ] = None,
    sim_config: Annotated[
        Path | None, typer.Option("--sim-config", help="Sim settings the demo's are merged over.")
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Write into a non-empty folder.")] = False,
) -> None:
    """Simulate a vine, segment, perceive, localise, plan, validate and export; print a summary."""
    if seed < 0:
        raise InvalidInputError(f"--seed must be an integer >= 0, got {seed}")
    if out.exists() and (not out.is_dir() or (any(out.iterdir()) and not force)):
        raise OutputPathError(f"output folder {out} is not empty; pass --force to write into it")
    for given in (weights, config, sim_config):
        if given is not None and out.resolve() in given.resolve().parents:
            raise OutputPathError(f"output folder {out} holds the input {given}; choose another")
    options = load_demo_options(config)
    sim_settings = demo_sim_settings(options, sim_config)
    console = Console(stderr=True)
    summary = run_demo(
        seed=seed,
        robot=robot,
        out=out,
        options=options,
        sim_settings=sim_settings,
        weights=weights,
        console=console,
    )
    _print(summary, out, Console())


def _print(summary: DemoSummary, out: Path, console: Console) -> None:
    table = Table("true cuts (visible)", "selected", "localised", "planned", "validated", "plan")
    table.add_row(
        f"{summary.true_cuts} ({summary.true_cuts_visible})",
        str(summary.selected),
        str(summary.localised),
        str(summary.planned),
        str(summary.validated),
        "[green]PASS[/green]" if summary.plan_passed else "[red]FAIL[/red]",
    )
    console.print(f"[bold]prunebot demo[/bold]: {summary.robot}, seed {summary.seed}")
    console.print(table)
    console.print(
        f"planning {summary.planning_time_s:.1f} s, execution {summary.execution_time_s:.1f} s, "
        f"whole demo {summary.wall_time_s:.1f} s"
    )
    for error in summary.errors:
        console.print(f"  {error}")
    console.print(f"artefacts in {out}: scene/, plan/, validation/, demo.json")

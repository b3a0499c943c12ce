"""`prunebot demo`: the whole stack on one simulated vine."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich import box
from rich.console import Console
from rich.table import Table

from prunebot.cli.plan import stage_bars
from prunebot.cli.tables import verdict
from prunebot.cli.view import VIEW_HOST, VIEW_PORT, check_port, serve_view
from prunebot.errors import InvalidInputError, OutputPathError
from prunebot.formats.output_paths import refuse_input_folder
from prunebot.pipeline.demo import (
    DemoOptions,
    DemoSummary,
    demo_settings,
    parse_stations,
    run_demo,
    with_inputs,
    with_stations,
)
from prunebot.pipeline.funnel import funnel_line
from prunebot.robot.model import Robot
from prunebot.settings import load_settings
from prunebot.sim.presets import load_preset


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
    planning_config: Annotated[
        Path | None,
        typer.Option("--planning-config", help="Planning settings (default config/planning.yaml)."),
    ] = None,
    validation_config: Annotated[
        Path | None,
        typer.Option(
            "--validation-config", help="Validation settings (default config/validation.yaml)."
        ),
    ] = None,
    preset: Annotated[
        str | None,
        typer.Option(
            "--preset",
            help="Scene preset merged over the sim settings before the demo's: vsp_cordon (the "
            "default scene) or potted (config/presets/NAME.yaml).",
        ),
    ] = None,
    stations: Annotated[
        str | None,
        typer.Option(
            "--stations",
            help="Robot base offsets along the row [m], comma-separated, e.g. -0.5,0,0.5 "
            "(default: config/demo.yaml's).",
        ),
    ] = None,
    inputs: Annotated[
        str | None,
        typer.Option(
            "--inputs",
            help="What the planner is fed: perceived (perception on each capture) or oracle "
            "(the true cuts and the true meshes; default: config/demo.yaml's).",
        ),
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Write into a non-empty folder.")] = False,
    view: Annotated[
        bool,
        typer.Option(
            "--view", help="Then serve the 3-D view of the last station (`prunebot view`)."
        ),
    ] = False,
) -> None:
    """Simulate a vine, segment, perceive, localise, plan, validate and export; print a summary.

    With several stations the robot works the vine from each base position in turn; a cut
    planned at one station is not planned again at the next.
    """
    if seed < 0:
        raise InvalidInputError(f"--seed must be an integer >= 0, got {seed}")
    offsets = parse_stations(stations) if stations is not None else None
    if out.exists() and (not out.is_dir() or (any(out.iterdir()) and not force)):
        raise OutputPathError(f"output folder {out} is not empty; pass --force to write into it")
    refuse_input_folder(out, (weights, config, sim_config, planning_config, validation_config))
    options = load_settings(DemoOptions, config)
    if inputs is not None:
        options = with_inputs(options, inputs)
    if offsets is not None:
        options = with_stations(options, offsets)
    base = None if preset is None else load_preset(preset, sim_config)
    settings = demo_settings(
        options,
        sim_config=sim_config,
        sim_base=base,
        planning_config=planning_config,
        validation_config=validation_config,
    )
    if view:
        check_port(VIEW_HOST, VIEW_PORT)
    model = Robot.load(robot)
    with stage_bars(Console(stderr=True)) as progress:
        summary = run_demo(
            seed=seed, robot=model, out=out, settings=settings, weights=weights, progress=progress
        )
    _print(summary, out, Console())
    if view:
        _view_last_station(summary, out)


def _view_last_station(summary: DemoSummary, out: Path) -> None:
    """Serve the view of the last station's plan, scene and validation report."""
    several = len(summary.stations) > 1
    folder = out / "stations" / str(summary.stations[-1].station) if several else out
    report = folder / "validation" / "report.json"
    serve_view(
        folder / "plan",
        scene=folder / "scene",
        validation=report if report.is_file() else None,
        host=VIEW_HOST,
        port=VIEW_PORT,
    )


def _print(summary: DemoSummary, out: Path, console: Console) -> None:
    several = len(summary.stations) > 1
    columns = ["true cuts (visible)", "selected", "localised", "planned", "validated", "plan"]
    if several:
        # One row per station and the merged row, narrow enough for an 80-column terminal.
        columns = ["station\n(base, m)", "true\n(visible)", *columns[1:3], "planned\nearlier"]
        columns += ["planned", "validated", "plan"]
    table = (
        Table(*columns, box=box.SIMPLE_HEAD, collapse_padding=True, pad_edge=False)
        if several
        else Table(*columns)
    )
    for station in summary.stations if several else []:
        table.add_row(
            f"{station.station} ({station.offset_m:+.2f})",
            f"{station.true_cuts} ({station.true_cuts_visible})",
            str(station.selected),
            str(station.localised),
            str(station.planned_earlier),
            str(station.planned),
            str(station.validated),
            verdict(station.plan_passed),
        )
    merged = [
        f"{summary.true_cuts} ({summary.true_cuts_visible})",
        str(summary.selected),
        str(summary.localised),
        str(summary.planned),
        str(summary.validated),
        verdict(summary.plan_passed),
    ]
    if several:
        merged = ["all", *merged[:3], str(summary.planned_earlier), *merged[3:]]
        table.add_section()
    table.add_row(*merged)
    where = f", {len(summary.stations)} stations" if several else ""
    console.print(f"[bold]prunebot demo[/bold]: {summary.robot}, seed {summary.seed}{where}")
    console.print(table)
    views = sum(s.scan_views for s in summary.stations)  # scene/scan.json of each station
    scan = f"scan {summary.scan_time_s:.1f} s ({views} views), " if views else ""
    console.print(
        f"{scan}planning {summary.planning_time_s:.1f} s, execution "
        f"{summary.execution_time_s:.1f} s"
        + (" (all stations)" if several else "")
        + f", whole demo {summary.wall_time_s:.1f} s"
    )
    if summary.funnel is not None:
        console.print(f"funnel: {funnel_line(summary.funnel)}", highlight=False)
    for error in summary.errors:
        console.print(f"  {error}")
    layout = "stations/<k>/{scene,plan,validation}/" if several else "scene/, plan/, validation/"
    console.print(f"artefacts in {out}: {layout}, demo.json")

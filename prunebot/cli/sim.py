"""Simulation commands of the `prunebot` CLI (`prunebot sim generate | dataset | view`).

PyBullet and the scene modules are imported inside the commands: other commands of the CLI do not
pay for them (nor see PyBullet's start-up banner).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from prunebot.errors import InvalidInputError
from prunebot.resources import resolve_robot_file
from prunebot.robot.model import Robot
from prunebot.settings import load_settings
from prunebot.sim.growth import check_seed
from prunebot.sim.presets import load_preset
from prunebot.sim.vine_settings import SimSettings

logger = logging.getLogger(__name__)

sim_app = typer.Typer(
    name="sim",
    help="The vine world: simulated dormant vines, rendered images and ground truth.",
    no_args_is_help=True,
)

SeedOption = Annotated[str, typer.Option("--seed", "-s", help="Scene seed (integer >= 0).")]
OutOption = Annotated[Path, typer.Option("--out", "-o", help="Output folder (must be empty).")]
RobotOption = Annotated[
    str, typer.Option("--robot", "-r", help="Shipped robot (ur5, panda) or a robot YAML path.")
]
ConfigOption = Annotated[
    Path | None,
    typer.Option("--config", help="Sim settings YAML (default: the shipped config/sim.yaml)."),
]
ForceOption = Annotated[bool, typer.Option("--force", help="Write into a non-empty output folder.")]
PresetOption = Annotated[
    str | None,
    typer.Option(
        "--preset",
        help="Scene preset merged over the settings: vsp_cordon (the default scene) or potted "
        "(config/presets/NAME.yaml).",
    ),
]


def parse_seed(text: str) -> int:
    """A seed from the command line; InvalidInputError naming the value otherwise."""
    try:
        value = int(text.strip())
    except ValueError:
        raise InvalidInputError(f"--seed must be an integer >= 0, got {text!r}") from None
    return check_seed(value)


def _load(
    robot: str, config: Path | None, preset: str | None = None
) -> tuple[SimSettings, Robot, Path, list[Path]]:
    settings = load_settings(SimSettings, config) if preset is None else load_preset(preset, config)
    robot_file = resolve_robot_file(robot)
    inputs = [robot_file] + ([config] if config is not None else [])
    return settings, Robot.from_yaml(robot_file), robot_file.resolve().parent, inputs


@sim_app.command("generate")
def generate_command(
    seed: SeedOption,
    out: OutOption,
    robot: RobotOption = "ur5",
    config: ConfigOption = None,
    preset: PresetOption = None,
    force: ForceOption = False,
    scan: Annotated[
        bool,
        typer.Option(
            "--scan/--no-scan",
            help="Also plan and render the scan views of planning.scan (views/, scan.json).",
        ),
    ] = False,
    planning_config: Annotated[
        Path | None,
        typer.Option("--planning-config", help="Planning settings YAML (the scan views)."),
    ] = None,
) -> None:
    """Grow, render and label one vine; write the scene folder.

    With --scan the arm's scan views (planning.scan) are planned from the capture configuration
    and rendered too, as `prunebot demo` does at each station.
    """
    from prunebot.pipeline.station_scan import simulate_station
    from prunebot.planning.planning_settings import PlanningSettings
    from prunebot.sim.generate import check_output_dir

    value = parse_seed(seed)
    settings, model, _, inputs = _load(robot, config, preset)
    if planning_config is not None:
        inputs.append(planning_config)
    planning = load_settings(PlanningSettings, planning_config)
    check_output_dir(out, force=force, inputs=tuple(inputs))
    start = time.perf_counter()
    capture, plan = simulate_station(value, model, settings, planning, out, scan=scan)
    cuts = capture.truth.cuts
    views = f", {len(plan.views)} scan views ({plan.scan_time_s:.1f} s)" if scan else ""
    Console().print(
        f"seed {value}: {len(capture.vine.canes)} canes, {len(capture.vine.nodes)} nodes, "
        f"{len(capture.segmentation.instances)} visible instances, {len(cuts)} true cuts "
        f"({sum(c.visible for c in cuts)} visible){views}; "
        f"{time.perf_counter() - start:.1f} s -> {out}"
    )
    arrival = plan.arrival
    if arrival is not None and arrival.problem is not None:
        then = (
            "captured from the travel pose" if arrival.blocked else "came straight to the capture"
        )
        Console().print(f"  arrival: {arrival.problem}; {then}")
    for name, reason in plan.skipped.items():
        Console().print(f"  scan view {name} left out: {reason}")


@sim_app.command("dataset")
def dataset_command(
    n: Annotated[int, typer.Option("--n", help="Number of images.", min=1)],
    out: OutOption,
    split: Annotated[
        float, typer.Option("--split", help="Share of images for training.", min=0.0, max=1.0)
    ] = 0.8,
    seed: Annotated[str, typer.Option("--seed", "-s", help="Seed of the first scene.")] = "0",
    robot: RobotOption = "ur5",
    config: ConfigOption = None,
    preset: PresetOption = None,
    force: ForceOption = False,
) -> None:
    """Render a COCO train/val set of vines (images/, train.json, val.json)."""
    from prunebot.sim.dataset import make_dataset
    from prunebot.sim.generate import check_output_dir

    value = parse_seed(seed)
    settings, model, robot_dir, inputs = _load(robot, config, preset)
    check_output_dir(out, force=force, inputs=tuple(inputs))
    columns = (
        TextColumn("[bold]rendering vines"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    )
    with Progress(*columns) as bar:
        task = bar.add_task("vines", total=n)
        result = make_dataset(
            settings,
            n=n,
            out=out,
            robot=model,
            robot_dir=robot_dir,
            split=split,
            seed=value,
            progress=lambda done, _total: bar.update(task, completed=done),
        )
    Console().print(
        f"{result.n_train} train + {result.n_val} val images, {result.n_annotations} "
        f"annotations -> {result.train_json}, {result.val_json}"
    )


@sim_app.command("view")
def view_command(
    seed: SeedOption = "0",
    robot: RobotOption = "ur5",
    config: ConfigOption = None,
    preset: PresetOption = None,
    seconds: Annotated[
        float, typer.Option("--seconds", help="Close after this long (0: when the window closes).")
    ] = 0.0,
) -> None:
    """Open the PyBullet GUI on one vine with the robot at its capture configuration."""
    import pybullet as p

    value = parse_seed(seed)
    settings, model, robot_dir, _ = _load(robot, config, preset)
    from prunebot.sim.generate import capture_configuration
    from prunebot.sim.growth import grow_vine
    from prunebot.sim.scene import VineWorld

    vine = grow_vine(settings.vine, seed=value)
    q = capture_configuration(model, settings)
    with VineWorld(vine, settings, robot=model, q=q, robot_dir=robot_dir, gui=True) as world:
        start = time.monotonic()
        while p.isConnected(physicsClientId=world.client):
            if seconds and time.monotonic() - start > seconds:
                break
            time.sleep(0.05)


def register(app: typer.Typer) -> None:
    """Add the simulation commands to `app`."""
    app.add_typer(sim_app, name="sim")

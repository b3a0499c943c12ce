"""Planning commands of the `prunebot` CLI: robot inspection and inverse kinematics."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from prunebot.cli import plan as plan_cli
from prunebot.cut_frame import cut_pose
from prunebot.errors import InvalidInputError
from prunebot.formats.json_files import write_json
from prunebot.formats.output_paths import refuse_input_overwrite
from prunebot.pipeline.ik_demo import run_ik_demo
from prunebot.planning.ik import IKResult, IKSettings, QPInverseKinematics
from prunebot.resources import resolve_robot_file
from prunebot.robot.model import Robot
from prunebot.robot.spec import RobotSpec
from prunebot.settings import load_settings

RobotOption = Annotated[
    str, typer.Option("--robot", "-r", help="Shipped robot (ur5, panda) or a robot YAML path.")
]
ConfigOption = Annotated[
    Path | None,
    typer.Option("--config", help="IK settings YAML (default: the shipped config/ik.yaml)."),
]
JsonOption = Annotated[
    Path | None, typer.Option("--json", help="Also write the results to this JSON file.")
]
Vector3 = tuple[float, float, float]


def register(app: typer.Typer) -> None:
    """Add the planning commands to `app`."""
    app.command("robot")(robot_command)
    app.command("ik")(ik_command)
    app.command("ik-demo")(ik_demo_command)
    plan_cli.register(app)


def robot_command(robot: RobotOption = "ur5") -> None:
    """Show a robot description: joints and limits, frames, TCP and camera at home."""
    model = Robot.load(robot)
    console = Console()
    console.print(f"[bold]{model.name}[/bold]: {model.spec.description}")
    table = Table("joint", "lower", "upper", "vel", "acc", "jerk", "home")
    limits = model.limits
    for i, name in enumerate(model.joint_names):
        table.add_row(
            name,
            *(
                f"{value:.4g}"
                for value in (
                    limits.lower[i],
                    limits.upper[i],
                    limits.velocity[i],
                    limits.acceleration[i],
                    limits.jerk[i],
                    model.q_home[i],
                )
            ),
        )
    console.print(table)
    tcp = model.tcp_pose(model.q_home)
    camera = model.camera_pose(model.q_home)
    console.print(
        f"base {model.spec.arm.base_frame}, flange {model.spec.arm.flange_frame}, "
        f"TCP {model.spec.tool.tcp_frame} ({_norm(model.T_flange_tcp.translation):.3f} m from "
        f"the flange), roll-symmetric shear: {model.roll_symmetric}"
    )
    console.print(
        f"TCP at home: p = {_fmt(tcp.translation)} m, approach z = {_fmt(tcp.rotation[:, 2])}"
    )
    console.print(
        f"camera at home: p = {_fmt(camera.translation)} m, "
        f"optical axis = {_fmt(camera.rotation[:, 2])}"
    )
    names = ", ".join(obj.name for obj in model.collision_model.geometryObjects)
    console.print(f"collision geometry: {names}")


def ik_command(
    position: Annotated[Vector3, typer.Option(help="Cut point in the base frame [m].")],
    approach: Annotated[Vector3, typer.Option(help="Approach direction (TCP +z), base frame.")] = (
        1.0,
        0.0,
        0.0,
    ),
    cane: Annotated[Vector3, typer.Option(help="Cane direction at the cut, base frame.")] = (
        0.0,
        0.0,
        1.0,
    ),
    robot: RobotOption = "ur5",
    cone: Annotated[
        float | None, typer.Option(help="Approach cone half-angle [deg] (overrides the config).")
    ] = None,
    flip: Annotated[
        bool | None, typer.Option("--flip/--no-flip", help="Allow the roll-flipped cut.")
    ] = None,
    branches: Annotated[int, typer.Option(min=1, help="Distinct solutions to look for.")] = 1,
    config: ConfigOption = None,
    json_out: JsonOption = None,
) -> None:
    """Solve the inverse kinematics of one cut pose, from the home configuration."""
    _check_json_out(json_out, robot, config)
    model = Robot.load(robot)
    settings = _settings(config, cone=cone, flip=flip)
    ik = QPInverseKinematics(model, settings)
    target = cut_pose(np.array(position), np.array(approach), np.array(cane))
    started = time.perf_counter()
    if branches == 1:
        results = [ik.solve(target, model.q_home)]
    else:
        found = ik.solve_branches(target, model.q_home, n_solutions=branches)
        results = found.solutions or [ik.solve(target, model.q_home)]
    elapsed = time.perf_counter() - started
    console = Console()
    table = _results_table()
    for i, result in enumerate(results):
        _add_result_row(table, f"solution {i + 1}", result, elapsed if i == 0 else None)
    console.print(table)
    for result in results:
        console.print(f"q = {_fmt(result.q)}" if result.success else f"failed: {result.reason}")
    _write_json(json_out, [{"target": _pose_dict(target), **r.to_dict()} for r in results])
    if not results[0].success:
        raise typer.Exit(1)


def ik_demo_command(
    robot: RobotOption = "ur5",
    branches: Annotated[int, typer.Option(min=1, help="Distinct solutions per cut.")] = 4,
    config: ConfigOption = None,
    json_out: JsonOption = None,
) -> None:
    """Reach a handful of cut-like poses in front of the robot and print the results."""
    _check_json_out(json_out, robot, config)
    model = Robot.load(robot)
    outcomes = run_ik_demo(model, _settings(config), n_branches=branches)
    table = _results_table(extra="branches")
    for outcome in outcomes:
        _add_result_row(
            table,
            outcome.cut.name,
            outcome.result,
            outcome.solve_time,
            extra=str(len(outcome.branches.solutions)),
        )
    console = Console()
    console.print(f"[bold]IK demo: {model.name}[/bold], cut poses around the TCP at home")
    console.print(table)
    for outcome in outcomes:
        if not outcome.result.success:
            console.print(f"{outcome.cut.name}: {outcome.result.reason}")
    reached = sum(outcome.result.success for outcome in outcomes)
    console.print(f"{reached} of {len(outcomes)} cuts reached")
    _write_json(
        json_out,
        [
            {
                "name": o.cut.name,
                "target": _pose_dict(o.cut.T_base_cut),
                "solve_time_s": o.solve_time,
                "branches": [b.q.tolist() for b in o.branches.solutions],
                **o.result.to_dict(),
            }
            for o in outcomes
        ],
    )


def _settings(
    path: Path | None, *, cone: float | None = None, flip: bool | None = None
) -> IKSettings:
    settings = load_settings(IKSettings, path)
    update: dict[str, object] = {}
    if cone is not None:
        if not 0.0 <= cone < 90.0:
            raise InvalidInputError(f"--cone must lie in [0, 90) degrees, got {cone}")
        update["approach_cone_deg"] = cone
    if flip is not None:
        update["allow_roll_flip"] = flip
    return settings.model_copy(update=update) if update else settings


def _results_table(extra: str | None = None) -> Table:
    columns = ["cut", "ok", "pos [mm]", "rot [deg]", "seeds", "iters", "flip", "tilt°"]
    columns += ["ms"] + ([extra] if extra else [])
    return Table(*columns)


def _add_result_row(
    table: Table, name: str, result: IKResult, seconds: float | None, extra: str | None = None
) -> None:
    row = [
        name,
        "yes" if result.success else "[red]no[/red]",
        f"{result.position_error * 1e3:.4f}",
        f"{np.degrees(result.orientation_error):.4f}",
        str(result.attempts),
        str(result.iterations),
        "yes" if result.roll_flipped else "no",
        f"{np.degrees(result.approach_tilt):.2f}",
        "-" if seconds is None else f"{seconds * 1e3:.1f}",
    ]
    table.add_row(*row, *([extra] if extra is not None else []))


def _check_json_out(path: Path | None, robot: str, config: Path | None) -> None:
    """Refuse a --json path that is one of the inputs: the settings, robot or tool file."""
    if path is None:
        return
    robot_file = resolve_robot_file(robot)
    tool_file = robot_file.parent / load_settings(RobotSpec, robot_file).tool.urdf
    inputs = {"--config": config, "--robot": robot_file, "the tool URDF": tool_file}
    refuse_input_overwrite({"--json": path}, inputs)


def _write_json(path: Path | None, payload: object) -> None:
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_json(path, payload, indent=2, end="\n")


def _pose_dict(T: object) -> dict[str, list[float]]:
    matrix = np.asarray(T.homogeneous)  # type: ignore[attr-defined]
    return {"translation": matrix[:3, 3].tolist(), "rotation": matrix[:3, :3].tolist()}


def _fmt(vector: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:+.3f}" for v in vector) + "]"


def _norm(vector: np.ndarray) -> float:
    return float(np.linalg.norm(vector))

"""The `prunebot check-start` command: whether the arm is at a plan's first configuration.

Exit status 0 when every joint is within the start tolerance (the URScript check's), 2 when one is
not (the message names the worst joint and the difference) or for bad input.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from prunebot.errors import InvalidInputError
from prunebot.formats.plan_folder import load_plan
from prunebot.formats.start_check import (
    START_TOLERANCE_RAD,
    check_start,
    parse_joint_list,
    read_joint_state,
)


def register(app: typer.Typer) -> None:
    """Add the command to `app`."""
    app.command("check-start")(check_start_command)


def check_start_command(
    plan_dir: Annotated[Path, typer.Argument(help="Plan folder (`prunebot plan --out`).")],
    joints: Annotated[
        str | None,
        typer.Option("--joints", help="The arm's joint positions [rad], comma-separated."),
    ] = None,
    joint_state: Annotated[
        Path | None,
        typer.Option(
            "--joint-state",
            help="A recorded joint state: a JSON list, or `ros2 topic echo --once "
            "/joint_states` output (YAML with name: and position:).",
        ),
    ] = None,
) -> None:
    """Check that the arm is at the plan's first configuration before the plan is sent.

    Every joint must be within the start tolerance of the URScript program's check.
    """
    if (joints is None) == (joint_state is None):
        raise InvalidInputError(
            "give the arm's positions with either --joints q1,q2,... or --joint-state FILE"
        )
    plan = load_plan(plan_dir)
    if joint_state is not None:
        actual = read_joint_state(joint_state, plan.joint_names)
        source = str(joint_state)
    else:
        actual = parse_joint_list(joints or "", n_joints=len(plan.joint_names))
        source = "--joints"
    result = check_start(
        actual,
        plan.q[0].tolist(),
        plan.joint_names,
        tolerance_rad=START_TOLERANCE_RAD,
        source=source,
    )
    typer.echo(
        f"start matches: every joint within {result.tolerance_rad} rad of the plan's first "
        f"configuration (largest: {result.joint}, {result.difference_rad:.4f} rad)"
    )

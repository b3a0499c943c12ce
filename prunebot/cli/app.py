"""The `prunebot` command line. Each command is a thin wrapper over a library function.

Each command group lives in its own module of `prunebot.cli` and is registered here; this package
is the only place that uses typer and rich.
"""

from __future__ import annotations

import importlib
import logging
import sys

import typer

from prunebot.cli import check_start as check_start_cli
from prunebot.cli import datasets as datasets_cli
from prunebot.cli import demo as demo_cli
from prunebot.cli import perception as perception_cli
from prunebot.cli import robot as robot_cli
from prunebot.cli import segmenter as segmenter_cli
from prunebot.cli import sim as sim_cli
from prunebot.cli import validation as validation_cli
from prunebot.cli import view as view_cli
from prunebot.errors import PrunebotError

app = typer.Typer(
    name="prunebot",
    help="Robotic grapevine winter pruning: perception, cut planning and validation.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.callback()
def _configure(
    verbose: bool = typer.Option(False, "--verbose", "-v", help="Log debug messages."),
) -> None:
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO,
        format="%(levelname)s %(name)s: %(message)s",
    )


perception_cli.register(app)
datasets_cli.register(app)
robot_cli.register(app)
sim_cli.register(app)
segmenter_cli.register(app)
validation_cli.register(app)
check_start_cli.register(app)
demo_cli.register(app)
view_cli.register(app)


#: Longest error line printed [characters]; the rest of a longer message is elided.
MAX_ERROR_CHARS = 2000

# The exceptions of the click that typer runs on: click itself, or (typer >= 0.20) its own copy.
_click_errors = importlib.import_module(typer.BadParameter.__module__)
# A group or command given no arguments prints its help, then raises this (click >= 8.2).
_NO_ARGS_IS_HELP = getattr(_click_errors, "NoArgsIsHelpError", ())


def run(argv: list[str] | None = None) -> int:
    """Run the command line on `argv` and return the exit status.

    A `PrunebotError` becomes one line `error: ...` on stderr and status 2. A usage error (an
    unknown option or command, a missing or malformed value) becomes one line `error: ... (see
    prunebot COMMAND --help)` and status 2 as well; `--help`, and a command group given no
    command, print the help.
    """
    try:
        status = app(args=argv, prog_name="prunebot", standalone_mode=False)
    except _NO_ARGS_IS_HELP:
        return 2  # the help is printed already
    except _click_errors.UsageError as exc:
        command = exc.ctx.command_path if exc.ctx is not None else "prunebot"
        return _print_error(f"{exc.format_message()} (see {command} --help)", exc.exit_code)
    except _click_errors.ClickException as exc:
        return _print_error(exc.format_message(), exc.exit_code)
    except typer.Abort:
        return _print_error("aborted", 1)
    except PrunebotError as exc:
        return _print_error(str(exc), 2)
    # Without standalone mode, `typer.Exit(code)` (and `--help`: 0) comes back as its code.
    return status if isinstance(status, int) else 0


def _print_error(message: str, status: int) -> int:
    """Print `error: MESSAGE` on one line of stderr (long messages elided); return `status`."""
    line = " ".join(message.split())
    if len(line) > MAX_ERROR_CHARS:
        line = f"{line[:MAX_ERROR_CHARS]}... ({len(line) - MAX_ERROR_CHARS} more characters)"
    typer.secho(f"error: {line}", fg=typer.colors.RED, err=True)
    return status


def main() -> None:
    """Entry point of the console script."""
    sys.exit(run())

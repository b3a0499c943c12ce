"""Planning commands of the `prunebot` CLI (robot inspection, inverse kinematics)."""

from __future__ import annotations

import typer


def register(app: typer.Typer) -> None:
    """Add the planning commands to `app`."""

"""Simulation commands of the `prunebot` CLI (`prunebot sim ...`)."""

from __future__ import annotations

import typer


def register(app: typer.Typer) -> None:
    """Add the simulation commands to `app`."""

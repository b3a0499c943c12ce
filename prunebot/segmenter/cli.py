"""Segmentation-network commands of the `prunebot` CLI."""

from __future__ import annotations

import typer


def register(app: typer.Typer) -> None:
    """Add the segmentation-network commands to `app`."""

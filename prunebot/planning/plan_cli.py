"""The `prunebot plan` command: cut targets in, a validated, exported cut plan out."""

from __future__ import annotations

import typer


def register(app: typer.Typer) -> None:
    """Add the `plan` command to `app`."""

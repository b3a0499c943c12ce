"""Where prunebot's shipped data lives: robot descriptions (robots/) and default settings (config/).

In a source checkout (editable install) these are the repository's top-level folders; an installed
wheel carries copies under `prunebot/_assets/`.
"""

from __future__ import annotations

from pathlib import Path

from prunebot.errors import AssetNotFoundError, NotFoundError

_PACKAGE_DIR = Path(__file__).resolve().parent


def _shipped_dir(name: str) -> Path:
    for candidate in (_PACKAGE_DIR.parent / name, _PACKAGE_DIR / "_assets" / name):
        if candidate.is_dir():
            return candidate
    raise AssetNotFoundError(
        f"prunebot's {name}/ folder was not found next to the package ({_PACKAGE_DIR.parent}) "
        f"nor inside it ({_PACKAGE_DIR / '_assets'}); reinstall prunebot"
    )


def robots_dir() -> Path:
    """The folder holding the shipped robot descriptions (`*.yaml`, `tools/`)."""
    return _shipped_dir("robots")


def config_dir() -> Path:
    """The folder holding the shipped default settings (`*.yaml`)."""
    return _shipped_dir("config")


def shipped_robot_names() -> list[str]:
    """Short names of the shipped robots: `ur5` for `robots/ur5_shear.yaml`."""
    return sorted(p.stem.removesuffix("_shear") for p in robots_dir().glob("*.yaml"))


def resolve_robot_file(name_or_path: str | Path) -> Path:
    """A robot YAML from a short name (`ur5`, `ur5_shear`) or a path to a file.

    Raises:
        AssetNotFoundError: a path that does not exist.
        NotFoundError: a short name that matches no shipped robot.

    """
    text = str(name_or_path)
    path = Path(text)
    if path.suffix in {".yaml", ".yml"} or path.parent != Path():
        if not path.is_file():
            raise AssetNotFoundError(f"robot description {path} does not exist")
        return path
    for stem in (text, f"{text}_shear"):
        candidate = robots_dir() / f"{stem}.yaml"
        if candidate.is_file():
            return candidate
    raise NotFoundError("robot", text, shipped_robot_names(), where=str(robots_dir()))

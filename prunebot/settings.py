"""One factory for typed settings: YAML (safe_load only) validated into pydantic models.

Every settings class derives from `Settings`: unknown keys are errors, values are validated, and a
class is as easy to build from keyword arguments in code as from a file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

from prunebot.errors import AssetNotFoundError, ConfigError

SettingsT = TypeVar("SettingsT", bound=BaseModel)


class Settings(BaseModel):
    """Base of every settings object: frozen, strict about unknown keys."""

    model_config = ConfigDict(extra="forbid", frozen=True)


def read_yaml(path: Path) -> Any:
    """Parse a YAML file with `yaml.safe_load`, turning I/O and syntax problems into ConfigError."""
    if not path.is_file():
        raise AssetNotFoundError(f"settings file {path} does not exist")
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from exc


def validate_settings(cls: type[SettingsT], data: Any, *, source: str) -> SettingsT:
    """Validate plain data into `cls`, with one readable line per problem.

    Args:
        cls: the settings model.
        data: parsed YAML/JSON (a mapping).
        source: where the data came from (a file name), for the message.

    """
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a mapping of settings, got {type(data).__name__}")
    try:
        return cls.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(f"{source}: " + describe_validation_error(exc, cls)) from exc


def load_settings(cls: type[SettingsT], path: Path, *, section: str | None = None) -> SettingsT:
    """Load `cls` from a YAML file, optionally from one top-level `section` of it."""
    data = read_yaml(path)
    if section is not None:
        if not isinstance(data, dict) or section not in data:
            keys = sorted(data) if isinstance(data, dict) else []
            raise ConfigError(f"{path}: no section {section!r}; sections: {', '.join(keys)}")
        data = data[section]
    return validate_settings(cls, data, source=str(path))


def describe_validation_error(exc: ValidationError, cls: type[BaseModel]) -> str:
    """Turn pydantic's report into lines naming each bad key and what was expected."""
    lines = []
    for error in exc.errors():
        location = ".".join(str(part) for part in error["loc"]) or "(top level)"
        if error["type"] == "extra_forbidden":
            allowed = _allowed_keys(cls, error["loc"][:-1])
            hint = f"; expected one of: {', '.join(allowed)}" if allowed else ""
            lines.append(f"unknown key {location!r}{hint}")
        elif error["type"] == "missing":
            lines.append(f"missing key {location!r}")
        else:
            lines.append(f"{location}: {error['msg']} (got {error.get('input')!r})")
    return "; ".join(lines)


def _allowed_keys(cls: type[BaseModel], parent: tuple[int | str, ...]) -> list[str]:
    """The field names of the model found at `parent` inside `cls`, if it is a model."""
    model: Any = cls
    for part in parent:
        fields = model.model_fields
        if isinstance(part, str) and part in fields:
            model = _model_of(fields[part].annotation)
            if model is None:
                return []
        # Otherwise `part` indexes a list or keys a dict: `model` is already its item model.
    fields = getattr(model, "model_fields", None)
    return sorted(fields) if fields else []


def _model_of(annotation: Any) -> Any:
    """The pydantic model inside an annotation (`Model`, `Model | None`, `dict[str, Model]`)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()):
        found = _model_of(arg)
        if found is not None:
            return found
    return None

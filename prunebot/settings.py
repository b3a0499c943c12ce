"""One factory for typed settings: YAML (safe loader only) validated into pydantic models.

Every settings class derives from `Settings`: unknown keys are errors, values are validated, and a
class is as easy to build from keyword arguments in code as from a file. `load_settings(cls, path)`
is the one way to read a settings file; with no path it reads the class's shipped file in config/.

A settings file either is the class itself (top-level keys are its fields) or holds it in one
section beside `version: 1` (`settings_section`). Keys a class renamed are listed in its
`renamed_keys`; a file (or keyword arguments) using an old name fails naming the new one.

Every number of every settings class is finite: NaN and infinity (YAML `.nan`, `.inf`) are errors
naming the key. The annotated types below give the ranges shared by dimensioned settings that
would take unbounded work or time when tiny or huge: spacings and steps of at least
`MIN_SPACING_M` (0.1 mm) or `MIN_STEP_DEG` (0.01 deg), rates in [`MIN_RATE_HZ`, `MAX_RATE_HZ`],
time budgets in (0, `MAX_TIME_BUDGET_S`], tolerances >= 0.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from pathlib import Path
from types import UnionType
from typing import Annotated, Any, ClassVar, Literal, TypeVar, Union, get_args, get_origin

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    create_model,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from prunebot.errors import ConfigError
from prunebot.resources import config_dir
from prunebot.text_files import read_yaml_file

SettingsT = TypeVar("SettingsT", bound="Settings")

#: The unit a field-name suffix stands for, longest suffixes first.
_UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_rad_s", "radians per second"),
    ("_m_s", "metres per second"),
    ("_per_m", "per metre"),
    ("_deg", "degrees"),
    ("_rad", "radians"),
    ("_mm", "millimetres"),
    ("_px", "pixels"),
    ("_hz", "hertz"),
    ("_m", "metres"),
    ("_s", "seconds"),
    ("_n", "newtons"),
)

MIN_SPACING_M = 1e-4
"""Smallest spacing or step of a length setting [m] (0.1 mm)."""

MIN_STEP_DEG = 0.01
"""Smallest step of an angle setting [deg]."""

MIN_STEP_RAD = math.radians(MIN_STEP_DEG)
"""Smallest step of an angle setting [rad] (0.01 deg)."""

MIN_RATE_HZ = 1.0
"""Lowest sample or controller rate [Hz]."""

MAX_RATE_HZ = 10_000.0
"""Highest sample or controller rate [Hz]."""

MAX_TIME_BUDGET_S = 600.0
"""Longest time budget of one search, solve or optimisation [s]."""

MAX_SCENE_EXTENT_M = 20.0
"""Default largest size of a scene, a vine or a set of obstacles [m], on each axis."""

SpacingM = Annotated[float, Field(ge=MIN_SPACING_M)]
"""A spacing, step or chunk size [m]: at least 0.1 mm."""

StepDeg = Annotated[float, Field(ge=MIN_STEP_DEG)]
"""An angle step [deg]: at least 0.01 deg."""

StepRad = Annotated[float, Field(ge=MIN_STEP_RAD)]
"""An angle step [rad]: at least 0.01 deg."""

RateHz = Annotated[float, Field(ge=MIN_RATE_HZ, le=MAX_RATE_HZ)]
"""A sample or controller rate [Hz]: 1 to 10000 Hz."""

TimeBudgetS = Annotated[float, Field(gt=0.0, le=MAX_TIME_BUDGET_S)]
"""A time budget [s]: positive, at most 600 s."""

Tolerance = Annotated[float, Field(ge=0.0)]
"""A tolerance or slack: finite (as every settings number) and >= 0."""


class Settings(BaseModel):
    """Base of every settings object: frozen, strict about unknown keys, renamed keys, NaN and inf.

    Class attributes:
        settings_file: the shipped file in config/ that `load_settings` reads when given no path
            (None: the class has no shipped file).
        settings_section: the top-level key of a file that holds this class beside `version: 1`
            (None: the file's top level is the class itself).
        renamed_keys: old key -> new key of fields this class renamed; an old key is an error
            that names the new key and its unit.

    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    settings_file: ClassVar[str | None] = None
    settings_section: ClassVar[str | None] = None
    renamed_keys: ClassVar[Mapping[str, str]] = {}

    @model_validator(mode="before")
    @classmethod
    def _reject_renamed_keys(cls, data: Any) -> Any:
        """Fail on a key of `renamed_keys` before any other check, naming its new name."""
        if isinstance(data, Mapping):
            for old, new in cls.renamed_keys.items():
                if old in data:
                    raise PydanticCustomError(
                        "renamed_key",
                        "{old} was renamed {new}{unit}",
                        {"old": old, "new": new, "unit": _unit_note(new)},
                    )
        return data

    @field_validator("*", mode="before")
    @classmethod
    def _reject_booleans_as_numbers(cls, value: Any, info: ValidationInfo) -> Any:
        """Fail on `true`/`false` given for a number (pydantic would read them as 1 and 0)."""
        field = cls.model_fields.get(info.field_name or "")
        if isinstance(value, bool) and field is not None and _is_number(field.annotation):
            raise PydanticCustomError(
                "boolean_number", "expected a number, not {value}", {"value": str(value).lower()}
            )
        return value


def _is_number(annotation: Any) -> bool:
    """Whether a field's type is a number (int or float, or one of them or None)."""
    options = get_args(annotation) if get_origin(annotation) in (Union, UnionType) else ()
    return annotation in (int, float) or (
        bool(options) and all(o in (int, float, type(None)) for o in options)
    )


def _unit_note(name: str) -> str:
    """` (metres)` for a name ending in `_m`: the unit its suffix stands for, or nothing."""
    for suffix, unit in _UNIT_SUFFIXES:
        if name.endswith(suffix):
            return f" ({unit})"
    return ""


def shipped_settings_path(cls: type[Settings]) -> Path:
    """The shipped file of `cls` in config/ (ConfigError if the class has none)."""
    if cls.settings_file is None:
        raise ConfigError(f"{cls.__name__} has no shipped settings file; give the path of one")
    return config_dir() / cls.settings_file


def load_settings(cls: type[SettingsT], path: Path | None = None) -> SettingsT:
    """Load `cls` from a YAML file: `path`, or the class's shipped file in config/ when None.

    A class with a `settings_section` is read from that section of the file, which holds
    `version: 1` and that section only.

    Raises:
        AssetNotFoundError: the file does not exist.
        ConfigError: the file is not valid YAML, or its keys or values do not fit `cls`.

    """
    source = path if path is not None else shipped_settings_path(cls)
    data = read_yaml(source)
    section = cls.settings_section
    if section is None:
        return validate_settings(cls, data, source=str(source))
    file_model = _section_file_model(cls, section)
    loaded: SettingsT = getattr(validate_settings(file_model, data, source=str(source)), section)
    return loaded


@functools.cache
def _section_file_model(cls: type[Settings], section: str) -> type[Settings]:
    """The model of a file holding `version: 1` and `cls` under `section`."""
    fields: dict[str, Any] = {"version": (Literal[1], ...), section: (cls, ...)}
    return create_model(f"{cls.__name__}File", __base__=Settings, **fields)


def read_yaml(path: Path) -> Any:
    """Parse a settings YAML file (`prunebot.text_files.read_yaml_file`: safe, no aliases).

    Raises:
        AssetNotFoundError: the file does not exist.
        ConfigError: it is too large, not UTF-8, not valid YAML or nested too deep; one line.

    """
    return read_yaml_file(path, what="settings file", error=ConfigError)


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


def describe_validation_error(exc: ValidationError, cls: type[BaseModel]) -> str:
    """Turn pydantic's report into lines naming each bad key and what was expected."""
    lines = []
    for error in exc.errors():
        location = ".".join(str(part) for part in error["loc"]) or "(top level)"
        if error["type"] == "extra_forbidden":
            allowed = _allowed_keys(cls, error["loc"][:-1])
            hint = f"; expected one of: {', '.join(allowed)}" if allowed else ""
            lines.append(f"unknown key {location!r}{hint}")
        elif error["type"] == "renamed_key":
            prefix = f"{location}." if error["loc"] else ""
            lines.append(f"{prefix}{error['msg']}")
        elif error["type"] == "missing":
            lines.append(f"missing key {location!r}")
        elif error["type"] == "value_error" and isinstance(error.get("input"), Mapping):
            lines.append(f"{location}: {error['msg']}")  # a check of a whole section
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


def merged_settings_data(base: Any, override: dict[str, Any]) -> dict[str, Any]:
    """`base` with `override` merged over it: mappings key by key, other values replaced.

    The form of a settings file laid over another (scene presets, the demo's sim overrides);
    a `base` that is not a mapping is replaced by `override` whole.
    """
    if not isinstance(base, dict):
        return dict(override)
    result = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            result[key] = merged_settings_data(base[key], value)
        else:
            result[key] = value
    return result

"""Reading a text document (JSON, YAML, CSV) from a file, every reading problem a typed error.

Every file prunebot reads as text goes through this module: settings and robot descriptions
(YAML), the JSON formats of `prunebot.formats` (through `read_json`), COCO and 3D2cut files,
camera.yaml, obstacle descriptions, validation reports and measured CSV files. A file

- that does not exist raises `AssetNotFoundError`;
- larger than the reader's limit (`MAX_JSON_BYTES`, `MAX_YAML_BYTES`, `MAX_TEXT_BYTES`), that
  cannot be read, that is not UTF-8 or holds a NUL character (a binary file) raises the caller's
  error class, naming the file, the byte or the limit and what was expected;
- that does not parse raises it naming the file, the line and column and the parser's problem,
  on one line: "FILE line L, column C: not valid YAML: ...". JSON is read strictly: a document
  holding the bare words `NaN`, `Infinity` or `-Infinity` (which Python's writer emits and no
  JSON standard allows) is refused naming the first such field ("FILE: cuts[0].t is nan"), so
  no reader receives a non-finite number from them (a number too large for a float, `1e400`,
  is left to the format's own finiteness checks).

Parsing is guarded so that no input reaches an exception other than the caller's error class:
JSON and YAML documents nested deeper than `MAX_NESTING_DEPTH` containers are refused (YAML while
it is composed, before the recursion goes deeper; JSON by the C decoder's recursion guard, then
by an iterative depth check of the parsed value), YAML aliases (`*name`, the "billion laughs"
expansion) are refused, and YAML is parsed with PyYAML's safe loader only. A leading UTF-8
byte-order mark is dropped.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import yaml
from yaml.composer import ComposerError
from yaml.error import MarkedYAMLError
from yaml.nodes import Node
from yaml.reader import ReaderError

from prunebot.errors import AssetNotFoundError, ConfigError, PrunebotError

_MIB = 1024 * 1024

MAX_JSON_BYTES = 64 * _MIB
"""Largest JSON document read by default [bytes]: ~1 s to parse, ~1 GB of Python objects."""

MAX_YAML_BYTES = _MIB // 2
"""Largest YAML document [bytes]: PyYAML's safe loader parses ~150 kB/s, so at most ~3 s.

Settings, robot descriptions and camera files are a few kB; larger data belongs in JSON.
"""

MAX_TEXT_BYTES = 64 * _MIB
"""Largest other text file (a measured CSV) [bytes]."""

MAX_NESTING_DEPTH = 100
"""Deepest nesting of containers (lists, mappings) in a JSON or YAML document.

Every prunebot format nests fewer than 10; YAML composition recurses ~3 Python frames per level,
so 100 levels stay well inside Python's recursion limit (1000).
"""

_UTF16_MARKS = (b"\xff\xfe", b"\xfe\xff")


def read_text(
    path: Path,
    *,
    what: str,
    error: type[PrunebotError] = ConfigError,
    kind: str = "text",
    max_bytes: int = MAX_TEXT_BYTES,
) -> str:
    """The text of `path`, decoded as UTF-8; `what` names the file in messages.

    Args:
        path: the file.
        what: what the file is, for messages (e.g. `cut targets file`).
        error: the error class of the caller's format.
        kind: the format expected, for messages (`JSON`, `YAML`, `CSV`).
        max_bytes: the largest file accepted [bytes].

    Raises:
        AssetNotFoundError: `path` is not a file.
        error: the file is over `max_bytes`, cannot be read, is not UTF-8 or holds a NUL.

    """
    if not path.is_file():
        raise AssetNotFoundError(f"{what} {path} does not exist")
    try:
        size = path.stat().st_size
        if size <= max_bytes:
            data = path.read_bytes()
            size = len(data)  # the file may have grown since
    except OSError as exc:
        raise error(f"{path}: cannot read the {what}: {exc.strerror or exc}") from exc
    if size > max_bytes:
        raise error(
            f"{path}: the {what} ({format_size(size)}) is over the {format_size(max_bytes)} "
            f"limit for a {kind} file; expected a smaller {kind} file"
        )
    return decode_utf8(data, source=str(path), error=error, kind=kind)


def decode_utf8(
    data: bytes, *, source: str, error: type[PrunebotError] = ConfigError, kind: str = "text"
) -> str:
    """`data` as UTF-8 text without a leading byte-order mark; `error` names the bad byte."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        hint = ", a UTF-16 byte-order mark" if exc.start == 0 and data[:2] in _UTF16_MARKS else ""
        raise error(
            f"{source} is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start}"
            f"{hint}): expected a UTF-8 {kind} file"
        ) from None
    nul = text.find("\x00")
    if nul >= 0:
        raise error(
            f"{source} holds a NUL character (offset {nul}), so it is a binary file: "
            f"expected a UTF-8 {kind} file"
        )
    return text.removeprefix("\ufeff")


def format_size(n_bytes: int) -> str:
    """`64 MiB`, `512 KiB`, `17 bytes`: a size for a message."""
    for unit, size in (("GiB", 1024 * _MIB), ("MiB", _MIB), ("KiB", 1024)):
        if n_bytes >= size:
            value = n_bytes / size
            return f"{value:.0f} {unit}" if value == int(value) else f"{value:.1f} {unit}"
    return f"{n_bytes} bytes"


def read_json_file(
    path: Path,
    *,
    what: str,
    error: type[PrunebotError] = ConfigError,
    max_bytes: int = MAX_JSON_BYTES,
    max_depth: int = MAX_NESTING_DEPTH,
) -> Any:
    """The parsed JSON of `path` (`read_text`, then `parse_json`)."""
    text = read_text(path, what=what, error=error, kind="JSON", max_bytes=max_bytes)
    return parse_json(text, source=str(path), error=error, max_depth=max_depth)


def parse_json(
    text: str,
    *,
    source: str,
    error: type[PrunebotError] = ConfigError,
    max_depth: int = MAX_NESTING_DEPTH,
) -> Any:
    """The parsed JSON `text`, `source` naming it; `error` for a syntax error or deep nesting."""
    constants: list[str] = []

    def constant(word: str) -> float:  # NaN, Infinity, -Infinity: noted, refused below
        constants.append(word)
        return float(word)

    try:
        value = json.loads(text, parse_constant=constant)
    except json.JSONDecodeError as exc:
        raise error(
            f"{source} line {exc.lineno}, column {exc.colno}: not valid JSON: {exc.msg}"
        ) from exc
    except RecursionError:
        raise error(_too_deep(source, "JSON", max_depth)) from None
    except ValueError as exc:  # an integer of more digits than Python converts (4300)
        raise error(f"{source}: not valid JSON: {_first_sentence(exc)}") from None
    if _nesting_exceeds(value, max_depth):
        raise error(_too_deep(source, "JSON", max_depth))
    found = non_finite_field(value) if constants else None
    if found is not None:
        raise error(
            f"{source}: {found[1] or 'the document'} is {found[0]}; expected a finite number "
            "(a file that holds NaN or infinity is not strict JSON)"
        )
    return value


def non_finite_field(data: Any, where: str = "") -> tuple[float, str] | None:
    """The first NaN or infinity in `data` and its field path (`a.b[2].c`); None when none."""
    if isinstance(data, float):
        return None if math.isfinite(data) else (data, where)
    if isinstance(data, dict):
        for key, value in data.items():
            found = non_finite_field(value, f"{where}.{key}" if where else str(key))
            if found is not None:
                return found
    elif isinstance(data, list | tuple):
        for index, value in enumerate(data):
            found = non_finite_field(value, f"{where}[{index}]")
            if found is not None:
                return found
    return None


def _nesting_exceeds(value: Any, max_depth: int) -> bool:
    """Whether `value` nests containers (lists, dicts) more than `max_depth` deep (no recursion)."""
    level = [value] if isinstance(value, dict | list) else []
    depth = 0
    while level:
        depth += 1
        if depth > max_depth:
            return True
        children: list[Any] = []
        for container in level:
            items = container.values() if isinstance(container, dict) else container
            children.extend([item for item in items if isinstance(item, dict | list)])
        level = children
    return False


def _too_deep(source: str, kind: str, max_depth: int) -> str:
    return (
        f"{source}: not valid {kind}: nested more than {max_depth} levels deep; "
        f"expected at most {max_depth} nested lists and mappings"
    )


def read_yaml_file(
    path: Path,
    *,
    what: str,
    error: type[PrunebotError] = ConfigError,
    max_bytes: int = MAX_YAML_BYTES,
    max_depth: int = MAX_NESTING_DEPTH,
) -> Any:
    """The parsed YAML of `path` (`read_text`, then `parse_yaml`)."""
    text = read_text(path, what=what, error=error, kind="YAML", max_bytes=max_bytes)
    return parse_yaml(text, source=str(path), error=error, max_depth=max_depth)


def parse_yaml(
    text: str,
    *,
    source: str,
    error: type[PrunebotError] = ConfigError,
    max_depth: int = MAX_NESTING_DEPTH,
) -> Any:
    """The parsed YAML `text` (safe loader, no aliases, at most `max_depth` nested containers).

    Raises:
        error: a syntax error ("SOURCE line L, column C: not valid YAML: ..."), an alias, deep
            nesting or a value the safe loader cannot build (a date that does not exist).

    """
    try:
        return _GuardedSafeLoader.load(text, max_depth=max_depth)
    except yaml.YAMLError as exc:
        raise error(_describe_yaml_error(exc, source, text)) from None
    except RecursionError:
        raise error(_too_deep(source, "YAML", max_depth)) from None
    except (ValueError, TypeError, OverflowError) as exc:  # e.g. `2024-02-30`, a huge integer
        raise error(f"{source}: not valid YAML: {_first_sentence(exc)}") from None


class _GuardedSafeLoader(yaml.SafeLoader):
    """PyYAML's safe loader that refuses aliases and containers nested over `max_depth`."""

    def __init__(self, stream: str, *, max_depth: int) -> None:
        super().__init__(stream)
        self._max_depth = max_depth
        self._depth = 0

    @classmethod
    def load(cls, text: str, *, max_depth: int) -> Any:
        """The single document of `text` (None when empty)."""
        loader = cls(text, max_depth=max_depth)
        try:
            return loader.get_single_data()
        finally:
            loader.dispose()

    def compose_node(self, parent: Node | None, index: Any) -> Node | None:
        """Compose the next node; raise (with its position) on an alias or one level too deep."""
        event = self.peek_event()  # type: ignore[no-untyped-call]
        if isinstance(event, yaml.AliasEvent):
            raise _composer_error(
                f"aliases are not accepted (*{event.anchor}); write the value out in full", event
            )
        if isinstance(event, yaml.ScalarEvent):
            return super().compose_node(parent, index)
        if self._depth >= self._max_depth:
            raise _composer_error(
                f"nested more than {self._max_depth} levels deep; "
                f"expected at most {self._max_depth} nested lists and mappings",
                event,
            )
        self._depth += 1
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _composer_error(problem: str, event: Any) -> ComposerError:
    """A YAML error of `problem` at the start of `event` (so it is reported with its position)."""
    return ComposerError(None, None, problem, event.start_mark)


def _describe_yaml_error(exc: yaml.YAMLError, source: str, text: str) -> str:
    """One line: "SOURCE line L, column C: not valid YAML: PROBLEM (CONTEXT at line L')"."""
    if isinstance(exc, MarkedYAMLError) and exc.problem_mark is not None:
        mark = exc.problem_mark
        where = f"{source} line {mark.line + 1}, column {mark.column + 1}"
        problem = exc.problem or exc.context or "syntax error"
        context = ""
        if exc.problem and exc.context:
            started = exc.context_mark
            at = f" at line {started.line + 1}" if started is not None else ""
            context = f" ({exc.context}{at})"
        return _one_line(f"{where}: not valid YAML: {problem}{context}")
    if isinstance(exc, ReaderError):
        line = text.count("\n", 0, exc.position) + 1
        column = exc.position - (text.rfind("\n", 0, exc.position) + 1) + 1
        return (
            f"{source} line {line}, column {column}: not valid YAML: unacceptable character "
            f"#x{int(exc.character):04x}: {exc.reason}"
        )
    return _one_line(f"{source}: not valid YAML: {exc}")


def _first_sentence(exc: BaseException) -> str:
    """The exception's message up to its first `;` (Python's hints after it name its internals)."""
    return _one_line(str(exc).split(";")[0])


def _one_line(message: str) -> str:
    return " ".join(message.split())

"""Reading and writing a JSON document, with the problems as typed errors.

Every JSON format of `prunebot.formats` (and the COCO and 3D2cut readers) reads its file through
`read_json`, a front of `prunebot.text_files.read_json_file`: a file that does not exist raises
`AssetNotFoundError`; a file over the size limit, not UTF-8, not JSON or nested too deep raises
the format's own error class, on one line naming the file and (for a syntax error) the line and
column. The document itself (its schema tag and fields) is checked by the format's reader.

The JSON outputs users keep are written through `write_json`: strict JSON (`allow_nan=False`, so
a NaN or infinity upstream is an `OutputValueError` naming the file and the field, never a file
no JSON reader accepts), written whole or not at all (`prunebot.formats.atomic_write`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from prunebot.errors import ConfigError, OutputValueError, PrunebotError
from prunebot.formats.atomic_write import write_text_atomic
from prunebot.text_files import MAX_JSON_BYTES, non_finite_field, read_json_file


def read_json(
    path: Path,
    *,
    what: str,
    error: type[PrunebotError] = ConfigError,
    max_bytes: int = MAX_JSON_BYTES,
) -> Any:
    """The parsed JSON of `path`, `what` naming the file in messages (e.g. `cut targets file`).

    Raises:
        AssetNotFoundError: `path` is not a file.
        error: the file is over `max_bytes`, not UTF-8, not valid JSON or nested too deep (see
            `prunebot.text_files`).

    """
    return read_json_file(path, what=what, error=error, max_bytes=max_bytes)


def write_json(path: Path, data: Any, *, indent: int | None = 2, end: str = "") -> None:
    """Write `data` to `path` as strict JSON (`indent`, then `end`), whole or not at all.

    Raises:
        OutputValueError: `data` holds a NaN or infinity, or a value JSON has no type for; the
            message names the file and the field (`cuts[0].search.position_on_cane`).

    """
    write_text_atomic(path, _json_text(data, path=path, indent=indent) + end)


def _json_text(data: Any, *, path: Path | str, indent: int | None = 2) -> str:
    """`data` as strict JSON; OutputValueError (naming `path` and the field) as `write_json`."""
    refuse_non_finite(data, path=path)
    try:
        return json.dumps(data, indent=indent, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise OutputValueError(f"{path}: cannot be written as JSON ({exc})") from exc


def refuse_non_finite(data: Any, *, path: Path | str) -> None:
    """OutputValueError naming `path` and the field when `data` holds a NaN or infinity."""
    field = non_finite_field(data)
    if field is not None:
        value, where = field
        raise OutputValueError(
            f"{path}: {where or 'the document'} is {value}, which JSON cannot hold; "
            "a finite number (or null) was expected"
        )

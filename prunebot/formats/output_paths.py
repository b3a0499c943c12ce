"""Output paths never overwrite an input: the one check every writer of files makes first.

Paths are compared resolved (symbolic links and `..` followed) and, when both exist, by
`os.path.samefile` (a hard link of an input is the input), so two spellings of one file are the
same file. Paths come either as a mapping label -> path (the label, e.g. `--coco`, names the path
in the message) or as bare paths (named by themselves); None entries are skipped, for options
left out. A refusal is an `InputOverwriteError`. The same checks refuse an output that cannot be
written at all, with an `OutputPathError`: an output file that is an existing folder, an output
folder that is an existing file, and any output that lies under a file (`check_output_file`,
`check_output_folder`).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from pathlib import Path

from prunebot.errors import InputOverwriteError, OutputPathError

LabelledPaths = Mapping[str, Path | None] | Iterable[Path | None]
"""Paths, labelled (label -> path) or bare."""

_UNSAFE_IN_FILE_NAMES = re.compile(r"[^A-Za-z0-9._-]")


def file_name_part(text: str) -> str:
    """`text` as a piece of one file name, never a path.

    Every character but letters, digits, `.`, `_` and `-` becomes `_` (a cut id `left/pp3`
    names the file `cut_left_pp3.png`, not a folder), and a leading `.` too (no hidden files,
    no `..`).
    """
    safe = _UNSAFE_IN_FILE_NAMES.sub("_", text)
    return "_" + safe[1:] if safe.startswith(".") else safe or "_"


def refuse_input_overwrite(outputs: LabelledPaths, inputs: LabelledPaths) -> None:
    """InputOverwriteError when an output file is the same file as one of the inputs.

    OutputPathError (`check_output_file`) when an output is a folder or lies under a file.
    """
    given = _labelled(inputs)
    for label, path in _labelled(outputs):
        check_output_file(path, label=label)
        same = next((name for name, source in given if _same_file(path, source)), None)
        if same is not None:
            named = path if label == str(path) else f"{label} {path}"
            raise InputOverwriteError(
                f"{named} is the same file as {same}: it would overwrite the input file; "
                "choose another output"
            )


def refuse_input_folder(out_dir: Path, inputs: LabelledPaths, *, holding: bool = True) -> None:
    """InputOverwriteError when `out_dir` is one of the inputs or (`holding`) holds one.

    OutputPathError (`check_output_folder`) when `out_dir` is a file or lies under one.
    """
    check_output_folder(out_dir)
    resolved = out_dir.resolve()
    for label, path in _labelled(inputs):
        given = path.resolve()
        if given == resolved:
            raise InputOverwriteError(
                f"output folder {out_dir} is the input {label}; choose another"
            )
        if holding and resolved in given.parents:
            raise InputOverwriteError(
                f"output folder {out_dir} holds the input {label}; choose another"
            )


def check_output_file(path: Path, *, label: str = "") -> None:
    """OutputPathError when the output file `path` is an existing folder or lies under a file."""
    named = path if not label or label == str(path) else f"{label} {path}"
    if path.is_dir():
        raise OutputPathError(f"output file {named} is a folder; give a file name")
    _refuse_file_above(path, str(named))


def check_output_folder(path: Path, *, label: str = "") -> None:
    """OutputPathError when the output folder `path` is an existing file or lies under one."""
    named = path if not label else f"{label} {path}"
    if path.exists() and not path.is_dir():
        raise OutputPathError(f"output folder {named} exists and is not a folder")
    _refuse_file_above(path, str(named))


def _refuse_file_above(path: Path, named: str) -> None:
    """OutputPathError when a folder above `path` is an existing file."""
    for parent in path.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise OutputPathError(f"output {named} lies under {parent}, which is a file")
            return


def _same_file(a: Path, b: Path) -> bool:
    """Whether `a` and `b` name one file (resolved, or by device and inode)."""
    if a.resolve() == b.resolve():
        return True
    try:
        return a.samefile(b)
    except OSError:  # one of them does not exist (yet)
        return False


def _labelled(paths: LabelledPaths) -> list[tuple[str, Path]]:
    if isinstance(paths, Mapping):
        return [(label, path) for label, path in paths.items() if path is not None]
    return [(str(path), path) for path in paths if path is not None]

"""Writing a file whole or not at all: a temporary file in the same folder, then a rename.

Every output a user keeps (a plan folder's files, targets.json, a validation report, demo.json,
a batch summary) is written through `atomic_file`, `write_bytes_atomic` or `write_text_atomic`:
the content goes to a hidden temporary file beside the destination (`.NAME.XXXXXXXX.tmp`), which
is flushed to disk and then renamed over the destination with `os.replace` (atomic on POSIX and
Windows within one file system). A reader sees the old file or the new one, never a part; a
write that fails (an exception, a full disk) removes the temporary file and leaves the
destination as it was. The file is created with the usual permissions (0666 less the umask).
A destination that cannot be written (a folder, a path under a file, a folder without write
permission) is an `OutputPathError` naming it, before anything is written.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

from prunebot.errors import OutputPathError


@contextlib.contextmanager
def atomic_file(path: Path) -> Iterator[BinaryIO]:
    """A binary file object whose content replaces `path` when the block ends without error.

    On an exception in the block (or while flushing) the temporary file is removed, `path` is
    left untouched and the exception propagates.
    """
    if path.is_dir():
        raise OutputPathError(f"cannot write {path}: it is a folder; give a file name")
    temporary = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
    try:
        descriptor = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except OSError as exc:  # no such folder, a file above it, no permission
        raise OutputPathError(f"cannot write {path}: {exc.strerror}") from None
    try:
        with os.fdopen(descriptor, "wb") as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        temporary.replace(path)  # os.replace: atomic
    except BaseException:
        with contextlib.suppress(OSError):
            temporary.unlink()
        raise


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write `data` to `path` whole or not at all (`atomic_file`)."""
    with atomic_file(path) as handle:
        handle.write(data)


def write_text_atomic(path: Path, text: str, *, encoding: str = "utf-8") -> None:
    """Write `text` to `path` (`encoding`, newlines as given) whole or not at all."""
    write_bytes_atomic(path, text.encode(encoding))

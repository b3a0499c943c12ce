"""Native libraries' own messages kept off the terminal, so that an error stays one line.

PyBullet prints its build time on stderr when it is first imported, and libpng prints "libpng
error: ..." there when OpenCV reads a broken PNG, from C, around Python's `sys.stderr`. The
callers read the result instead (a None image is a typed error naming the file), so these
messages are dropped: `quiet_native_stderr` points file descriptor 2 at the null device for the
duration of the block.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def quiet_native_stderr() -> Iterator[None]:
    """Discard what native code writes to file descriptor 2 inside the block."""
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no descriptor 2 (a detached process): nothing to keep quiet
        yield
        return
    try:
        with Path(os.devnull).open("wb") as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        sys.stderr.flush()
        os.dup2(saved, 2)
        os.close(saved)

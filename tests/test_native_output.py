"""Native code's messages on file descriptor 2 are dropped inside `quiet_native_stderr`."""

from __future__ import annotations

import os
import sys

import pytest

from prunebot.native_output import quiet_native_stderr


def test_writes_to_descriptor_2_are_dropped_only_inside_the_block(
    capfd: pytest.CaptureFixture[str],
) -> None:
    os.write(2, b"before\n")
    with quiet_native_stderr():
        os.write(2, b"libpng error: Read Error\n")
    os.write(2, b"after\n")
    print("python", file=sys.stderr)
    assert capfd.readouterr().err == "before\nafter\npython\n"


def test_the_descriptor_is_restored_after_an_exception(capfd: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ValueError), quiet_native_stderr():
        raise ValueError
    os.write(2, b"seen\n")
    assert capfd.readouterr().err == "seen\n"

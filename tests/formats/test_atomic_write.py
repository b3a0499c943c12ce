import os
import stat
from pathlib import Path

import numpy as np
import pytest

from prunebot.errors import OutputPathError
from prunebot.formats.atomic_write import atomic_file, write_bytes_atomic, write_text_atomic


def test_a_write_replaces_the_file_whole(tmp_path: Path) -> None:
    path = tmp_path / "a.txt"
    write_text_atomic(path, "first\n")
    write_text_atomic(path, "second, longer\n")
    assert path.read_text() == "second, longer\n"
    write_bytes_atomic(path, b"\x00\x01")
    assert path.read_bytes() == b"\x00\x01"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_a_failed_write_leaves_the_old_file_and_no_partial_one(tmp_path: Path) -> None:
    path = tmp_path / "trajectory.npz"
    write_bytes_atomic(path, b"old")
    with pytest.raises(RuntimeError, match="disk full"), atomic_file(path) as handle:
        handle.write(b"half of the new")
        raise RuntimeError("disk full")
    assert path.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["trajectory.npz"]
    fresh = tmp_path / "fresh.json"
    with pytest.raises(RuntimeError), atomic_file(fresh) as handle:
        handle.write(b"{")
        raise RuntimeError("interrupted")
    assert not fresh.exists() and [p.name for p in tmp_path.iterdir()] == ["trajectory.npz"]


def test_numpy_writes_through_the_file_object(tmp_path: Path) -> None:
    path = tmp_path / "x.npz"
    with atomic_file(path) as handle:
        np.savez(handle, t=np.arange(3.0))
    with np.load(path) as arrays:
        assert arrays["t"].tolist() == [0.0, 1.0, 2.0]


def test_the_file_gets_the_usual_permissions(tmp_path: Path) -> None:
    umask = os.umask(0o022)
    os.umask(umask)
    path = tmp_path / "a.txt"
    write_text_atomic(path, "x")
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask


def test_a_destination_that_cannot_be_written_is_a_typed_error(tmp_path: Path) -> None:
    (tmp_path / "folder").mkdir()
    (tmp_path / "a_file").write_text("kept")
    with pytest.raises(OutputPathError, match="it is a folder"):
        write_text_atomic(tmp_path / "folder", "x")
    with pytest.raises(OutputPathError, match="cannot write .*a_file/x.json: Not a directory"):
        write_text_atomic(tmp_path / "a_file" / "x.json", "x")
    assert (tmp_path / "a_file").read_text() == "kept"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "folder"]

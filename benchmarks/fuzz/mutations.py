"""Seeded mutations of valid input files: bytes, JSON/YAML documents, numpy arrays, CSV text.

Every mutation is a pure function of the valid input and a `random.Random`, so a case is the same
for the same seed. Documents are mutated as trees (`mutate_tree`): one node, picked among the
numeric leaves half of the time, is replaced by a hostile value, removed, duplicated, reversed or
made ragged. The hypothesis suite (tests/test_hostile_inputs.py) reuses the same node kinds.
"""

from __future__ import annotations

import copy
import io
import json
import math
import random
import struct
import zlib
from collections.abc import Callable
from typing import Any

import numpy as np
import yaml

Path_ = tuple[Any, ...]
"""Where a node is in a document: the keys and indices from the root."""

DEEP_LEVELS = 100_000
"""How deep the deep-nesting mutation nests (Python's recursion limit is 1000)."""

ALIAS_BOMB = 'a: &a ["x","x","x","x","x","x","x","x","x"]\n' + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [{','.join(['*' + chr(97 + i)] * 9)}]\n" for i in range(8)
)
"""A YAML "billion laughs": nine levels of nine aliases each (9^9 strings when expanded)."""

HOSTILE_NUMBERS: tuple[float, ...] = (
    math.nan,
    math.inf,
    -math.inf,
    1e308,
    -1e308,
    1e30,
    0.0,
    -1.0,
    1e-12,
)
"""Numbers every numeric field is tried with: non-finite, huge, zero, negative and tiny."""

WRONG_TYPES: tuple[Any, ...] = ("x", [], {}, None, True, [[1, 2], [3]], {"a": 1})
"""Values of the wrong container or scalar type."""

TEXT_KINDS = ("utf16", "binary", "truncate", "empty", "deep")
"""Byte-level mutations of any text file."""

TREE_KINDS = (
    "number",
    "number",
    "wrong_type",
    "empty_list",
    "drop_key",
    "extra_key",
    "duplicate",
    "reverse",
    "ragged",
)
"""Document-level mutations (`number` twice: numeric fields are the main target)."""


# --- bytes --------------------------------------------------------------------------------------


def mutate_text_bytes(data: bytes, kind: str, rng: random.Random) -> bytes:
    """A byte-level mutation of a text file (`TEXT_KINDS`, plus `alias_bomb` for YAML)."""
    if kind == "utf16":
        return data.decode("utf-8", errors="replace").encode("utf-16")
    if kind == "binary":
        return b"\x89PNG\r\n\x1a\n" + bytes(rng.randrange(256) for _ in range(512))
    if kind == "truncate":
        return data[: rng.randrange(max(1, len(data)))]
    if kind == "empty":
        return b""
    if kind == "deep":
        return b"[" * DEEP_LEVELS + b"]" * DEEP_LEVELS
    if kind == "alias_bomb":
        return ALIAS_BOMB.encode()
    raise ValueError(f"unknown text mutation {kind!r}")


def png_header(width: int, height: int) -> bytes:
    """A PNG whose header claims `width` x `height` pixels, with a tiny (wrong) image body."""
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    body = zlib.compress(b"\x00" * 16)

    def chunk(tag: bytes, payload: bytes) -> bytes:
        crc = zlib.crc32(tag + payload) & 0xFFFFFFFF
        return struct.pack(">I", len(payload)) + tag + payload + struct.pack(">I", crc)

    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", body) + chunk(b"IEND", b"")


IMAGE_KINDS = ("truncate", "binary", "empty", "huge_header", "text")


def mutate_image_bytes(data: bytes, kind: str, rng: random.Random) -> bytes:
    """A broken image file (`IMAGE_KINDS`)."""
    if kind == "huge_header":
        return png_header(200_000, 200_000)
    if kind == "text":
        return b'{"not": "an image"}\n'
    return mutate_text_bytes(data, kind, rng)


# --- documents ----------------------------------------------------------------------------------


def tree_paths(document: Any) -> list[Path_]:
    """Every node of a JSON-like document (the root is `()`), depth first."""
    paths: list[Path_] = []
    stack: list[tuple[Path_, Any]] = [((), document)]
    while stack:
        path, node = stack.pop()
        paths.append(path)
        items = (
            node.items() if isinstance(node, dict) else enumerate(node) if _is_list(node) else []
        )
        stack.extend(((*path, key), child) for key, child in items)
    return paths


def get_node(document: Any, path: Path_) -> Any:
    """The node at `path`."""
    for key in path:
        document = document[key]
    return document


def set_node(document: Any, path: Path_, value: Any) -> Any:
    """`document` with the node at `path` replaced (the root when `path` is empty)."""
    if not path:
        return value
    get_node(document, path[:-1])[path[-1]] = value
    return document


def is_number(value: Any) -> bool:
    """A JSON number (not a bool)."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def mutate_tree(document: Any, kind: str, rng: random.Random) -> tuple[Any, str]:
    """A copy of `document` with one node mutated (`TREE_KINDS`), and where and how."""
    document = copy.deepcopy(document)
    paths = tree_paths(document)
    picked = _pick(paths, document, kind, rng)
    if picked is None:
        return mutate_tree(document, "wrong_type", rng)
    node = get_node(document, picked)
    where = ".".join(str(key) for key in picked) or "(root)"
    mutate = _TREE_MUTATIONS[kind]
    value, what = mutate(node, rng)
    return set_node(document, picked, value), f"{where}: {what}"


def _pick(paths: list[Path_], document: Any, kind: str, rng: random.Random) -> Path_ | None:
    """A node the mutation `kind` applies to (None when there is none)."""
    wanted: dict[str, Callable[[Any], bool]] = {
        "number": is_number,
        "wrong_type": lambda node: True,
        "empty_list": _is_list,
        "drop_key": lambda node: isinstance(node, dict) and bool(node),
        "extra_key": lambda node: isinstance(node, dict),
        "duplicate": lambda node: _is_list(node) and bool(node),
        "reverse": lambda node: _is_list(node) and len(node) > 1,
        "ragged": lambda node: _is_list(node) and len(node) > 1 and all(map(_is_list, node)),
    }
    fits = [path for path in paths if wanted[kind](get_node(document, path))]
    return rng.choice(fits) if fits else None


def _is_list(node: Any) -> bool:
    return isinstance(node, list)


def _number(node: Any, rng: random.Random) -> tuple[Any, str]:
    value = rng.choice(HOSTILE_NUMBERS)
    if value == -1.0:
        value = -abs(node) if node else -1.0
    return value, f"{node!r} -> {value!r}"


def _wrong_type(node: Any, rng: random.Random) -> tuple[Any, str]:
    value = rng.choice([v for v in WRONG_TYPES if type(v) is not type(node)])
    return copy.deepcopy(value), f"{type(node).__name__} -> {value!r}"


def _drop_key(node: dict[str, Any], rng: random.Random) -> tuple[Any, str]:
    key = rng.choice(sorted(node, key=str))
    return {k: v for k, v in node.items() if k != key}, f"key {key!r} removed"


def _extra_key(node: dict[str, Any], rng: random.Random) -> tuple[Any, str]:
    return {**node, "unexpected_key": 1}, "key 'unexpected_key' added"


def _duplicate(node: list[Any], rng: random.Random) -> tuple[Any, str]:
    i = rng.randrange(len(node))
    return [*node[: i + 1], copy.deepcopy(node[i]), *node[i + 1 :]], f"item {i} duplicated"


def _ragged(node: list[Any], rng: random.Random) -> tuple[Any, str]:
    i = rng.randrange(len(node))
    rows = copy.deepcopy(node)
    rows[i] = rows[i][:-1] if rows[i] else [0.0]
    return rows, f"row {i} made {len(rows[i])} long"


_TREE_MUTATIONS: dict[str, Callable[[Any, random.Random], tuple[Any, str]]] = {
    "number": _number,
    "wrong_type": _wrong_type,
    "empty_list": lambda node, rng: ([], f"list of {len(node)} -> []"),
    "drop_key": _drop_key,
    "extra_key": _extra_key,
    "duplicate": _duplicate,
    "reverse": lambda node, rng: (node[::-1], f"list of {len(node)} reversed"),
    "ragged": _ragged,
}


def dump_json(document: Any) -> bytes:
    """JSON as Python writes it by default: NaN and Infinity as bare words (invalid JSON)."""
    return (json.dumps(document, indent=1) + "\n").encode()


def dump_yaml(document: Any) -> bytes:
    """YAML (`.nan`, `.inf` for the non-finite numbers)."""
    return yaml.safe_dump(document, sort_keys=False).encode()


# --- arrays -------------------------------------------------------------------------------------

ARRAY_KINDS = (
    "nan",
    "inf",
    "huge",
    "reverse",
    "drop_column",
    "one_row",
    "empty",
    "bool",
    "complex",
    "transpose",
)


def mutate_array(array: np.ndarray, kind: str, rng: random.Random) -> tuple[np.ndarray, str]:
    """A copy of `array` mutated (`ARRAY_KINDS`), and how."""
    out = np.array(array, copy=True)
    if kind in ("nan", "inf", "huge") and out.size and out.dtype.kind == "f":
        flat = out.reshape(-1)
        value = {"nan": np.nan, "inf": np.inf, "huge": 1e300}[kind]
        chosen = rng.sample(range(flat.size), k=max(1, flat.size // rng.choice((1, 10, 1000))))
        with np.errstate(over="ignore"):  # 1e300 is inf in a float32 array
            flat[chosen] = value
        return out, f"{len(chosen)} of {flat.size} values -> {value}"
    if kind == "reverse" and out.ndim >= 1:
        return out[::-1].copy(), "reversed"
    if kind == "drop_column" and out.ndim == 2 and out.shape[1] > 1:
        return out[:, :-1].copy(), "last column dropped"
    if kind == "one_row" and out.ndim >= 1:
        return out[:1].copy(), "one row"
    if kind == "empty":
        return out[:0].copy(), "empty"
    if kind == "bool":
        return out.astype(bool), "as bool"
    if kind == "complex" and out.dtype.kind in "fiu":
        return out.astype(complex), "as complex"
    if kind == "transpose" and out.ndim == 2:
        return out.T.copy(), "transposed"
    return out.reshape(-1).copy(), "flattened"


def npy_bytes(array: np.ndarray) -> bytes:
    """An array as a .npy file."""
    buffer = io.BytesIO()
    np.save(buffer, array, allow_pickle=False)
    return buffer.getvalue()


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """Arrays as an .npz file."""
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)  # type: ignore[arg-type]
    return buffer.getvalue()


# --- CSV ----------------------------------------------------------------------------------------

CSV_KINDS = ("nan", "inf", "huge", "text", "missing_cell", "extra_cell", "no_header", "empty")


def mutate_csv(text: str, kind: str, rng: random.Random) -> tuple[str, str]:
    """A CSV file with one cell or row mutated (`CSV_KINDS`), and how."""
    lines = text.splitlines()
    header = next(i for i, line in enumerate(lines) if line and not line.startswith("#"))
    rows = [i for i in range(header + 1, len(lines)) if lines[i].strip()]
    if kind == "no_header":
        return "\n".join(lines[:header] + lines[header + 1 :]) + "\n", "header removed"
    if kind == "empty" or not rows:
        return "\n".join(lines[: header + 1]) + "\n", "no rows"
    row = rng.choice(rows)
    cells = lines[row].split(",")
    column = rng.randrange(len(cells))
    if kind == "missing_cell":
        cells.pop(column)
    elif kind == "extra_cell":
        cells.append("1")
    else:
        cells[column] = {"nan": "nan", "inf": "inf", "huge": "1e308", "text": "x"}[kind]
    lines[row] = ",".join(cells)
    return "\n".join(lines) + "\n", f"line {row + 1}: {kind}"

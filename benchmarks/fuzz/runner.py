"""Run one hostile case as a real `prunebot` process and classify how it ended.

The process runs in the case folder under a time limit (its whole process group is killed past
it) and an address-space cap (`RLIMIT_AS`). Every input file is hashed before and after. The
outcome is the first that applies:

- `changed_input`: an input file's bytes changed, or it was removed;
- `hang`: still running at the time limit;
- `traceback`: a Python traceback on stderr, or the process died of a signal;
- `accepted_non_finite`: exit 0 and an output file or stdout holding NaN or infinity, or
  `validate` passing a plan (plan.json, trajectory.npz) the case made non-finite;
- `unhelpful`: an exit status other than 0, 2 or the command's verdict (validate's 1), or status
  2 without exactly one `error: ...` line, or an error line over `MAX_MESSAGE_CHARS`;
- `ok`: one `error: ...` line and status 2, or a legitimate success or verdict.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import resource
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

from benchmarks.fuzz.cases import REPO, Case, prunebot
from prunebot.text_files import non_finite_field

OUTCOMES = ("ok", "traceback", "hang", "changed_input", "accepted_non_finite", "unhelpful")
MAX_MESSAGE_CHARS = 400
"""Longest helpful error line [characters]."""

_LOG_LINE = re.compile(r"^(DEBUG|INFO|WARNING) \S+: ")
_NON_FINITE = re.compile(r"(?<![\w.])-?(nan|inf)(?![\w])")
"""A non-finite number as Python and numpy print one (prose says NaN: not matched)."""


@dataclass(frozen=True)
class Result:
    """How one case ended."""

    outcome: str
    returncode: int | None
    seconds: float
    stderr_head: list[str]
    note: str = ""


def run_case(case: Case, *, timeout_s: float, memory_bytes: int, source: Path = REPO) -> Result:
    """Run `case` with the prunebot of `source` (a source tree) and classify it (see the module)."""
    inputs = _hashes(case.folder / "in")
    start = time.perf_counter()
    process = subprocess.Popen(
        prunebot(*case.argv),
        cwd=case.folder,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
        preexec_fn=lambda: _limit_memory(memory_bytes),
        env={**os.environ, "PYTHONPATH": str(source), "COLUMNS": "100", "NO_COLOR": "1"},
    )
    try:
        out, err = process.communicate(timeout=timeout_s)
        hung = False
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        out, err = process.communicate()
        hung = True
    seconds = time.perf_counter() - start
    stdout = out.decode(errors="replace")
    stderr = err.decode(errors="replace")
    head = stderr.strip().splitlines()[-6:]
    outcome, note = _classify(case, process.returncode, hung, stdout, stderr, inputs)
    return Result(outcome, None if hung else process.returncode, seconds, head, note)


def _limit_memory(memory_bytes: int) -> None:
    resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))


def _hashes(folder: Path) -> dict[Path, str]:
    """SHA-256 of every file under `folder`."""
    return {
        path: hashlib.sha256(path.read_bytes()).hexdigest()
        for path in sorted(folder.rglob("*"))
        if path.is_file() and not path.is_symlink()
    }


def _classify(
    case: Case,
    returncode: int,
    hung: bool,
    stdout: str,
    stderr: str,
    inputs: dict[Path, str],
) -> tuple[str, str]:
    changed = [
        path
        for path, digest in inputs.items()
        if not path.is_file() or hashlib.sha256(path.read_bytes()).hexdigest() != digest
    ]
    if changed:
        return "changed_input", f"{changed[0].relative_to(case.folder)} changed"
    if hung:
        return "hang", ""
    if "Traceback (most recent call last)" in stderr or returncode < 0:
        return "traceback", f"exit {returncode}"
    if returncode == 0:
        return _check_success(case, stdout)
    return _check_failure(case, returncode, stderr)


def _check_success(case: Case, stdout: str) -> tuple[str, str]:
    """`accepted_non_finite` when the outputs or stdout hold NaN/inf (see the module)."""
    if (
        case.target.command == "validate"
        and case.injected_non_finite
        and case.target.mutated.startswith("plan/")
    ):
        return "accepted_non_finite", "validate passed a non-finite trajectory"
    match = _NON_FINITE.search(stdout)
    if match:
        return "accepted_non_finite", f"stdout: {match.group(0)!r}"
    for path in sorted((case.folder / "out").rglob("*")):
        if path.is_file() and path.stat().st_size < 64 << 20:
            where = _non_finite_in(path)
            if where:
                return "accepted_non_finite", f"{path.name}: {where}"
    return "ok", ""


def _non_finite_in(path: Path) -> str:
    """Where an output file holds a non-finite number ("" when nowhere or not a data file)."""
    text = path.read_text(errors="replace")
    try:
        if path.suffix == ".json":
            found = non_finite_field(json.loads(text))
        elif path.suffix == ".yaml":
            found = non_finite_field(list(yaml.safe_load_all(text)))
        elif path.suffix == ".csv":
            cells = [cell for line in text.splitlines() for cell in line.split(",")]
            bad = [c for c in cells if c.strip().lower().lstrip("+-") in ("nan", "inf")]
            found = (float(bad[0]), "a cell") if bad else None
        else:
            match = _NON_FINITE.search(text)
            found = (float(match.group(0)), "the text") if match else None
    except (ValueError, yaml.YAMLError):
        return ""  # not this format after all: the reader of the output would refuse it
    return f"{found[1] or 'the document'} is {found[0]}" if found else ""


def _check_failure(case: Case, returncode: int, stderr: str) -> tuple[str, str]:
    """`unhelpful` unless a verdict or one short `error:` line with status 2."""
    if returncode in case.target.verdicts:
        return "ok", f"verdict {returncode}"
    if returncode != 2:
        return "unhelpful", f"exit {returncode}"
    lines = [line for line in stderr.splitlines() if line.strip() and not _LOG_LINE.match(line)]
    errors = [line for line in lines if line.startswith("error: ")]
    if len(errors) != 1 or len(lines) != 1:
        return "unhelpful", f"{len(lines)} lines on stderr"
    if len(errors[0]) > MAX_MESSAGE_CHARS:
        return "unhelpful", f"error line of {len(errors[0])} characters"
    return "ok", ""

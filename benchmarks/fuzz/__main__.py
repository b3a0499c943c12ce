"""Hostile-input benchmark: seeded mutations of valid inputs, run through the real command line.

N cases spread round robin over every command and input file (perceive, plan from targets,
vine descriptions, a scene and a capture, validate, eval-3d2cut, ik, robot, sim generate,
roll-tune --fit, check-start), each cycling through the mutations that fit its format: wrong
encoding, truncation, deep nesting, YAML alias bombs, wrong types, empty lists, missing and extra
keys, NaN/inf/huge/zero/negative numbers, duplicated and reversed lists, ragged rows, broken
arrays and images, hostile option values, and outputs that point at an input, an input folder, a
folder, a path under a file or a hard link of an input. Each case runs `python -m prunebot.cli`
in its own folder under a time limit and a memory cap and is classified (benchmarks/fuzz/
runner.py): ok, traceback, hang, changed_input, accepted_non_finite, unhelpful. The baseline is
the README's promise: every case ok.

    python -m benchmarks.fuzz --cases 800 [--seed 0] [--workers 2] [--timeout 60]
        [--memory-gib 6] [--work DIR] [--source DIR] [--only NAME...] [--json out.json]

Each case's record is also appended to WORK/cases-SEED.jsonl as it ends. `--source` runs
another prunebot source tree (e.g. `git archive` of an earlier commit) on the same cases, for a
before/after comparison.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import tempfile
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from benchmarks.fuzz.cases import (
    REPO,
    TARGETS,
    available_targets,
    build_seeds,
    make_case,
    plan_cases,
)
from benchmarks.fuzz.runner import OUTCOMES, run_case


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Make and run the cases; return the JSON document."""
    work = Path(args.work) if args.work else Path(tempfile.mkdtemp(prefix="prunebot-fuzz-"))
    chosen = [t for t in TARGETS if not args.only or any(w in t.name for w in args.only)]
    seeds = build_seeds(work / "seeds", chosen)
    targets = [t for t in available_targets(seeds) if t in chosen]
    planned = plan_cases(args.cases, args.seed, targets)
    cases_dir = work / f"cases-{args.seed}"
    shutil.rmtree(cases_dir, ignore_errors=True)

    def one(item: tuple[int, Any, str]) -> dict[str, Any]:
        index, target, kind = item
        folder = cases_dir / f"{index:05d}"
        try:
            case = make_case(index, target, kind, seeds, folder, args.seed)
        except Exception as exc:  # a bug of the generator: reported, not fatal to the run
            return {"index": index, "target": target.name, "command": target.command,
                    "kind": kind, "outcome": "harness_error", "note": repr(exc)}  # fmt: skip
        result = run_case(
            case,
            timeout_s=args.timeout,
            memory_bytes=int(args.memory_gib * 2**30),
            source=args.source.resolve(),
        )
        if result.outcome == "ok" and not args.keep:
            shutil.rmtree(folder, ignore_errors=True)
        return {
            "index": index,
            "target": target.name,
            "command": target.command,
            "kind": kind,
            "detail": case.detail,
            "argv": ["prunebot", *case.argv],
            "outcome": result.outcome,
            "returncode": result.returncode,
            "seconds": round(result.seconds, 2),
            "note": result.note,
            "stderr_tail": [line[:500] for line in result.stderr_head],
        }

    t0 = time.perf_counter()
    stream = work / f"cases-{args.seed}.jsonl"
    with stream.open("w", encoding="utf-8") as log, ThreadPoolExecutor(args.workers) as pool:
        results = []
        for record in pool.map(one, planned):
            results.append(record)
            log.write(json.dumps(record) + "\n")
            log.flush()
    return _summary(args, results, time.perf_counter() - t0, work)


def _summary(
    args: argparse.Namespace, results: list[dict[str, Any]], seconds: float, work: Path
) -> dict[str, Any]:
    per_command: dict[str, Counter[str]] = {}
    per_target: dict[str, Counter[str]] = {}
    for r in results:
        per_command.setdefault(r["command"], Counter())[r["outcome"]] += 1
        per_target.setdefault(r["target"], Counter())[r["outcome"]] += 1
    totals = Counter(r["outcome"] for r in results)
    return {
        "benchmark": "fuzz",
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count()},
        "cases": len(results),
        "seed": args.seed,
        "timeout_s": args.timeout,
        "memory_gib": args.memory_gib,
        "wall_s": round(seconds, 1),
        "work": str(work),
        "outcomes": {name: totals.get(name, 0) for name in (*OUTCOMES, *sorted(totals))},
        "per_command": {c: dict(sorted(n.items())) for c, n in sorted(per_command.items())},
        "per_target": {t: dict(sorted(n.items())) for t, n in sorted(per_target.items())},
        "failures": [r for r in results if r["outcome"] != "ok"],
    }


def main() -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=800)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--timeout", type=float, default=60.0, help="per case [s]")
    parser.add_argument("--memory-gib", type=float, default=6.0, help="address-space cap [GiB]")
    parser.add_argument("--work", default=None, help="seed and case folder (default: a temp dir)")
    parser.add_argument(
        "--source", type=Path, default=REPO, help="prunebot source tree to run (a baseline)"
    )
    parser.add_argument(
        "--only", nargs="+", default=None, help="run the targets whose name holds one of these"
    )
    parser.add_argument("--keep", action="store_true", help="keep the folders of ok cases too")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    result = run(args)
    table = Table(title=f"{result['cases']} hostile cases, {result['wall_s']:.0f} s")
    table.add_column("command")
    for name in OUTCOMES:
        table.add_column(name, justify="right")
    for command, counts in result["per_command"].items():
        table.add_row(command, *(str(counts.get(name, 0)) for name in OUTCOMES))
    table.add_row("all", *(str(result["outcomes"][name]) for name in OUTCOMES))
    Console().print(table)
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()

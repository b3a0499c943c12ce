"""The hostile-input benchmark: its cases are seeded, cover every target, and are classified."""

from __future__ import annotations

import json
import random
import subprocess
import sys
from pathlib import Path

import numpy as np

from benchmarks.fuzz import mutations as m
from benchmarks.fuzz.cases import REPO, TARGETS, Case, Target, kinds_of, plan_cases
from benchmarks.fuzz.runner import _classify


def test_the_cases_are_seeded_and_spread_over_every_target() -> None:
    planned = plan_cases(3 * len(TARGETS), 0, TARGETS)
    assert planned == plan_cases(3 * len(TARGETS), 0, TARGETS)
    assert {target.name for _, target, _ in planned} == {target.name for target in TARGETS}
    assert planned != plan_cases(3 * len(TARGETS), 1, TARGETS)
    for _, target, kind in planned:
        assert kind in kinds_of(target)


def test_a_tree_mutation_changes_one_node_deterministically() -> None:
    document = {"a": [1.0, 2.0], "b": {"c": 3}}
    first = m.mutate_tree(document, "number", random.Random(5))
    assert first == m.mutate_tree(document, "number", random.Random(5))
    assert first[0] != document and document == {"a": [1.0, 2.0], "b": {"c": 3}}
    ragged, _ = m.mutate_tree({"T": [[1, 2], [3, 4]]}, "ragged", random.Random(0))
    assert sorted(len(row) for row in ragged["T"]) == [1, 2]


def test_an_array_mutation_writes_non_finite_values() -> None:
    array, detail = m.mutate_array(np.zeros((4, 3)), "nan", random.Random(0))
    assert np.isnan(array).any() and "nan" in detail


def _case(tmp_path: Path, command: str = "plan", verdicts: tuple[int, ...] = ()) -> Case:
    target = Target("t", command, (), "f", "json", lambda i, o: [], verdicts=verdicts)
    (tmp_path / "in").mkdir(exist_ok=True)
    (tmp_path / "out").mkdir(exist_ok=True)
    return Case(0, target, "number", "", [], tmp_path, injected_non_finite=False)


def test_the_outcomes_are_told_apart(tmp_path: Path) -> None:
    case = _case(tmp_path)
    source = tmp_path / "in" / "f.json"
    source.write_text("{}")
    before = {source: "0" * 64}
    assert _classify(case, 0, False, "", "", {})[0] == "ok"
    assert _classify(case, 2, False, "", "error: f.json: bad\n", {})[0] == "ok"
    assert _classify(case, 2, False, "", "INFO x: y\nerror: bad\n", {})[0] == "ok"
    assert _classify(case, 1, False, "", "Traceback (most recent call last):\n", {})[0] == (
        "traceback"
    )
    assert _classify(case, -11, False, "", "", {})[0] == "traceback"
    assert _classify(case, None, True, "", "", {})[0] == "hang"  # type: ignore[arg-type]
    assert _classify(case, 0, False, "", "", before)[0] == "changed_input"
    assert _classify(case, 2, False, "", "libpng error\nerror: bad\n", {})[0] == "unhelpful"
    assert _classify(case, 2, False, "", "error: " + "x" * 400, {})[0] == "unhelpful"
    assert _classify(case, 1, False, "", "", {})[0] == "unhelpful"
    assert _classify(case, 0, False, "tcp: [nan, 0, 0]", "", {})[0] == "accepted_non_finite"
    assert _classify(case, 0, False, "no depth (holes are NaN or 0)", "", {})[0] == "ok"
    (tmp_path / "out" / "plan.json").write_text('{"t": NaN}')
    assert _classify(case, 0, False, "", "", {})[0] == "accepted_non_finite"


def test_a_verdict_status_is_ok_for_its_command(tmp_path: Path) -> None:
    assert _classify(_case(tmp_path, "validate", (1,)), 1, False, "", "", {})[0] == "ok"


def test_the_benchmark_runs_a_few_cases_and_writes_its_counts(tmp_path: Path) -> None:
    out = tmp_path / "fuzz.json"
    argv = [sys.executable, "-m", "benchmarks.fuzz", "--cases", "6", "--seed", "3"]
    argv += ["--work", str(tmp_path / "work"), "--json", str(out), "--workers", "1"]
    argv += ["--only", "robot", "roll-tune"]
    subprocess.run(argv, check=True, cwd=REPO, capture_output=True, timeout=300)
    report = json.loads(out.read_text())
    assert report["cases"] == 6 and sum(report["outcomes"].values()) == 6
    assert set(report["per_command"]) == {"robot", "ik", "roll-tune"}
    assert report["outcomes"]["ok"] == 6, report["failures"]
    lines = (tmp_path / "work" / "cases-3.jsonl").read_text().splitlines()
    assert len(lines) == 6 and json.loads(lines[0])["argv"][0] == "prunebot"

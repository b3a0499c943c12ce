"""Validate many plan/scene pairs in parallel on the local cores (one process per case).

A case is a folder holding a scene folder and a plan folder (by default `scene/` and `plan/`).
Each worker validates one case without media, writes its report.json under the output folder and
returns a `CaseSummary`; `summarise` counts pass rates and failure reasons.
"""

from __future__ import annotations

import logging
import re
import time
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from prunebot.errors import PrunebotError
from prunebot.validation.settings import ValidationSettings

logger = logging.getLogger(__name__)

REASON_KINDS = (
    ("contact", "contact"),
    ("roll error", "roll error"),
    ("off square", "squareness"),
    ("from the cut point", "position error"),
    ("jaws", "cane not in the jaws"),
    ("blade plane", "cane not in the jaws"),
    ("reference cut", "no reference cut"),
    ("limits:", "joint limits"),
    ("tracking error", "tracking"),
)


def reason_kind(reason: str) -> str:
    """A short category of a failure reason, for counting."""
    lowered = reason.lower()
    for key, kind in REASON_KINDS:
        if key in lowered:
            return kind
    return re.sub(r"[-+]?\d+(\.\d+)?", "#", reason.split(":")[0]).strip() or "other"


@dataclass(frozen=True)
class CaseSummary:
    """One case's outcome.

    Attributes:
        case: the case folder's name.
        status: `passed`, `failed` or `error` (bad input).
        cuts, cuts_passed: cuts in the plan and cuts that validated.
        reasons: failure reasons (or the error message).
        wall_s: time in the worker [s].
        report: the report.json written (None on error).

    """

    case: str
    status: str
    cuts: int
    cuts_passed: int
    reasons: tuple[str, ...]
    wall_s: float
    report: str | None


def validate_case(
    case_dir: Path,
    *,
    plan_name: str,
    scene_name: str,
    settings: ValidationSettings,
    out_dir: Path,
    dynamic: bool,
) -> CaseSummary:
    """Validate one case (runs in a worker process)."""
    from prunebot.validation.validator import validate_folders

    started = time.perf_counter()
    try:
        report = validate_folders(
            case_dir / plan_name, case_dir / scene_name, settings=settings, dynamic=dynamic
        )
    except PrunebotError as exc:
        return CaseSummary(
            case_dir.name, "error", 0, 0, (str(exc),), time.perf_counter() - started, None
        )
    target = out_dir / case_dir.name
    target.mkdir(parents=True, exist_ok=True)
    report.save(target / "report.json")
    return CaseSummary(
        case=case_dir.name,
        status="passed" if report.passed else "failed",
        cuts=len(report.cuts),
        cuts_passed=report.cuts_passed,
        reasons=tuple(report.reasons),
        wall_s=time.perf_counter() - started,
        report=str(target / "report.json"),
    )


def validate_batch(
    cases: Sequence[Path],
    *,
    plan_name: str,
    scene_name: str,
    settings: ValidationSettings,
    out_dir: Path,
    workers: int,
    dynamic: bool = False,
    progress: Callable[[CaseSummary, int, int], None] | None = None,
) -> list[CaseSummary]:
    """Validate every case with `workers` processes; results in the order of `cases`."""
    results: dict[Path, CaseSummary] = {}
    with ProcessPoolExecutor(max_workers=max(1, workers)) as pool:
        futures = {
            pool.submit(
                validate_case,
                case,
                plan_name=plan_name,
                scene_name=scene_name,
                settings=settings,
                out_dir=out_dir,
                dynamic=dynamic,
            ): case
            for case in cases
        }
        for done, future in enumerate(as_completed(futures), start=1):
            summary = future.result()
            results[futures[future]] = summary
            if progress is not None:
                progress(summary, done, len(cases))
    return [results[case] for case in cases]


@dataclass(frozen=True)
class BatchSummary:
    """Pass rates, failure reasons by kind and timings of a batch."""

    cases: int
    passed: int
    failed: int
    errors: int
    cuts: int
    cuts_passed: int
    reason_counts: dict[str, int]
    mean_wall_s: float
    max_wall_s: float
    total_wall_s: float

    @property
    def pass_rate(self) -> float:
        """Share of cases that passed (0 without cases)."""
        return self.passed / self.cases if self.cases else 0.0


def summarise(results: Sequence[CaseSummary], *, total_wall_s: float) -> BatchSummary:
    """Count the outcomes of a batch."""
    counts: Counter[str] = Counter()
    for result in results:
        parts = [part for reason in result.reasons for part in reason.split("; ")]
        kinds = {"input error" if result.status == "error" else reason_kind(p) for p in parts}
        counts.update(kinds)
    walls = [r.wall_s for r in results]
    return BatchSummary(
        cases=len(results),
        passed=sum(r.status == "passed" for r in results),
        failed=sum(r.status == "failed" for r in results),
        errors=sum(r.status == "error" for r in results),
        cuts=sum(r.cuts for r in results),
        cuts_passed=sum(r.cuts_passed for r in results),
        reason_counts=dict(counts.most_common()),
        mean_wall_s=sum(walls) / len(walls) if walls else 0.0,
        max_wall_s=max(walls, default=0.0),
        total_wall_s=total_wall_s,
    )

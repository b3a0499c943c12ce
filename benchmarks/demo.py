"""End-to-end benchmark: `prunebot demo` over seeded vines, three rows of inputs, with the funnel.

For each seed the whole stack runs from every station of the demo config (or `--stations`):
simulate, segment, perceive, localise, plan, validate; no media. Three rows, in one run:
- `degraded`: the demo's own inputs (config/demo.yaml: network-like instances, RealSense-like
  depth);
- `perfect`: the simulator's perfect instances and exact depth (the demo's degradation and
  depth noise left out), perceived and localised as above;
- `oracle`: the planner fed the true cuts each station sees, with their true regions, against
  the true vine meshes (`inputs: oracle`): the arm and the planner alone.
A true cut is done when a closing judged `correct` severs its cane inside its valid interval,
at any station, counted once (the funnel's `done`). Every true cut lands in one stage of the
funnel (`prunebot.pipeline.funnel`: not in any image, perception missed it, wrong internode,
not localised, localisation missed the cane, left out: planned earlier, no candidate, gate,
failed validation, done). A wrong cut is a closing judged `wrong`; a false cut a planned cut
matching no true cut (within the validation's match distance); a repeat a closing that cuts a
true cut already cut. The time per vine is the whole demo, every station included.

    python -m benchmarks.demo [--seeds 50] [--start 0] [--robot ur5] [--workers 2]
        [--stations -0.5,0,0.5] [--config demo.yaml] [--planning-config planning.yaml]
        [--rows degraded,perfect,oracle] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import track
from rich.table import Table

from prunebot.pipeline.funnel import STAGES
from prunebot.planning.planning_settings import PlanningSettings
from prunebot.settings import load_settings

ROWS: dict[str, str] = {
    "degraded": "degraded segmentation, RealSense-like depth (demo default)",
    "perfect": "perfect instances, exact depth",
    "oracle": "oracle: true cuts and regions, true meshes",
}
"""The rows of the benchmark: key -> what its inputs are."""

PERFECT_DROPS = ("degrade", "depth_noise")
"""The demo's `sim` sections the perfect and oracle rows leave out (config/sim.yaml's apply)."""

STAGE_HEADERS = {
    "not in any image": "not in\nimage",
    "perception missed it": "percep.\nmissed",
    "wrong internode": "wrong\ninternode",
    "not localised": "not\nlocalised",
    "localisation missed the cane": "loc.\nmissed",
    "left out: planned earlier": "planned\nearlier",
    "no candidate": "no\ncandidate",
    "gate": "gate",
    "failed validation": "failed\nvalid.",
}
"""Short column headers of the funnel stages before `done` (the table's last columns)."""


@dataclass(frozen=True)
class VineOutcome:
    """One vine through the stack, in one row of inputs."""

    seed: int
    row: str
    stations: int
    true_cuts: int
    true_cuts_visible: int
    planned_earlier: int
    planned: int
    validated: int
    done: int
    wrong_cuts: int
    false_cuts: int
    repeats: int
    planning_time_s: float
    execution_time_s: float
    wall_time_s: float
    stages: dict[str, int] = field(default_factory=dict)
    reasons: dict[str, int] = field(default_factory=dict)
    closings: dict[str, int] = field(default_factory=dict)
    wrong_causes: dict[str, int] = field(default_factory=dict)
    losses: list[dict[str, Any]] = field(default_factory=list)
    """Every true cut not done: its point and cane ids, stage, reason, station and target."""
    contact_plans: int = 0
    """Stations whose plan, replayed against the true scene, had a forbidden contact."""
    scan_contacts: int = 0
    """Forbidden contacts of the stations' scan moves (validation/scan_report.json)."""
    scan_time_s: float = 0.0


def row_options(row: str, config: Path | None = None, stations: list[float] | None = None) -> Any:
    """The `DemoOptions` of one row: the config's (or shipped), without media, its inputs."""
    from prunebot.pipeline.demo import DemoOptions, with_stations

    if row not in ROWS:
        raise ValueError(f"row {row!r} is not one of {', '.join(ROWS)}")
    options = load_settings(DemoOptions, config)
    if stations is not None:
        options = with_stations(options, stations)
    update: dict[str, Any] = {"media": False}
    if row != "degraded":
        update["sim"] = {k: v for k, v in options.sim.items() if k not in PERFECT_DROPS}
    update["inputs"] = "oracle" if row == "oracle" else "perceived"
    return options.model_copy(update=update)


def run_one(
    seed: int,
    robot: str,
    row: str,
    stations: list[float] | None = None,
    config: Path | None = None,
    planning_config: Path | None = None,
) -> VineOutcome:
    """Run the demo on one seed with one row's inputs in a scratch folder."""
    from prunebot.pipeline.demo import demo_settings, run_demo
    from prunebot.robot.model import Robot

    options = row_options(row, config, stations)
    with tempfile.TemporaryDirectory() as folder:
        settings = demo_settings(options, planning_config=planning_config)
        summary = run_demo(seed=seed, robot=Robot.load(robot), out=Path(folder), settings=settings)
        contact_plans, scan_contacts = _contacts(Path(folder))
    cuts = [cut for station in summary.stations for cut in station.cuts]
    funnel = summary.funnel
    if funnel is None:
        raise RuntimeError(f"seed {seed}, row {row}: the demo gave no funnel")
    return VineOutcome(
        seed=seed,
        row=row,
        stations=len(summary.stations),
        true_cuts=summary.true_cuts,
        true_cuts_visible=summary.true_cuts_visible,
        planned_earlier=summary.planned_earlier,
        planned=summary.planned,
        validated=summary.validated,
        done=funnel.stages["done"],
        wrong_cuts=funnel.closings["wrong"],
        false_cuts=sum(c.true_cut is None for c in cuts),
        repeats=funnel.repeats,
        planning_time_s=summary.planning_time_s,
        execution_time_s=summary.execution_time_s,
        wall_time_s=summary.wall_time_s,
        stages=dict(funnel.stages),
        reasons=dict(funnel.reasons),
        closings=dict(funnel.closings),
        wrong_causes=dict(funnel.wrong_cuts),
        losses=[_loss(fate) for fate in funnel.fates if fate.stage != "done"],
        contact_plans=contact_plans,
        scan_contacts=scan_contacts,
        scan_time_s=summary.scan_time_s,
    )


def _contacts(folder: Path) -> tuple[int, int]:
    """Stations with a forbidden plan contact, and the scans' contacts, from the demo's files."""
    plans = 0
    for report in folder.rglob("validation/report.json"):
        contacts = json.loads(report.read_text())["clearance"]["contacts"]
        plans += any(not c["allowed"] for c in contacts)
    scans = sum(
        len(json.loads(r.read_text())["contacts"]) for r in folder.rglob("scan_report.json")
    )
    return plans, scans


def _loss(fate: Any) -> dict[str, Any]:
    """A JSON-ready record of one true cut that was not done (a `funnel.CutFate`)."""
    return {
        "point_id": fate.point_id,
        "cane_id": fate.cane_id,
        "stage": fate.stage,
        "reason": fate.reason,
        "station": fate.station,
        "target_id": fate.target_id,
    }


def _run(job: tuple[int, str, str, list[float] | None, Path | None, Path | None]) -> VineOutcome:
    return run_one(*job)


def _summed(outcomes: list[VineOutcome], name: str) -> dict[str, int]:
    total: Counter[str] = Counter()
    for outcome in outcomes:
        total.update(getattr(outcome, name))
    return dict(total.most_common())


def aggregate(outcomes: list[VineOutcome]) -> dict[str, Any]:
    """One row: sums over its vines, shares of the true and visible cuts, medians per vine."""
    true = sum(o.true_cuts for o in outcomes)
    visible = sum(o.true_cuts_visible for o in outcomes)
    done = sum(o.done for o in outcomes)
    stages = _summed(outcomes, "stages")
    return {
        "vines": len(outcomes),
        "stations": outcomes[0].stations,
        "true_cuts": true,
        "true_cuts_visible": visible,
        "planned_earlier": sum(o.planned_earlier for o in outcomes),
        "planned": sum(o.planned for o in outcomes),
        "validated": sum(o.validated for o in outcomes),
        "done": done,
        "done_share_of_true": done / true if true else 0.0,
        "done_share_of_visible": done / visible if visible else 0.0,
        "wrong_cuts": sum(o.wrong_cuts for o in outcomes),
        "false_cuts": sum(o.false_cuts for o in outcomes),
        "repeats": sum(o.repeats for o in outcomes),
        "contact_plans": sum(o.contact_plans for o in outcomes),
        "scan_contacts": sum(o.scan_contacts for o in outcomes),
        "median_scan_time_s": statistics.median(o.scan_time_s for o in outcomes),
        "funnel": {stage: stages.get(stage, 0) for stage in STAGES},
        "funnel_reasons": _summed(outcomes, "reasons"),
        "closings": _summed(outcomes, "closings"),
        "wrong_causes": _summed(outcomes, "wrong_causes"),
        "median_wall_time_s": statistics.median(o.wall_time_s for o in outcomes),
        "median_planning_time_s": statistics.median(o.planning_time_s for o in outcomes),
        "median_execution_time_s": statistics.median(o.execution_time_s for o in outcomes),
    }


def summary_table(rows: dict[str, dict[str, Any]]) -> Table:
    """Per row: true cuts (visible), done, share of visible, wrong cuts, contacts, the funnel."""
    table = Table("input", "vines", "true\n(visible)", title="prunebot demo: the funnel")
    for column in ("done", "share of\nvisible", "wrong\ncuts", "contact\nplans"):
        table.add_column(column, justify="right")
    for header in STAGE_HEADERS.values():
        table.add_column(header, justify="right")
    table.add_column("median\ns/vine", justify="right")
    for name, row in rows.items():
        table.add_row(
            name,
            str(row["vines"]),
            f"{row['true_cuts']} ({row['true_cuts_visible']})",
            str(row["done"]),
            f"{100 * row['done_share_of_visible']:.1f} %",
            str(row["wrong_cuts"]),
            str(row["contact_plans"] + row["scan_contacts"]),
            *(str(row["funnel"][stage]) for stage in STAGE_HEADERS),
            f"{row['median_wall_time_s']:.1f}",
        )
    return table


def reasons_table(rows: dict[str, dict[str, Any]], *, top: int = 12) -> Table:
    """The funnel's stages with their reasons and the wrong cuts by cause, per row."""
    labels = Counter[str]()
    for row in rows.values():
        labels.update({k: v for k, v in row["funnel_reasons"].items() if k not in STAGES})
    causes = Counter[str]()
    for row in rows.values():
        causes.update(row["wrong_causes"])
    table = Table("stage: reason", *rows, title="reasons (most frequent first)")
    for label, _ in labels.most_common(top):
        table.add_row(label, *(str(r["funnel_reasons"].get(label, 0)) for r in rows.values()))
    table.add_section()
    for cause, _ in causes.most_common(top):
        table.add_row(
            f"wrong cut: {cause}", *(str(r["wrong_causes"].get(cause, 0)) for r in rows.values())
        )
    return table


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks.demo", description=__doc__)
    parser.add_argument("--seeds", type=int, default=50, help="number of vines")
    parser.add_argument("--start", type=int, default=0, help="first seed")
    parser.add_argument("--robot", default="ur5")
    parser.add_argument("--workers", type=int, default=2, help="parallel processes")
    parser.add_argument(
        "--stations", default=None, help="base offsets along the row [m], e.g. -0.5,0,0.5"
    )
    parser.add_argument(
        "--config", type=Path, default=None, help="demo settings (default config/demo.yaml)"
    )
    parser.add_argument(
        "--planning-config",
        type=Path,
        default=None,
        help="planning settings (default config/planning.yaml)",
    )
    parser.add_argument(
        "--rows", default=",".join(ROWS), help=f"rows to run, comma-separated ({', '.join(ROWS)})"
    )
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.workers < 1:
        parser.error("--seeds and --workers must be at least 1")
    names = [name.strip() for name in args.rows.split(",") if name.strip()]
    unknown = [name for name in names if name not in ROWS]
    if not names or unknown:
        parser.error(f"--rows: {args.rows!r}; expected some of {', '.join(ROWS)}")
    from prunebot.errors import PrunebotError
    from prunebot.pipeline.demo import parse_stations

    try:
        stations = parse_stations(args.stations) if args.stations is not None else None
        options = row_options("degraded", args.config, stations)
        load_settings(PlanningSettings, args.planning_config)
    except PrunebotError as exc:
        parser.error(str(exc))
    jobs = [
        (seed, args.robot, row, stations, args.config, args.planning_config)
        for row in names
        for seed in range(args.start, args.start + args.seeds)
    ]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        outcomes = list(track(pool.map(_run, jobs), total=len(jobs), description="vines"))
    rows = {name: aggregate([o for o in outcomes if o.row == name]) for name in names}
    console = Console(width=max(Console().width, 160))  # the funnel's columns need room
    console.print(summary_table(rows))
    console.print(reasons_table(rows))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        report = {
            "benchmark": "demo",
            "seeds": list(range(args.start, args.start + args.seeds)),
            "robot": args.robot,
            "stations_m": options.stations_m,
            "rows": {name: ROWS[name] for name in names},
            "planning_config": None if args.planning_config is None else str(args.planning_config),
            "stages": list(STAGES),
            "summary": rows,
            "vines": [asdict(o) for o in outcomes],
        }
        args.json.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""`run_demo`: one simulated vine through the whole stack, every artefact written.

Steps, each a library call of its stage: grow and render a vine (`prunebot.sim`), segment it
(the simulator's degraded instances, or a Mask R-CNN weights file), perceive, localise and plan
(`prunebot.planning.plan_cli.run_plan` in scene mode, never reading the ground truth), then
validate the plan in PyBullet against the scene's ground truth (`prunebot.validation`).

Output folder layout: scene/ (as `prunebot sim generate`), segmentation.json (with weights),
plan/ (as `prunebot plan`), validation/ (as `prunebot validate`), demo.json (the summary).
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

from pydantic import Field
from rich.console import Console

from prunebot.perception.coco import segmentation_to_coco_results
from prunebot.perception.settings import load_perception_settings
from prunebot.planning.plan_cli import PlannedVine, PlanRequest, run_plan
from prunebot.planning.planning_settings import PlanningSettings
from prunebot.planning.robot import Robot
from prunebot.resources import config_dir, resolve_robot_file
from prunebot.settings import Settings, read_yaml, validate_settings
from prunebot.sim.vine_settings import SimSettings, default_settings_path

logger = logging.getLogger(__name__)


class DemoOptions(Settings):
    """The `demo` section of config/demo.yaml."""

    sim: dict[str, Any] = Field(default_factory=dict)
    obstacles: Literal["perceived", "scene"] = "perceived"
    dynamic: bool = False
    media: bool = True


class _DemoFile(Settings):
    version: Literal[1]
    demo: DemoOptions


def load_demo_options(path: Path | None = None) -> DemoOptions:
    """The demo options (the shipped config/demo.yaml when `path` is None)."""
    source = path or config_dir() / "demo.yaml"
    return validate_settings(_DemoFile, read_yaml(source), source=str(source)).demo


def demo_sim_settings(options: DemoOptions, sim_config: Path | None = None) -> SimSettings:
    """config/sim.yaml (or `sim_config`) with the demo's `sim` section merged over it."""
    source = sim_config or default_settings_path()
    data = _merge(read_yaml(source), options.sim)
    return validate_settings(SimSettings, data, source=f"{source} + demo.sim")


def _merge(base: Any, override: dict[str, Any]) -> Any:
    """`base` with `override`'s keys replaced, recursively for mappings."""
    if not isinstance(base, dict):
        return override
    merged = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            merged[key] = _merge(base[key], value)
        else:
            merged[key] = value
    return merged


@dataclass(frozen=True)
class DemoSummary:
    """The figures `prunebot demo` prints and writes to demo.json.

    Attributes:
        seed, robot: the scene.
        true_cuts: cuts of the ground truth; true_cuts_visible: those in the image.
        selected: cuts perception selected; localised: those lifted to 3D.
        planned: cuts in the plan; validated: planned cuts that passed validation.
        plan_passed: the whole plan passed validation.
        planning_time_s: perception + localisation + planning; execution_time_s: the trajectory.
        wall_time_s: the whole demo.
        errors: the reasons of skipped or failed cuts.

    """

    seed: int
    robot: str
    true_cuts: int
    true_cuts_visible: int
    selected: int
    localised: int
    planned: int
    validated: int
    plan_passed: bool
    planning_time_s: float
    execution_time_s: float
    wall_time_s: float
    errors: list[str]


def run_demo(
    *,
    seed: int,
    robot: str,
    out: Path,
    options: DemoOptions,
    sim_settings: SimSettings,
    weights: Path | None = None,
    console: Console,
) -> DemoSummary:
    """Run the whole stack on one simulated vine; write every artefact under `out`."""
    started = time.perf_counter()
    scene_dir = _simulate(seed, robot, sim_settings, out / "scene", console)
    segmentation = _segment(scene_dir, weights, out)
    planned = _plan(scene_dir, segmentation, options, out / "plan", console)
    report = _validate(out / "plan", scene_dir, options, out / "validation", console)
    summary = _summary(seed, robot, scene_dir, planned, report, time.perf_counter() - started)
    (out / "demo.json").write_text(json.dumps(asdict(summary), indent=2) + "\n", encoding="utf-8")
    return summary


def _simulate(
    seed: int, robot: str, settings: SimSettings, scene_dir: Path, console: Console
) -> Path:
    from prunebot.sim.generate import simulate, write_scene

    robot_file = resolve_robot_file(robot)
    model = Robot.from_yaml(robot_file)
    with console.status("simulating the vine"):
        capture = simulate(settings, seed=seed, robot=model, robot_dir=robot_file.resolve().parent)
        write_scene(capture, settings, scene_dir)
    return scene_dir


def _segment(scene_dir: Path, weights: Path | None, out: Path) -> Path:
    """The segmentation to perceive: a network's on the image, else the degraded instances."""
    if weights is None:
        detections = scene_dir / "detections.json"
        return detections if detections.is_file() else scene_dir / "instances.json"
    from prunebot.perception.overlay import read_image
    from prunebot.segmenter.inference import MaskRCNNSegmenter

    rgb = read_image(scene_dir / "rgb.png")[:, :, ::-1].copy()
    segmentation = MaskRCNNSegmenter(weights).segment(rgb)
    path = out / "segmentation.json"
    path.write_text(json.dumps(segmentation_to_coco_results(segmentation)), encoding="utf-8")
    return path


def _plan(
    scene_dir: Path, segmentation: Path, options: DemoOptions, plan_dir: Path, console: Console
) -> PlannedVine:
    settings = PlanningSettings.from_yaml(config_dir() / "planning.yaml")
    request = PlanRequest(
        None,
        None,
        settings,
        scene=scene_dir,
        segmentation=segmentation,
        obstacles=options.obstacles,
        perception=load_perception_settings(None),
    )
    return run_plan(request, plan_dir, console=console)


def _validate(
    plan_dir: Path, scene_dir: Path, options: DemoOptions, out: Path, console: Console
) -> Any:
    from prunebot.validation.settings import ValidationSettings
    from prunebot.validation.validator import Validator, load_inputs

    settings = ValidationSettings.from_yaml()
    # The plan's cane ids come from perception, not from the scene: match cuts by distance.
    settings = settings.model_copy(
        update={"cut": settings.cut.model_copy(update={"match_by": "distance"})}
    )
    out.mkdir(parents=True, exist_ok=True)
    with (
        console.status("validating in PyBullet"),
        Validator(load_inputs(plan_dir, scene_dir), settings) as validator,
    ):
        report = validator.validate(dynamic=options.dynamic)
        if options.media:
            from prunebot.validation.media import write_media

            report = write_media(validator, report, out)
    report.save(out / "report.json")
    return report


def _summary(
    seed: int, robot: str, scene_dir: Path, planned: PlannedVine, report: Any, wall: float
) -> DemoSummary:
    truth = json.loads((scene_dir / "ground_truth.json").read_text(encoding="utf-8"))
    true_cuts = truth.get("cuts", [])
    observed = planned.inputs.observed
    plan = planned.plan
    errors = [f"{s.target_id}: {s.reason}" for s in plan.skipped] + list(report.reasons)
    return DemoSummary(
        seed=seed,
        robot=Robot.load(robot).name,
        true_cuts=len(true_cuts),
        true_cuts_visible=sum(bool(c.get("visible")) for c in true_cuts),
        selected=len(observed.perception.selection.selected) if observed else 0,
        localised=len(observed.localisation.targets) if observed else 0,
        planned=len(plan.cuts),
        validated=report.cuts_passed,
        plan_passed=bool(report.passed),
        planning_time_s=plan.statistics.planning_time,
        execution_time_s=plan.statistics.execution_time,
        wall_time_s=wall,
        errors=errors,
    )

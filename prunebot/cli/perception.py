"""Perception commands of the `prunebot` CLI."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Annotated

import typer

from prunebot.errors import InvalidInputError, OutputPathError
from prunebot.formats.json_files import write_json
from prunebot.formats.output_paths import refuse_input_overwrite
from prunebot.localisation.depth_image import DepthImage, load_depth
from prunebot.perception.coco import load_coco
from prunebot.perception.overlay import draw_overlay, read_image, write_png
from prunebot.perception.perceive import perceive
from prunebot.perception.settings import PerceptionSettings
from prunebot.settings import load_settings

logger = logging.getLogger(__name__)


def check_outputs(outputs: dict[str, Path | None], inputs: dict[str, Path | None]) -> None:
    """Refuse an output path that equals an input or another output."""
    refuse_input_overwrite(outputs, inputs)
    seen: dict[Path, str] = {}
    for name, path in outputs.items():
        if path is None:
            continue
        resolved = path.resolve()
        if resolved in seen:
            raise OutputPathError(f"{name} {path} is the same file as {seen[resolved]}; refusing")
        seen[resolved] = name


def perceive_command(
    coco: Annotated[Path, typer.Option("--coco", help="COCO ground-truth or results JSON.")],
    out: Annotated[Path, typer.Option("--out", help="Where to write points.json.")],
    image_id: Annotated[
        int | None,
        typer.Option("--image-id", help="Image id in the COCO file (optional with one image)."),
    ] = None,
    image: Annotated[
        Path | None, typer.Option("--image", help="The image, for the overlay.")
    ] = None,
    overlay: Annotated[
        Path | None, typer.Option("--overlay", help="Where to write an overlay PNG.")
    ] = None,
    depth: Annotated[
        Path | None,
        typer.Option(
            "--depth",
            help="The capture's depth image (.npy in metres or 16-bit .png in millimetres): "
            "canes growing downwards are then attached by depth, and each node goes only to a "
            "cane at its depth.",
        ),
    ] = None,
    config: Annotated[
        Path | None,
        typer.Option(
            "--config", help="Perception settings (default: the shipped config/perception.yaml)."
        ),
    ] = None,
) -> None:
    """Build the plant graph and the pruning points of one image from its COCO segmentation."""
    check_outputs(
        {"--out": out, "--overlay": overlay},
        {"--coco": coco, "--image": image, "--depth": depth, "--config": config},
    )
    settings = load_settings(PerceptionSettings, config)
    image_bgr = read_image(image) if image is not None else None
    size = None if image_bgr is None else (image_bgr.shape[1], image_bgr.shape[0])
    segmentation = load_coco(coco, settings.coco, image_id=image_id, image_size_wh=size)
    depth_m = None if depth is None else _depth_for(depth, segmentation.image_size_wh)
    result = perceive(segmentation, settings, depth_m=depth_m)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_json(out, result.to_dict(), indent=1, end="\n")
    selected = len(result.selection.selected)
    logger.info(
        "%d items, %d edges, %d potential pruning points (%d selected), %d issues -> %s",
        len(result.graph.items),
        len(result.graph.edges),
        len(result.selection.points),
        selected,
        len(result.graph.issues),
        out,
    )
    if overlay is not None:
        overlay.parent.mkdir(parents=True, exist_ok=True)
        write_png(overlay, draw_overlay(result, image_bgr))
        logger.info("overlay -> %s", overlay)


def _depth_for(path: Path, size_wh: tuple[int, int]) -> DepthImage:
    """The depth image [m] at `path`, refused unless it has the segmentation's size."""
    depth_m = load_depth(path)
    if depth_m.shape != (size_wh[1], size_wh[0]):
        raise InvalidInputError(
            f"{path} is {depth_m.shape[1]}x{depth_m.shape[0]} px but the segmentation is "
            f"{size_wh[0]}x{size_wh[1]} px"
        )
    return depth_m


def register(app: typer.Typer) -> None:
    """Add the perception commands to `app`."""
    app.command("perceive")(perceive_command)

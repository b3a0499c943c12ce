"""Dataset commands of the `prunebot` CLI."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Annotated, Literal

import typer
from rich.console import Console
from rich.progress import track
from rich.table import Table

from prunebot.datasets.settings import DatasetSettings
from prunebot.datasets.three_d2cut_eval import (
    FolderEvaluation,
    evaluate_folder,
    find_photo,
    report_document,
)
from prunebot.datasets.topology_eval import TopologyScore
from prunebot.errors import AssetNotFoundError, DatasetError
from prunebot.formats.json_files import write_json
from prunebot.formats.output_paths import refuse_input_overwrite
from prunebot.perception.settings import PerceptionSettings
from prunebot.settings import load_settings, validate_settings

logger = logging.getLogger(__name__)

Policy = Literal["guyot", "spur", "config"]


def eval_3d2cut_command(
    folder: Annotated[Path, typer.Argument(help="Folder of 3D2cut annotation files (JSON).")],
    out: Annotated[Path, typer.Option("--out", help="Where to write report.json.")],
    pattern: Annotated[
        str, typer.Option("--pattern", help="Which files of the folder to read.")
    ] = "*_annotation.json",
    scale: Annotated[
        float | None,
        typer.Option("--scale", help="Rasterise at this fraction of full resolution."),
    ] = None,
    policy: Annotated[
        str,
        typer.Option(
            "--policy", help="Pruning policy: guyot, spur, or config (the perception setting)."
        ),
    ] = "guyot",
    synthetic_nodes: Annotated[
        bool | None,
        typer.Option(
            "--synthetic-nodes/--no-synthetic-nodes",
            help="Draw synthetic nodes along shoots (default: the dataset setting).",
        ),
    ] = None,
    config: Annotated[
        Path | None,
        typer.Option("--config", help="Dataset settings (default: config/datasets.yaml)."),
    ] = None,
    perception_config: Annotated[
        Path | None,
        typer.Option(
            "--perception-config", help="Perception settings (default: config/perception.yaml)."
        ),
    ] = None,
) -> None:
    """Rasterise 3D2cut skeletons, rebuild their plant graphs and score the recovered edges.

    Writes report.json, and beside it `<stem>.coco.json` (the masks) and `<stem>.overlay.png`
    (the graph and the chosen cuts, on the photo when it lies beside the JSON) per file.
    """
    if policy not in ("guyot", "spur", "config"):
        raise DatasetError(f"--policy {policy!r} is not one of guyot, spur, config")
    if not folder.is_dir():
        raise AssetNotFoundError(f"annotation folder {folder} does not exist")
    annotations = sorted(folder.glob(pattern))
    if not annotations:
        raise AssetNotFoundError(f"no file in {folder} matches {pattern!r}")
    dataset = load_settings(DatasetSettings, config).three_d2cut
    updates: dict[str, object] = {}
    if scale is not None:
        updates["scale"] = scale
    if synthetic_nodes is not None:
        updates["synthetic_nodes"] = dataset.synthetic_nodes.model_copy(
            update={"enabled": synthetic_nodes}
        )
    dataset = validate_settings(
        type(dataset), {**dataset.model_dump(), **updates}, source="--scale / --synthetic-nodes"
    )
    perception = load_settings(PerceptionSettings, perception_config)
    pruning = perception.pruning
    if policy != "config":
        pruning = pruning.model_copy(update={"policy": policy})
    pruning = pruning.model_copy(update={"guyot": pruning.guyot.scaled(dataset.scale)})
    perception = perception.model_copy(update={"pruning": pruning})
    out_dir = out.parent
    _check_outputs(
        annotations, out, out_dir, {"--config": config, "--perception-config": perception_config}
    )
    out_dir.mkdir(parents=True, exist_ok=True)
    evaluation = evaluate_folder(
        annotations,
        dataset,
        perception,
        out_dir,
        progress=lambda files: track(files, description="3D2cut round trip", transient=True),
    )
    document = report_document(evaluation, dataset, perception, source_dir=folder)
    write_json(out, document, indent=1, end="\n")
    Console(stderr=True).print(_table(evaluation))
    logger.info("report -> %s", out)


def _check_outputs(
    annotations: list[Path], out: Path, out_dir: Path, extra_inputs: dict[str, Path | None]
) -> None:
    """Refuse outputs that would overwrite an input (annotation, photo, settings file)."""
    inputs: dict[str, Path | None] = {}
    for annotation in annotations:
        inputs[str(annotation)] = annotation
        photo = find_photo(annotation, None)
        if photo is not None:
            inputs[str(photo)] = photo
    inputs.update(extra_inputs)
    outputs = [out]
    for annotation in annotations:
        stem = annotation.name.removesuffix(".json")
        outputs += [out_dir / f"{stem}.coco.json", out_dir / f"{stem}.overlay.png"]
    refuse_input_overwrite(outputs, inputs)


def _table(evaluation: FolderEvaluation) -> Table:
    table = Table(title="3D2cut round trip: recovered parent links")
    for column in ("image", "label", "edges", "TP", "FP", "FN", "precision", "recall", "F1"):
        table.add_column(column, justify="left" if column in ("image", "label") else "right")
    for image in evaluation.images:
        _rows(table, image.annotation.name.removesuffix("_annotation.json"), image.score)
    _rows(table, "all", evaluation.total)
    kinds = ", ".join(f"{k} {n}" for k, n in evaluation.total.failure_counts().items())
    table.caption = f"failures: {kinds}"
    return table


def _rows(table: Table, name: str, score: TopologyScore) -> None:
    rows = [*sorted(score.per_label.items()), ("all", score.overall)]
    for index, (label, counts) in enumerate(rows):
        table.add_row(
            name if index == 0 else "",
            label,
            str(counts.tp + counts.fn),
            str(counts.tp),
            str(counts.fp),
            str(counts.fn),
            f"{counts.precision:.3f}",
            f"{counts.recall:.3f}",
            f"{counts.f1:.3f}",
            end_section=index == len(rows) - 1,
        )


def register(app: typer.Typer) -> None:
    """Add the dataset commands to `app`."""
    app.command("eval-3d2cut")(eval_3d2cut_command)

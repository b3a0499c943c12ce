"""Mask R-CNN inference time per image on this machine: ResNet-50-FPN (the paper's) vs MobileNetV3.

    python -m benchmarks.segmentation [--runs 3] [--json out.json]

Untrained weights (timing does not depend on them, except through the number of detections:
the score threshold is 0, so every model returns the full 100 detections a trained model may
return at most). Images are painted synthetic vines at 1280x720 and 3840x2160; the median of
`--runs` runs after one warm-up, on the CPU with torch's default threads.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path
from typing import Any

import torch
from rich.console import Console
from rich.table import Table

from prunebot.perception.synthetic import SceneSpec, generate_vine_scene
from prunebot.segmenter.checkpoint import ModelMeta
from prunebot.segmenter.inference import MaskRCNNSegmenter
from prunebot.segmenter.model import BACKBONES, build_model
from prunebot.segmenter.settings import InferenceSettings, SegmenterSettings
from prunebot.segmenter.synthetic_dataset import paint_scene

SIZES = ((1280, 720), (3840, 2160))


def main() -> None:
    """Run the benchmark, print the table, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    settings = SegmenterSettings()
    classes = tuple(settings.coco.result_category_ids.values())
    rows: list[dict[str, Any]] = []
    for width, height in SIZES:
        scene = generate_vine_scene(SceneSpec(width=width, height=height, n_instances=60))
        rgb = paint_scene(scene, seed=0)
        for name in BACKBONES:
            torch.manual_seed(0)
            model = build_model(name, num_classes=len(classes) + 1, settings=settings.model)
            meta = ModelMeta(name, classes, settings.model)
            segmenter = MaskRCNNSegmenter.from_model(
                model, meta, settings=InferenceSettings(score_threshold=0.0)
            )
            segmenter.segment(rgb)
            times = []
            for _ in range(args.runs):
                start = time.perf_counter()
                result = segmenter.segment(rgb)
                times.append(time.perf_counter() - start)
            rows.append(
                {
                    "backbone": name,
                    "title": BACKBONES[name].title,
                    "width": width,
                    "height": height,
                    "median_s": statistics.median(times),
                    "runs_s": times,
                    "detections": len(result.instances),
                    "parameters": sum(p.numel() for p in model.parameters()),
                }
            )
    table = Table(title=f"Mask R-CNN inference per image (CPU, {torch.get_num_threads()} threads)")
    for column in ("image", "backbone", "median [s]", "vs r50", "detections", "parameters"):
        table.add_column(column)
    for row in rows:
        base = next(r for r in rows if r["backbone"] == "r50" and r["width"] == row["width"])
        table.add_row(
            f"{row['width']}x{row['height']}",
            row["title"],
            f"{row['median_s']:.2f}",
            f"{base['median_s'] / row['median_s']:.1f}x",
            str(row["detections"]),
            f"{row['parameters'] / 1e6:.1f} M",
        )
    Console().print(table)
    if args.json is not None:
        document = {"threads": torch.get_num_threads(), "untrained": True, "rows": rows}
        args.json.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()

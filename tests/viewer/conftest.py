"""Viewer fixtures: the validation fixtures' scene and plans, a report file, a perceived vine."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from prunebot.validation.report import ValidationReport


@pytest.fixture(scope="session")
def blind_report_path(
    blind_report: ValidationReport, tmp_path_factory: pytest.TempPathFactory
) -> Path:
    """report.json of the plan blind to cane 4, validated against its scene."""
    path = tmp_path_factory.mktemp("blind_validation") / "report.json"
    blind_report.save(path)
    return path


def write_perceived_files(plan_dir: Path) -> None:
    """A perceived vine in `plan_dir`: two canes, a trellis capsule and a box, one target."""
    targets = [
        {
            "id": "t0",
            "cane_id": "3",
            "position": [0.5, 0.0, 0.4],
            "approach": [1.0, 0.0, 0.0],
            "cane_tangent": [0.0, 0.0, 1.0],
            "region": {
                "centre_line": [[0.5, 0.0, 0.35], [0.5, 0.0, 0.45]],
                "interval_m": [0.02, 0.08],
                "nominal_m": 0.05,
                "radius_m": 0.004,
            },
        }
    ]
    obstacles = {
        "version": 1,
        "vine": {
            "canes": [
                {"id": "3", "radius": 0.004, "points": [[0.5, 0.0, 0.3], [0.5, 0.0, 0.5]]},
                {"id": "4", "radius": 0.004, "points": [[0.5, 0.1, 0.3], [0.5, 0.1, 0.5]]},
            ],
            "boxes": [{"center": [0.6, 0.0, 0.2], "size": [0.05, 0.05, 0.05]}],
        },
        "trellis": {"capsules": [{"a": [0.7, -1.0, 0.3], "b": [0.7, 1.0, 0.3], "radius": 0.002}]},
    }
    (plan_dir / "targets.json").write_text(json.dumps(targets))
    (plan_dir / "obstacles.json").write_text(json.dumps(obstacles))

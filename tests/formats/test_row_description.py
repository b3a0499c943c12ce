"""The row description: config/row.yaml, the simulator's trellis, bad files."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from prunebot.errors import ConfigError
from prunebot.formats.row_description import (
    RowDescription,
    load_row_description,
    load_row_pose,
)
from prunebot.settings import load_settings
from prunebot.sim.growth import build_trellis
from prunebot.sim.vine_settings import SimSettings, TrellisSettings


def _all_posts_m(row: RowDescription) -> list[float]:
    return [row.post_position_m(k) for k in row.post_indices(row.row.start_m, row.row.end_m)]


@pytest.mark.parametrize(
    "trellis",
    [TrellisSettings(), load_settings(SimSettings).vine.trellis],
    ids=["defaults", "config/sim.yaml"],
)
def test_the_shipped_row_is_the_simulators_trellis(trellis: TrellisSettings) -> None:
    row = load_row_description()
    true = build_trellis(trellis)
    assert [w.name for w in row.wires] == [w.name for w in true.wires]
    for wire, truth in zip(row.wires, true.wires, strict=True):
        assert wire.height_m == pytest.approx(truth.z_m)
        assert wire.lateral_m == pytest.approx(truth.x_m)
        assert wire.diameter_m == pytest.approx(truth.diameter_m)
        assert (row.row.start_m, row.row.end_m) == pytest.approx((truth.y0_m, truth.y1_m))
    assert _all_posts_m(row) == pytest.approx([p.y_m for p in true.posts])
    assert row.posts is not None
    for post in true.posts:
        assert (row.posts.width_m, row.posts.height_m) == pytest.approx(
            (post.width_m, post.height_m)
        )
        assert row.posts.lateral_m == pytest.approx(post.x_m)


def _write(tmp_path: Path, data: object) -> Path:
    path = tmp_path / "row.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def _shipped_data() -> dict[str, Any]:
    return load_row_description().model_dump(mode="json")


def test_a_valid_file_loads_and_places_the_posts(tmp_path: Path) -> None:
    data = {
        "version": 1,
        "row": {"start_m": 0.0, "end_m": 20.0},
        "wires": [{"name": "cordon", "height_m": 1.0, "diameter_m": 0.003}],
        "posts": {"spacing_m": 6.0, "first_m": 1.0, "width_m": 0.1, "height_m": 2.0},
    }
    row = load_row_description(_write(tmp_path, data))
    assert row.wires[0].lateral_m == 0.0
    assert _all_posts_m(row) == [1.0, 7.0, 13.0, 19.0]
    assert list(row.post_indices(6.5, 13.0)) == [1, 2]
    assert list(row.post_indices(-5.0, 0.5)) == []
    assert row.trunks == ()


def test_trunks_load_with_their_cylinders(tmp_path: Path) -> None:
    data = {
        "version": 1,
        "row": {"start_m": 0.0, "end_m": 20.0},
        "trunks": [
            {"along_m": 1.2, "diameter_m": 0.12, "height_m": 0.9},
            {"along_m": 2.4, "lateral_m": 0.02, "diameter_m": 0.1, "height_m": 0.85},
        ],
    }
    row = load_row_description(_write(tmp_path, data))
    assert [(t.along_m, t.lateral_m, t.diameter_m, t.height_m) for t in row.trunks] == [
        (1.2, 0.0, 0.12, 0.9),
        (2.4, 0.02, 0.1, 0.85),
    ]


@pytest.mark.parametrize(
    ("change", "named"),
    [
        (lambda d: d["wires"][1].update(height_m=float("nan")), "wires.1.height_m"),
        (lambda d: d["posts"].update(spacing_m=float("inf")), "posts.spacing_m"),
        (lambda d: d["wires"][0].update(sag_m=0.01), "wires.0.sag_m"),
        (lambda d: d.update(rows=2), "rows"),
        (lambda d: d["wires"][0].update(diameter_m=-0.001), "wires.0.diameter_m"),
        (lambda d: d["row"].update(end_m=-7.0), "row"),
        (lambda d: d["posts"].update(first_m=9.0), "posts.first_m"),
        (lambda d: d["wires"][2].update(name="cordon"), "'cordon'"),
        (lambda d: d["posts"].update(spacing_m=0.01), "posts.spacing_m"),
        (
            lambda d: d.update(trunks=[{"along_m": 0.0, "diameter_m": 0.0, "height_m": 1.0}]),
            "trunks.0.diameter_m",
        ),
        (lambda d: d.update(trunks=[{"along_m": 0.0, "diameter_m": 0.1}]), "trunks.0.height_m"),
        (
            lambda d: d.update(trunks=[{"along_m": 99.0, "diameter_m": 0.1, "height_m": 1.0}]),
            "trunks[0].along_m",
        ),
    ],
)
def test_a_bad_value_or_unknown_key_is_one_line_naming_it(
    tmp_path: Path, change: object, named: str
) -> None:
    data = _shipped_data()
    change(data)  # type: ignore[operator]
    path = _write(tmp_path, data)
    with pytest.raises(ConfigError) as raised:
        load_row_description(path)
    message = str(raised.value)
    assert "\n" not in message and str(path) in message and named in message


def test_a_row_pose_file_gives_the_row_frame(tmp_path: Path) -> None:
    path = tmp_path / "pose.yaml"
    pose = {"version": 1, "T_base_row": {"xyz": [0.7, 0.1, -0.8], "rpy": [0.0, 0.0, 0.5]}}
    path.write_text(yaml.safe_dump(pose), encoding="utf-8")
    T = load_row_pose(path)
    assert T[:3, 3] == pytest.approx([0.7, 0.1, -0.8])
    assert T[:3, 1] == pytest.approx([-np.sin(0.5), np.cos(0.5), 0.0])  # the row's line
    pose["T_base_row"] = {"xyz": [0.7, float("nan"), 0.0], "rpy": [0.0, 0.0, 0.0]}
    path.write_text(yaml.safe_dump(pose), encoding="utf-8")
    with pytest.raises(ConfigError, match="T_base_row.xyz"):
        load_row_pose(path)

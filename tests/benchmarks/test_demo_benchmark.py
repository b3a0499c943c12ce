from __future__ import annotations

import json

import pytest
import yaml

from benchmarks import demo as demo_benchmark
from prunebot.pipeline.funnel import STAGES
from tests.pipeline.conftest import SEED, SMALL_DEMO


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> dict:  # type: ignore[type-arg]
    folder = tmp_path_factory.mktemp("bench")
    config = folder / "demo.yaml"
    config.write_text(yaml.safe_dump(SMALL_DEMO), encoding="utf-8")
    out = folder / "demo.json"
    argv = ["--seeds", "1", "--start", str(SEED), "--workers", "2", "--stations", "0"]
    assert demo_benchmark.main([*argv, "--config", str(config), "--json", str(out)]) == 0
    data: dict = json.loads(out.read_text())  # type: ignore[type-arg]
    return data


def test_the_benchmark_has_three_rows_with_the_funnel(report: dict) -> None:  # type: ignore[type-arg]
    assert list(report["summary"]) == ["degraded", "perfect", "oracle"]
    assert report["stages"] == list(STAGES) and report["stations_m"] == [0.0]
    for name, row in report["summary"].items():
        assert row["vines"] == 1, name
        assert list(row["funnel"]) == list(STAGES)
        assert sum(row["funnel"].values()) == row["true_cuts"] >= row["true_cuts_visible"] > 0
        assert row["done"] == row["funnel"]["done"]
        assert row["done_share_of_visible"] == pytest.approx(row["done"] / row["true_cuts_visible"])
        assert row["wrong_cuts"] == row["closings"]["wrong"]
        assert sum(row["wrong_causes"].values()) == row["wrong_cuts"]
        assert sum(row["funnel_reasons"].values()) == row["true_cuts"]
    # Every row sees the same vine; the oracle loses nothing to perception.
    rows = report["summary"].values()
    assert len({(r["true_cuts"], r["true_cuts_visible"]) for r in rows}) == 1
    oracle = report["summary"]["oracle"]["funnel"]
    assert oracle["perception missed it"] == oracle["wrong internode"] == 0
    assert oracle["done"] >= report["summary"]["degraded"]["funnel"]["done"]
    assert sorted((v["row"], v["seed"]) for v in report["vines"]) == sorted(
        (row, SEED) for row in ("degraded", "perfect", "oracle")
    )
    for vine in report["vines"]:
        summary = report["summary"][vine["row"]]
        # Every true cut not done is listed with its stage and reason.
        assert len(vine["losses"]) == vine["true_cuts"] - vine["done"]
        assert all(loss["stage"] in STAGES and loss["stage"] != "done" for loss in vine["losses"])
        assert summary["vines"] == 1
        assert 0 <= vine["contact_plans"] <= vine["stations"] and vine["scan_contacts"] >= 0
        # The perceiving rows scan each station; the oracle perceives nothing and takes no scan.
        assert (vine["scan_time_s"] > 0.0) == (vine["row"] != "oracle")
    for row in report["summary"].values():
        assert row["contact_plans"] == sum(
            v["contact_plans"] for v in report["vines"] if report["summary"][v["row"]] is row
        )


def test_one_row_with_other_planning_settings(tmp_path) -> None:  # type: ignore[no-untyped-def]
    config = tmp_path / "demo.yaml"
    config.write_text(yaml.safe_dump(SMALL_DEMO), encoding="utf-8")
    planning = tmp_path / "planning.yaml"
    planning.write_text(
        "version: 1\nplanning:\n  candidates:\n    max_candidates: 1\n", encoding="utf-8"
    )
    out = tmp_path / "demo.json"
    argv = ["--seeds", "1", "--start", str(SEED), "--workers", "1", "--stations", "0"]
    argv += ["--rows", "oracle", "--planning-config", str(planning), "--config", str(config)]
    assert demo_benchmark.main([*argv, "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert list(data["summary"]) == ["oracle"] and data["planning_config"] == str(planning)
    assert [v["row"] for v in data["vines"]] == ["oracle"]


def test_bad_arguments_are_refused(tmp_path) -> None:  # type: ignore[no-untyped-def]
    planning = tmp_path / "planning.yaml"
    planning.write_text("version: 1\nplanning:\n  candidates:\n    branches: 0\n", "utf-8")
    with pytest.raises(SystemExit):
        demo_benchmark.main(["--planning-config", str(planning)])
    with pytest.raises(SystemExit):
        demo_benchmark.main(["--seeds", "0"])
    with pytest.raises(SystemExit):
        demo_benchmark.main(["--stations", "0,0"])
    with pytest.raises(SystemExit):
        demo_benchmark.main(["--rows", "oracle,best"])

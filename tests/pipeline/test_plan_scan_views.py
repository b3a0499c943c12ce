"""`run_plan`'s perceived obstacles with the canes of further views (scan views, `--view`)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from prunebot.errors import AssetNotFoundError
from prunebot.localisation.occupancy import OccupancySettings
from prunebot.perception.coco import load_coco
from prunebot.perception.perceive import perceive
from prunebot.perception.plant_graph import PlantGraph
from prunebot.perception.pruning_points import find_pruning_points
from prunebot.pipeline.plan import INPUT_MODES, MovedView, PlanInputs, PlanRequest
from prunebot.planning.planning_settings import PlanningSettings
from prunebot.planning.unexplained_surface import UnexplainedSurfaceSettings
from prunebot.progress import no_progress
from prunebot.robot.model import Robot
from tests.sim.conftest import write_scene_with_views


@pytest.fixture(scope="module")
def scene_with_views(tmp_path_factory: pytest.TempPathFactory, ur5: Robot) -> Path:
    out = tmp_path_factory.mktemp("scene")
    return write_scene_with_views(out, ur5, seed=2, size_px=(480, 270), left_rad=0.15)


def _inputs(scene: Path, settings: PlanningSettings | None = None, **extra: object) -> PlanInputs:
    request = PlanRequest(
        None, None, settings or PlanningSettings(), scene=scene, obstacles="perceived", **extra
    )
    return INPUT_MODES["scene"](request, no_progress)


def _from_view(inputs: PlanInputs, view: str) -> list[str]:
    return [p.name for p in inputs.obstacles.pieces if p.name.startswith(f"vine/{view}/")]


def test_the_scene_s_scan_views_add_the_wood_the_capture_did_not_see(
    scene_with_views: Path,
) -> None:
    inputs = _inputs(scene_with_views)
    added = _from_view(inputs, "left") + _from_view(inputs, "up")
    assert added, "the views see wood beyond the capture's image"
    (note,) = [n for n in inputs.notes if n.startswith("obstacles from")]
    assert note.startswith("obstacles from 2 further views:")
    ids = [c["id"] for c in inputs.obstacle_description["vine"]["canes"]]
    assert any(i.startswith(("left/", "up/")) for i in ids)
    # The capture's own canes keep their ids: the targets' canes are among them.
    assert {t.cane_id for t in inputs.targets} <= set(ids)

    alone = _inputs(scene_with_views, views=())
    assert not _from_view(alone, "left") and not _from_view(alone, "up")
    assert not [n for n in alone.notes if "further view" in n]
    assert len(alone.obstacles) < len(inputs.obstacles)


def test_views_named_in_the_request_replace_the_scene_s(scene_with_views: Path) -> None:
    inputs = _inputs(scene_with_views, views=(scene_with_views / "views" / "up",))
    assert not _from_view(inputs, "left")
    assert any("from 1 further view" in n for n in inputs.notes)
    assert scene_with_views / "views" / "up" / "depth.npy" in inputs.files
    with pytest.raises(AssetNotFoundError, match="view folder"):
        _inputs(scene_with_views, views=(scene_with_views / "views" / "none",))


def test_a_view_from_another_base_pose_is_carried_into_this_base_frame(
    scene_with_views: Path,
) -> None:
    left = scene_with_views / "views" / "left"
    same = _inputs(scene_with_views, views=(), moved_views=(MovedView("here", left, np.eye(4)),))
    direct = _inputs(scene_with_views, views=(left,))
    boxes = [p.aabb_min for p in direct.obstacles.pieces if p.name.startswith("vine/left/")]
    moved_boxes = [p.aabb_min for p in same.obstacles.pieces if p.name.startswith("vine/here/")]
    # Taken from this very base, it adds only what the capture did not look at: the wood the
    # same view adds as this station's own, where that view adds it.
    assert boxes and moved_boxes and len(moved_boxes) < len(boxes)
    gaps = [np.linalg.norm(np.array(boxes) - box, axis=1).min() for box in moved_boxes]
    assert max(gaps) < 0.02
    # Taken from a base 2 m along y: its canes lie 2 m off, where the capture did not look, so
    # all of them are added, shifted by the base's move.
    T = np.eye(4)
    T[1, 3] = 2.0
    far = _inputs(scene_with_views, views=(), moved_views=(MovedView("far", left, T),))
    shifted = [p for p in far.obstacles.pieces if p.name.startswith("vine/far/")]
    assert len(shifted) >= len(boxes)
    assert min(p.aabb_min[1] for p in shifted) > 2.0 + min(b[1] for b in boxes) - 0.05


def test_the_unseen_space_is_carved_by_every_view(scene_with_views: Path) -> None:
    on = PlanningSettings(occupancy=OccupancySettings(enabled=True))
    with_views = _inputs(scene_with_views, on)
    alone = _inputs(scene_with_views, on, views=())

    def blocked(inputs: PlanInputs) -> int:
        (tree,) = [p for p in inputs.obstacles.pieces if p.name == "unseen/octree"]
        return len(tree.geometry.toBoxes())  # the occupied and unknown cells away from the cuts

    # Space one view leaves unseen another sees free: fewer blocked cells.
    assert blocked(with_views) < blocked(alone)


def test_a_view_s_cane_the_start_configuration_touches_is_left_out_with_a_note(ur5: Robot) -> None:
    from prunebot.pipeline.plan import _release_view_pieces_at_start
    from prunebot.planning.vine_obstacles import obstacles_from_description

    q = ur5.q_home
    tcp = np.asarray(ur5.tcp_pose(q).translation)
    far = tcp + np.array([0.0, 0.0, 1.5])

    def cane(cane_id: str, at: np.ndarray) -> dict[str, object]:
        step = np.array([0.0, 0.1, 0.0])
        points = [at - step, at + step]
        return {"id": cane_id, "radius": 0.01, "points": [list(map(float, p)) for p in points]}

    description = {"version": 1, "vine": {"canes": [cane("4", far), cane("up/9.0", tcp)]}}
    obstacles = obstacles_from_description(description, folder=Path())
    kept, notes = _release_view_pieces_at_start(obstacles, description, ur5, PlanningSettings(), q)
    assert not any(p.name.startswith("vine/up/9.0/") for p in kept.pieces)
    assert any(p.name.startswith("vine/4/") for p in kept.pieces)
    assert notes == [
        "the start configuration touches up/9.0 (seen from a further view, or seen and not "
        "explained by the perceived vine): left out of the collision scene"
    ]
    # The capture's own cane there is not released: the planner refuses that start.
    own = {"version": 1, "vine": {"canes": [cane("9", tcp)]}}
    same, none = _release_view_pieces_at_start(
        obstacles_from_description(own, folder=Path()), own, ur5, PlanningSettings(), q
    )
    assert none == [] and len(same) > 0


def test_a_node_the_capture_missed_is_counted_from_the_views(
    scene_with_views: Path, tmp_path: Path
) -> None:
    """The capture's segmentation loses a kept node; two views that see it put the cut back."""
    full = _inputs(scene_with_views, views=())
    cut = full.targets[0]
    instances = json.loads((scene_with_views / "instances.json").read_text())
    graph = perceive(load_coco(scene_with_views / "instances.json")).graph
    kept = _kept_node_of(graph, cut.pixel)
    blind = tmp_path / "blind"
    shutil.copytree(scene_with_views, blind)
    instances["annotations"] = [a for a in instances["annotations"] if int(a["id"]) != kept]
    (blind / "instances.json").write_text(json.dumps(instances))
    views = []
    for name in ("a", "b"):  # views that see what the capture saw before the node went missing
        shutil.copytree(scene_with_views, tmp_path / name, ignore=shutil.ignore_patterns("views"))
        views.append(tmp_path / name)

    alone = _inputs(blind, views=())
    assert not any(_near(t.pixel, cut.pixel) for t in alone.targets)  # one node short
    fused = _inputs(blind, views=tuple(views))
    (note,) = [n for n in fused.notes if "the capture missed" in n]
    assert "the capture missed, seen from further views, counted: " in note
    assert f"cane {cut.cane_id} at " in note and note.endswith("(a, b)")
    assert any(_near(t.pixel, cut.pixel) for t in fused.targets)
    assert not [n for n in alone.notes if "the capture missed" in n]


def _near(a: tuple[float, float] | None, b: tuple[float, float] | None) -> bool:
    assert a is not None and b is not None
    return bool(np.hypot(a[0] - b[0], a[1] - b[1]) < 4.0)


def _kept_node_of(graph: PlantGraph, pixel: tuple[float, float] | None) -> int:
    """The node a selected cut at `pixel` keeps last (the lower end of its internode)."""
    points = find_pruning_points(graph)
    for point in points:
        low = point.between[0]
        if _near(point.xy, pixel) and low.kind.value == "node":
            return low.item_id
    raise AssertionError("the first target does not lie above a node")


def test_a_cane_the_capture_missed_is_cut_from_the_views(
    scene_with_views: Path, tmp_path: Path
) -> None:
    """The capture's segmentation loses a cut cane and its nodes; a scan view's cut takes over."""
    full = _inputs(scene_with_views, views=())
    cut = full.targets[0]
    graph = perceive(load_coco(scene_with_views / "instances.json")).graph
    cane = graph.item(int(cut.cane_id))
    gone = {cane.id, *cane.children_ids}
    instances = json.loads((scene_with_views / "instances.json").read_text())
    instances["annotations"] = [a for a in instances["annotations"] if int(a["id"]) not in gone]
    blind = tmp_path / "blind"
    shutil.copytree(scene_with_views, blind)
    (blind / "instances.json").write_text(json.dumps(instances))

    def near_cut(inputs: PlanInputs) -> list[str]:
        return [
            t.id for t in inputs.targets if np.linalg.norm(t.p_base_cut - cut.p_base_cut) < 0.02
        ]

    assert near_cut(_inputs(blind, views=())) == []
    off = PlanningSettings.model_validate({"view_fusion": {"cuts": {"enabled": False}}})
    assert near_cut(_inputs(blind, off)) == []
    fused = _inputs(blind)  # on by default
    (found,) = near_cut(fused)
    assert found.startswith(("left/pp", "up/pp"))
    target = next(t for t in fused.targets if t.id == found)
    ids = [c["id"] for c in fused.obstacle_description["vine"]["canes"]]
    assert target.cane_id in ids and target.cane_id.startswith(("left/", "up/"))
    (note,) = [n for n in fused.notes if "the capture did not see" in n]
    assert found in note
    # Seen from its own view alone, the same cut is uncertain: not planned, and the plan says why.
    view = found.split("/")[0]
    alone = _inputs(blind, views=(blind / "views" / view,))
    assert found not in [t.id for t in alone.targets]
    (note,) = [n for n in alone.notes if "left uncertain" in n]
    assert f"{found}: only {view} saw the wood of its cut region (2 views needed)" in note


def _unexplained_cells(inputs: PlanInputs) -> int:
    pieces = [p for p in inputs.obstacles.pieces if p.name.startswith("unexplained/")]
    return sum(len(p.geometry.toBoxes()) for p in pieces)


def test_a_cane_perception_lost_is_kept_clear_as_seen_surface(
    scene_with_views: Path, tmp_path: Path
) -> None:
    # These 480 x 270 images sample the wood at every pixel as a 1280 x 720 one at every 4th.
    settings = PlanningSettings(unexplained_surface=UnexplainedSurfaceSettings(stride_px=1))
    scene = tmp_path / "scene"
    shutil.copytree(scene_with_views, scene)
    removed = 0
    for instances in [scene / "instances.json", *scene.glob("views/*/instances.json")]:
        data = json.loads(instances.read_text())
        canes = [a for a in data["annotations"] if a["category_id"] == 2]
        largest = max(canes, key=lambda a: a["area"])
        data["annotations"] = [a for a in data["annotations"] if a is not largest]
        instances.write_text(json.dumps(data))
        removed += 1
    assert removed == 3
    # An arrival view (here the capture's own images) is read as well.
    (scene / "arrival").mkdir()
    for name in ("depth.npy", "camera.yaml"):
        shutil.copy(scene / name, scene / "arrival" / name)
    whole = _inputs(scene_with_views, settings)
    lost = _inputs(scene, settings)
    # Its wood is still seen: the plan keeps clear of it though the model lost it.
    assert _unexplained_cells(lost) > _unexplained_cells(whole) + 20
    (note,) = [n for n in lost.notes if n.startswith("the seen surface no perceived piece")]
    assert note.endswith("from 4 depth images")
    assert scene / "arrival" / "depth.npy" in lost.files
    off = settings.model_copy(
        update={"unexplained_surface": UnexplainedSurfaceSettings(enabled=False)}
    )
    assert _unexplained_cells(_inputs(scene, off)) == 0


def test_an_unexplained_block_the_start_touches_is_left_out_with_a_note(ur5: Robot) -> None:
    from prunebot.pipeline.plan import _release_view_pieces_at_start
    from prunebot.planning.vine_obstacles import VineObstacles, box_piece

    q = ur5.q_home
    tcp = np.asarray(ur5.tcp_pose(q).translation)
    at_tool = box_piece(tcp, np.full(3, 0.02), name="unexplained/3")
    away = box_piece(tcp + np.array([0.0, 0.0, 1.5]), np.full(3, 0.02), name="unexplained/4")
    description: dict[str, object] = {"version": 1, "vine": {"canes": []}}
    kept, notes = _release_view_pieces_at_start(
        VineObstacles((at_tool, away)), description, ur5, PlanningSettings(), q
    )
    assert [p.name for p in kept.pieces] == ["unexplained/4"]
    assert notes and notes[0].startswith("the start configuration touches unexplained/3 ")

"""Joining the scan views' canes to the capture's obstacles (`localisation.view_fusion`)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from prunebot.camera import CameraModel, look_at
from prunebot.localisation.occupancy import EmptySpace, LookedAt
from prunebot.localisation.perceived_vine import CentreLine, PerceivedVine
from prunebot.localisation.view_fusion import (
    ViewCanes,
    ViewFusionSettings,
    fuse_descriptions,
    resample,
    view_canes,
)
from prunebot.perception.categories import Category

SETTINGS = ViewFusionSettings()


def _cane(cane_id: str, start: list[float], end: list[float], radius: float = 0.005) -> Any:
    points = np.linspace(start, end, 5)
    return {"id": cane_id, "radius": radius, "points": points.tolist()}


def _capture(*canes: Any) -> dict[str, Any]:
    return {"version": 1, "vine": {"canes": list(canes)}}


def test_wood_the_capture_saw_adds_nothing() -> None:
    capture = _capture(_cane("4", [0.6, 0.0, 0.3], [0.6, 0.0, 0.6]))
    # The same cane seen from a scan view, its centre line 6 mm off (depth noise, radius).
    again = _cane("17", [0.606, 0.0, 0.3], [0.606, 0.0, 0.6])
    fused = fuse_descriptions(capture, [ViewCanes("left", [again])], SETTINGS)
    assert fused.added == {"left": []}
    assert fused.description["vine"]["canes"] == capture["vine"]["canes"]


def test_a_cane_only_a_scan_view_saw_is_added_whole() -> None:
    capture = _capture(_cane("4", [0.6, 0.0, 0.3], [0.6, 0.0, 0.6]))
    unseen = _cane("9", [0.6, 0.2, 0.3], [0.6, 0.2, 0.6], radius=0.007)
    fused = fuse_descriptions(capture, [ViewCanes("up", [unseen])], SETTINGS)
    assert fused.added == {"up": ["up/9.0"]}
    added = fused.description["vine"]["canes"][-1]
    assert added["id"] == "up/9.0" and added["radius"] == 0.007
    points = np.asarray(added["points"])
    assert np.allclose(points[0], [0.6, 0.2, 0.3]) and np.allclose(points[-1], [0.6, 0.2, 0.6])
    assert np.max(np.linalg.norm(np.diff(points, axis=0), axis=1)) <= SETTINGS.step_m + 1e-12


def test_only_the_stretch_the_capture_missed_is_added_and_it_meets_the_seen_part() -> None:
    # The capture sees the cane's lower half (it leaves the image); the view sees all of it.
    capture = _capture(_cane("4", [0.6, 0.0, 0.3], [0.6, 0.0, 0.45]))
    whole = _cane("12", [0.6, 0.0, 0.3], [0.6, 0.0, 0.7])
    fused = fuse_descriptions(capture, [ViewCanes("right", [whole])], SETTINGS)
    (added,) = [c for c in fused.description["vine"]["canes"] if c["id"].startswith("right/")]
    z = np.asarray(added["points"])[:, 2]
    reach = 2 * 0.005 + SETTINGS.tolerance_m
    # It starts one sample inside the explained part, so the two pieces overlap ...
    assert z[0] + SETTINGS.step_m > 0.45 and z[0] <= 0.45 + reach
    # ... and goes on to the cane's far end.
    assert z[-1] == pytest.approx(0.7)


def test_two_views_that_saw_the_same_unseen_cane_add_it_once() -> None:
    capture = _capture(_cane("4", [0.6, 0.0, 0.3], [0.6, 0.0, 0.6]))
    first = _cane("9", [0.6, 0.2, 0.3], [0.6, 0.2, 0.6])
    second = _cane("3", [0.605, 0.2, 0.3], [0.605, 0.2, 0.6])
    views = [ViewCanes("left", [first]), ViewCanes("up", [second])]
    fused = fuse_descriptions(capture, views, SETTINGS)
    assert fused.added == {"left": ["left/9.0"], "up": []}


def test_a_cane_the_capture_saw_in_two_places_adds_the_gap_between_them() -> None:
    # An occluder hid the middle of the cane in the capture: two pieces, a gap of 10 cm.
    capture = _capture(
        _cane("4", [0.6, 0.0, 0.3], [0.6, 0.0, 0.4]), _cane("5", [0.6, 0.0, 0.5], [0.6, 0.0, 0.6])
    )
    whole = _cane("12", [0.6, 0.0, 0.3], [0.6, 0.0, 0.6])
    fused = fuse_descriptions(capture, [ViewCanes("up", [whole])], SETTINGS)
    assert fused.added == {"up": ["up/12.0"]}
    z = np.asarray(fused.description["vine"]["canes"][-1]["points"])[:, 2]
    assert 0.4 < z[0] < 0.43 and 0.47 < z[-1] < 0.5


def test_resampling_keeps_the_vertices_and_bounds_the_step() -> None:
    line = np.array([[0.0, 0.0, 0.0], [0.012, 0.0, 0.0], [0.012, 0.003, 0.0]])
    out = resample(line, 0.005)
    assert np.allclose(out[0], line[0]) and np.allclose(out[-1], line[-1])
    assert any(np.allclose(p, line[1]) for p in out)
    assert np.max(np.linalg.norm(np.diff(out, axis=0), axis=1)) <= 0.005 + 1e-12
    assert len(resample(line[:1], 0.005)) == 1


def test_a_view_places_the_wood_the_capture_only_guessed() -> None:
    # The capture saw the cane up to z = 0.45 m and continued it straight beyond the image border
    # (a guess, 18 mm off the curving cane up there); a view sees where the cane really is.
    seen = np.linspace([0.6, 0.0, 0.3], [0.6, 0.0, 0.45], 4)
    guess = np.linspace([0.6, 0.0, 0.5], [0.6, 0.0, 0.7], 5)
    capture = _capture({"id": "4", "radius": 0.004, "points": np.vstack([seen, guess]).tolist()})
    real = _cane("12", [0.6, 0.0, 0.46], [0.6, 0.018, 0.7], radius=0.004)
    everything = fuse_descriptions(capture, [ViewCanes("right", [real])], SETTINGS)
    assert everything.added == {"right": []}  # the guess explains the view's cane
    fused = fuse_descriptions(
        capture, [ViewCanes("right", [real])], SETTINGS, observed=[(seen, 0.004)]
    )
    assert fused.added == {"right": ["right/12.0"]}
    # The guess stays (the capture's cane keeps its id and its points) beside the view's piece.
    assert fused.description["vine"]["canes"][0] == capture["vine"]["canes"][0]
    z = np.asarray(fused.description["vine"]["canes"][-1]["points"])[:, 2]
    assert z[-1] == pytest.approx(0.7)


def test_a_view_s_own_guess_is_explained_by_the_capture_s_guess() -> None:
    # Both the capture and the view saw the cane up to z = 0.45 m and continued it straight on.
    points = np.linspace([0.6, 0.0, 0.3], [0.6, 0.0, 0.7], 9)
    pixels = np.array([[100.0, 10.0 * k] for k in range(4)] + [[np.nan, np.nan]] * 5)
    line = CentreLine(7, Category.CANE, points, 0.004, pixels)
    view = view_canes("left", PerceivedVine((line,), {}))
    assert [(c["id"], c.get("guess", False), len(c["points"])) for c in view.canes] == [
        ("7", False, 4),
        ("7-beyond0", True, 6),
    ]
    capture = _capture({"id": "4", "radius": 0.004, "points": points.tolist()})
    fused = fuse_descriptions(capture, [view], SETTINGS, observed=[(points[:4], 0.004)])
    assert fused.added == {"left": []}


def test_a_view_s_guess_through_space_an_image_saw_empty_is_dropped() -> None:
    # The capture at the origin looks along +x (60 x 45 deg) at a wall 1 m away: it sees empty
    # the space in front of the wall, up to |y| = 0.35 m at x = 0.6 m.
    T = look_at(eye=np.zeros(3), target=np.array([1.0, 0.0, 0.0]), up=np.array([0.0, 0.0, 1.0]))
    camera = CameraModel.from_fov(
        width=160, height=120, hfov_deg=60.0, vfov_deg=45.0, T_base_camera=T
    )
    wall = np.full((camera.height, camera.width), 1.0)
    # A turned view continued a cane straight through that space, and on beside the image.
    guess = {**_cane("3-beyond0", [0.6, 0.0, 0.0], [0.6, 1.0, 0.0], radius=0.004), "guess": True}
    capture = _capture(_cane("4", [1.0, 0.0, -0.3], [1.0, 0.0, 0.3]))
    blind = fuse_descriptions(capture, [ViewCanes("pan", [guess])], SETTINGS)
    assert blind.added == {"pan": ["pan/3-beyond0.0"]}
    fused = fuse_descriptions(
        capture, [ViewCanes("pan", [guess])], SETTINGS, empty_space=EmptySpace([(wall, camera)])
    )
    (added,) = [c for c in fused.description["vine"]["canes"] if c["id"].startswith("pan/")]
    y = np.asarray(added["points"])[:, 1]
    # Kept only from where the cube about a point (radius plus the clearance) leaves the image.
    edge = 0.6 * np.tan(np.radians(30.0))
    assert edge - 0.04 < y[0] < edge and y[-1] == pytest.approx(1.0)
    # What a view saw is never dropped so: the same line seen, not guessed, stays whole.
    seen = _cane("3", [0.6, 0.0, 0.0], [0.6, 1.0, 0.0], radius=0.004)
    kept = fuse_descriptions(
        capture, [ViewCanes("pan", [seen])], SETTINGS, empty_space=EmptySpace([(wall, camera)])
    )
    assert kept.added == {"pan": ["pan/3.0"]}


def test_another_stations_view_adds_only_where_this_stations_images_did_not_look() -> None:
    # This station's capture at the origin looks along +x at a wall 1 m away (|y| <= 0.58 m).
    T = look_at(eye=np.zeros(3), target=np.array([1.0, 0.0, 0.0]), up=np.array([0.0, 0.0, 1.0]))
    camera = CameraModel.from_fov(
        width=160, height=120, hfov_deg=60.0, vfov_deg=45.0, T_base_camera=T
    )
    wall = np.full((camera.height, camera.width), 1.0)
    capture = _capture(_cane("4", [0.9, 0.0, -0.2], [0.9, 0.0, 0.2]))
    # An earlier station saw the same cane 3 cm off (oblique and further away) and, beside the
    # image, a cane this station cannot see.
    offset = _cane("4", [0.93, 0.0, -0.2], [0.93, 0.0, 0.2])
    beside = _cane("7", [0.9, 0.8, -0.2], [0.9, 0.8, 0.2])
    looked = LookedAt([(wall, camera)], margin_m=SETTINGS.tolerance_m)
    view = ViewCanes("station 0/capture", [offset, beside], from_elsewhere=True)
    fused = fuse_descriptions(capture, [view], SETTINGS, looked_at=looked)
    assert fused.added == {"station 0/capture": ["station 0/capture/7.0"]}
    # This station's own view is not held back so: it adds the offset line beside the capture's.
    own = fuse_descriptions(
        capture, [ViewCanes("left", [offset, beside])], SETTINGS, looked_at=looked
    )
    assert own.added == {"left": ["left/4.0", "left/7.0"]}


def test_a_view_that_saw_two_canes_side_by_side_keeps_the_one_the_capture_missed() -> None:
    # The capture saw the target cane 4 only; its neighbour 20 mm away lay in a merged mask.
    capture = _capture(_cane("4", [0.6, 0.0, 0.3], [0.6, 0.0, 0.6], radius=0.004))
    target = _cane("7", [0.6, 0.001, 0.3], [0.6, 0.001, 0.6], radius=0.004)
    neighbour = _cane("8", [0.6, 0.02, 0.3], [0.6, 0.02, 0.6], radius=0.004)
    fused = fuse_descriptions(capture, [ViewCanes("left", [target, neighbour])], SETTINGS)
    # Cane 4 explains the view's own line of it, not the neighbour beside it.
    assert fused.added == {"left": ["left/8.0"]}
    # Seen alone, the neighbour lies within the reach of cane 4 and is taken for it.
    alone = fuse_descriptions(capture, [ViewCanes("left", [neighbour])], SETTINGS)
    assert alone.added == {"left": []}

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from prunebot.perception.plant_graph import build_plant_graph
from prunebot.perception.plant_graph_literal import (
    build_plant_graph_literal,
    find_pruning_points_literal,
)
from prunebot.perception.pruning_points import (
    PathPointKind,
    find_pruning_points,
    nearest_in_mask,
    roll_angle_rad,
)

from .builders import CORDON, inst, rect, reference_plant, scene, union

PAIRS = [
    (build_plant_graph, find_pruning_points),
    (build_plant_graph_literal, find_pruning_points_literal),
]


def test_roll_dx_zero_is_zero():
    assert roll_angle_rad((5.0, 10.0), (5.0, 0.0)) == 0.0
    assert roll_angle_rad((5.0, 0.0), (5.0, 10.0)) == 0.0


def test_roll_dy_zero_is_half_pi():
    assert roll_angle_rad((10.0, 3.0), (0.0, 3.0)) == math.pi / 2
    assert roll_angle_rad((0.0, 3.0), (10.0, 3.0)) == math.pi / 2


def test_roll_positive_slope():
    # d = (1, 1): atan(1) - pi/2 = -pi/4.
    assert roll_angle_rad((1.0, 1.0), (0.0, 0.0)) == pytest.approx(-math.pi / 4)


def test_roll_negative_slope():
    # d = (1, -1): atan(-1) + pi/2 = pi/4.
    assert roll_angle_rad((1.0, -1.0), (0.0, 0.0)) == pytest.approx(math.pi / 4)
    # d = (2, -6): atan(-3) + pi/2.
    assert roll_angle_rad((2.0, 0.0), (0.0, 6.0)) == pytest.approx(math.atan(-3.0) + math.pi / 2)


coords = st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False)


@given(coords, coords, coords, coords)
def test_roll_is_perpendicular_symmetric_and_bounded(x1, y1, x2, y2):
    dx, dy = x1 - x2, y1 - y2
    alpha = roll_angle_rad((x1, y1), (x2, y2))
    assert -math.pi / 2 <= alpha <= math.pi / 2
    assert alpha == roll_angle_rad((x2, y2), (x1, y1))
    norm = math.hypot(dx, dy)
    if norm > 1e-6:
        assert abs(math.cos(alpha) * dx + math.sin(alpha) * dy) <= 1e-9 * norm + 1e-12


@pytest.mark.parametrize(("build", "find"), PAIRS)
def test_points_between_consecutive_points(build, find):
    graph = build(reference_plant())
    points = [p for p in find(graph) if p.cane_id == 1]
    between = [(p.between[0].item_id, p.between[1].item_id) for p in points]
    assert between == [(1, 11), (11, 2), (2, 12), (12, 13)]
    kinds = [(p.between[0].kind, p.between[1].kind) for p in points]
    assert kinds[0] == (PathPointKind.CANE_BASE, PathPointKind.NODE)
    assert kinds[1] == (PathPointKind.NODE, PathPointKind.CANE_BASE)
    first = points[0]
    assert first.xy == ((52.5 + 52.5) / 2, (154.5 + 129.5) / 2)
    assert first.roll_rad == 0.0 and not first.moved_into_mask
    # node 12 (52.5, 99.5) and node 13 (52.5, 69.5)
    assert points[3].xy == (52.5, 84.5)
    # Cane 2 has no children: its path is its base alone.
    assert [p for p in find(graph) if p.cane_id == 2] == []


def bent_plant():
    # A cane that rises at cols 20-25 and turns right along rows 60-65; nodes on both arms.
    bent = union(rect(20, 60, 26, 160), rect(20, 60, 90, 66))
    return scene(
        inst(0, "cordon", CORDON),
        inst(1, "cane", bent),
        inst(11, "node", rect(18, 100, 28, 104)),
        inst(12, "node", rect(75, 58, 79, 68)),
    )


@pytest.mark.parametrize(("build", "find"), PAIRS)
def test_midpoint_outside_mask_moves_to_nearest_pixel(build, find):
    graph = build(bent_plant())
    point = next(p for p in find(graph) if p.between[0].item_id == 11)
    assert point.between[1].item_id == 12
    n11, n12 = graph.item(11).center_xy, graph.item(12).center_xy
    assert point.midpoint_xy == ((n11[0] + n12[0]) / 2, (n11[1] + n12[1]) / 2)
    assert point.moved_into_mask
    mask = graph.item(1).mask
    ys, xs = np.nonzero(mask.array)
    d2 = (xs + mask.x0 - point.midpoint_xy[0]) ** 2 + (ys + mask.y0 - point.midpoint_xy[1]) ** 2
    assert point.xy == (float(xs[d2.argmin()] + mask.x0), float(ys[d2.argmin()] + mask.y0))
    assert mask.array[int(point.xy[1]) - mask.y0, int(point.xy[0]) - mask.x0]
    # The roll is still from the two points it lies between.
    assert point.roll_rad == roll_angle_rad(n11, n12)


def test_nearest_in_mask_keeps_inside_points():
    mask = rect(10, 10, 20, 20)
    assert nearest_in_mask(mask, (14.2, 15.7)) == ((14.2, 15.7), False)
    assert nearest_in_mask(mask, (30.0, 15.0)) == ((19.0, 15.0), True)
    assert nearest_in_mask(mask, (0.0, 0.0)) == ((10.0, 10.0), True)

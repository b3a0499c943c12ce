"""A plant skeleton: annotated points with parent links, grouped into labelled branches.

Pixels: x right, y down, origin top-left; every point is (x, y). A branch is a polyline of
points that share a label: it starts where the label changes from the parent's (its first
vertex is then the parent point it grows from, so the polyline touches its parent), or at a fork
where a second child carries the parent's own label.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

XY = tuple[float, float]


@dataclass(frozen=True)
class SkeletonPoint:
    """One annotated point.

    Attributes:
        id: the annotation's feature id.
        xy: position [px].
        kind: the annotation's point type (`rootCrown`, `branchNode`, `growingTip`,
            `branchToPhotoEdge`, `pruningCut`).
        label: the branch label (`root`, `mainTrunk`, `oldWood`, `courson`, `cane`, `shoot`,
            `lateralShoot`).
        parent_id: the parent point's id (None for the root crown).

    """

    id: int
    xy: XY
    kind: str
    label: str
    parent_id: int | None


@dataclass(frozen=True)
class Branch:
    """One labelled polyline of the skeleton.

    Attributes:
        id: index among the skeleton's branches (root branch 0, then in order of first point).
        label: the branch label shared by its own points.
        point_ids: the branch's own points, base upwards.
        attach_point_id: the parent point it grows from (None for the root branch).
        parent_branch_id: the branch holding that point (None for the root branch).

    """

    id: int
    label: str
    point_ids: tuple[int, ...]
    attach_point_id: int | None
    parent_branch_id: int | None

    @property
    def polyline_ids(self) -> tuple[int, ...]:
        """The vertices to draw: the attachment point (if any), then the branch's own points."""
        head = () if self.attach_point_id is None else (self.attach_point_id,)
        return head + self.point_ids


@dataclass(frozen=True, eq=False)
class PlantSkeleton:
    """A tree of annotated points and its branches.

    Attributes:
        points: every point, by id.
        branches: the branches, by id.
        image_size_wh: (width, height) of the photo [px].
        image_file_name: the photo's file name as the annotation gives it.
        source: where the skeleton was read from (for messages).

    """

    points: Mapping[int, SkeletonPoint]
    branches: tuple[Branch, ...]
    image_size_wh: tuple[int, int]
    image_file_name: str | None = None
    source: str = "skeleton"
    _children: dict[int, tuple[int, ...]] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        children: dict[int, list[int]] = {i: [] for i in self.points}
        for point in self.points.values():
            if point.parent_id is not None:
                children[point.parent_id].append(point.id)
        object.__setattr__(self, "_children", {k: tuple(sorted(v)) for k, v in children.items()})

    def children(self, point_id: int) -> tuple[int, ...]:
        """Ids of a point's children, ascending."""
        return self._children[point_id]

    def polyline(self, branch: Branch) -> list[XY]:
        """The branch's vertices as (x, y) [px]."""
        return [self.points[i].xy for i in branch.polyline_ids]

    def label_counts(self) -> dict[str, int]:
        """Number of branches per label."""
        counts: dict[str, int] = {}
        for branch in self.branches:
            counts[branch.label] = counts.get(branch.label, 0) + 1
        return counts

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary of the branches."""
        return {
            "image_size_wh": list(self.image_size_wh),
            "image_file_name": self.image_file_name,
            "branches": [
                {
                    "id": b.id,
                    "label": b.label,
                    "point_ids": list(b.point_ids),
                    "attach_point_id": b.attach_point_id,
                    "parent_branch_id": b.parent_branch_id,
                }
                for b in self.branches
            ],
        }


def split_branches(points: Mapping[int, SkeletonPoint], root_id: int) -> tuple[Branch, ...]:
    """Group a tree of points (parents already checked) into labelled branches.

    At a point with several children of its own label, the branch continues into the child with
    the longest run of that label below it (ties: the smaller id); the others start new
    branches of the same label. A child with another label always starts a new branch.
    """
    children: dict[int, list[int]] = {i: [] for i in points}
    for point in points.values():
        if point.parent_id is not None:
            children[point.parent_id].append(point.id)
    run = _same_label_runs(points, children, root_id)
    branches: list[Branch] = []
    starts = [root_id]  # first points of the branches still to follow
    branch_of: dict[int, int] = {}
    while starts:
        first = starts.pop(0)
        label = points[first].label
        own = [first]
        while True:
            same = sorted(
                (c for c in children[own[-1]] if points[c].label == label),
                key=lambda c: (-run[c], c),
            )
            for other in children[own[-1]]:
                if other not in same[:1]:
                    starts.append(other)
            if not same:
                break
            own.append(same[0])
        branch_id = len(branches)
        attach = points[first].parent_id
        branches.append(
            Branch(
                branch_id,
                label,
                tuple(own),
                attach,
                None if attach is None else branch_of[attach],
            )
        )
        branch_of.update({i: branch_id for i in own})
        starts.sort()
    return tuple(branches)


def _same_label_runs(
    points: Mapping[int, SkeletonPoint], children: dict[int, list[int]], root_id: int
) -> dict[int, int]:
    """For each point, the number of points in the longest same-label chain starting at it."""
    order: list[int] = []
    stack = [root_id]
    while stack:
        point_id = stack.pop()
        order.append(point_id)
        stack.extend(children[point_id])
    run: dict[int, int] = {}
    for point_id in reversed(order):
        label = points[point_id].label
        below = [run[c] for c in children[point_id] if points[c].label == label]
        run[point_id] = 1 + max(below, default=0)
    return run

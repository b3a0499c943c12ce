"""Input checks run before the plant graph is built: thresholds, clipping, empty masks, boxes.

Both graph implementations (the fast one and the literal reference) start from the same
`PreparedInstances`, so the checks never make them disagree.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace

from prunebot.perception.categories import Category
from prunebot.perception.issues import Issue, IssueCode
from prunebot.perception.segmentation import Instance, Segmentation
from prunebot.perception.settings import PerceptionSettings

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class PreparedInstances:
    """The instances a graph is built from, by class and ascending id, masks inside the image.

    Attributes:
        image_size_wh: (width, height) [px].
        cordons, canes, nodes: kept instances of each class.
        issues: problems found, including every dropped instance.

    """

    image_size_wh: tuple[int, int]
    cordons: tuple[Instance, ...]
    canes: tuple[Instance, ...]
    nodes: tuple[Instance, ...]
    issues: tuple[Issue, ...]

    @property
    def all(self) -> tuple[Instance, ...]:
        """Every kept instance, cordons first, then canes, then nodes."""
        return self.cordons + self.canes + self.nodes


def prepare_instances(
    segmentation: Segmentation, settings: PerceptionSettings
) -> PreparedInstances:
    """Apply score thresholds, clip masks to the image and report what does not fit."""
    width, height = segmentation.image_size_wh
    issues: list[Issue] = []
    kept: dict[Category, list[Instance]] = {c: [] for c in Category}
    if not segmentation.instances:
        issues.append(Issue(IssueCode.NO_INSTANCES, None, "the segmentation has no instances"))
    for inst in sorted(segmentation.instances, key=lambda i: i.id):
        checked = _check_instance(inst, width, height, settings, issues)
        if checked is not None:
            kept[checked.category].append(checked)
    if not kept[Category.CORDON]:
        issues.append(
            Issue(IssueCode.NO_CORDON, None, "no cordon instance: no cane can connect to the plant")
        )
    for issue in issues:
        logger.debug("%s: %s", issue.code.value, issue.message)
    return PreparedInstances(
        image_size_wh=(width, height),
        cordons=tuple(kept[Category.CORDON]),
        canes=tuple(kept[Category.CANE]),
        nodes=tuple(kept[Category.NODE]),
        issues=tuple(issues),
    )


def _check_instance(
    inst: Instance, width: int, height: int, settings: PerceptionSettings, issues: list[Issue]
) -> Instance | None:
    name = f"{inst.category.value} {inst.id}"
    threshold = settings.score_thresholds.for_category(inst.category)
    if inst.score < threshold:
        message = f"{name}: score {inst.score:.3f} below the {inst.category.value} threshold"
        issues.append(Issue(IssueCode.BELOW_SCORE_THRESHOLD, inst.id, message, dropped=True))
        return None
    area = inst.mask.area_px
    if area == 0:
        issues.append(Issue(IssueCode.EMPTY_MASK, inst.id, f"{name}: mask has no pixels", True))
        return None
    mask = inst.mask.clipped(width, height)
    if mask.area_px == 0:
        message = f"{name}: mask lies entirely outside the {width}x{height} image"
        issues.append(Issue(IssueCode.MASK_OUTSIDE_IMAGE, inst.id, message, dropped=True))
        return None
    if mask.area_px < area:
        message = f"{name}: {area - mask.area_px} of {area} mask pixels lie outside the image"
        issues.append(Issue(IssueCode.MASK_CLIPPED, inst.id, message))
    iou = _box_iou(inst.bbox_pixels(width, height), (mask.x0, mask.y0, mask.x1, mask.y1))
    if iou < settings.checks.bbox_mask_min_iou:
        message = f"{name}: box {inst.bbox_xywh} disagrees with its mask (IoU {iou:.2f})"
        issues.append(Issue(IssueCode.BBOX_MASK_MISMATCH, inst.id, message))
    return replace(inst, mask=mask)


def _box_iou(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> float:
    """Intersection over union of two pixel boxes (x0, y0, x1, y1), x1, y1 exclusive."""
    ix = max(0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0

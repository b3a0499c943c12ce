"""Canes that touch the plant but not at their bottom, attached where depth shows the contact.

Algorithm 1 accepts a connection only when the overlap lies in the bottom slot of the cane's
mask, since canes grow upwards. A cane growing downwards (its base on the cordon near the top
of its mask) is therefore left unconnected (`contact_not_at_bottom`) and gets no cut. With the
capture's depth image the real contact can be told from a cane merely passing in front of the
cordon: where a cane grows from it, the two surfaces meet in depth.

For each cane left unconnected with `contact_not_at_bottom`, with `depth_m` the depth [m]:
- its mask is dilated as in Algorithm 1 (`connections.dilation_px`, up to `max_iter` tries)
  until it overlaps a cordon (spur canes grow from the cordon; a cane lying over another cane
  is left as it is);
- each parent it then overlaps gives a contact (the overlap's pixel nearest the cane), which
  counts only at an end of the cane (its pixels within `end_px` lie on one side of it), where a
  cane's base can be;
- the cane's depth near the contact (median over its pixels within `window_px`) and the
  parent's there differ by at most `tolerance_m` for the contact to count;
- the cane is attached at the counting contact whose depths agree best (ties: lower cordon id),
  and the attachment is reported as an issue.

Canes attached this way grow from the cordon like any other, but are not used as parents of
other canes (Algorithm 1's rounds are over).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from prunebot.perception.issues import Issue, IssueCode
from prunebot.perception.mask_geometry import median_depth_near, nearest_mask_pixel
from prunebot.perception.segmentation import Instance
from prunebot.perception.settings import ConnectionSettings, DepthAttachmentSettings

_OTHER_SIDE_SHARE = 0.1
"""At a cane's end, at most this share of its nearby pixels lies on the far side."""


@dataclass(frozen=True)
class DepthContact:
    """Where a cane touches a parent: the parent, the overlap's centroid, the depth step."""

    parent_id: int
    attach_xy: tuple[float, float]
    iteration: int
    depth_step_m: float

    def issue(self, cane_id: int) -> Issue:
        """The attachment as a reported issue."""
        x, y = self.attach_xy
        return Issue(
            IssueCode.CANE_ATTACHED_BY_DEPTH,
            cane_id,
            f"cane {cane_id}: attached to {self.parent_id} at ({x:.0f}, {y:.0f}) px, not at its "
            f"bottom (a cane growing downwards?): depth shows the contact "
            f"({1000 * self.depth_step_m:.0f} mm step)",
        )


def depth_contact(
    cane: Instance,
    parents: list[Instance],
    depth_m: NDArray[np.floating],
    connections: ConnectionSettings,
    settings: DepthAttachmentSettings,
) -> DepthContact | None:
    """The contact of `cane` with one of `parents` that depth confirms, or None."""
    height, width = depth_m.shape
    full = cane.mask.to_full(width, height).astype(np.uint8)
    distance_px = np.asarray(cv2.distanceTransform(1 - full, cv2.DIST_L2, 3), dtype=np.float32)
    grown = full
    kernel = np.ones((connections.dilation_px, connections.dilation_px), dtype=np.uint8)
    for iteration in range(connections.max_iter):
        if iteration:
            grown = np.asarray(cv2.dilate(grown, kernel), dtype=np.uint8)
        contacts = [
            _contact(cane, parent, grown, distance_px, iteration, depth_m, settings)
            for parent in parents
        ]
        touching = [c for c in contacts if c is not None and _at_an_end(cane, c, settings)]
        if touching:
            agreeing = [c for c in touching if c.depth_step_m <= settings.tolerance_m]
            if not agreeing:
                return None
            return min(agreeing, key=lambda c: (c.depth_step_m, c.parent_id))
    return None


def _contact(
    cane: Instance,
    parent: Instance,
    grown: NDArray[np.uint8],
    distance_px: NDArray[np.float32],
    iteration: int,
    depth_m: NDArray[np.floating],
    settings: DepthAttachmentSettings,
) -> DepthContact | None:
    """Where the grown cane overlaps `parent` nearest the cane, and the depth step there.

    None without overlap; the step is infinite where either side has no valid depth.
    """
    m = parent.mask
    window = grown[m.y0 : m.y1, m.x0 : m.x1] & m.array
    if not window.any():
        return None
    ys, xs = np.nonzero(window)
    nearest = int(np.argmin(distance_px[ys + m.y0, xs + m.x0]))
    xy = (float(xs[nearest] + m.x0), float(ys[nearest] + m.y0))
    cane_depth = median_depth_near(
        depth_m, cane.mask, nearest_mask_pixel(cane.mask, xy), settings.window_px
    )
    parent_depth = median_depth_near(depth_m, parent.mask, xy, settings.window_px)
    if cane_depth is None or parent_depth is None:
        step = float("inf")
    else:
        step = abs(cane_depth - parent_depth)
    return DepthContact(parent.id, xy, iteration, step)


def _at_an_end(cane: Instance, contact: DepthContact, settings: DepthAttachmentSettings) -> bool:
    """Whether the contact lies at one of the cane's ends (a cane grows from its base).

    Around the cane's pixel nearest the contact, its pixels within `end_px` are projected on
    their principal axis: at an end they lie on one side only (at most `_OTHER_SIDE_SHARE`
    of them further than a quarter of `end_px` on the other side); mid-cane, on both.
    """
    ys, xs = np.nonzero(cane.mask.array)
    points = np.column_stack([xs + cane.mask.x0, ys + cane.mask.y0]).astype(float)
    centre = np.asarray(nearest_mask_pixel(cane.mask, contact.attach_xy))
    near = points[np.sum((points - centre) ** 2, axis=1) <= settings.end_px**2] - centre
    if len(near) < 3:
        return True
    _, _, vt = np.linalg.svd(near - near.mean(axis=0), full_matrices=False)
    along = near @ vt[0]
    reach = settings.end_px / 4.0
    before, after = np.count_nonzero(along < -reach), np.count_nonzero(along > reach)
    return bool(min(before, after) <= _OTHER_SIDE_SHARE * len(near))

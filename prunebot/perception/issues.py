"""Problems found in the input or while building the graph, reported instead of raised."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Any


class IssueCode(StrEnum):
    """What went wrong; `docs/perception.md` lists each code."""

    NO_INSTANCES = "no_instances"
    NO_CORDON = "no_cordon"
    BELOW_SCORE_THRESHOLD = "below_score_threshold"
    EMPTY_MASK = "empty_mask"
    MASK_OUTSIDE_IMAGE = "mask_outside_image"
    MASK_CLIPPED = "mask_clipped"
    BBOX_MASK_MISMATCH = "bbox_mask_mismatch"
    CANE_UNCONNECTED = "cane_unconnected"
    NODE_UNCONNECTED = "node_unconnected"
    CANE_JOINED = "cane_joined"
    CANE_ATTACHED_BY_DEPTH = "cane_attached_by_depth"
    NODE_FROM_VIEW = "node_from_view"


@dataclass(frozen=True)
class Issue:
    """One reported problem.

    Attributes:
        code: the kind of problem.
        instance_id: the instance it concerns (None for the whole image).
        message: a sentence for a person.
        dropped: whether the instance was left out of the graph because of it.

    """

    code: IssueCode
    instance_id: int | None
    message: str
    dropped: bool = False

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "code": self.code.value,
            "instance_id": self.instance_id,
            "message": self.message,
            "dropped": self.dropped,
        }

"""Perception settings (config/perception.yaml), validated into typed objects."""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import Field

from prunebot.perception.categories import Category
from prunebot.settings import Settings


def _default_category_names() -> dict[str, Category]:
    return {
        "main cordon": Category.CORDON,
        "cordon": Category.CORDON,
        "cane": Category.CANE,
        "node": Category.NODE,
    }


def _default_result_ids() -> dict[int, Category]:
    return {1: Category.CORDON, 2: Category.CANE, 3: Category.NODE}


class CocoSettings(Settings):
    """How COCO categories map onto the perception classes.

    Attributes:
        category_names: COCO category name -> class. Names match case-insensitively, with `_`
            and `-` read as spaces.
        result_category_ids: category id -> class, used for a results file (a bare list of
            detections), which carries no category names.
        unknown_categories: `error` raises on a category that maps to no class; `ignore` drops
            its annotations (and says so in the log).

    """

    category_names: dict[str, Category] = Field(default_factory=_default_category_names)
    result_category_ids: dict[int, Category] = Field(default_factory=_default_result_ids)
    unknown_categories: Literal["error", "ignore"] = "error"


class ScoreThresholds(Settings):
    """Minimum detector score kept, per class (instances below are dropped and reported)."""

    cordon: float = Field(0.5, ge=0.0, le=1.0)
    cane: float = Field(0.5, ge=0.0, le=1.0)
    node: float = Field(0.5, ge=0.0, le=1.0)

    def for_category(self, category: Category) -> float:
        """Return the threshold of one class."""
        value: float = getattr(self, category.value)
        return value


class ConnectionSettings(Settings):
    """Parameters of Algorithm 1 (connections between two groups of masks).

    Attributes:
        dilation_px: side of the square dilation kernel [px].
        max_iter: tries per mask (the first without dilation, each later one dilates once more).
        n: the mask's vertical extent is split into `n` slots; a connection is accepted only when
            the overlap's centroid lies in the bottom one.

    """

    renamed_keys: ClassVar[dict[str, str]] = {
        "dilation": "dilation_px",
    }

    dilation_px: int = Field(5, ge=1, le=101)
    max_iter: int = Field(10, ge=1, le=1000)
    n: int = Field(3, ge=1, le=1000)


class NodeDepthSettings(Settings):
    """Which canes may carry a node, by depth (`perception.node_depth`).

    Used when perception is given the capture's depth image: a node goes only to a cane in its
    box whose median depth there lies within `tolerance_m` of the node's median depth, and among
    those to the one whose axis passes nearest the node's centre (`by: axis`) or with the most
    pixels in the box (`by: overlap`, the paper's count).

    Attributes:
        enabled: check node parents against depth when a depth image is given.
        tolerance_m: largest depth difference between a node and its cane [m]. On simulated
            vines with exact depth, 99 % of nodes lie within 4.4 mm of their own cane, while
            more than half of the other canes in their boxes lie further than 8 mm.
        by: how the node's cane is chosen among those at its depth: `axis` or `overlap`.
        axis_window_radii: a cane's axis near a node is fitted to its pixels within this many
            node radii of the node's centre.

    """

    enabled: bool = True
    tolerance_m: float = Field(0.006, ge=0.0, le=0.5)
    by: Literal["axis", "overlap"] = "axis"
    axis_window_radii: float = Field(3.0, gt=0.0, le=20.0)


class DepthAttachmentSettings(Settings):
    """Canes that touch the plant but not at their bottom, attached by depth.

    The rule is `depth_attachment`'s: with a depth image, a cane Algorithm 1 leaves unconnected
    (`contact_not_at_bottom`) is attached where one of its ends touches a cordon and the two
    surfaces there lie within `tolerance_m` in depth.

    Attributes:
        enabled: attach such canes when a depth image is given.
        tolerance_m: largest depth step between the cane and its parent at the contact [m].
        window_px: pixels this close to the contact give each side's depth [px].
        end_px: radius around the contact that must hold the cane on one side only [px].

    """

    enabled: bool = True
    tolerance_m: float = Field(0.03, ge=0.0, le=1.0)
    window_px: float = Field(15.0, ge=1.0, le=1000.0)
    end_px: float = Field(30.0, ge=1.0, le=10000.0)


class CaneJoiningSettings(Settings):
    """Canes whose mask an occluder splits, joined again (`perception.cane_joining`).

    The rule is `cane_joining`'s: a piece that is unconnected or grows from another cane
    continues a connected cane when its base lies near that cane's tip, in line with it, and
    what lies between them is hidden: by another instance, or (with depth) wood at their depth.

    Attributes:
        enabled: join split canes before the pruning policy counts their nodes.
        max_gap_px: largest gap between the tip of the lower piece and the upper piece [px].
        max_bend_deg: largest angle between the two pieces' directions at the gap [deg].
        min_hidden_fraction: share of the gap's pixels that must be hidden: covered by another
            instance or, with depth, at the pieces' depth.
        max_depth_step_m: largest depth difference between the two ends, with depth [m].
        hidden_depth_m: a gap pixel this near the pieces' depth is wood on the cane [m].
        max_rounds: rounds of joining (a cane split into k pieces needs k - 1).

    """

    enabled: bool = True
    max_gap_px: float = Field(40.0, ge=0.0, le=10000.0)
    max_bend_deg: float = Field(30.0, ge=0.0, le=90.0)
    min_hidden_fraction: float = Field(0.6, ge=0.0, le=1.0)
    max_depth_step_m: float = Field(0.03, ge=0.0, le=10.0)
    hidden_depth_m: float = Field(0.01, ge=0.0, le=1.0)
    max_rounds: int = Field(4, ge=1, le=100)


class CheckSettings(Settings):
    """Input checks that report problems without stopping.

    Attributes:
        bbox_mask_min_iou: a box whose IoU with its mask's tight box is below this is reported.

    """

    bbox_mask_min_iou: float = Field(0.5, ge=0.0, le=1.0)


class GuyotSettings(Settings):
    """Guyot (cane) pruning: renew the head with one cane and one spur.

    The rules are `pruning_policy.GuyotPruningPolicy`'s (docs/datasets.md, "Guyot pruning").

    Attributes:
        cane_nodes: nodes (buds) kept on the shoot chosen as next year's cane.
        spur_nodes: nodes kept on the shoot chosen as the renewal spur.
        shoot_depth: tree depth of this year's shoots (cordon 0; 2 when they grow on last
            year's spur and cane, as in a Guyot head; 1 when they grow on the cordon itself).
        thickness_tolerance: shoots whose thickness is within this fraction of the thickest
            count as equally thick when the cane is chosen.
        without_nodes: a kept shoot with fewer detected nodes than it keeps: `nominal_internode`
            places its cut (cane_nodes + 1/2) internodes along it; `base_cuts_only` leaves
            it uncut.
        nominal_internode_px: internode length assumed by `nominal_internode` [px].
        base_cut_offset_px: a shoot removed at its base is cut this far along it [px].

    """

    cane_nodes: int = Field(8, ge=1, le=100)
    spur_nodes: int = Field(2, ge=1, le=100)
    shoot_depth: int = Field(2, ge=1, le=10)
    thickness_tolerance: float = Field(0.15, ge=0.0, le=1.0)
    without_nodes: Literal["nominal_internode", "base_cuts_only"] = "nominal_internode"
    nominal_internode_px: float = Field(140.0, gt=0.0)
    base_cut_offset_px: float = Field(10.0, ge=0.0)

    def scaled(self, scale: float) -> GuyotSettings:
        """The same settings for an image resized by `scale` (pixel lengths multiplied)."""
        return self.model_copy(
            update={
                "nominal_internode_px": self.nominal_internode_px * scale,
                "base_cut_offset_px": self.base_cut_offset_px * scale,
            }
        )


class PruningSettings(Settings):
    """Which pruning policy selects the cuts among the potential pruning points.

    Attributes:
        policy: name of the policy (`spur`: spur pruning; `guyot`: cane pruning of a Guyot
            head).
        nodes_to_keep: nodes (buds) kept on each cane; the cut goes just above the last kept one
            (spur pruning).
        guyot: the Guyot policy's settings.

    """

    policy: Literal["spur", "guyot"] = "spur"
    nodes_to_keep: int = Field(2, ge=1, le=100)
    guyot: GuyotSettings = Field(default_factory=GuyotSettings)


class PerceptionSettings(Settings):
    """Everything perception reads from config/perception.yaml."""

    settings_file = "perception.yaml"

    version: Literal[1] = 1
    coco: CocoSettings = Field(default_factory=CocoSettings)
    score_thresholds: ScoreThresholds = Field(default_factory=ScoreThresholds)
    connections: ConnectionSettings = Field(default_factory=ConnectionSettings)
    node_depth: NodeDepthSettings = Field(default_factory=NodeDepthSettings)
    depth_attachment: DepthAttachmentSettings = Field(default_factory=DepthAttachmentSettings)
    cane_joining: CaneJoiningSettings = Field(default_factory=CaneJoiningSettings)
    checks: CheckSettings = Field(default_factory=CheckSettings)
    pruning: PruningSettings = Field(default_factory=PruningSettings)

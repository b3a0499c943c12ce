"""Where along each cane of a validation scene a cut may go: `CaneCutRule`s by cane id.

- A simulated scene (`source = "ground_truth"`): the true cut regions of the true vine
  (`prunebot.sim.cut_regions`, with the settings' bud and upper clearances) and the plant tree:
  correct inside a true region, redundant on wood a correct cut on the lineage removes anyway,
  wrong elsewhere (a cane with no true cut whose lineage keeps it may not be cut at all).
- A perceived scene (`validate --perceived`): there are no true nodes, so the judgement is
  relative to perception. A cane with a target may be cut inside the target's region (projected
  onto the perceived cane), or, for a target of a point, within `point_target_half_length_m` of
  the point along the cane; cutting it beyond that (away from the cane's first point) is
  redundant; a perceived cane without a target may not be cut. No node is known, so a cut
  outside the region says where, not which bud it hits.
"""

from __future__ import annotations

import numpy as np

from prunebot.geometry import arc_length_at
from prunebot.sim.cut_regions import CaneCutRule, ValidStretch, cane_cut_rules, true_cut_regions
from prunebot.sim.vine_model import arc_lengths
from prunebot.validation.scene_input import ReferenceCut, ValidationScene
from prunebot.validation.settings import CutCheckSettings


def scene_cut_rules(scene: ValidationScene, settings: CutCheckSettings) -> dict[str, CaneCutRule]:
    """The rule of every cane of `scene`, by cane id (see the module docstring)."""
    if scene.source == "perceived":
        return perceived_cut_rules(scene, settings)
    regions = true_cut_regions(
        scene.vine,
        scene.true_cuts,
        scene.T_base_row,
        bud_clearance_m=settings.bud_clearance_m,
        upper_clearance_m=settings.upper_clearance_m,
    )
    return {str(k): rule for k, rule in cane_cut_rules(scene.vine, regions).items()}


def perceived_cut_rules(
    scene: ValidationScene, settings: CutCheckSettings
) -> dict[str, CaneCutRule]:
    """Rules from the reference cuts (perception's targets) on the perceived canes."""
    R, t = scene.T_base_row[:3, :3], scene.T_base_row[:3, 3]
    rules = {}
    for cane in scene.vine.canes:
        points_base = cane.tube.points @ R.T + t
        stretches = [
            _stretch(reference, points_base, settings)
            for reference in scene.reference_cuts
            if reference.cane_id == str(cane.id)
        ]
        ordered = [s for s in stretches if s is not None]
        beyond = min((s.hi_m for s in ordered), default=None)
        rules[str(cane.id)] = CaneCutRule(
            cane_id=cane.id,
            valid=tuple(sorted(ordered, key=lambda s: s.lo_m)),
            removed_beyond_m=beyond,
            removed_by="its target's cut" if beyond is not None else "",
        )
    return rules


def _stretch(
    reference: ReferenceCut, points_base: np.ndarray, settings: CutCheckSettings
) -> ValidStretch | None:
    """A target's valid stretch along its perceived cane.

    None when the region runs against the cane's direction (towards its first point): such a
    target's cane may then not be cut.
    """
    if reference.region is not None and reference.region.interval_length_m > 0.0:
        lo_point = reference.region.point_at(reference.region.interval_m[0])
        hi_point = reference.region.point_at(reference.region.interval_m[1])
        lo, hi = _project(points_base, lo_point), _project(points_base, hi_point)
        return ValidStretch(lo, hi) if lo <= hi else None
    s = _project(points_base, reference.p_base)
    half = settings.point_target_half_length_m
    length = float(arc_lengths(points_base)[-1])
    return ValidStretch(max(0.0, s - half), min(length, s + half))


def _project(points_base: np.ndarray, p_base: np.ndarray) -> float:
    """Arc length [m] along the polyline of the point nearest `p_base`."""
    return arc_length_at(points_base, arc_lengths(points_base), p_base)[0]

"""From an RGB-D capture to cut targets: perception, then localisation, timed per stage.

An `Observation` is what a capture holds (the colour image's path, the depth image [m], the
camera and the instance segmentation); `observe_cuts` runs `perceive` and `localise` on it.
Further views of the same vine (scan views) are perceived too: the nodes they see that the
capture missed join the capture's plant graph before the policy chooses the cuts
(`prunebot.localisation.node_fusion`), and, when asked, their own cuts on canes the capture did
not see at all are localised with their own depth and camera (`prunebot.localisation.view_cuts`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2

from prunebot.camera import CameraModel, check_image_file
from prunebot.errors import AssetNotFoundError, InvalidInputError
from prunebot.localisation.depth_image import DepthImage, check_depth_fits, load_depth
from prunebot.localisation.localise import Localisation, LocalisationSettings, localise
from prunebot.localisation.node_fusion import (
    FusedNode,
    NodeFusionSettings,
    ViewGraph,
    fuse_view_nodes,
)
from prunebot.localisation.perceived_vine import (
    PerceivedVine,
    PerceivedVineSettings,
    perceive_vine,
)
from prunebot.localisation.view_cuts import ViewCuts, ViewCutSettings, view_cuts
from prunebot.native_output import quiet_native_stderr
from prunebot.perception.coco import load_coco
from prunebot.perception.perceive import PerceptionResult, perceive, reselect
from prunebot.perception.segmentation import Segmentation
from prunebot.perception.settings import PerceptionSettings
from prunebot.progress import ProgressCallback, no_progress


@dataclass(frozen=True, eq=False)
class Observation:
    """One RGB-D capture with its segmentation.

    Attributes:
        rgb: the colour image file (checked for size; perception reads only the masks).
        depth_m: depth [m], shape (height, width), NaN = hole.
        camera: intrinsics and T_base_camera.
        segmentation: the instances (cordon, cane, node masks).

    """

    rgb: Path
    depth_m: DepthImage
    camera: CameraModel
    segmentation: Segmentation

    @classmethod
    def load(
        cls,
        *,
        rgb: Path,
        depth: Path,
        camera: Path,
        segmentation: Path,
        perception: PerceptionSettings | None = None,
    ) -> Observation:
        """Read the files; InvalidInputError when their sizes disagree."""
        model = CameraModel.load_yaml(camera)
        if not rgb.is_file():
            raise AssetNotFoundError(f"colour image {rgb} does not exist")
        check_image_file(rgb, what="colour image")
        with quiet_native_stderr():
            image = cv2.imread(str(rgb), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise InvalidInputError(f"{rgb}: cannot read the colour image")
        if image.shape[:2] != (model.height, model.width):
            raise InvalidInputError(
                f"{rgb} is {image.shape[1]}x{image.shape[0]} px but the camera is "
                f"{model.width}x{model.height} px"
            )
        depth_m = load_depth(depth)
        check_depth_fits(depth_m, model, source=str(depth))
        coco = (perception or PerceptionSettings()).coco
        seg = load_coco(segmentation, coco, image_size_wh=(model.width, model.height))
        if seg.image_size_wh != (model.width, model.height):
            raise InvalidInputError(
                f"{segmentation} is for a {seg.image_size_wh[0]}x{seg.image_size_wh[1]} px image "
                f"but the camera is {model.width}x{model.height} px"
            )
        return cls(rgb, depth_m, model, seg)


@dataclass(frozen=True)
class ObservedCuts:
    """Perception and localisation of one observation, with their times [s].

    Attributes:
        perception: the capture's perception (its graph with the nodes further views added).
        localisation: the targets and the points that gave none.
        stage_times: seconds per stage (perception, views, node fusion, localisation).
        views: the further views, perceived (in the order given).
        fused_nodes: the nodes the capture missed that further views saw.
        view_cuts: the further views' cuts on canes the capture did not see, kept and
            uncertain.
        capture_vine: the capture's canes traced (`perceive_vine`, on the fused graph) when the
            view cuts needed them, so the obstacles reuse them; None otherwise.

    """

    perception: PerceptionResult
    localisation: Localisation
    stage_times: dict[str, float]
    views: tuple[ViewGraph, ...] = ()
    fused_nodes: tuple[FusedNode, ...] = ()
    view_cuts: ViewCuts = field(default_factory=ViewCuts)
    capture_vine: PerceivedVine | None = None


def observe_cuts(
    observation: Observation,
    *,
    perception: PerceptionSettings | None = None,
    localisation: LocalisationSettings | None = None,
    progress: ProgressCallback = no_progress,
    views: Sequence[tuple[str, Observation]] = (),
    node_fusion: NodeFusionSettings | None = None,
    centre_lines: PerceivedVineSettings | None = None,
    cuts_from_views: ViewCutSettings | None = None,
    elsewhere: frozenset[str] = frozenset(),
) -> ObservedCuts:
    """Perceive the pruning points of `observation` and localise them in the base frame.

    Each of `views` (name, observation) is perceived as well; with `node_fusion` enabled (the
    default) the nodes they see that the capture missed join the capture's graph first, its
    canes traced with `centre_lines`. With `cuts_from_views` enabled (off by default) their cuts
    on canes the capture did not see are localised too (`view_cuts`), except those of the views
    named in `elsewhere` (taken from other base poses).
    """
    started = time.perf_counter()
    perceived = perceive(observation.segmentation, perception, depth_m=observation.depth_m)
    progress("perception", 1, 1)
    times = {"perception": time.perf_counter() - started}
    seen = perceive_views(views, perception)
    if views:
        times["views"] = time.perf_counter() - started - times["perception"]
    fused: tuple[FusedNode, ...] = ()
    node_fusion = node_fusion or NodeFusionSettings()
    if seen and node_fusion.enabled:
        begun = time.perf_counter()
        capture = (perceived.graph, observation.depth_m, observation.camera)
        fusion = fuse_view_nodes(*capture, seen, node_fusion, centre_lines)
        if fusion.added:
            perceived = reselect(perceived, fusion.graph)
        fused = fusion.added
        times["node fusion"] = time.perf_counter() - begun
    middle = time.perf_counter()
    localised = localise(
        perceived.selection.points,
        perceived.graph,
        observation.depth_m,
        observation.camera,
        localisation,
    )
    progress("localisation", 1, 1)
    times["localisation"] = time.perf_counter() - middle
    from_views, traced = ViewCuts(), None
    cuts_from_views = cuts_from_views or ViewCutSettings()
    if seen and cuts_from_views.enabled:
        begun = time.perf_counter()
        traced = perceive_vine(
            perceived.graph, observation.depth_m, observation.camera, centre_lines
        )
        seen = tuple(replace(view, vine=view.traced(centre_lines)) for view in seen)
        lines = [(line.points_base, line.radius_m) for line in traced.lines]
        from_views = view_cuts(lines, seen, localisation, cuts_from_views, elsewhere=elsewhere)
        times["view cuts"] = time.perf_counter() - begun
    return ObservedCuts(perceived, localised, times, seen, fused, from_views, traced)


def perceive_views(
    views: Sequence[tuple[str, Observation]], perception: PerceptionSettings | None = None
) -> tuple[ViewGraph, ...]:
    """Each further view's plant graph and pruning points (perceived with its own depth)."""
    seen = []
    for name, view in views:
        perceived = perceive(view.segmentation, perception, depth_m=view.depth_m)
        points = tuple(perceived.selection.points)
        seen.append(ViewGraph(name, perceived.graph, view.depth_m, view.camera, points))
    return tuple(seen)

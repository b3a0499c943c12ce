"""The error hierarchy: every misuse or bad input raises a subclass of `PrunebotError`.

Messages say what was wrong and what exists or was expected, so a user can fix the input without
reading a traceback. A cut that cannot be reached is not an error: it is a result with a reason.
"""

from __future__ import annotations

from collections.abc import Iterable


class PrunebotError(Exception):
    """Root of every error prunebot raises on purpose."""


class ConfigError(PrunebotError):
    """A settings or description file (YAML, JSON) is malformed, has unknown keys or bad values."""


class AssetNotFoundError(PrunebotError):
    """A file the input names (URDF, mesh, robot description) does not exist."""


class DependencyError(PrunebotError):
    """A package prunebot needs is missing or unusable."""


class MissingDependencyError(DependencyError):
    """An optional package is not installed; the message names the extra that installs it."""


class ClusterConnectionError(PrunebotError):
    """A compute cluster (a Ray address) that cannot be reached or joined; names the address."""


class NotFoundError(PrunebotError):
    """A name (frame, joint, robot, solver) that does not exist among those available."""

    def __init__(self, kind: str, name: str, available: Iterable[str], *, where: str = "") -> None:
        self.kind = kind
        self.name = name
        self.available = sorted(available)
        location = f" in {where}" if where else ""
        super().__init__(
            f"{kind} {name!r} does not exist{location}; available: {format_names(self.available)}"
        )


class FrameNotFoundError(NotFoundError):
    """A frame name that is not in the kinematic model."""

    def __init__(self, name: str, available: Iterable[str], *, where: str = "") -> None:
        super().__init__("frame", name, available, where=where)


class JointNotFoundError(NotFoundError):
    """A joint name that is not in the kinematic model."""

    def __init__(self, name: str, available: Iterable[str], *, where: str = "") -> None:
        super().__init__("joint", name, available, where=where)


class InvalidInputError(PrunebotError):
    """An argument with the wrong shape, type or value (a programming error by the caller)."""


def format_names(names: Iterable[str], *, limit: int = 40) -> str:
    """Join names for a message, eliding the tail of long lists."""
    listed = list(names)
    if not listed:
        return "(none)"
    shown = ", ".join(listed[:limit])
    return shown if len(listed) <= limit else f"{shown}, ... ({len(listed) - limit} more)"


class PerceptionError(PrunebotError):
    """Perception input (a segmentation, a COCO file, an image) that cannot be used as given."""


class CocoFormatError(PerceptionError, ConfigError):
    """A COCO annotation or results file is malformed; the message names the entry and field."""


class UnknownCategoryError(NotFoundError, PerceptionError):
    """A category name (or id) that maps to none of the perception classes."""

    def __init__(self, name: str, available: Iterable[str], *, where: str = "") -> None:
        super().__init__("category", name, available, where=where)


class SegmentationError(PerceptionError, InvalidInputError):
    """An instance with a malformed field (bbox, score, mask, duplicate id); names the instance."""


class OutputPathError(PerceptionError, InvalidInputError):
    """An output path that would overwrite an input file or another output."""


class TargetFileError(ConfigError):
    """A cut targets file (targets.json) is malformed; the message names the entry and field."""


class ObstacleFileError(ConfigError):
    """A vine or trellis obstacle file (mesh, JSON, YAML) cannot be read as obstacles."""


class PlanningError(PrunebotError):
    """A cut plan could not be made that passes the safety gate (nothing unsafe is returned)."""


class ExportError(InvalidInputError):
    """A plan export that cannot be written as asked (wrong robot family, unknown format, path)."""


class DatasetError(PrunebotError):
    """An external dataset file (annotation, folder) that cannot be used as given."""


class AnnotationFormatError(DatasetError, ConfigError):
    """A dataset annotation file is malformed; the message names the file, feature and field."""


class ParentLinkError(AnnotationFormatError):
    """An annotated tree whose parent links are broken (missing parent, several roots, cycle)."""


class CyclicParentLinkError(ParentLinkError):
    """An annotated tree whose parent links form a cycle; the message lists the features in it."""


class CoordinateOutOfImageError(AnnotationFormatError):
    """An annotated point that lies outside the image; the message gives the point and the size."""


class SegmenterError(PrunebotError):
    """The segmentation network cannot be built, trained or run as asked."""


class TrainingDataError(SegmenterError, DatasetError):
    """A training or evaluation dataset (folder layout, COCO file, image) that cannot be used."""


class WeightsFileError(SegmenterError, ConfigError):
    """A weights or checkpoint file that is unreadable or does not fit the model asked for."""


class TrainingDivergedError(SegmenterError):
    """The training loss became NaN or infinite; the message gives the iteration and the losses."""


class DeviceError(SegmenterError, DependencyError):
    """A torch device (--device) that does not exist on this machine."""


class OutputExistsError(OutputPathError):
    """An output file that exists already; pass --force to replace it."""


class InputOverwriteError(OutputPathError, ExportError):
    """An output file or folder that is one of the inputs (or holds one): it would overwrite it."""


class OutputValueError(InvalidInputError):
    """A value an output file cannot hold (NaN or infinity in JSON); names the file and field."""


class DepthImageError(InvalidInputError):
    """A depth image that cannot be read or does not fit the camera (size, type, unit)."""


class ValidationInputError(ConfigError):
    """A plan or scene folder that cannot be validated as given; the message names the file."""


class PlanFolderError(ValidationInputError):
    """A plan folder with a missing or malformed plan.json / trajectory file."""


class SceneFolderError(ValidationInputError):
    """A scene folder with a missing or malformed scene.json / ground_truth.json."""


class RobotMismatchError(ValidationInputError):
    """A plan made for another robot than the one it is validated with (name or joints differ)."""


class MeasurementFileError(ValidationInputError):
    """A measured blade-angle CSV (roll tuning) that is malformed; names the row and column."""


class CaseFolderError(ValidationInputError):
    """A batch case folder that holds no case (no scene/ or plan/, nor subfolders with them)."""


class StartMismatchError(PrunebotError):
    """An arm that is not at a plan's first configuration; names the worst joint and by how much."""


class SeedSpecError(InvalidInputError):
    """A seed list (`0-9`, `0,3,5`) that cannot be read; the message names the bad part."""

"""Weights files and training checkpoints (torch.save of plain dictionaries).

A weights file holds `format`, `meta` (backbone, classes, model settings) and `model` (the state
dict). A checkpoint is a weights file plus `optimizer`, `scheduler`, `iteration` (iterations
done), `rng` (torch, numpy and Python generator states) and `settings`; either can be given
wherever weights are expected. Files are read with `weights_only=True` (no code is unpickled).
A bare torchvision state dict is accepted as initial weights when its backbone and class count
fit; its classes are then taken to be the dataset's.
"""

from __future__ import annotations

import os
import random
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from prunebot.errors import AssetNotFoundError, WeightsFileError
from prunebot.perception.categories import Category
from prunebot.segmenter.model import BACKBONES
from prunebot.segmenter.settings import ModelSettings

FORMAT = "prunebot.segmenter.weights/1"
_CLASS_KEY = "roi_heads.box_predictor.cls_score.weight"


@dataclass(frozen=True)
class ModelMeta:
    """What a weights file was made for.

    Attributes:
        backbone: a key of `BACKBONES`.
        classes: the classes, in label order (label k is classes[k - 1]).
        model: the network settings it was built with.

    """

    backbone: str
    classes: tuple[Category, ...]
    model: ModelSettings

    @property
    def num_classes(self) -> int:
        """Classes including the background."""
        return len(self.classes) + 1

    def to_dict(self) -> dict[str, Any]:
        """Plain data for the file."""
        return {
            "backbone": self.backbone,
            "classes": [c.value for c in self.classes],
            "model": self.model.model_dump(mode="json"),
        }

    @classmethod
    def from_dict(cls, data: Any, *, source: str) -> ModelMeta:
        """Read `meta` back, raising WeightsFileError on anything unexpected."""
        try:
            return cls(
                backbone=str(data["backbone"]),
                classes=tuple(Category(c) for c in data["classes"]),
                model=ModelSettings.model_validate(data["model"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise WeightsFileError(f"{source}: malformed 'meta' ({exc})") from exc


@dataclass(frozen=True)
class LoadedWeights:
    """A weights file, read and checked.

    Attributes:
        meta: what the weights are for (None for a bare state dict).
        state_dict: the model's parameters and buffers.
        content: the whole file (a checkpoint also holds optimizer, scheduler, iteration, rng).

    """

    meta: ModelMeta | None
    state_dict: dict[str, torch.Tensor]
    content: dict[str, Any]


def atomic_save(obj: Any, path: Path) -> None:
    """torch.save to a temporary file beside `path`, then rename it over `path`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    torch.save(obj, tmp)
    tmp.replace(path)


def save_weights(path: Path, model: nn.Module, meta: ModelMeta, **extra: Any) -> None:
    """Write a weights file (plus any `extra` fields, e.g. a checkpoint's)."""
    atomic_save(
        {"format": FORMAT, "meta": meta.to_dict(), "model": model.state_dict(), **extra}, path
    )


def load_weights(
    path: Path, *, backbone: str | None = None, classes: tuple[Category, ...] | None = None
) -> LoadedWeights:
    """Read a weights file or checkpoint and check it fits `backbone` and `classes` (when given)."""
    if not path.is_file():
        raise AssetNotFoundError(f"weights file {path} does not exist")
    try:
        content = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises pickle, zip and runtime errors alike
        raise WeightsFileError(f"{path}: not a torch weights file ({type(exc).__name__})") from exc
    if isinstance(content, Mapping) and content.get("format") == FORMAT:
        meta = ModelMeta.from_dict(content.get("meta"), source=str(path))
        state = content.get("model")
    elif isinstance(content, Mapping) and all(
        isinstance(v, torch.Tensor) for v in content.values()
    ):
        meta, state = None, dict(content)
    else:
        raise WeightsFileError(
            f"{path}: neither a prunebot weights file ({FORMAT}) nor a bare state dict"
        )
    if not isinstance(state, Mapping) or _CLASS_KEY not in state:
        raise WeightsFileError(f"{path}: holds no Mask R-CNN box predictor ({_CLASS_KEY})")
    loaded = LoadedWeights(meta, dict(state), dict(content))
    check_fits(loaded, backbone=backbone, classes=classes, source=str(path))
    return loaded


def check_fits(
    loaded: LoadedWeights,
    *,
    backbone: str | None,
    classes: tuple[Category, ...] | None,
    source: str,
) -> None:
    """Raise WeightsFileError when the weights are for another backbone or other classes."""
    found_backbone = loaded.meta.backbone if loaded.meta else guess_backbone(loaded.state_dict)
    if backbone is not None and found_backbone != backbone:
        raise WeightsFileError(
            f"{source}: weights are for backbone {found_backbone!r}, not {backbone!r}"
        )
    n_found = int(loaded.state_dict[_CLASS_KEY].shape[0])
    if classes is None:
        return
    wanted = ", ".join(["background", *classes])
    if loaded.meta is not None and loaded.meta.classes != classes:
        have = ", ".join(["background", *loaded.meta.classes])
        raise WeightsFileError(
            f"{source}: weights are for {n_found} classes ({have}); the data has "
            f"{len(classes) + 1} ({wanted})"
        )
    if n_found != len(classes) + 1:
        raise WeightsFileError(
            f"{source}: weights are for {n_found} classes; the data has {len(classes) + 1} "
            f"({wanted})"
        )


def guess_backbone(state: Mapping[str, torch.Tensor]) -> str:
    """The backbone a bare state dict belongs to, from its parameter names."""
    if "backbone.body.layer1.0.conv1.weight" in state:
        return "r50"
    if "backbone.body.0.0.weight" in state:
        return "mbv3"
    return f"unknown (none of {', '.join(BACKBONES)})"


def load_state(model: nn.Module, state: Mapping[str, torch.Tensor], *, source: str) -> None:
    """Load `state` into `model`, turning shape and key mismatches into WeightsFileError."""
    counters = "num_batches_tracked"  # BatchNorm has them, FrozenBatchNorm not: never required
    own_keys = set(model.state_dict())
    clean = {k: v for k, v in state.items() if k in own_keys or not k.endswith(counters)}
    own = {k for k in own_keys if not k.endswith(counters)}
    missing, unexpected = sorted(own - set(clean)), sorted(set(clean) - own_keys)
    if missing or unexpected:
        raise WeightsFileError(
            f"{source}: weights do not fit the model: {len(missing)} missing "
            f"({', '.join(missing[:3])}), {len(unexpected)} unexpected "
            f"({', '.join(unexpected[:3])})"
        )
    try:
        model.load_state_dict(clean, strict=False)
    except RuntimeError as exc:
        raise WeightsFileError(f"{source}: weights do not fit the model: {exc}") from exc


def rng_state() -> dict[str, Any]:
    """The generator states of torch (CPU and CUDA), numpy and Python, as plain data."""
    legacy: tuple[Any, ...] = tuple(np.random.get_state(legacy=True))  # noqa: NPY002
    kind, keys, pos, has_gauss, cached = legacy
    state: dict[str, Any] = {
        "torch": torch.get_rng_state(),
        "numpy": [kind, torch.from_numpy(keys.astype(np.int64)), pos, has_gauss, cached],
        "python": random.getstate(),
    }
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def restore_rng(state: Mapping[str, Any]) -> None:
    """Set the generators back to a state from `rng_state`."""
    torch.set_rng_state(state["torch"])
    kind, keys, pos, has_gauss, cached = state["numpy"]
    legacy = (kind, keys.numpy().astype(np.uint32), pos, has_gauss, cached)
    np.random.set_state(legacy)  # noqa: NPY002
    random.setstate(_as_tuples(state["python"]))
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def _as_tuples(value: Any) -> Any:
    """Lists back to tuples (Python's random state is nested tuples)."""
    if isinstance(value, list | tuple):
        return tuple(_as_tuples(v) for v in value)
    return value

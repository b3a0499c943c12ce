"""COCO instance datasets on disk: where the files are, and a torch `Dataset` over them.

A dataset folder DIR holds one COCO ground-truth file per split; these layouts are recognised,
in this order, for a split named S (`train`, `val`):

1. `DIR/S.json`, image `file_name`s relative to DIR (what `prunebot sim dataset` writes:
   `DIR/images/000000.png`, `DIR/train.json`, `DIR/val.json`);
2. `DIR/annotations/instances_S.json` with images in `DIR/images/`, `DIR/images/S/`, `DIR/S/`
   or `DIR/S2017/` (the common COCO layout);
3. `DIR/S/annotations.json` or `DIR/S/_annotations.coco.json`, images in `DIR/S/`.

A `file_name` is looked up in each image folder of its layout and in DIR itself. Categories are
matched to the classes by name (`coco` settings); the classes of a dataset are those its
categories name, so a dataset of canes and nodes gives a three-class model (background too).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch
from numpy.typing import NDArray
from torch.utils.data import Dataset

from prunebot.errors import CocoFormatError, TrainingDataError, UnknownCategoryError
from prunebot.native_output import quiet_native_stderr
from prunebot.perception.categories import Category
from prunebot.perception.coco import normalise_category_name, read_json, segmentation_from_coco
from prunebot.perception.segmentation import Segmentation
from prunebot.perception.settings import CocoSettings
from prunebot.segmenter.resizing import fit_scale, mask_to_frame, resize_image, scaled_size

logger = logging.getLogger(__name__)

#: (image uint8 tensor (3, h, w), target) -> the same, transformed.
Transform = Callable[[Any, dict[str, Any]], tuple[Any, dict[str, Any]]]


@dataclass(frozen=True)
class SplitFiles:
    """Where one split lives.

    Attributes:
        annotations: the COCO ground-truth JSON.
        image_dirs: folders searched, in order, for each image `file_name`.

    """

    annotations: Path
    image_dirs: tuple[Path, ...]


def find_split(data_dir: Path, split: str) -> SplitFiles:
    """Locate split `split` of the dataset in `data_dir` (layouts in the module docstring)."""
    if not data_dir.is_dir():
        raise TrainingDataError(f"dataset folder {data_dir} does not exist")
    candidates = [
        SplitFiles(data_dir / f"{split}.json", (data_dir,)),
        SplitFiles(
            data_dir / "annotations" / f"instances_{split}.json",
            (
                data_dir / "images",
                data_dir / "images" / split,
                data_dir / split,
                data_dir / f"{split}2017",
                data_dir,
            ),
        ),
        SplitFiles(data_dir / split / "annotations.json", (data_dir / split, data_dir)),
        SplitFiles(data_dir / split / "_annotations.coco.json", (data_dir / split, data_dir)),
    ]
    for candidate in candidates:
        if candidate.annotations.is_file():
            return candidate
    tried = ", ".join(str(c.annotations.relative_to(data_dir)) for c in candidates)
    raise TrainingDataError(f"{data_dir}: no annotations for split {split!r}; looked for {tried}")


@dataclass(frozen=True)
class CocoSplit:
    """One split, read and checked: its ground truth, its classes and its image files.

    Attributes:
        files: where it lives.
        ground_truth: the parsed COCO document.
        classes: the classes its categories name, in class-id order; label k is classes[k - 1].
        category_ids: class -> the dataset's category id for it (the first, if several).
        image_paths: image id -> its file.
        annotations_by_image: image id -> its annotations (crowd regions left out).

    """

    files: SplitFiles
    ground_truth: dict[str, Any]
    classes: tuple[Category, ...]
    category_ids: dict[Category, int]
    image_paths: dict[int, Path]
    annotations_by_image: dict[int, list[dict[str, Any]]]

    @property
    def image_ids(self) -> list[int]:
        """Image ids in file order."""
        return list(self.image_paths)

    def label_of(self, category: Category) -> int:
        """The network label (1-based) of a class."""
        return self.classes.index(category) + 1

    def segmentation(self, image_id: int, settings: CocoSettings) -> Segmentation:
        """The ground truth of one image."""
        doc = {
            "images": [img for img in self.ground_truth["images"] if img["id"] == image_id],
            "annotations": self.annotations_by_image.get(image_id, []),
            "categories": self.ground_truth["categories"],
        }
        return segmentation_from_coco(
            doc, settings, image_id=image_id, source=str(self.files.annotations)
        )


def load_split(data_dir: Path, split: str, settings: CocoSettings) -> CocoSplit:
    """Find, read and check one split: categories known, images present and readable."""
    files = find_split(data_dir, split)
    source = str(files.annotations)
    data = read_json(files.annotations)
    if not isinstance(data, dict):
        raise CocoFormatError(f"{source}: a ground-truth file must be a mapping")
    for key in ("images", "annotations", "categories"):
        if not isinstance(data.get(key), list):
            raise CocoFormatError(f"{source}: field {key!r} must be a list")
    category_ids = _category_ids(data["categories"], settings, source)
    classes = tuple(c for c in Category if c in category_ids)
    if not classes:
        raise TrainingDataError(f"{source}: no category maps to a class ({', '.join(Category)})")
    image_paths = {
        img["id"]: _image_path(img, files, source) for img in _images(data["images"], source)
    }
    by_image: dict[int, list[dict[str, Any]]] = {image_id: [] for image_id in image_paths}
    for index, ann in enumerate(data["annotations"]):
        if not isinstance(ann, dict) or ann.get("image_id") not in by_image:
            raise CocoFormatError(f"{source}: annotation {index}: 'image_id' names no image")
        if not ann.get("iscrowd", 0):
            by_image[ann["image_id"]].append(ann)
    return CocoSplit(
        files=files,
        ground_truth=data,
        classes=classes,
        category_ids=category_ids,
        image_paths=image_paths,
        annotations_by_image=by_image,
    )


def _category_ids(entries: list[Any], settings: CocoSettings, source: str) -> dict[Category, int]:
    known = {normalise_category_name(k): v for k, v in settings.category_names.items()}
    found: dict[Category, int] = {}
    for index, entry in enumerate(entries):
        if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
            raise CocoFormatError(f"{source}: category {index}: needs a string field 'name'")
        if not isinstance(entry.get("id"), int):
            raise CocoFormatError(f"{source}: category {index}: field 'id' must be an integer")
        category = known.get(normalise_category_name(entry["name"]))
        if category is None:
            if settings.unknown_categories == "ignore":
                logger.info("%s: category %r maps to no class; ignored", source, entry["name"])
                continue
            raise UnknownCategoryError(
                entry["name"], settings.category_names, where=f"coco.category_names ({source})"
            )
        found.setdefault(category, entry["id"])
    return found


def _images(entries: list[Any], source: str) -> list[dict[str, Any]]:
    for index, image in enumerate(entries):
        if (
            not isinstance(image, dict)
            or not isinstance(image.get("id"), int)
            or not isinstance(image.get("file_name"), str)
        ):
            raise CocoFormatError(f"{source}: image {index}: needs an integer 'id', a 'file_name'")
    return list(entries)


def _image_path(image: dict[str, Any], files: SplitFiles, source: str) -> Path:
    for folder in files.image_dirs:
        path: Path = folder / str(image["file_name"])
        if path.is_file():
            if not cv2.haveImageReader(str(path)):
                raise TrainingDataError(f"{path} (image {image['id']} of {source}): not an image")
            return path
    folders = ", ".join(str(f) for f in files.image_dirs)
    raise TrainingDataError(
        f"{source}: image {image['id']} file {image['file_name']!r} is in none of: {folders}"
    )


def read_rgb(path: Path) -> NDArray[np.uint8]:
    """Read an image file as RGB uint8, or raise TrainingDataError."""
    with quiet_native_stderr():
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise TrainingDataError(f"{path}: not an image OpenCV can read")
    return np.ascontiguousarray(bgr[:, :, ::-1])


class CocoInstanceDataset(Dataset[tuple[Any, dict[str, Any]]]):
    """Images and Mask R-CNN targets of one split, shrunk to the network's size.

    Items are (image float tensor (3, h, w) in [0, 1], target) where the target holds `boxes`
    (n, 4) xyxy [px], `labels` (n,), `masks` (n, h, w) uint8 and `image_id`. Images larger than
    the network's input are shrunk on loading (their masks with them); `transform` (augmentation)
    sees uint8 tv_tensors; boxes are recomputed from the transformed masks.
    """

    def __init__(
        self,
        split: CocoSplit,
        settings: CocoSettings,
        *,
        min_size: int,
        max_size: int,
        transform: Transform | None = None,
    ) -> None:
        self.split = split
        self.settings = settings
        self.min_size = min_size
        self.max_size = max_size
        self.transform = transform
        self._ids = split.image_ids

    def __len__(self) -> int:
        return len(self._ids)

    def __getitem__(self, index: int) -> tuple[Any, dict[str, Any]]:
        from torchvision import tv_tensors

        image_id = self._ids[index]
        path = self.split.image_paths[image_id]
        rgb = read_rgb(path)
        truth = self.split.segmentation(image_id, self.settings)
        if (rgb.shape[1], rgb.shape[0]) != truth.image_size_wh:
            raise TrainingDataError(
                f"{path}: the image is {rgb.shape[1]}x{rgb.shape[0]} but image {image_id} is "
                f"annotated as {truth.width}x{truth.height}"
            )
        scale = min(1.0, fit_scale(truth.width, truth.height, **self._sizes()))
        size = scaled_size(truth.width, truth.height, scale=scale)
        rgb = resize_image(rgb, size_wh=size)
        kept = [i for i in truth.instances if i.category in self.split.classes]
        sx, sy = size[0] / truth.width, size[1] / truth.height
        frames = [mask_to_frame(i.mask, scale_x=sx, scale_y=sy, size_wh=size) for i in kept]
        masks = np.stack(frames) if frames else np.zeros((0, size[1], size[0]), dtype=np.uint8)
        image: Any = tv_tensors.Image(torch.from_numpy(rgb).permute(2, 0, 1).contiguous())
        target: dict[str, Any] = {
            "masks": tv_tensors.Mask(torch.from_numpy(masks)),
            "labels": torch.tensor([self.split.label_of(i.category) for i in kept]).long(),
            "image_id": image_id,
        }
        target["boxes"] = boxes_from_masks(target["masks"], canvas_hw=(size[1], size[0]))
        if self.transform is not None:
            image, target = self.transform(image, target)
        return image.float() / 255.0, drop_empty(target)

    def _sizes(self) -> dict[str, int]:
        return {"min_size": self.min_size, "max_size": self.max_size}


def boxes_from_masks(masks: torch.Tensor, *, canvas_hw: tuple[int, int]) -> Any:
    """Tight xyxy boxes of (n, h, w) masks (x1, y1 exclusive), as tv_tensors.BoundingBoxes."""
    from torchvision import tv_tensors

    boxes = torch.zeros((masks.shape[0], 4), dtype=torch.float32)
    for k, mask in enumerate(masks):
        ys, xs = torch.nonzero(mask, as_tuple=True)
        if xs.numel():
            boxes[k] = torch.stack([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]).float()
    return tv_tensors.BoundingBoxes(boxes, format="XYXY", canvas_size=canvas_hw)


def drop_empty(target: dict[str, Any]) -> dict[str, Any]:
    """Recompute boxes from the masks and drop instances whose mask has no pixels left."""
    masks = torch.Tensor.as_subclass(target["masks"], torch.Tensor)
    canvas = (int(masks.shape[-2]), int(masks.shape[-1]))
    keep = masks.flatten(1).amax(dim=1) > 0 if masks.shape[0] else torch.zeros(0, dtype=torch.bool)
    masks = masks[keep]
    boxes = boxes_from_masks(masks, canvas_hw=canvas)
    return {
        "boxes": torch.Tensor.as_subclass(boxes, torch.Tensor),
        "labels": torch.as_tensor(target["labels"])[keep],
        "masks": masks,
        "image_id": target["image_id"],
    }


def collate(batch: list[tuple[Any, dict[str, Any]]]) -> tuple[list[Any], list[dict[str, Any]]]:
    """Keep images and targets as lists (Mask R-CNN takes images of different sizes)."""
    return [item[0] for item in batch], [item[1] for item in batch]

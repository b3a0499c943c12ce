"""Training augmentation with torchvision.transforms.v2: image, boxes and masks move together."""

from __future__ import annotations

from typing import Any

from prunebot.segmenter.settings import AugmentationSettings


def build_train_transform(settings: AugmentationSettings) -> Any:
    """Horizontal flip, scale jitter (zoom about the centre, same canvas) and colour jitter.

    The result takes and returns (tv_tensors.Image uint8, target dict with tv_tensors.Mask and
    tv_tensors.BoundingBoxes); the colour jitter touches only the image.
    """
    from torchvision.transforms import v2

    steps: list[Any] = []
    if settings.hflip_probability > 0:
        steps.append(v2.RandomHorizontalFlip(p=settings.hflip_probability))
    if settings.scale_range != (1.0, 1.0):
        steps.append(v2.RandomAffine(degrees=0.0, scale=settings.scale_range))
    if settings.brightness or settings.contrast or settings.saturation or settings.hue:
        steps.append(
            v2.ColorJitter(
                brightness=settings.brightness,
                contrast=settings.contrast,
                saturation=settings.saturation,
                hue=settings.hue,
            )
        )
    return v2.Compose(steps)

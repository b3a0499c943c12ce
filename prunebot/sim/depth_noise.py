"""A RealSense-like depth error model.

Noise grows with the square of the distance; holes appear on thin structures, at depth
discontinuities and at random, a range limit and quantisation.

Stereo depth z = f b / d for a disparity d [px] between imagers of baseline b [m] and focal length
f [px]; a disparity error of `subpixel_px` gives sigma_z = z^2 subpixel / (f b) (Intel's D400
depth-RMS-error formula, "Tuning depth cameras for best performance"). Holes are 0, as the camera
reports them. All knobs at zero return the input unchanged.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from prunebot.errors import InvalidInputError
from prunebot.sim.vine_settings import DepthNoiseSettings

DepthImage = NDArray[np.float64]


def is_identity(settings: DepthNoiseSettings) -> bool:
    """Whether every knob is off."""
    return (
        settings.subpixel_px == 0
        and (settings.thin_hole_width_px == 0 or settings.thin_hole_probability == 0)
        and settings.edge_hole_jump_m == 0
        and settings.dropout_probability == 0
        and settings.max_range_m == 0
        and settings.quantisation_m == 0
    )


def depth_sigma_m(z_m: DepthImage, settings: DepthNoiseSettings) -> DepthImage:
    """Depth noise standard deviation at distance `z_m` [m]."""
    return np.asarray(z_m**2 * settings.subpixel_px / (settings.focal_px * settings.baseline_m))


def add_depth_noise(depth_m: DepthImage, settings: DepthNoiseSettings, *, seed: int) -> DepthImage:
    """The noisy depth image (0 = no measurement), shape as `depth_m`."""
    depth = np.asarray(depth_m, dtype=np.float64)
    if depth.ndim != 2:
        raise InvalidInputError(f"depth must be a 2D image, got shape {depth.shape}")
    if is_identity(settings):
        return depth.copy()
    rng = np.random.default_rng(seed)
    valid = depth > 0
    holes = np.zeros(depth.shape, dtype=bool)
    if settings.thin_hole_width_px > 0 and settings.thin_hole_probability > 0:
        thin = thin_structures(depth, width_px=settings.thin_hole_width_px)
        holes |= thin & (rng.random(depth.shape) < settings.thin_hole_probability)
    if settings.edge_hole_jump_m > 0:
        holes |= depth_edges(
            depth, jump_m=settings.edge_hole_jump_m, width_px=settings.edge_hole_width_px
        )
    if settings.dropout_probability > 0:
        holes |= rng.random(depth.shape) < settings.dropout_probability
    noisy = depth.copy()
    if settings.subpixel_px > 0:
        noisy += rng.normal(0.0, 1.0, depth.shape) * depth_sigma_m(depth, settings)
    if settings.quantisation_m > 0:
        noisy = np.round(noisy / settings.quantisation_m) * settings.quantisation_m
    if settings.max_range_m > 0:
        holes |= depth > settings.max_range_m
    noisy[holes | ~valid | (noisy <= 0)] = 0.0
    return noisy


def thin_structures(depth_m: DepthImage, *, width_px: float) -> NDArray[np.bool_]:
    """Pixels of near structures narrower than `width_px` (a closing removes them).

    Holes count as far away, so a cane in front of the sky is a thin near structure.
    """
    far = float(depth_m.max()) + 1.0 if depth_m.size else 1.0
    filled = np.where(depth_m > 0, depth_m, far).astype(np.float32)
    size = max(3, int(np.ceil(width_px)) | 1)
    kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (size, size))
    closed = cv2.morphologyEx(filled, cv2.MORPH_CLOSE, kernel)
    jump = np.maximum(0.02, 0.02 * filled)
    return np.asarray((closed - filled > jump) & (depth_m > 0))


def depth_edges(depth_m: DepthImage, *, jump_m: float, width_px: int) -> NDArray[np.bool_]:
    """Pixels next to a depth jump larger than `jump_m` (either side), grown by `width_px`."""
    filled = np.where(depth_m > 0, depth_m, 0.0).astype(np.float32)
    kernel = np.ones((3, 3), np.uint8)
    high = cv2.dilate(filled, kernel)
    low = cv2.erode(filled, kernel)
    edges = (high - low) > jump_m
    if width_px > 0:
        grow = np.ones((2 * width_px + 1, 2 * width_px + 1), np.uint8)
        edges = cv2.dilate(edges.astype(np.uint8), grow) > 0
    return np.asarray(edges)


def to_millimetre_png(depth_m: DepthImage) -> NDArray[np.uint16]:
    """Depth as 16-bit millimetres (the RealSense z16 unit), clipped to 65.535 m; 0 = hole."""
    mm = np.round(np.clip(depth_m, 0.0, 65.535) * 1000.0)
    return mm.astype(np.uint16)

"""Procedural textures: old cordon bark, cane bark, node bark, post timber, soil and sky.

Textures are RGB images (uint8, shape (size, size, 3)) that tile: u runs along the columns
(around a tube), v along the rows (along a tube), so bark fissures run down the rows. Each is a
pure function of its size and a seed.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from prunebot.errors import InvalidInputError

Image = NDArray[np.uint8]  # RGB, shape (height, width, 3)


def tiling_noise(
    rng: np.random.Generator, *, size: int, cells: tuple[int, int], octaves: int = 4
) -> NDArray[np.float64]:
    """Smooth value noise that tiles, in [0, 1], shape (size, size).

    `cells` = (rows, columns) of random values at the coarsest octave; fewer rows than columns
    stretches the features along the rows (fibres along a cane).
    """
    total = np.zeros((size, size))
    weight_sum = 0.0
    for octave in range(octaves):
        rows, cols = (max(1, c * 2**octave) for c in cells)
        grid = rng.random((rows, cols))
        tiled = np.tile(grid, (3, 3))
        big = cv2.resize(tiled, (3 * size, 3 * size), interpolation=cv2.INTER_CUBIC)
        weight = 0.5**octave
        total += weight * big[size : 2 * size, size : 2 * size]
        weight_sum += weight
    total /= weight_sum
    low, high = total.min(), total.max()
    return np.asarray((total - low) / max(high - low, 1e-9), dtype=np.float64)


def _colourise(
    value: NDArray[np.float64], dark: tuple[int, int, int], light: tuple[int, int, int]
) -> Image:
    d, lt = np.array(dark, float), np.array(light, float)
    rgb = d + value[..., None] * (lt - d)
    return np.asarray(np.clip(rgb, 0, 255), dtype=np.uint8)


def cordon_bark(size: int, *, seed: int) -> Image:
    """Old wood: dark grey-brown, deep longitudinal fissures and loose, paler bark strips."""
    rng = np.random.default_rng(seed)
    base = tiling_noise(rng, size=size, cells=(2, 8))
    fibres = tiling_noise(rng, size=size, cells=(1, 24), octaves=3)
    fissures = np.clip((fibres - 0.62) * 5.0, 0.0, 1.0)
    strips = np.clip((tiling_noise(rng, size=size, cells=(3, 6)) - 0.7) * 4.0, 0.0, 1.0)
    value = 0.55 * base + 0.45 * fibres
    image = _colourise(value, (52, 40, 32), (128, 104, 84)).astype(np.float64)
    image *= (1.0 - 0.7 * fissures)[..., None]
    image = image * (1 - strips[..., None]) + strips[..., None] * np.array([150, 128, 104.0])
    return np.asarray(np.clip(image, 0, 255), dtype=np.uint8)


def cane_bark(size: int, *, seed: int) -> Image:
    """One-year wood: smooth tan to reddish brown with fine striations and a few dark marks."""
    rng = np.random.default_rng(seed)
    base = tiling_noise(rng, size=size, cells=(2, 4))
    stria = tiling_noise(rng, size=size, cells=(1, 40), octaves=2)
    marks = np.clip((tiling_noise(rng, size=size, cells=(6, 6)) - 0.8) * 5.0, 0.0, 1.0)
    value = 0.7 * base + 0.3 * stria
    image = _colourise(value, (98, 66, 44), (168, 122, 84)).astype(np.float64)
    image *= (1.0 - 0.45 * marks)[..., None]
    return np.asarray(np.clip(image, 0, 255), dtype=np.uint8)


def node_bark(size: int, *, seed: int) -> Image:
    """Node swellings: darker, slightly rougher cane bark, bud scales brown-black."""
    rng = np.random.default_rng(seed)
    value = tiling_noise(rng, size=size, cells=(4, 4))
    return _colourise(value, (70, 42, 26), (140, 92, 56))


def post_timber(size: int, *, seed: int) -> Image:
    """Weathered, treated pine: grey-green with grain along the rows."""
    rng = np.random.default_rng(seed)
    grain = tiling_noise(rng, size=size, cells=(1, 16), octaves=3)
    base = tiling_noise(rng, size=size, cells=(3, 3))
    return _colourise(0.6 * grain + 0.4 * base, (92, 88, 70), (160, 154, 128))


def soil(size: int, *, seed: int) -> Image:
    """Dry inter-row soil: brown clods, pebbles and sparse pale grass."""
    rng = np.random.default_rng(seed)
    base = tiling_noise(rng, size=size, cells=(8, 8), octaves=5)
    image = _colourise(base, (84, 64, 46), (150, 122, 92)).astype(np.float64)
    pebbles = np.clip((tiling_noise(rng, size=size, cells=(40, 40), octaves=1) - 0.85) * 8, 0, 1)
    image = image * (1 - pebbles[..., None]) + pebbles[..., None] * np.array([170, 162, 150.0])
    grass = np.clip((tiling_noise(rng, size=size, cells=(24, 24), octaves=2) - 0.78) * 6, 0, 1)
    image = image * (1 - grass[..., None]) + grass[..., None] * np.array([150, 150, 96.0])
    return np.asarray(np.clip(image, 0, 255), dtype=np.uint8)


def sky(size: int, *, seed: int) -> Image:
    """A winter sky over a distant tree line: pale blue with thin clouds, a dark band below.

    Not tiling: row 0 is the top of the sky; the lowest fifth is the tree line.
    """
    rng = np.random.default_rng(seed)
    rows = np.linspace(0.0, 1.0, size)[:, None] * np.ones((1, size))
    blue = np.array([118, 160, 210.0])
    haze = np.array([214, 224, 232.0])
    image = blue + rows[..., None] ** 0.7 * (haze - blue)
    clouds = np.clip((tiling_noise(rng, size=size, cells=(2, 5)) - 0.5) * 2.0, 0.0, 1.0)
    image = image * (1 - 0.8 * clouds[..., None]) + 0.8 * clouds[..., None] * 240.0
    ridge = 0.8 + 0.06 * tiling_noise(rng, size=size, cells=(1, 12), octaves=3)[0]
    below = rows > ridge[None, :]
    trees = _colourise(tiling_noise(rng, size=size, cells=(6, 30)), (46, 58, 44), (92, 100, 78))
    image[below] = trees[below]
    return np.asarray(np.clip(image, 0, 255), dtype=np.uint8)


#: Texture name -> generator (size, seed) -> RGB image.
TEXTURES: dict[str, Callable[..., Image]] = {
    "cordon": cordon_bark,
    "cane": cane_bark,
    "node": node_bark,
    "post": post_timber,
    "soil": soil,
    "sky": sky,
}


def write_textures(folder: Path, *, size: int, seed: int) -> dict[str, Path]:
    """Write every texture as `<name>.png` into `folder`; returns name -> path."""
    if size < 16:
        raise InvalidInputError(f"texture size must be at least 16 px, got {size}")
    folder.mkdir(parents=True, exist_ok=True)
    paths = {}
    for index, (name, make) in enumerate(TEXTURES.items()):
        path = folder / f"{name}.png"
        image = make(size, seed=seed * 16 + index)
        cv2.imwrite(str(path), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
        paths[name] = path
    return paths

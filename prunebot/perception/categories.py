"""The three perception classes of the paper and the colours every overlay uses for them."""

from __future__ import annotations

from enum import StrEnum

RGB = tuple[int, int, int]


class Category(StrEnum):
    """A segmentation class: the main cordon, a cane (one-year shoot) or a node (bud swelling)."""

    CORDON = "cordon"
    CANE = "cane"
    NODE = "node"


#: Class ids written to points.json and the overlay legend (1-based, as in COCO).
CLASS_IDS: dict[Category, int] = {Category.CORDON: 1, Category.CANE: 2, Category.NODE: 3}

#: Class colours of the paper (RGB): cordon blue, cane orange, node green.
CLASS_COLOURS_RGB: dict[Category, RGB] = {
    Category.CORDON: (30, 90, 255),
    Category.CANE: (255, 140, 0),
    Category.NODE: (0, 200, 0),
}

#: Pruning points are drawn red.
PRUNING_POINT_COLOUR_RGB: RGB = (255, 0, 0)


def item_colour_rgb(item_id: int) -> RGB:
    """Return a distinct, deterministic colour for one item (golden-ratio hue walk)."""
    hue = (item_id * 0.618033988749895) % 1.0
    sector = int(hue * 6.0)
    fraction = hue * 6.0 - sector
    value, low = 230, 60
    rising = int(low + (value - low) * fraction)
    falling = int(value - (value - low) * fraction)
    table: list[RGB] = [
        (value, rising, low),
        (falling, value, low),
        (low, value, rising),
        (low, falling, value),
        (rising, low, value),
        (value, low, falling),
    ]
    return table[sector % 6]

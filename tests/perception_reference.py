"""The perception of the three images as it was before the one-pass rewrite, kept as a reference.

A frozen copy of perception/blobs.py's ``_perceive_pose`` at the commit before
the one-pass ``perceive`` (per image, ``cv2.cvtColor``, then per colour present a
``cv2.boundingRect`` + ``cv2.connectedComponentsWithStats``, rows as Python
tuples). What the rewrite left as it was is used, not copied: perception/colours.py's
``class_flags`` and the overflow rules of perception/blobs.py (``OVERFLOW_RULES``).
tests/test_perception.py and tests/test_images.py check that today's
``perceive`` and ``segment`` give exactly what this gives: same vectors, same
blobs, same centroids.
"""

from __future__ import annotations

import cv2
import numpy as np

from perception.blobs import OVERFLOW_RULES
from perception.colours import BIN_OFFSETS, COLOUR_TABLE, COLOURS, N_BINS, class_flags

Row = tuple[int, float, int, int, int, int]  # (x0, cx, y0, y1, area, x1)


def _label_type(n_pixels: int) -> int:
    return cv2.CV_16U if (n_pixels + 1) // 2 + 1 < 65535 else cv2.CV_32S


def _components(mask: np.ndarray, params, x0: int, y0: int) -> list[Row]:
    x, y, w, h = cv2.boundingRect(mask)
    if w == 0:
        return []
    crop = mask[y : y + h, x : x + w]
    _, _, stats, centroids = cv2.connectedComponentsWithStats(
        crop, connectivity=params.connectivity, ltype=_label_type(w * h)
    )
    x, y = x + x0, y + y0
    min_w, min_h, min_a = params.min_width, params.min_height, params.min_area
    return [
        (x + left, x + cx, y + top, y + top + height, area, x + left + width)
        for (left, top, width, height, area), cx in zip(stats[1:].tolist(), centroids[1:, 0].tolist())
        if width >= min_w and height >= min_h and area >= min_a
    ]


def image_rows(rgb: np.ndarray, params) -> dict[str, list[Row]]:
    """Blobs of one (H, W, 3) uint8 RGB image as rows per colour present."""
    flags = class_flags(cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2HSV))
    x, y, w, h = cv2.boundingRect(flags)
    if w == 0:
        return {}
    crop = flags[y : y + h, x : x + w]
    present = int(np.bitwise_or.reduce(crop, axis=None))
    return {
        name: _components(np.bitwise_and(crop, 1 << k), params, x, y)
        for k, name in enumerate(COLOURS)
        if present & (1 << k)
    }


def fill(rows: dict[str, list[Row]], overflow: str) -> np.ndarray:
    """(18,) float32 bins from rows per colour."""
    out = np.zeros(N_BINS, np.float32)
    for colour in COLOUR_TABLE:
        if group := rows.get(colour.name):
            chosen = OVERFLOW_RULES[overflow](group, colour.n_bins)
            start = BIN_OFFSETS[colour.name]
            out[start : start + len(chosen)] = [r[3] - r[2] for r in chosen]
    return out


def perceive(images: np.ndarray, params) -> np.ndarray:
    """(54,) float32 of a (3, H, W, 3) uint8 RGB pose, the way perceive did it before."""
    return np.concatenate([fill(image_rows(image, params), params.overflow) for image in images])


def segment(image: np.ndarray, params) -> list[tuple]:
    """Blobs of one image as (colour, x0, x1, y0, y1, area, cx), left to right (ties by colour)."""
    rank = {name: k for k, name in enumerate(COLOURS)}
    tagged = sorted(
        (*row, rank[colour], colour) for colour, rows in image_rows(image, params).items() for row in rows
    )
    return [(colour, x0, x1, y0, y1, area, cx) for x0, cx, y0, y1, area, x1, _, colour in tagged]

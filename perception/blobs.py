"""Camera images -> coloured blobs -> panel-height bins.

Pipeline (pure numpy + OpenCV)::

    RGB (H, W, 3) uint8
      -> cv2.cvtColor to HSV; one class bit per pixel    (colours.class_flags)
      -> per colour present in the image: its mask, cropped to the mask's
         bounding box (cv2.boundingRect), then
         cv2.connectedComponentsWithStats (8-connected by default)
      -> filter: drop slivers and noise                  (SegmentParams)
      -> Blob list                                       (segment)
      -> per colour: choose at most n_bins blobs, order left to right,
         write their heights                             (fill_bins, 18 bins)

``perceive`` does the same for the three cameras (left, forward, right) and
concatenates their 18-bin vectors into 54 features; it converts the three
images to HSV in one call. ``perceive(images)`` equals the concatenation of
``fill_bins(segment(image), overflow=...)`` over the three images.

Rules (defaults in ``SegmentParams``; see docs/perception.md):

- Pixel bounds: a blob covers columns ``x0 <= x < x1`` and rows
  ``y0 <= y < y1`` (x0, y0 inclusive; x1, y1 exclusive), row 0 at the top.
  Its height is the bounding-box height ``y1 - y0`` in pixels, in [0, H].
- Connectivity: pixels of one colour that touch (8-connected, diagonals
  included) form one blob; blobs of different colours never merge, even when
  they touch.
- Slivers: a blob narrower than ``min_width`` px (default 2) is dropped.
  A 2 mm panel's end face can cover one pixel column at an image edge where
  the front face covers none; such a 1-px blob would otherwise take a bin and
  shift every later bin of its colour.
- Flat lines: a blob lower than ``min_height`` px (default 2) is dropped.
- Noise: a blob of fewer than ``min_area`` pixels (default 4) is dropped.
- Border: a blob cut by the image border is kept; its height is the visible
  height. This includes a panel colour that fills the whole frame: one blob of
  height H (no special case, so the vector never jumps from H to 0 as the
  last background pixel leaves the view).
- Order: left to right by left edge ``x0``, ties by centroid column ``cx``,
  then by top and bottom rows. The paper fills bins "left to right".
- More blobs of a colour than bins (``overflow``): "largest" (default) keeps
  the n_bins blobs of largest area (ties: the leftmost), then fills the bins
  with them left to right. In the room a colour never has more real panels in
  view than it has bins, so any extra blob is an artefact, and artefacts are
  small; "largest" keeps the real panels where "leftmost" would drop the
  rightmost real panel. "leftmost" (the first n_bins left to right) is
  offered for comparison. Both are deterministic: the same image always
  gives the same vector.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import cv2
import numpy as np

from perception.colours import (
    BIN_OFFSETS,
    COLOUR_TABLE,
    COLOURS,
    N_BINS,
    class_flags,
)
from perception.errors import PerceptionError

N_CAMERAS = 3
"""Cameras per pose: left, forward, right."""

N_FEATURES = N_CAMERAS * N_BINS
"""Length of the perception vector (54)."""

_COLOUR_RANK = {name: k for k, name in enumerate(COLOURS)}


@dataclass(frozen=True, slots=True)
class Blob:
    """One connected region of one panel colour in one image.

    Attributes:
        colour: colour class name ("green", "yellow", "blue", "red").
        x0: leftmost column, inclusive (pixels, 0 = image left edge).
        x1: rightmost column + 1, exclusive.
        y0: top row, inclusive (0 = image top edge).
        y1: bottom row + 1, exclusive.
        area: number of pixels in the region (pixels).
        cx: centroid column, the mean column index of its pixels (pixels).
    """

    colour: str
    x0: int
    x1: int
    y0: int
    y1: int
    area: int
    cx: float

    @property
    def height(self) -> int:
        """Bounding-box height ``y1 - y0`` in pixels: the value put in a bin."""
        return self.y1 - self.y0

    @property
    def width(self) -> int:
        """Bounding-box width ``x1 - x0`` in pixels."""
        return self.x1 - self.x0


Row = tuple[int, float, int, int, int, int]
"""A blob as the bin rules see it: (x0, cx, y0, y1, area, x1).

The left-to-right key comes first, so plain tuple order is the left-to-right
order: x0, then cx, y0, y1 (then area, x1). The order is total, so the same
image always gives the same vector.
"""


def _keep_largest(rows: list[Row], n: int) -> list[Row]:
    """The n rows of largest area (ties: leftmost), in left-to-right order."""
    if len(rows) > n:
        rows = sorted(rows, key=lambda r: (-r[4], r))[:n]
    return sorted(rows)


def _keep_leftmost(rows: list[Row], n: int) -> list[Row]:
    """The first n rows in left-to-right order."""
    return sorted(rows)[:n]


OVERFLOW_RULES: dict[str, Callable[[list[Row], int], list[Row]]] = {
    "largest": _keep_largest,
    "leftmost": _keep_leftmost,
}
"""What to do with more blobs of a colour than bins, by name."""


def _check_overflow(overflow: str) -> Callable[[list[Row], int], list[Row]]:
    """The overflow rule named ``overflow``, or a ValueError listing the choices."""
    try:
        return OVERFLOW_RULES[overflow]
    except (KeyError, TypeError):
        choices = ", ".join(repr(k) for k in OVERFLOW_RULES)
        raise PerceptionError(f"unknown overflow rule {overflow!r}; choose from {choices}") from None


@dataclass(frozen=True)
class SegmentParams:
    """Thresholds of segmentation and binning (pixels unless stated).

    Attributes:
        min_width: drop blobs narrower than this (1-px end-face slivers).
        min_height: drop blobs lower than this (1-px horizontal lines).
        min_area: drop blobs with fewer pixels than this (salt noise).
        connectivity: 8 (diagonal neighbours join a blob) or 4.
        overflow: rule when a colour has more blobs than bins, "largest"
            (keep the largest, fill left to right) or "leftmost".
    """

    min_width: int = 2
    min_height: int = 2
    min_area: int = 4
    connectivity: int = 8
    overflow: str = "largest"

    def __post_init__(self) -> None:
        for name in ("min_width", "min_height", "min_area"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise PerceptionError(f"SegmentParams.{name} must be an integer >= 1, got {value!r}")
        if self.connectivity not in (4, 8) or isinstance(self.connectivity, bool):
            raise PerceptionError(f"SegmentParams.connectivity must be 4 or 8, got {self.connectivity!r}")
        _check_overflow(self.overflow)


DEFAULT_PARAMS = SegmentParams()


def _describe(arr: np.ndarray) -> str:
    """'dtype shape' of an array, for error messages."""
    return f"{arr.dtype} {arr.shape}"


def _as_uint8_images(images: object, layout: str, ndim: int) -> np.ndarray:
    """Validate an RGB image array and return it as an ndarray.

    Args:
        images: the array to check.
        layout: the expected shape, for the message, e.g. "(3, H, W, 3)".
        ndim: expected number of dimensions; the last is 3 channels and, for
            ndim >= 4, the one before the image is 3 cameras.

    Raises:
        ValueError: "expected uint8 images of shape <layout>, got <dtype> <shape>".
    """
    arr = np.asarray(images)
    shape = arr.shape
    ok = arr.dtype == np.uint8 and arr.ndim == ndim and shape[-1] == 3
    ok = ok and (ndim < 4 or shape[-4] == N_CAMERAS) and min(shape[-3:-1]) >= 1
    if not ok:
        what = "a uint8 image" if ndim == 3 else "uint8 images"
        empty = " with H, W >= 1" if arr.ndim == ndim and 0 in shape[-3:-1] else ""
        hint = "; drop the alpha channel with [..., :3]" if arr.ndim == ndim and shape[-1] == 4 else ""
        raise PerceptionError(f"expected {what} of shape {layout}{empty}, got {_describe(arr)}{hint}")
    return arr


def _label_type(n_pixels: int) -> int:
    """Narrowest label type of connectedComponents that cannot overflow."""
    return cv2.CV_16U if (n_pixels + 1) // 2 + 1 < 65535 else cv2.CV_32S


class _Scratch(threading.local):
    """Per-thread arrays reused between calls, one set per image-stack shape.

    With them, perceiving a pose allocates no large array. On the 2-core
    build machine (a VM) a fresh 170 kB array costs page faults worth as much
    as the whole segmentation of a pose.
    """

    MAX_SHAPES = 4

    def __init__(self) -> None:
        self.sets: dict[tuple[int, int], tuple[np.ndarray, np.ndarray, list[np.ndarray], np.ndarray]] = {}

    def get(self, rows: int, width: int) -> tuple[np.ndarray, np.ndarray, list[np.ndarray], np.ndarray]:
        """(rgb (rows, width, 3), hsv (rows, width, 3), four (rows, width) planes, composite), uint8.

        The composite (flat) holds the colour tiles of ``_components``: at most
        one tile per colour and image, each at most (H, W) plus a separator row.
        """
        key = (rows, width)
        if key not in self.sets:
            if len(self.sets) >= self.MAX_SHAPES:
                self.sets.clear()
            self.sets[key] = (
                np.empty((rows, width, 3), np.uint8),
                np.empty((rows, width, 3), np.uint8),
                [np.empty((rows, width), np.uint8) for _ in range(4)],
                np.empty(len(COLOURS) * (rows + N_CAMERAS) * width, np.uint8),
            )
        return self.sets[key]


_SCRATCH = _Scratch()


def _flags(images: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Class bits (``colours.class_flags``) of stacked RGB images.

    Args:
        images: (..., H, W, 3) uint8 RGB, any memory layout; the images are
            stacked along rows, image i at rows [i H, (i + 1) H).

    Returns:
        (rows, W) uint8 class bits and the flat composite scratch array, both
        per-thread scratch arrays that the next call overwrites.
    """
    width = images.shape[-2]
    rows = images.size // (3 * width)
    rgb, hsv, planes, composite = _SCRATCH.get(rows, width)
    if images.flags.c_contiguous:
        rgb = images.reshape(rows, width, 3)
    else:
        np.copyto(rgb.reshape(images.shape), images)
    cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV, dst=hsv)
    return class_flags(hsv, out=planes), composite


_BITS = np.array([1 << k for k in range(len(COLOURS))], np.uint8)
_N_BINS_OF = np.array([c.n_bins for c in COLOUR_TABLE], np.int64)
_OFFSET_OF = np.array([BIN_OFFSETS[c.name] for c in COLOUR_TABLE], np.int64)
_MASK_LUTS = [np.where(np.arange(256) == 1 << k, 255, 0).astype(np.uint8) for k in range(len(COLOURS))]
"""Per colour: class bits -> 255 for that colour, else 0 (a table, not ``cv2.compare`` with a
number: OpenCV reads a 1 x 1 image and a number as two scalars)."""


def _colour_boxes(flags: np.ndarray, n_images: int, height: int) -> tuple[np.ndarray, ...]:
    """Bounding box of each colour present in each image, from row and column ORs.

    Args:
        flags: (n_images * height, W) uint8 class bits, C-contiguous.
        n_images, height: how the images are stacked.

    Returns:
        (image, colour, x0, y0, x1, y1) int64 arrays, one entry per (image,
        colour) present, image-major; y0, y1 are rows of ``flags`` (image i
        starts at row i * height), x1, y1 exclusive.
    """
    width = flags.shape[1]
    if width % 8 == 0:  # OR eight pixels at a time, then the eight bytes of each row's word
        words = np.bitwise_or.reduce(flags.view(np.uint64), axis=1)
        row_bits = np.bitwise_or.reduce(words.view(np.uint8).reshape(-1, 8), axis=1)
    else:
        row_bits = np.bitwise_or.reduce(flags, axis=1)
    col_bits = np.bitwise_or.reduce(flags.reshape(n_images, height, width), axis=1)
    rows = (row_bits.reshape(n_images, height, 1) & _BITS) != 0  # (n, H, 4)
    cols = (col_bits.reshape(n_images, width, 1) & _BITS) != 0  # (n, W, 4)
    image, colour = np.nonzero(cols.any(axis=1))
    rows, cols = rows[image, :, colour], cols[image, :, colour]  # (m, H), (m, W)
    y0 = image * height + rows.argmax(axis=1)
    y1 = (image + 1) * height - rows[:, ::-1].argmax(axis=1)
    x0 = cols.argmax(axis=1)
    x1 = width - cols[:, ::-1].argmax(axis=1)
    return image, colour, x0, y0, x1, y1


def _components(flags: np.ndarray, composite: np.ndarray, n_images: int, height: int,
                params: SegmentParams) -> tuple[np.ndarray, ...] | None:
    """The blobs of stacked images that pass the sliver and noise filters, in one labelling.

    Each colour of each image is cropped to its bounding box and its mask
    (255 where the pixel has that colour) written as one tile of a composite
    binary image: tiles stacked top to bottom, left-aligned, one zero row
    between tiles and zeros right of narrower tiles, so that no blob joins
    pixels of two colours or two images. One
    ``cv2.connectedComponentsWithStats`` labels the composite; each component
    is mapped back to its image and colour by the tile its top row lies in.
    Inside a tile, coordinates are those of the colour's crop, so areas,
    bounds and centroids are exactly those of labelling each colour's crop
    on its own.

    Args:
        flags: (n_images * height, W) uint8 class bits, C-contiguous.
        composite: flat uint8 scratch of at least 4 (n_images * height +
            n_images) W bytes.
        n_images, height: how the images are stacked.
        params: thresholds and connectivity.

    Returns:
        None when no pixel has a panel colour; else arrays (image, colour,
        x0, cx, y0, y1, area, x1) with one entry per blob kept, in image
        coordinates (rows within its own image; ``colour`` indexes COLOURS).
    """
    image, colour, x0, y0, x1, y1 = _colour_boxes(flags, n_images, height)
    if len(image) == 0:
        return None
    tile_h = y1 - y0
    tile_top = np.zeros(len(image), np.int64)  # composite row of each tile
    np.cumsum(tile_h[:-1] + 1, out=tile_top[1:])
    rows, width = int(tile_top[-1] + tile_h[-1]), int((x1 - x0).max())
    canvas = composite[: rows * width].reshape(rows, width)
    canvas.fill(0)
    for k, a, b, c, d, top in zip(colour.tolist(), x0.tolist(), y0.tolist(), x1.tolist(), y1.tolist(),
                                  tile_top.tolist()):
        cv2.LUT(flags[b:d, a:c], _MASK_LUTS[k], dst=canvas[top : top + d - b, : c - a])
    _, _, stats, centroids = cv2.connectedComponentsWithStats(
        canvas, connectivity=params.connectivity, ltype=_label_type(rows * width)
    )
    left, top, w, h, area = stats[1:].T
    keep = (w >= params.min_width) & (h >= params.min_height) & (area >= params.min_area)
    tile = np.searchsorted(tile_top, top[keep], side="right") - 1
    left, top, w, h, area = left[keep], top[keep], w[keep], h[keep], area[keep]
    x = x0[tile]
    bx0 = x + left
    by0 = top + (y0 - image * height - tile_top)[tile]
    return image[tile], colour[tile], bx0, x + centroids[1:, 0][keep], by0, by0 + h, area, bx0 + w


def _bins(blobs: tuple[np.ndarray, ...] | None, n_images: int, overflow: str) -> np.ndarray:
    """(n_images * 18,) float32 bins of ``_components``' blobs by an overflow rule, vectorised.

    The same choice and order as ``OVERFLOW_RULES[overflow]`` applied to each
    image and colour: rows sorted by (x0, cx, y0, y1, area, x1); "largest"
    first keeps the n_bins of largest area (ties by that order).
    """
    out = np.zeros(n_images * N_BINS, np.float32)
    if blobs is None:
        return out
    image, colour, x0, cx, y0, y1, area, x1 = blobs
    group = image * len(COLOURS) + colour
    n_bins = _N_BINS_OF[colour]
    if overflow == "largest" and np.any(np.bincount(group, minlength=n_images * len(COLOURS))[group] > n_bins):
        order = np.lexsort((x1, area, y1, y0, cx, x0, -area, group))
        ranked = group[order]
        kept = order[np.arange(len(order)) - np.searchsorted(ranked, ranked) < n_bins[order]]
        image, colour, x0, cx, y0, y1, area, x1, group, n_bins = (
            a[kept] for a in (image, colour, x0, cx, y0, y1, area, x1, group, n_bins)
        )
    order = np.lexsort((x1, area, y1, y0, cx, x0, group))
    ranked = group[order]
    rank = np.arange(len(order)) - np.searchsorted(ranked, ranked)
    chosen = rank < n_bins[order]
    order = order[chosen]
    out[image[order] * N_BINS + _OFFSET_OF[colour[order]] + rank[chosen]] = y1[order] - y0[order]
    return out


def segment(image: np.ndarray, params: SegmentParams = DEFAULT_PARAMS) -> list[Blob]:
    """The panel blobs in one camera image.

    Args:
        image: (H, W, 3) uint8 RGB.
        params: thresholds (slivers, noise, connectivity).

    Returns:
        the blobs that pass the filters, sorted left to right (see module doc).

    Raises:
        ValueError: wrong dtype, shape or channel count (expected vs got).
    """
    image = _as_uint8_images(image, "(H, W, 3)", ndim=3)
    blobs = _components(*_flags(image), 1, image.shape[0], params)
    if blobs is None:
        return []
    _, colour, x0, cx, y0, y1, area, x1 = (a.tolist() for a in blobs)
    tagged = sorted(zip(x0, cx, y0, y1, area, x1, colour))
    return [Blob(COLOURS[k], x0, x1, y0, y1, area, cx) for x0, cx, y0, y1, area, x1, k in tagged]


def _fill(rows: dict[str, list[Row]], select: Callable[[list[Row], int], list[Row]]) -> np.ndarray:
    """(18,) float32 bins from rows per colour, by an overflow rule."""
    out = np.zeros(N_BINS, np.float32)
    for colour in COLOUR_TABLE:
        if group := rows.get(colour.name):
            chosen = select(group, colour.n_bins)
            start = BIN_OFFSETS[colour.name]
            out[start : start + len(chosen)] = [r[3] - r[2] for r in chosen]
    return out


def fill_bins(blobs: Iterable[Blob], *, overflow: str = "largest") -> np.ndarray:
    """One camera's 18 bins from its blobs.

    For each colour (green 5, yellow 4, blue 6, red 3 bins), that colour's
    blobs, chosen by the ``overflow`` rule if there are more than bins, fill its
    bins in left-to-right order with their heights; unused bins are 0.

    Args:
        blobs: blobs of one image (any order), e.g. ``segment(image)``.
        overflow: "largest" (default) or "leftmost"; see the module doc.

    Returns:
        (18,) float32 heights in pixels.

    Raises:
        ValueError: unknown overflow rule or blob colour.
    """
    select = _check_overflow(overflow)
    groups: dict[str, list[Row]] = {name: [] for name in COLOURS}
    for b in blobs:
        if b.colour not in groups:
            raise PerceptionError(f"unknown blob colour {b.colour!r}; choose from {', '.join(COLOURS)}")
        groups[b.colour].append((b.x0, b.cx, b.y0, b.y1, b.area, b.x1))
    return _fill(groups, select)


def _perceive_pose(images: np.ndarray, params: SegmentParams) -> np.ndarray:
    """The perception vector of one validated pose, in one pass over its three images.

    One ``cv2.cvtColor`` and one class-bit step for the three images stacked
    as one (3 H, W, 3) array, one ``cv2.connectedComponentsWithStats`` over a
    composite of every colour's crop of every image (``_components``), then
    the bins filled with numpy (``_bins``).

    Args:
        images: (3, H, W, 3) uint8.
        params: thresholds and overflow rule.

    Returns:
        (54,) float32.
    """
    n_cams, height = images.shape[:2]
    return _bins(_components(*_flags(images), n_cams, height, params), n_cams, params.overflow)


def perceive(images: np.ndarray, params: SegmentParams = DEFAULT_PARAMS) -> np.ndarray:
    """The 54-feature perception vector of one pose.

    Args:
        images: (3, H, W, 3) uint8 RGB, cameras left, forward, right.
        params: thresholds and overflow rule.

    Returns:
        (54,) float32 panel heights in pixels, each in [0, H]: camera
        (left, forward, right), then colour (green 5, yellow 4, blue 6,
        red 3), then left to right; unused bins 0.

    Raises:
        ValueError: wrong dtype, shape or channel count (expected vs got).
    """
    images = _as_uint8_images(images, "(3, H, W, 3)", ndim=4)
    return _perceive_pose(images, params)


def perceive_batch(images: np.ndarray, params: SegmentParams = DEFAULT_PARAMS) -> np.ndarray:
    """Perception vectors of many poses; row i equals ``perceive(images[i])``.

    Poses are processed one at a time, each as ``perceive`` does: on the
    2-core build machine, converting 4 to 64 poses in one ``cvtColor`` call
    was measured 2 to 4 times slower per pose (large temporary arrays).

    Args:
        images: (n, 3, H, W, 3) uint8 RGB; n may be 0.
        params: thresholds and overflow rule.

    Returns:
        (n, 54) float32.

    Raises:
        ValueError: wrong dtype, shape or channel count (expected vs got).
    """
    images = _as_uint8_images(images, "(n, 3, H, W, 3)", ndim=5)
    out = np.zeros((images.shape[0], N_FEATURES), np.float32)
    for i, pose in enumerate(images):
        out[i] = _perceive_pose(pose, params)
    return out

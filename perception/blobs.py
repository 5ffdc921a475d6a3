"""Camera images -> coloured blobs -> panel-height bins.

Pipeline (pure numpy + OpenCV)::

    RGB (H, W, 3) uint8, the three images of a pose stacked as (3 H, W, 3)
      -> the rows equal to the row above, in RGB (one compare, one row sum)
      -> one cv2.cvtColor to HSV and one class bit per pixel
         (colours.class_flags): of one row per run of equal RGB rows where at
         most half the rows start a run (flat colours: rendered frames,
         _row_flags), else of all rows (_flags)
      -> of the class bits, each run of equal consecutive rows of an image
         kept once, a zero row after each image          (_distinct_rows)
      -> of those, the columns with a panel colour, each run of equal
         consecutive columns kept once; each kept pixel weighted by the image
         pixels it stands for; one cv2.connectedComponentsWithStats (8-connected
         by default), all colours at once; one np.bincount over (label,
         colour) gives each label's colours, weighted areas and column sums
                                                         (_union_components)
      -> an image where two colours touch (one label, two colours) is
         labelled again, each colour's mask a tile of its own
                                                         (_tile_components)
      -> filter: drop slivers and noise                  (SegmentParams)
      -> Blob list                                       (segment)
      -> per colour: choose at most n_bins blobs, order left to right,
         write their heights                             (fill_bins, 18 bins)

``perceive`` does the same for the three cameras (left, forward, right) in
one pass: one colour conversion and one labelling for the three images
(a second labelling only for an image where panels of two colours touch);
``perceive(images)`` equals the concatenation of
``fill_bins(segment(image), overflow=...)`` over the three images. Dropping a
row equal to the row above (or a column equal to the one on its left)
changes no blob's connectivity, and the weights restore areas, bounds and
column sums, so the result is exactly that of labelling each colour's crop
of each image on its own, centroids included (tests/perception_reference.py
keeps that per-colour labelling, and the tests compare bit for bit).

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

import bisect
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Annotated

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
from perception.runs import label_pose
from watermaze_common import checks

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
    return OVERFLOW_RULES[checks.check_choice("overflow rule", overflow, OVERFLOW_RULES, PerceptionError)]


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

    # the same in the metadata, which watermaze_mj/config.py reads (the ``[segment]`` section is this class)
    min_width: Annotated[int, {"doc": "drop blobs narrower than this (1-px end-face slivers)", "unit": "pixels",
                               "ge": 1}] = 2
    min_height: Annotated[int, {"doc": "drop blobs lower than this (1-px horizontal lines)", "unit": "pixels",
                                "ge": 1}] = 2
    min_area: Annotated[int, {"doc": "drop blobs with fewer pixels than this (salt noise)", "unit": "pixels",
                              "ge": 1}] = 4
    connectivity: Annotated[int, {"doc": "8: diagonal neighbours join a blob; or 4", "choices": (4, 8)}] = 8
    overflow: Annotated[str, {"doc": "a colour with more blobs than bins keeps the largest (filled left to "
                                     "right) or the leftmost", "choices": tuple(OVERFLOW_RULES)}] = "largest"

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


class _Scratch(threading.local):
    """Per-thread arrays reused between calls, one set per image-stack shape.

    With them, perceiving a pose allocates no large array. On the 2-core
    build machine (a VM) a fresh 170 kB array costs page faults worth as much
    as the whole segmentation of a pose.
    """

    MAX_SHAPES = 4

    def __init__(self) -> None:
        self.sets: dict[tuple[int, int], tuple] = {}

    def get(self, rows: int, width: int) -> tuple:
        """Working arrays for ``rows`` stacked image rows of ``width`` pixels, uint8.

        (rgb (rows, width, 3), hsv (rows, width, 3), four (rows, width)
        planes, padded, bands, composite): the last plane, where the class
        bits go, is the top of ``padded`` (rows + 1, width), whose last row
        stays 0; ``bands`` holds one colour mask per colour of the images'
        distinct rows, the composite (flat) the tiles cut from them.
        """
        key = (rows, width)
        if key not in self.sets:
            if len(self.sets) >= self.MAX_SHAPES:
                self.sets.clear()
            padded = np.zeros((rows + 1, width), np.uint8)
            most = 2 * rows + 1  # distinct rows and separators: at most an image's rows + 1 each
            self.sets[key] = (
                np.empty((rows, width, 3), np.uint8),
                np.empty((rows, width, 3), np.uint8),
                [np.empty((rows, width), np.uint8) for _ in range(3)] + [padded[:rows]],
                padded,
                np.empty((len(COLOURS), most, width), np.uint8),
                np.empty(len(COLOURS) * (most + 1) * width, np.uint8),
            )
        return self.sets[key]


_SCRATCH = _Scratch()


def _flags(images: np.ndarray) -> tuple[np.ndarray, ...]:
    """Class bits (``colours.class_flags``) of stacked RGB images.

    Args:
        images: (..., H, W, 3) uint8 RGB, any memory layout; the images are
            stacked along rows, image i at rows [i H, (i + 1) H).

    Returns:
        (padded, bands, composite): ``padded`` (rows + 1, W) uint8, the class
        bits of the rows, then one row of zeros; the other two are the
        working arrays of ``_components``. All are per-thread scratch arrays
        that the next call overwrites.
    """
    width = images.shape[-2]
    rows = images.size // (3 * width)
    rgb, hsv, planes, padded, bands, composite = _SCRATCH.get(rows, width)
    if images.flags.c_contiguous:
        rgb = images.reshape(rows, width, 3)
    else:
        np.copyto(rgb.reshape(images.shape), images)
    cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV, dst=hsv)
    class_flags(hsv, out=planes)  # into padded[:rows]
    return padded, bands, composite


def _rgb_rows(images: np.ndarray, rows: int, width: int) -> np.ndarray:
    """The stacked images as (rows, 3 W) uint8 C-contiguous (a per-thread copy if they are not)."""
    if not images.flags.c_contiguous:
        scratch = _SCRATCH.get(rows, width)[0]
        np.copyto(scratch.reshape(images.shape), images)
        images = scratch
    return images.reshape(rows, 3 * width)


def _row_flags(rgb_rows: np.ndarray, width: int) -> np.ndarray:
    """Class bits of some RGB rows ((m, 3 W) uint8), then a row of zeros: (m + 1, W) uint8."""
    m = len(rgb_rows)
    padded = np.zeros((m + 1, width), np.uint8)
    hsv = cv2.cvtColor(rgb_rows.reshape(m, width, 3), cv2.COLOR_RGB2HSV)
    class_flags(hsv, out=[np.empty((m, width), np.uint8) for _ in range(3)] + [padded[:m]])
    return padded


_COLOUR_OF_BIT = {1 << k: k for k in range(len(COLOURS))}
_MASK_LUTS = [np.where(np.arange(256) == 1 << k, 255, 0).astype(np.uint8) for k in range(len(COLOURS))]
"""Per colour: class bits -> 255 for that colour, else 0 (a table, not ``cv2.compare`` with a
number: OpenCV reads a 1 x 1 image and a number as two scalars)."""


def _distinct_rows(padded: np.ndarray, n_images: int, height: int, image_rows: list[int] | None = None
                   ) -> tuple[np.ndarray, list[int], list[int], list[int], list[int]]:
    """The stacked images with every run of equal consecutive rows kept once.

    A row equal to the row above it changes no blob's connectivity (the same
    pixels touch the same neighbours above and below), so it can be dropped
    when the row kept for the run counts as many rows as the run has. Panels
    are upright in the camera images, so most rows repeat the row above: on
    rendered poses about 43 of the 360 rows of a pose remain.

    Args:
        padded: (n + 1, W) uint8 class bits of n rows of the stacked images,
            then a row of zeros (``_flags``, ``_row_flags``).
        n_images, height: how the images are stacked.
        image_rows: the row of the stacked images of each of the n rows,
            increasing, each image's first row among them, each row the first
            of a run of equal RGB rows; None: all rows (n = n_images * height).

    Returns:
        (rows, weight, first, image, block): ``rows`` (m, W) uint8, each
        image's distinct rows followed by one zero row (so that no blob joins
        two images); per row of ``rows``, lists of how many image rows it
        stands for (0 for a separator), its first image row (within its image)
        and its image (-1 for a separator); ``block``, the index in ``rows``
        of each image's first row, then m.
    """
    total = n_images * height
    n = len(padded) - 1  # rows of class bits
    if image_rows is None:
        starts = set(range(0, n, height))  # an image's first row starts a run
        image_rows = range(n)
    else:
        starts = {j for j, g in enumerate(image_rows) if g % height == 0}
    if n > 1:
        changed = cv2.reduce(cv2.compare(padded[1:n], padded[: n - 1], cv2.CMP_NE), 1, cv2.REDUCE_SUM,
                             dtype=cv2.CV_32S)  # REDUCE_MAX is some 50 times slower (OpenCV 5.1)
        starts.update((np.flatnonzero(changed) + 1).tolist())
    kept = sorted(starts)
    source, weight, first, image, block = [], [], [], [], []
    for j, after in zip(kept, kept[1:] + [n]):  # runs end at images' ends: their first rows are kept
        row = image_rows[j]
        end = image_rows[after] if after < n else total
        i, r = divmod(row, height)
        if r == 0:
            block.append(len(source))
        source.append(j)
        weight.append(end - row)
        first.append(r)
        image.append(i)
        if end % height == 0:  # image i's last run, then a zero row
            source.append(n)
            weight.append(0)
            first.append(0)
            image.append(-1)
    block.append(len(source))
    return padded[source], weight, first, image, block


def _weighted_sums(keys: np.ndarray, row_weight: np.ndarray, n_keys: int, n_pixels: int
                   ) -> tuple[list[int], list[int]]:
    """Per key: the sum of row weights over its pixels (an area in image
    pixels) and of row weight times column (a column sum), exact integers.

    One ``np.bincount`` adds, per pixel, weight * (1 + column * 2**shift): the
    area stays below 2**shift (at most ``n_pixels``) and every partial sum an
    integer below 2**53, so float64 adds them exactly and the two sums come
    apart by bit shifts. Beyond that range, two bincounts.

    Args:
        keys: (rows, cols) non-negative integers below ``n_keys``.
        row_weight: (rows,) float64 weight of each row.
        n_keys: number of keys.
        n_pixels: an upper bound of any area.
    """
    cols = keys.shape[1]
    flat = keys.ravel()
    shift = n_pixels.bit_length()
    if (n_pixels * cols) << shift < 1 << 53:
        codes = (row_weight[:, None] * (1.0 + np.arange(cols) * float(1 << shift))).ravel()
        packed = [int(v) for v in np.bincount(flat, codes, n_keys).tolist()]
        mask = (1 << shift) - 1
        return [v & mask for v in packed], [v >> shift for v in packed]
    area = np.bincount(flat, np.repeat(row_weight, cols), n_keys)
    col_sum = np.bincount(flat, (row_weight[:, None] * np.arange(cols)).ravel(), n_keys)
    return [int(v) for v in area.tolist()], [int(v) for v in col_sum.tolist()]


Labelled = tuple[int, int, int, int, int, int, int, int, int]
"""A component before filtering: (image, colour index, x0, y0, y1, area, width,
column sum, x), the column sum counted from column x of the image."""


def _union_components(rows: np.ndarray, weight: list[int], first: list[int], image: list[int],
                      params: SegmentParams, n_pixels: int) -> tuple[list[Labelled], set[int]]:
    """Components of all panel colours at once, and the images where two colours touch.

    The distinct rows are cropped to the columns with a panel colour, and each
    run of equal consecutive columns is kept once, as rows are
    (``_distinct_rows``). One ``cv2.connectedComponentsWithStats`` labels what
    remains (any nonzero class bit is foreground); one ``np.bincount`` over
    (label, class bit) gives each label's colours with their areas and column
    sums, each kept pixel counted as many times as the image pixels it stands
    for. A label of one colour is exactly a component of that colour's mask;
    a label of several colours (panels of two colours touching, which no
    rendered pose of the room showed) marks its image for
    ``_tile_components``.

    Returns:
        (components of the images without touching colours, those images).
    """
    x, _, w, _ = cv2.boundingRect(rows)
    if w == 0:
        return [], set()
    crop = rows[:, x : x + w]
    starts = [0]
    if w > 1:
        changed = cv2.reduce(cv2.compare(crop[:, 1:], crop[:, :-1], cv2.CMP_NE), 0, cv2.REDUCE_SUM,
                             dtype=cv2.CV_32S)
        starts += (np.flatnonzero(changed) + 1).tolist()
    ends = starts[1:] + [w]
    cols = crop[:, starts]
    _, labels, stats, _ = cv2.connectedComponentsWithStats(cols, connectivity=params.connectivity,
                                                           ltype=cv2.CV_32S)
    keys = np.multiply(labels, 16)
    keys += cols
    weights = np.array(weight, np.float64)
    n_keys = 16 * len(stats)
    runs = list(zip(starts, ends))
    shift = n_pixels.bit_length()  # areas < 2**shift
    if (n_pixels * (x + w)) << shift < 1 << 53:  # column sums * 2**shift + areas: exact in float64
        column_code = np.array([(e - s) + ((s + e - 1) * (e - s) // 2 << shift) for s, e in runs],
                               np.float64)  # pixels of the run, plus their column sum (from x) times 2**shift
        sums = np.bincount(keys.ravel(), np.multiply.outer(weights, column_code).ravel(), n_keys)
        where = np.flatnonzero(sums[16:]) + 16  # (label, class bit) of every label but the background
        codes = sums[where].tolist()
    else:  # images of millions of pixels: the two sums apart
        run_w = np.array([e - s for s, e in runs], np.float64)
        run_x = np.array([(s + e - 1) * (e - s) // 2 for s, e in runs], np.float64)
        area = np.bincount(keys.ravel(), np.multiply.outer(weights, run_w).ravel(), n_keys)
        where = np.flatnonzero(area[16:]) + 16
        column_sum = np.bincount(keys.ravel(), np.multiply.outer(weights, run_x).ravel(), n_keys)
        codes = [int(a) + (int(c) << shift) for a, c in zip(area[where].tolist(), column_sum[where].tolist())]
    mask = (1 << shift) - 1
    stats_list = stats.tolist()
    found: list[Labelled] = []
    mixed: set[int] = set()
    previous = 0
    for key, code in zip(where.tolist(), codes):
        label = key >> 4
        left, top, width, h, _ = stats_list[label]
        if label == previous:  # a second colour in one label
            mixed.add(image[top])
            continue
        previous = label
        code = int(code)
        last = top + h - 1
        x0 = x + starts[left]
        found.append((image[top], _COLOUR_OF_BIT[key & 15], x0, first[top], first[last] + weight[last],
                      code & mask, x + ends[left + width - 1] - x0, code >> shift, x))
    if mixed:
        found = [c for c in found if c[0] not in mixed]
    return found, mixed


def _tile_components(rows: np.ndarray, weight: list[int], first: list[int], i: int, bands: np.ndarray,
                     composite: np.ndarray, params: SegmentParams, n_pixels: int) -> list[Labelled]:
    """Components of one image, each colour labelled apart: the exact path for touching colours.

    Each colour's mask (255 where a pixel has that colour) of the image's
    distinct rows is cropped to its bounding box and written as one tile of a
    composite binary image: tiles stacked top to bottom, left-aligned, one
    zero row between tiles and zeros right of narrower tiles, so that no blob
    joins pixels of two colours. One ``cv2.connectedComponentsWithStats``
    labels the composite; each component goes back to its colour by the tile
    its top row lies in.

    Args:
        rows, weight, first: image i's distinct rows (then its zero row) and
            their tables (``_distinct_rows``).
        i: the image.
        bands, composite: working arrays (``_flags``).
    """
    m = len(rows)
    tiles = []  # (colour, x, y, w, h) of each colour's crop of rows
    for k, lut in enumerate(_MASK_LUTS):
        x, y, w, h = cv2.boundingRect(cv2.LUT(rows, lut, dst=bands[k, :m]))
        if w:
            tiles.append((k, x, y, w, h))
    if not tiles:
        return []
    n_rows = sum(t[4] for t in tiles) + len(tiles) - 1
    n_cols = max(t[3] for t in tiles)
    canvas = composite[: n_rows * n_cols].reshape(n_rows, n_cols)
    canvas.fill(0)
    tile_top, row_of = [], []  # composite row of each tile; row of rows of each composite row
    top = 0
    for k, x, y, w, h in tiles:
        canvas[top : top + h, :w] = bands[k, y : y + h, x : x + w]
        tile_top.append(top)
        row_of += range(y, y + h)
        row_of.append(m - 1)  # separator: the zero row that ends the image
        top += h + 1
    del row_of[-1]
    _, labels, stats, _ = cv2.connectedComponentsWithStats(canvas, connectivity=params.connectivity,
                                                           ltype=cv2.CV_32S)
    area, col_sum = _weighted_sums(labels, np.array(weight, np.float64)[row_of], len(stats), n_pixels)
    found: list[Labelled] = []
    for label, (left, top, w, h, _) in enumerate(stats.tolist()[1:], start=1):
        t = bisect.bisect_right(tile_top, top) - 1
        k, x, y, _, _ = tiles[t]
        top_u = top - tile_top[t] + y
        last_u = top_u + h - 1
        found.append((i, k, x + left, first[top_u], first[last_u] + weight[last_u], area[label], w,
                      col_sum[label], x))
    return found


def _components(images: np.ndarray, n_images: int, height: int,
                params: SegmentParams) -> dict[tuple[int, int], list[Row]]:
    """The blobs of stacked images that pass the sliver and noise filters.

    Where at most half the rows differ from the row above in RGB (flat
    colours, as MuJoCo renders the room), only one row of each run is
    converted to HSV and class bits (``_row_flags``); else all rows
    (``_flags``). Repeated rows of class bits are dropped
    (``_distinct_rows``); then one labelling of all colours of all images
    (``_union_components``), and for an image where two colours touch, one
    labelling of its colours apart (``_tile_components``). Areas and column sums count each distinct row as
    many times as the rows it stands for, so the result is exactly that of
    labelling each colour's crop of each image on its own (what
    tests/perception_reference.py does), centroids included: the centroid is
    computed from exact integer sums relative to that crop.

    Args:
        images: (n_images, height, W, 3) or (height, W, 3) uint8 RGB, validated.
        n_images, height: how the images are stacked.
        params: thresholds and connectivity.

    Returns:
        {(image, colour index): rows (x0, cx, y0, y1, area, x1)} of the blobs
        kept, image coordinates (rows within the blob's own image).
    """
    total = n_images * height
    width = images.shape[-2]
    rgb = _rgb_rows(images, total, width)
    starts = set(range(0, total, height))  # an image's first row starts a run
    if total > 1:
        differ = _SCRATCH.get(total, width)[1].reshape(total, 3 * width)[1:]  # a fresh 170 kB array: page faults
        cv2.compare(rgb[1:], rgb[:-1], cv2.CMP_NE, dst=differ)
        changed = cv2.reduce(differ, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S)
        starts.update((np.flatnonzero(changed) + 1).tolist())
    if 2 * len(starts) <= total:  # flat colours (rendered frames): convert one row of each run
        kept = sorted(starts)
        rows, weight, first, image, block = _distinct_rows(_row_flags(rgb[kept], width), n_images, height, kept)
    else:  # noise or shading in every row
        rows, weight, first, image, block = _distinct_rows(_flags(images)[0], n_images, height)
    n_pixels = total * width
    found, mixed = _union_components(rows, weight, first, image, params, n_pixels)
    if mixed:
        _, bands, composite = _SCRATCH.get(total, width)[3:]
    for i in sorted(mixed):  # image i labelled again, each colour apart
        b0, b1 = block[i], block[i + 1]
        found += _tile_components(rows[b0:b1], weight[b0:b1], first[b0:b1], i, bands, composite, params,
                                  n_pixels)
    return _filtered_groups([(i, k, x0, x0 + w, y0, y1, a, s + a * x) for i, k, x0, y0, y1, a, w, s, x in found],
                            params)


def _filtered_groups(found: list[tuple[int, int, int, int, int, int, int, int]],
                     params: SegmentParams) -> dict[tuple[int, int], list[Row]]:
    """The blobs that pass the sliver and noise filters, by (image, colour index), from components
    (image, colour index, x0, x1, y0, y1, area, sum of the columns of its pixels). The centroid is
    ``c + (column sum - area * c) / area`` with ``c`` the left edge of that colour's crop of the image
    (the leftmost of its components, filtered or not): exactly what labelling each colour's crop on its
    own gives (tests/perception_reference.py)."""
    crop_left: dict[tuple[int, int], int] = {}  # left edge of each colour's crop of each image
    for i, k, x0, *_ in found:
        if crop_left.get((i, k), x0 + 1) > x0:
            crop_left[(i, k)] = x0
    min_w, min_h, min_a = params.min_width, params.min_height, params.min_area
    groups: dict[tuple[int, int], list[Row]] = {}
    for i, k, x0, x1, y0, y1, a, s in found:
        if x1 - x0 >= min_w and y1 - y0 >= min_h and a >= min_a:
            c = crop_left[(i, k)]
            groups.setdefault((i, k), []).append((x0, c + (s - a * c) / a, y0, y1, a, x1))
    return groups


def _run_components(images: np.ndarray, n_images: int, height: int,
                    params: SegmentParams) -> dict[tuple[int, int], list[Row]]:
    """What ``_components`` returns, by the compiled run-length labelling (perception/runs.py): the same
    blobs, the same rows, bit for bit."""
    found = label_pose(images, n_images, height, params.connectivity).tolist()
    return _filtered_groups([(i, _COLOUR_OF_BIT[bit], *rest) for i, bit, *rest in found], params)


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
    groups = _components(image, 1, image.shape[0], params)
    tagged = sorted((*row, k) for (_, k), rows in groups.items() for row in rows)
    return [Blob(COLOURS[k], x0, x1, y0, y1, area, cx) for x0, cx, y0, y1, area, x1, k in tagged]


_N_BINS_OF = [c.n_bins for c in COLOUR_TABLE]
_OFFSET_OF = [BIN_OFFSETS[c.name] for c in COLOUR_TABLE]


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
        checks.check_choice("blob colour", b.colour, COLOURS, PerceptionError)
        groups[b.colour].append((b.x0, b.cx, b.y0, b.y1, b.area, b.x1))
    return _fill(groups, select)


def _perceive_pose(images: np.ndarray, params: SegmentParams, components=_run_components) -> np.ndarray:
    """The perception vector of one validated pose, in one pass over its three images.

    One ``cv2.cvtColor`` and one class-bit step for the three images stacked
    as one (3 H, W, 3) array, one ``cv2.connectedComponentsWithStats`` for
    the three images' distinct rows and columns (``_components``), then the
    bins by ``OVERFLOW_RULES`` in Python (a pose has a few dozen blobs at
    most, where numpy's per-call cost is the larger).

    Args:
        images: (3, H, W, 3) uint8.
        params: thresholds and overflow rule.

    Returns:
        (54,) float32.
    """
    n_cams, height = images.shape[:2]
    groups = components(images, n_cams, height, params)
    select = OVERFLOW_RULES[params.overflow]
    index, heights = [], []
    for (i, k), rows in groups.items():
        start = i * N_BINS + _OFFSET_OF[k]
        for j, row in enumerate(select(rows, _N_BINS_OF[k]), start=start):
            index.append(j)
            heights.append(row[3] - row[2])
    out = np.zeros(n_cams * N_BINS, np.float32)
    out[index] = heights
    return out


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


def perceive_opencv(images: np.ndarray, params: SegmentParams = DEFAULT_PARAMS) -> np.ndarray:
    """``perceive`` by the OpenCV one-pass pipeline (one ``cv2.cvtColor`` of the rows that differ, one
    ``cv2.connectedComponentsWithStats`` for the three images; the module docstring), which the compiled
    run-length labelling replaced in ``perceive`` (perception/runs.py): the same vector, bit for bit
    (tests/test_perception.py); kept for the comparison and the benchmark."""
    images = _as_uint8_images(images, "(3, H, W, 3)", ndim=4)
    return _perceive_pose(images, params, _components)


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

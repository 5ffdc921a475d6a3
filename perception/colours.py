"""The four panel colour classes, as OpenCV HSV boxes, defined once.

OpenCV's 8-bit HSV (``cv2.COLOR_RGB2HSV``): hue H in [0, 179] (degrees / 2),
saturation S and value V in [0, 255]. A pixel belongs to a class when
S >= ``S_MIN``, V >= ``V_MIN`` and its hue lies in one of the class's hue
ranges (bounds inclusive, exactly as ``cv2.inRange``). Red wraps around hue 0,
so it has two ranges. Any other pixel (grey walls, floor, sky, dark or washed
out pixels) belongs to no class.

The hue of each material colour (docs/ARCHITECTURE.md, Conventions) and the lighting it tolerates:
gain = factor on the material RGB, clipped at 255, for which the lit colour
stays in its class (checked in 0.01 steps; too dark, V drops under
``V_MIN``; too bright, the clipped channels wash S out under ``S_MIN`` or,
for blue, shift the hue towards cyan)::

    class   material rgb          hue   range             gain in class
    green   (0.10, 0.75, 0.15)    62    44..84            0.42 .. 5.3
    yellow  (0.90, 0.85, 0.10)    28    18..40            0.35 .. 5.3 (hue 30 once clipped)
    blue    (0.10, 0.25, 0.90)    114   92..130           0.35 .. 3.9 (hue 101 at gain 3)
    red     (0.90, 0.10, 0.10)    0     0..10, 168..179   0.35 .. 5.3

The gaps between ranges (orange 11..17, 41..43, cyan 85..91, violet and
magenta 131..167) belong to no class, so a colour halfway between two classes
is never counted as either.

The bin order of the perception vector follows ``COLOURS``: green, yellow,
blue, red with 5, 4, 6 and 3 bins (one per panel of that colour in the room).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from collections.abc import Mapping, Sequence

import cv2
import numpy as np
from perception.errors import PerceptionError

S_MIN = 120
"""Smallest saturation (0..255, OpenCV scale) of a panel pixel."""

V_MIN = 80
"""Smallest value (brightness, 0..255) of a panel pixel."""


@dataclass(frozen=True)
class ColourClass:
    """One panel colour: its bins and its HSV box.

    Attributes:
        name: colour name used in blobs and errors ("green", ...).
        n_bins: bins of this colour in one camera's 18-bin vector.
        hue_ranges: inclusive OpenCV hue ranges (lo, hi), each in [0, 179].
        material_rgb: the panel material colour (docs/ARCHITECTURE.md), RGB in
            [0, 1] (documentation and tests; segmentation uses the HSV box).
    """

    name: str
    n_bins: int
    hue_ranges: tuple[tuple[int, int], ...]
    material_rgb: tuple[float, float, float]

    def inrange_bounds(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(lower, upper) uint8 HSV bounds for ``cv2.inRange``, one per hue range."""
        return [
            (np.array([lo, S_MIN, V_MIN], np.uint8), np.array([hi, 255, 255], np.uint8))
            for lo, hi in self.hue_ranges
        ]


COLOUR_TABLE: tuple[ColourClass, ...] = (
    ColourClass("green", 5, ((44, 84),), (0.10, 0.75, 0.15)),
    ColourClass("yellow", 4, ((18, 40),), (0.90, 0.85, 0.10)),
    ColourClass("blue", 6, ((92, 130),), (0.10, 0.25, 0.90)),
    ColourClass("red", 3, ((0, 10), (168, 179)), (0.90, 0.10, 0.10)),
)
"""The one table of colour classes, in bin order."""

COLOURS: tuple[str, ...] = tuple(c.name for c in COLOUR_TABLE)
"""Colour names in bin order: ("green", "yellow", "blue", "red")."""

BINS_PER_COLOUR: Mapping[str, int] = MappingProxyType({c.name: c.n_bins for c in COLOUR_TABLE})
"""Bins per colour in one camera's vector: green 5, yellow 4, blue 6, red 3."""

BIN_OFFSETS: Mapping[str, int] = MappingProxyType(
    {c.name: sum(d.n_bins for d in COLOUR_TABLE[:i]) for i, c in enumerate(COLOUR_TABLE)}
)
"""Index of each colour's first bin in one camera's vector: 0, 5, 9, 15."""

N_BINS = sum(c.n_bins for c in COLOUR_TABLE)
"""Bins per camera (18)."""


def _hue_lut() -> np.ndarray:
    """(256,) uint8 table: OpenCV hue -> class bit (1 << k for COLOURS[k], 0 for none)."""
    lut = np.zeros(256, np.uint8)
    for k, colour in enumerate(COLOUR_TABLE):
        for lo, hi in colour.hue_ranges:
            lut[lo : hi + 1] = 1 << k
    return lut


_HUE_LUT = _hue_lut()
_FLAG_TO_INDEX = np.zeros(256, np.uint8)
_FLAG_TO_INDEX[[1 << k for k in range(len(COLOUR_TABLE))]] = np.arange(1, len(COLOUR_TABLE) + 1)


def class_flags(hsv: np.ndarray, out: Sequence[np.ndarray] | None = None) -> np.ndarray:
    """Colour class of every pixel of an HSV image, as one bit per class.

    Equal, pixel for pixel, to ``cv2.inRange(hsv, lo, hi)`` over each class's
    ``inrange_bounds()`` (the union of its ranges); done as split + threshold +
    one hue look-up table because that is several times faster than one
    three-channel ``cv2.inRange`` per colour.

    Args:
        hsv: (H, W, 3) uint8 from ``cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)``.
        out: optional four (H, W) uint8 C-contiguous scratch arrays, reused
            for the planes and the result (saves allocations in a loop); the
            result is then ``out[3]``.

    Returns:
        (H, W) uint8: bit k (value ``1 << k``) set for ``COLOURS[k]``; 0 for
        no class. At most one bit is set.
    """
    if out is None:
        out = [np.empty(hsv.shape[:2], np.uint8) for _ in range(4)]
    h, s, v, flags = out
    cv2.split(hsv, [h, s, v])
    cv2.threshold(s, S_MIN - 1, 255, cv2.THRESH_BINARY, dst=s)  # 255 where s >= S_MIN
    cv2.threshold(v, V_MIN - 1, 255, cv2.THRESH_BINARY, dst=v)  # 255 where v >= V_MIN
    cv2.min(s, v, dst=s)  # 255 where vivid
    cv2.LUT(h, _HUE_LUT, dst=flags)
    cv2.bitwise_and(flags, s, dst=flags)
    return flags


def class_map(image: np.ndarray) -> np.ndarray:
    """Colour class of every pixel of an RGB image, as an index.

    Args:
        image: (H, W, 3) uint8 RGB.

    Returns:
        (H, W) uint8: 0 = no class, k + 1 = ``COLOURS[k]``.
    """
    hsv = cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2HSV)
    return cv2.LUT(class_flags(hsv), _FLAG_TO_INDEX)


def _rgb_to_uint8(rgb: Sequence[float] | np.ndarray) -> np.ndarray:
    """One RGB colour as a (1, 1, 3) uint8 image; floats in [0, 1] are scaled by 255 and rounded."""
    arr = np.asarray(rgb)
    if arr.shape != (3,) or not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)):
        raise PerceptionError(f"expected an RGB colour of 3 numbers, got {arr.dtype} {arr.shape}")
    if np.issubdtype(arr.dtype, np.floating):
        if not np.all((arr >= 0.0) & (arr <= 1.0)):
            raise PerceptionError(f"expected float RGB in [0, 1], got {arr.tolist()}")
        arr = np.rint(arr * 255.0)
    elif not np.all((arr >= 0) & (arr <= 255)):
        raise PerceptionError(f"expected integer RGB in [0, 255], got {arr.tolist()}")
    return arr.astype(np.uint8).reshape(1, 1, 3)


def classify_rgb(rgb: Sequence[float] | np.ndarray) -> str | None:
    """The colour class of one RGB colour, as segmentation would see it.

    Args:
        rgb: 3 numbers. Floats (e.g. an MJCF material ``rgba[:3]``) are read as
            [0, 1] and rounded to the nearest uint8 level; integers as [0, 255].

    Returns:
        "green", "yellow", "blue", "red", or None for a non-panel colour.

    Raises:
        ValueError: not 3 numbers, or out of range.
    """
    labels = class_map(_rgb_to_uint8(rgb))
    k = int(labels[0, 0])
    return COLOURS[k - 1] if k else None

"""Perception: camera images -> coloured panel blobs -> 54 panel heights.

Pure numpy + OpenCV; imports neither mujoco nor watermaze_mj. The SOFM lives
in ``perception.sofm`` and is imported from there, not from here.

    from perception import perceive
    vec = perceive(obs.images)   # (3, H, W, 3) uint8 -> (54,) float32

See docs/perception.md for the pipeline, the rules and the parameters.
"""

from perception.colours import (
    BIN_OFFSETS,
    BINS_PER_COLOUR,
    COLOUR_TABLE,
    COLOURS,
    N_BINS,
    ColourClass,
    class_map,
    classify_rgb,
)
from perception.errors import PerceptionError
from perception.blobs import (
    DEFAULT_PARAMS,
    N_CAMERAS,
    N_FEATURES,
    OVERFLOW_RULES,
    Blob,
    SegmentParams,
    fill_bins,
    perceive,
    perceive_batch,
    segment,
)

__all__ = [
    "BIN_OFFSETS",
    "BINS_PER_COLOUR",
    "COLOUR_TABLE",
    "COLOURS",
    "DEFAULT_PARAMS",
    "N_BINS",
    "N_CAMERAS",
    "N_FEATURES",
    "OVERFLOW_RULES",
    "PerceptionError",
    "Blob",
    "ColourClass",
    "SegmentParams",
    "class_map",
    "classify_rgb",
    "fill_bins",
    "perceive",
    "perceive_batch",
    "segment",
]

"""Perception: camera images -> coloured panel blobs -> 54 panel heights.

Pure numpy + OpenCV; imports neither mujoco nor watermaze_mj. The SOFM lives
in ``perception.sofm`` and is imported from there, not from here.

    from perception import perceive
    vec = perceive(obs.images)   # (3, H, W, 3) uint8 -> (54,) float32

The names below are imported from their modules when first used (PEP 562): ``import
perception`` (or ``from perception.errors import PerceptionError``) imports neither OpenCV nor
the compiled kernels until a name that needs them is used.

See docs/perception.md for the pipeline, the rules and the parameters.
"""

import importlib

_WHERE = {
    "BIN_OFFSETS": "colours", "BINS_PER_COLOUR": "colours", "COLOUR_TABLE": "colours", "COLOURS": "colours",
    "N_BINS": "colours", "ColourClass": "colours", "class_map": "colours", "classify_rgb": "colours",
    "PerceptionError": "errors",
    "DEFAULT_PARAMS": "blobs", "N_CAMERAS": "blobs", "N_FEATURES": "blobs", "OVERFLOW_RULES": "blobs",
    "Blob": "blobs", "SegmentParams": "blobs", "fill_bins": "blobs", "perceive": "blobs", "perceive_batch": "blobs",
    "segment": "blobs",
}
"""Each public name and the module of this package that defines it."""


def __getattr__(name: str):
    """A public name, imported from its module (:data:`_WHERE`) when first used."""
    if name in _WHERE:
        return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = sorted(_WHERE)

"""PNG images of a pose: the three camera views, side by side (``watermaze_mj/frames.py``'s
:func:`~watermaze_mj.frames.camera_strip`, as in a video frame), and the top-down view."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np

from .. import io
from ..frames import camera_strip
from ..world import CAMERAS


def write_pose_images(images: np.ndarray, overhead: np.ndarray, out: Path) -> list[Path]:
    """Write ``cam_left.png``, ``cam_forward.png``, ``cam_right.png``, ``cameras.png`` (side by
    side) and ``overhead.png`` into ``out``: ``images`` (3, H, W, 3), ``overhead`` (H, W, 3) uint8; each
    atomically (``io.atomic_write``)."""
    named = [*((f"{name}.png", image) for name, image in zip(CAMERAS, images)),
             ("cameras.png", camera_strip(images)), ("overhead.png", overhead)]
    return [_write_png(out / name, image) for name, image in named]


def _write_png(path: Path, image: np.ndarray) -> Path:
    return io.atomic_write(path, lambda fh: fh.write(iio.imwrite("<bytes>", image, extension=".png")))

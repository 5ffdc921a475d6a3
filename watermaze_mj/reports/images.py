"""PNG images of a pose: the three camera views, side by side (``watermaze_mj/frames.py``'s
:func:`~watermaze_mj.frames.camera_strip`, as in a video frame), and the top-down view."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np

from ..frames import camera_strip
from ..world import CAMERAS


def write_pose_images(images: np.ndarray, overhead: np.ndarray, out: Path) -> list[Path]:
    """Write ``cam_left.png``, ``cam_forward.png``, ``cam_right.png``, ``cameras.png`` (side by
    side) and ``overhead.png`` into ``out``: ``images`` (3, H, W, 3), ``overhead`` (H, W, 3) uint8."""
    paths = []
    for name, image in zip(CAMERAS, images):
        paths.append(out / f"{name}.png")
        iio.imwrite(paths[-1], image)
    paths.append(out / "cameras.png")
    iio.imwrite(paths[-1], camera_strip(images))
    paths.append(out / "overhead.png")
    iio.imwrite(paths[-1], overhead)
    return paths

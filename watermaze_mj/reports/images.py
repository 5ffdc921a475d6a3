"""PNG images of a pose: the three camera views, side by side, and the top-down view."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np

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


def camera_strip(images: np.ndarray, gap: int = 4) -> np.ndarray:
    """The three (H, W, 3) camera images left to right with a dark gap, (H, 3W + 2 gap, 3) uint8."""
    h = images.shape[1]
    sep = np.full((h, gap, 3), 20, np.uint8)
    return np.concatenate([images[0], sep, images[1], sep, images[2]], axis=1)

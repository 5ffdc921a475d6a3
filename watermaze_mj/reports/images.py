"""PNG images of a pose: the three camera views, side by side, and the top-down view."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np

from ..cameras import render_overhead
from ..config import Config
from ..maze import WaterMaze
from ..world import CAMERAS


def write_pose_images(cfg: Config, pose: tuple[float, float, float], out: Path) -> list[Path]:
    """Write ``cam_left.png``, ``cam_forward.png``, ``cam_right.png``, ``cameras.png`` and
    ``overhead.png`` for the robot at ``pose`` (x m, y m, heading rad) into ``out``."""
    with WaterMaze(cfg, seed=0) as maze:
        obs = maze.reset(pose=pose)
        top = render_overhead(maze.model, maze.data)
    paths = []
    for name, image in zip(CAMERAS, obs.images):
        paths.append(out / f"{name}.png")
        iio.imwrite(paths[-1], image)
    paths.append(out / "cameras.png")
    iio.imwrite(paths[-1], camera_strip(obs.images))
    paths.append(out / "overhead.png")
    iio.imwrite(paths[-1], top)
    return paths


def camera_strip(images: np.ndarray, gap: int = 4) -> np.ndarray:
    """The three (H, W, 3) camera images left to right with a dark gap, (H, 3W + 2 gap, 3) uint8."""
    h = images.shape[1]
    sep = np.full((h, gap, 3), 20, np.uint8)
    return np.concatenate([images[0], sep, images[1], sep, images[2]], axis=1)

"""`watermaze demo`: a smoke test of the simulator. The camera images at the room's centre, then a
few random-policy episodes (no SOFM) from the test starts of the seed, under physics."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Callable

import numpy as np
from tqdm import tqdm

from ..cameras import render_overhead
from ..config import Config
from ..maze import WaterMaze
from ..reports.images import write_pose_images
from ..task import Task
from ..analysis.episodes import mean_interval, write_episodes_csv
from ..experiments.runner import run
from ..experiments.training import UniformRandom, test_jobs


def pose_images(cfg: Config, pose: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """(the three camera images (3, H, W, 3), the top-down view (H, W, 3)) of the robot at ``pose``."""
    with WaterMaze(cfg, seed=0) as maze:
        obs = maze.reset(pose=pose)
        return obs.images, render_overhead(maze.model, maze.data)


def render_pose(cfg: Config, pose: tuple[float, float, float], out: Path | Callable[[], Path]) -> list[Path]:
    """The PNGs of :func:`pose_images` at ``pose`` in ``out`` (``reports/images.py``); their paths.
    ``out``: the folder, or a function that makes it, called once the images are made (a pose outside
    the room then leaves no folder behind)."""
    images = pose_images(cfg, pose)
    return write_pose_images(*images, out() if callable(out) else out)


def run_demo(cfg: Config, out: Path, episodes: int = 5, seed: int = 0) -> None:
    t0 = time.perf_counter()
    pose = (cfg.room.width / 2, cfg.room.depth / 2, math.pi / 2)
    for p in render_pose(cfg, pose, out):
        print(f"wrote {p}")
    with WaterMaze(cfg, seed=seed) as maze:
        bar = tqdm(total=episodes, desc="random episodes", unit="ep")
        jobs = run(maze.batch, Task(cfg), test_jobs(cfg, None, UniformRandom(), seed, 0, episodes),
                   tick=lambda _, ended: bar.update(ended))
        bar.close()
    eps = [job.results[0] for job in jobs]
    write_episodes_csv(out / "episodes.csv", eps)
    m, lo, hi = mean_interval(np.array([e.moves for e in eps]))
    print(f"wrote {out / 'episodes.csv'}")
    ci = "" if lo is None else f" (95% CI {lo:.1f}..{hi:.1f})"
    print(f"random policy: {episodes} episodes, mean moves {m:.1f}{ci}, "
          f"{sum(e.success for e in eps)} reached the platform; {time.perf_counter() - t0:.1f} s")

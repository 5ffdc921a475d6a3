"""What `make run` runs until the reproduction exists: camera images at a pose and
a few random-policy episodes, written as PNG and CSV."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..config import Config
from ..maze import WaterMaze
from ..reports.images import write_pose_images
from .episodes import UniformRandom, mean_interval, run_episode, write_episodes_csv


def run_demo(cfg: Config, out: Path, episodes: int = 5, seed: int = 0) -> None:
    t0 = time.perf_counter()
    pose = (cfg.room.width / 2, cfg.room.depth / 2, math.pi / 2)
    for p in write_pose_images(cfg, pose, out):
        print(f"wrote {p}")
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])
    eps = []
    with WaterMaze(cfg, seed=seed) as maze:
        for _ in tqdm(range(episodes), desc="random episodes", unit="ep"):
            eps.append(run_episode(maze, UniformRandom(), rng))
    write_episodes_csv(out / "episodes.csv", eps)
    m, lo, hi = mean_interval(np.array([e.moves for e in eps]))
    print(f"wrote {out / 'episodes.csv'}")
    print(f"random policy: {episodes} episodes, mean moves {m:.1f} (95% CI {lo:.1f}..{hi:.1f}), "
          f"{sum(e.success for e in eps)} reached the platform; {time.perf_counter() - t0:.1f} s")

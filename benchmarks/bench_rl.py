"""Deep-RL training on the fast path: environment steps per second of each agent with and without the
speed settings of ``watermaze_mj/experiments/rl._speed_settings`` (same weights, tested), beside
the environment alone (``MazeVecEnv`` with random actions), measured in one run.

    .venv/bin/python benchmarks/bench_rl.py [--steps 8192]

What the figures say: SB3's own work (rollout bookkeeping, minibatch gradient steps) costs most of
a training step; the maze is a small share of it.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

import watermaze_mj.experiments.rl as rl
from watermaze_mj import Config
from watermaze_mj.experiments.maps import train_sofm
from watermaze_mj.maze import FAST


def train_rate(cfg: Config, som, algo: str, steps: int, fast: bool) -> float:
    keep = rl._speed_settings
    if not fast:
        rl._speed_settings = lambda model: None
    try:
        t0 = time.perf_counter()
        rl.train_rl(cfg, som, algo, steps, 0, FAST)
        return steps / (time.perf_counter() - t0)
    finally:
        rl._speed_settings = keep


def env_rate(cfg: Config, som, algo: str, steps: int) -> float:
    env = rl.MazeVecEnv(cfg, rl.envs_of(cfg, algo), FAST, rl.OBSERVATION[algo], som)
    rng = np.random.default_rng(0)
    env.reset()
    t0 = time.perf_counter()
    for _ in range(steps // env.num_envs):
        env.step(rng.integers(0, 5, env.num_envs))
    rate = steps / (time.perf_counter() - t0)
    env.close()
    return rate


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=8192)
    a = p.parse_args()
    torch.set_num_threads(1)
    cfg = Config.default()
    som = train_sofm(cfg, 0, "analytic")
    rl.train_rl(cfg, som, "ppo", 256, 0, FAST)  # imports and first-call costs out of the timings
    print(f"{'agent':10s} {'env alone':>10s} {'SB3 as is':>10s} {'ours':>10s} {'speed-up':>9s} {'env share':>10s}  (steps/s)")
    for algo in rl.RL_ALGOS:
        env = env_rate(cfg, som, algo, a.steps)
        plain = train_rate(cfg, som, algo, a.steps, fast=False)
        fast = train_rate(cfg, som, algo, a.steps, fast=True)
        print(f"{algo:10s} {env:10,.0f} {plain:10,.0f} {fast:10,.0f} {fast / plain:8.2f}x {fast / env:9.0%}")


if __name__ == "__main__":
    main()

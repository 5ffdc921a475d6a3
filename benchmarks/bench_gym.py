"""WaterMaze-v0 on the fast path (kinematic + analytic): robot-moves per second of the native vector
environment at N = 1, 16, 256 robots against the single environment, measured in one run.

    .venv/bin/python benchmarks/bench_gym.py [--seconds 3]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import watermaze_mj  # noqa: F401  (registers WaterMaze-v0)

FAST = {"sim": "kinematic", "camera": "analytic"}


def single_rate(seconds: float) -> float:
    env = gym.make("WaterMaze-v0", **FAST)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    moves, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        _, _, terminated, truncated, _ = env.step(int(rng.integers(5)))
        moves += 1
        if terminated or truncated:
            env.reset()
    rate = moves / (time.perf_counter() - t0)
    env.close()
    return rate


def vector_rate(n: int, seconds: float) -> float:
    envs = gym.make_vec("WaterMaze-v0", num_envs=n, vectorization_mode="vector_entry_point", **FAST)
    rng = np.random.default_rng(0)
    envs.reset(seed=0)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        envs.step(rng.integers(0, 5, n))
        steps += 1
    rate = steps * n / (time.perf_counter() - t0)  # robot-moves (the reset steps count too, as in Gymnasium)
    envs.close()
    return rate


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=3.0)
    a = p.parse_args()
    single = single_rate(a.seconds)
    print(f"{'environment':32s} {'robot-moves/s':>14s} {'x single':>9s}")
    print(f"{'single WaterMaze-v0':32s} {single:14,.0f} {1.0:9.1f}")
    for n in (1, 16, 256):
        rate = vector_rate(n, a.seconds)
        print(f"{f'vector env, N = {n}':32s} {rate:14,.0f} {rate / single:9.1f}" + ("   target >= 10" if n == 256 else ""))


if __name__ == "__main__":
    main()

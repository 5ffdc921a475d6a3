"""Simulator speed: one move, one observe(), against the raw MuJoCo renderer, measured in one run.

    .venv/bin/python benchmarks/bench_sim.py [--moves N]
"""

from __future__ import annotations

import argparse
import math
import time

import watermaze_mj  # noqa: F401  (headless GL before mujoco)
import mujoco
import numpy as np

from watermaze_mj import WaterMaze


def median_ms(fn, n: int) -> float:
    times = []
    for _ in range(n):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times) * 1e3)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--moves", type=int, default=400)
    ap.add_argument("--frames", type=int, default=200)
    args = ap.parse_args()

    maze = WaterMaze(seed=0)
    rng = np.random.default_rng(0)
    maze.reset(observe=False)

    def one_move():
        if maze.move(int(rng.integers(5))).on_platform:
            maze.reset(observe=False)

    move_ms = median_ms(one_move, args.moves)
    steps = []
    for _ in range(100):
        steps.append(maze.move(int(rng.integers(5))).sim_time / maze.model.opt.timestep)
        if maze.on_platform:
            maze.reset(observe=False)
    step_ms = median_ms(lambda: mujoco.mj_step(maze.model, maze.data), 2000)

    maze.reset(pose=(5.0, 4.0, 0.5))
    cam = maze.config.cameras
    raw = mujoco.Renderer(maze.model, height=cam.height_px, width=cam.width)
    opt = mujoco.MjvOption()
    opt.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] = 0

    def raw_render(camera="cam_forward"):
        raw.update_scene(maze.data, camera=camera, scene_option=opt)
        raw.render()

    def raw_three():
        for camera in ("cam_left", "cam_forward", "cam_right"):
            raw_render(camera)

    observe_ms, raw_ms, three_ms = [], [], []
    for _ in range(10):  # interleaved rounds: all three see the same machine load
        observe_ms.append(median_ms(maze.observe, args.frames // 10))
        raw_ms.append(median_ms(raw_render, args.frames // 10))
        three_ms.append(median_ms(raw_three, args.frames // 10))
    raw.close()
    maze.close()
    obs, one, three = (float(np.median(v)) for v in (observe_ms, raw_ms, three_ms))
    print(f"move (turn + 0.5 m under physics): median {move_ms:.2f} ms "
          f"({np.median(steps):.0f} physics steps of {maze.model.opt.timestep * 1e3:.0f} ms; mj_step {step_ms * 1e3:.1f} us, "
          f"so physics is {np.median(steps) * step_ms / move_ms:.0%} of a move)   target < 5 ms")
    print(f"observe() 3 cameras {cam.width}x{cam.height_px}: median {obs:.2f} ms; raw mujoco.Renderer "
          f"update_scene + render, one camera: {one:.2f} ms, the three cameras back to back: {three:.2f} ms")
    print(f"observe / (3 raw renders back to back) = {obs / three:.2f}   target < 1.5;  "
          f"observe / (3 x one isolated raw render) = {obs / (3 * one):.2f}")


if __name__ == "__main__":
    main()

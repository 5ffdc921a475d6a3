"""The fast path for one robot: one analytic pose against the per-pose cost in a batch of 2000, one
kinematic move, and the fast single Gymnasium environment's steps/s, measured in one run.

    .venv/bin/python benchmarks/bench_fastpath.py [--rounds 7] [--no-compile]

Every pair is timed in interleaved rounds (each round times each variant once, on the same machine
load) and the medians over rounds are compared. Times are this process's CPU seconds
(``time.process_time``): what our code costs, not the time other processes take the cores on a
shared machine (the fixed 5,000 steps/s budget could not be compared with wall time under load). The numba kernels (watermaze_mj/analytic.py,
watermaze_mj/robot/kinematic.py) run against the numpy implementations they replaced
(tests/analytic_reference.py, tests/kinematic_reference.py), which give the same numbers bit for bit.
``--no-compile`` skips the two fresh processes that time the kernels' compilation and cache load.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))  # the numpy references

import gymnasium as gym  # noqa: E402

import watermaze_mj  # noqa: E402,F401  (registers WaterMazeFast-v0)
from watermaze_mj import Config  # noqa: E402
from watermaze_mj.analytic import AnalyticCamera  # noqa: E402
from watermaze_mj.experiments.sampling import draw_poses  # noqa: E402
from watermaze_mj.robot import KinematicMoves  # noqa: E402

from analytic_reference import NumpyAnalyticCamera  # noqa: E402
from kinematic_reference import NumpyKinematicMoves  # noqa: E402

BATCH = 2000
ENV_BUDGET_S = 1 / 5000  # the fast single environment's target: 5,000 steps/s


CLOCK = time.process_time


def _per_call(fn, calls: int) -> float:
    t = CLOCK()
    for i in range(calls):
        fn(i)
    return (CLOCK() - t) / calls


def _rounds(variants: dict, rounds: int) -> dict[str, float]:
    """Median seconds per call of each variant (name -> (fn(i), calls per round)), interleaved."""
    for fn, _ in variants.values():
        fn(0)  # warm: compiled, caches filled
    times: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(rounds):
        for name, (fn, calls) in variants.items():
            times[name].append(_per_call(fn, calls))
    return {k: float(np.median(v)) for k, v in times.items()}


def analytic_times(rounds: int) -> dict[str, float]:
    """Seconds per pose: one pose per call, and a batch of 2000 per call (divided by 2000)."""
    cfg = Config.default()
    cam, ref = AnalyticCamera(cfg), NumpyAnalyticCamera(cfg)
    poses = draw_poses(cfg, BATCH, seed=1)
    one = [poses[i : i + 1] for i in range(BATCH)]
    eight = [poses[i : i + 8] for i in range(0, BATCH, 8)]  # MazeVecEnv's robots per step
    t = _rounds({
        "kernel, one pose": (lambda i: cam.vectors(one[i % BATCH]), 2000),
        "kernel, 8 poses": (lambda i: cam.vectors(eight[i % len(eight)]), 500),
        "kernel, batch": (lambda i: cam.vectors(poses), 20),
        "numpy, one pose": (lambda i: ref.vectors(one[i % BATCH]), 200),
        "numpy, batch": (lambda i: ref.vectors(poses), 2),
    }, rounds)
    t["kernel, batch"] /= BATCH
    t["kernel, 8 poses"] /= 8
    t["numpy, batch"] /= BATCH
    return t


def move_times(rounds: int) -> dict[str, float]:
    """Seconds per robot of KinematicMoves.move: one robot per call, and a batch of 2000."""
    cfg = Config.default()
    km, ref = KinematicMoves(cfg), NumpyKinematicMoves(cfg)
    poses = draw_poses(cfg, BATCH, seed=2)
    actions = np.random.default_rng(2).integers(0, 5, BATCH)
    one = [(poses[i : i + 1], actions[i : i + 1]) for i in range(BATCH)]
    t = _rounds({
        "kernel, one robot": (lambda i: km.move(*one[i % BATCH]), 2000),
        "kernel, batch": (lambda i: km.move(poses, actions), 20),
        "numpy, one robot": (lambda i: ref.move(*one[i % BATCH]), 400),
        "numpy, batch": (lambda i: ref.move(poses, actions), 4),
    }, rounds)
    t["kernel, batch"] /= BATCH
    t["numpy, batch"] /= BATCH
    return t


def env_step_time(rounds: int, steps: int = 3000) -> float:
    """Median seconds per step of ``WaterMazeFast-v0`` (random actions, resets included)."""
    env = gym.make("WaterMazeFast-v0")
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    actions = rng.integers(0, 5, steps).tolist()

    def run() -> float:
        t = CLOCK()
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        return (CLOCK() - t) / steps

    run()
    per_step = float(np.median([run() for _ in range(rounds)]))
    env.close()
    return per_step


FIRST_CALL = """
import time, numpy as np
t = time.perf_counter()
from watermaze_mj import Config
from watermaze_mj.analytic import AnalyticCamera
from watermaze_mj.robot import KinematicMoves
t_import = time.perf_counter() - t
cfg = Config.default()
cam, km = AnalyticCamera(cfg), KinematicMoves(cfg)
t = time.perf_counter()
cam.vectors(np.array([[5.0, 4.0, 0.3]])); cam.boxes(np.array([[5.0, 4.0, 0.3]]))
km.move(np.array([[5.0, 4.0, 0.3]]), np.array([2])); km.ranges_fast(5.0, 4.0, 0.3)
print(t_import, time.perf_counter() - t)
"""


def first_call_times() -> tuple[tuple[float, float], tuple[float, float]]:
    """(import s, first calls s) in a new process: with an empty numba cache (compiling), then again
    with the cache it left (what each spawned worker pays)."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        runs = [subprocess.run([sys.executable, "-c", FIRST_CALL], env=env, check=True, capture_output=True,
                               text=True).stdout.split() for _ in range(2)]
    return tuple(tuple(float(v) for v in r) for r in runs)  # type: ignore[return-value]


def table_rows(rounds: int = 7) -> list[dict]:
    """The rows of the common benchmark table, measured now."""
    return _rows(analytic_times(rounds), env_step_time(rounds))


def _rows(a: dict[str, float], step: float) -> list[dict]:
    return [
        {"stage": "one analytic pose (numba kernel)", "ours_s": a["kernel, one pose"],
         "limit_s": a["kernel, batch"], "limit": "the same kernel's per-pose cost in a batch of 2000", "target": 5.0},
        {"stage": "fast single env step (WaterMazeFast-v0)", "ours_s": step, "limit_s": ENV_BUDGET_S,
         "limit": "200 us, i.e. 5,000 steps/s (a fixed budget, not measured)", "target": 1.0},
    ]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=7)
    p.add_argument("--no-compile", action="store_true", help="skip timing the kernels' compilation")
    args = p.parse_args()
    us = 1e6
    a = analytic_times(args.rounds)
    print(f"analytic camera, us per pose (median of {args.rounds} interleaved rounds):")
    print(f"  {'':10s} {'one pose':>9s} {'batch/pose':>11s} {'ratio':>6s}")
    for impl in ("kernel", "numpy"):
        one, batch = a[f"{impl}, one pose"], a[f"{impl}, batch"]
        print(f"  {impl:10s} {one * us:9.2f} {batch * us:11.2f} {one / batch:6.1f}")
    print(f"  kernel, 8 poses per call (MazeVecEnv's batch): {a['kernel, 8 poses'] * us:.2f} us per pose")
    print(f"  one pose: kernel / numpy batch per pose = {a['kernel, one pose'] / a['numpy, batch']:.2f}; "
          f"numpy / kernel = {a['numpy, one pose'] / a['kernel, one pose']:.0f} x")
    m = move_times(args.rounds)
    print("kinematic move (KinematicMoves.move), us per robot:")
    for impl in ("kernel", "numpy"):
        one, batch = m[f"{impl}, one robot"], m[f"{impl}, batch"]
        print(f"  {impl:10s} {one * us:9.2f} {batch * us:11.2f} {one / batch:6.1f}")
    if not args.no_compile:
        (imp0, first0), (imp1, first1) = first_call_times()
        print(f"first calls in a new process: {first0:.2f} s compiling (empty cache; import {imp0:.2f} s), "
              f"{first1:.2f} s from the cache (import {imp1:.2f} s)")
    rows = _rows(a, env_step_time(args.rounds))
    print(f"fast single env: {1 / rows[1]['ours_s']:,.0f} steps/s ({rows[1]['ours_s'] * us:.0f} us per step)")
    print()
    print(f"{'stage':42s} {'ours us':>9s} {'limit us':>9s} {'ratio':>6s} {'target':>7s}  limit")
    for r in rows:
        ratio = r["ours_s"] / r["limit_s"]
        print(f"{r['stage']:42s} {r['ours_s'] * us:9.2f} {r['limit_s'] * us:9.2f} {ratio:6.2f} {'<= ' + str(r['target']):>7s}"
              f"  {r['limit']}")


if __name__ == "__main__":
    main()

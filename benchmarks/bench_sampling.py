"""Perception datasets: the analytic path per core, and `watermaze sample --n N` on all cores for both paths.

    .venv/bin/python benchmarks/bench_sampling.py [--n 10000]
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

from watermaze_mj import Config
from watermaze_mj.analytic import AnalyticCamera
from watermaze_mj.experiments.sampling import draw_poses


def timed_sample(n: int, camera: str, out: Path) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "watermaze_mj.cli", "sample", "--n", str(n), "--out", str(out),
                    "--camera", camera], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=10_000)
    args = ap.parse_args()
    cfg = Config.default()
    cam = AnalyticCamera(cfg)
    poses = draw_poses(cfg, 20_000, seed=0)
    cam.vectors(poses[:512])
    best = min(_time(lambda: cam.vectors(poses)) for _ in range(3))
    print(f"analytic path, one process: {len(poses) / best:,.0f} poses/s   target > 20,000 per core")
    with tempfile.TemporaryDirectory() as tmp:
        ta = timed_sample(args.n, "analytic", Path(tmp) / "a.npz")
        tr = timed_sample(args.n, "rendered", Path(tmp) / "r.npz")
    print(f"watermaze sample --n {args.n} on {os.cpu_count()} cores (process start included): "
          f"rendered {tr:.1f} s, analytic {ta:.1f} s; rendered / analytic = {tr / ta:.0f}x")


def _time(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


if __name__ == "__main__":
    main()

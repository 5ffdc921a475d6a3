"""One BLAS thread per process (what the command line sets for --workers 1, infra/pool.blas_threads_here) against
OpenBLAS's default of one thread per core, for a run alone and for two runs side by side (a sweep: one
process per seed, as a researcher starts them by hand or from a scheduler).

    .venv/bin/python benchmarks/bench_blas_threads.py [--repeats 2]

Each run is ``watermaze reproduce --scale quick --sim kinematic --camera analytic --workers 1 --no-video
--no-table1 --seed S`` in a fresh folder (a SOFM trained, a random walk, TD's training and the test
episodes, all in its one process). "default" sets ``OPENBLAS_NUM_THREADS`` to the cores (what OpenBLAS
does when nothing is set, and what the command line leaves alone when the user sets it); "one" leaves the
variables unset, so the command line sets one (the run's ``--workers 1``). The wall seconds are the best of ``--repeats``; side by
side, the slower of the two.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def command(seed: int, out: Path) -> list[str]:
    return [sys.executable, "-m", "watermaze_mj.cli", "reproduce", "--scale", "quick", "--sim", "kinematic",
            "--camera", "analytic", "--workers", "1", "--no-video", "--no-table1", "--seed", str(seed),
            "--out", str(out)]


def timed(mode: str, seeds: list[int], tmp: Path) -> float:
    """Wall seconds until the last of ``seeds``' runs, started together, has ended."""
    env = {k: v for k, v in os.environ.items() if k not in VARIABLES}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    if mode == "default":
        env["OPENBLAS_NUM_THREADS"] = str(os.cpu_count() or 1)
    outs = [tmp / f"{mode}-{len(seeds)}-{s}" for s in seeds]
    for o in outs:
        shutil.rmtree(o, ignore_errors=True)
    t = time.perf_counter()
    procs = [subprocess.Popen(command(s, o), env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
             for s, o in zip(seeds, outs)]
    for p in procs:
        err = p.communicate()[1]
        if p.returncode != 0:
            raise SystemExit(f"a run failed ({p.returncode}):\n{err[-2000:]}")
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        timed("one", [0], tmp)  # compiled caches and imports warm
        rows = {}
        for mode in ("default", "one"):
            rows[mode] = [min(timed(mode, seeds, tmp) for _ in range(args.repeats)) for seeds in ([0], [0, 1])]
    cores = os.cpu_count()
    print(f"{cores} cores, load average {os.getloadavg()[0]:.2f} at the end")
    print("| BLAS threads per process | one run alone | two runs side by side |")
    print("|---|---|---|")
    for mode, label in (("default", f"{cores} (OpenBLAS's default)"), ("one", "1 (the command line's for --workers 1)")):
        print(f"| {label} | {rows[mode][0]:.1f} s | {rows[mode][1]:.1f} s |")
    print(f"| default / one | {rows['default'][0] / rows['one'][0]:.2f} | {rows['default'][1] / rows['one'][1]:.2f} |")


if __name__ == "__main__":
    main()

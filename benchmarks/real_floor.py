"""A finished run of the real path (physics + rendered) beside its floor at the stage limits, measured in
this process after the run, on the same machine and day.

    .venv/bin/python benchmarks/real_floor.py RUN_FOLDER [--wall SECONDS] [--cores N]

The run's work is counted from its files: its robot-moves as ``bench_floor.py`` counts them (test moves of
every ``results/*.json``, the random walks' transitions, ``max(sizes)`` moves per TD training) and its
rendered poses without a move (the vectors of ``cache/vectors-rendered-*.npz``: the SOFM's samples and Table
I's). The stage limits are ``make bench``'s (``bench_sim.py``): a move's physics steps in one
``mj_step(nstep)`` call with the model's sensors (the mean over a random walk's moves) and the three
cameras' raw ``mujoco.Renderer`` calls back to back. The floor is

    (robot-moves x (physics limit + render limit) + rendered poses x render limit) / cores,

what the run would take if each move cost only its physics steps and its three renders and every core were
busy all the time (perception, the navigators, the SOFM and the files cost nothing there). Printed: the
counts, the limits, the floor, the run's wall time (``--wall``, else the sum of its ``run.json`` timings)
and the ratio; with the training and evaluation stage alone beside the floor of its moves. (Not a
``bench_*.py``: it needs a finished run, so ``make bench-all`` leaves it out.)
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
if str(ROOT) not in sys.path:
    sys.path.insert(1, str(ROOT))

from bench_floor import robot_moves  # noqa: E402
from bench_sim import measure_moves, measure_observe  # noqa: E402

from watermaze_mj.experiments.sampling import load_samples  # noqa: E402


def rendered_poses(out: Path) -> int:
    """The poses rendered without a move: the rows of the run's cached rendered samples files (read by
    ``sampling.load_samples``, which refuses anything else)."""
    return sum(len(load_samples(p)[1]) for p in sorted((out / "cache").glob("vectors-rendered-*.npz")))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path, help="a finished run's folder (reproduce on the default path)")
    ap.add_argument("--wall", type=float, default=None, help="the run's wall seconds (default: run.json's timings)")
    ap.add_argument("--cores", type=int, default=os.cpu_count(), help="the cores it ran on (default: this machine's)")
    ap.add_argument("--moves", type=int, default=300, help="bench_sim.py's sample moves (default 300)")
    ap.add_argument("--rounds", type=int, default=7, help="bench_sim.py's rounds (default 7)")
    args = ap.parse_args()

    run = json.loads((args.run / "run.json").read_text())
    if (run.get("sim"), run.get("camera")) != ("physics", "rendered"):
        raise SystemExit(f"real_floor: {args.run} ran sim={run.get('sim')!r} camera={run.get('camera')!r}; "
                         "it needs the real path (physics, rendered)")
    timings = run["timings_s"]
    wall = args.wall if args.wall is not None else float(sum(timings.values()))
    moves = robot_moves(args.run)
    poses = rendered_poses(args.run)
    mv, ob = measure_moves(args.moves, args.rounds), measure_observe()
    physics, render = mv["limit", "wall"], ob["three"]
    floor = (moves["total"] * (physics + render) + poses * render) / args.cores
    stage = timings.get("training + evaluation")
    stage_floor = moves["total"] * (physics + render) / args.cores
    print(f"{args.run}: commit {run.get('commit', '?')[:7]}, seeds {run.get('seeds')}, {args.cores} cores, "
          f"load {os.getloadavg()[0]:.2f} at the limits' measurement")
    print(f"  robot-moves {moves['total']:,} (tests {moves['tests']:,}, walks {moves['walks']:,}, TD {moves['td']:,}); "
          f"rendered poses without a move {poses:,}")
    print(f"  stage limits: physics {physics * 1e3:.3f} ms a move (one mj_step(nstep) call, with sensors), "
          f"three raw renders {render * 1e3:.3f} ms; our move (PhysicsLocomotion.move) "
          f"{mv['locomotion', 'wall'] * 1e3:.3f} ms, observe() {ob['observe'] * 1e3:.3f} ms")
    print(f"  floor {floor:.0f} s ({floor / 60:.1f} min); the run {wall:.0f} s ({wall / 60:.1f} min): "
          f"{wall / floor:.2f} x")
    if stage is not None:
        print(f"  training + evaluation {stage:.0f} s against the floor of its moves {stage_floor:.0f} s: "
              f"{stage / stage_floor:.2f} x")
    print("  the run's stages (run.json): " + ", ".join(f"{k} {v:.0f} s" for k, v in timings.items()))


if __name__ == "__main__":
    main()

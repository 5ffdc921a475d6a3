"""Whole runs beside their floor: the robot-moves a run makes times the per-move cost of the fast path's
kernels alone, in a batch, measured in the same process, divided by the cores.

    .venv/bin/python benchmarks/bench_floor.py [--runs quick,paper-5,paper-20,sensitivity] [--keep DIR]
        [--json FILE] [--out docs/benchmarks.md] [--render FILE --out docs/benchmarks.md]

A run (``reproduce`` on the fast path without Table I or video, or the sensitivity study) is made in a
temporary folder, timed by the wall clock, and its robot-moves counted from what it wrote:

- test moves: ``moves_made`` of every ``results/*.json`` (each evaluation records its own);
- random walks: the transitions of each ``seed-*/transitions.npz``;
- TD training: ``max(sizes)`` moves for each ``seed-*/td*/done.json`` (one per seed and lambda);

and the same in each ``world-*/`` folder (the sensitivity study's world readings, runs of their own).

The kernels' cost per robot-move is one kinematic move (``KinematicMoves.move``), the analytic camera's
54-vectors (``AnalyticCamera.vectors``) and the SOFM's best-matching unit (``SOFM.winner``) of 2000
robots in one call each, from random poses, the median of rounds timed before and after the run (so that
the machine's load falls on both). The floor is moves x that cost / cores: what the run would take if
every move cost only its kernels and both cores were busy all the time. docs/scaling.md reports the
ratios and docs/speed.md where the rest goes.

First it prints the cost per robot-move of the parts runs are made of (:func:`per_move_costs`): test
episodes of three navigators in one lock step and TD's training of five seeds in one lock step, each
beside the kernels.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from watermaze_mj import Config  # noqa: E402
from watermaze_mj.analytic import AnalyticCamera  # noqa: E402
from watermaze_mj.config import SCALES  # noqa: E402
from watermaze_mj.experiments.maps import train_sofm  # noqa: E402
from watermaze_mj.experiments.sampling import draw_poses  # noqa: E402
from watermaze_mj.maze import FAST  # noqa: E402
from watermaze_mj.robot import KinematicMoves  # noqa: E402

BATCH = 2000
RUNS = ("quick", "paper-5", "paper-20", "sensitivity")
"""The runs: ``reproduce --scale quick`` (1 seed), ``--scale paper`` with 5 and with 20 seeds (the default
methods graph, td, hybrid, mdp; no deep RL), and ``experiment sensitivity`` with 10 seeds."""


def kernel_cost(cfg: Config, som, rounds: int = 7) -> float:
    """Median wall seconds per robot-move of the kernels in a batch of :data:`BATCH` (module docstring)."""
    moves, camera = KinematicMoves(cfg), AnalyticCamera(cfg)
    poses = draw_poses(cfg, BATCH, seed=3)
    actions = np.random.default_rng(3).integers(0, 5, BATCH)

    def once() -> None:
        new = moves.move(poses, actions)[0]
        som.winner(camera.vectors(new))

    once()  # compiled, caches warm
    times = []
    for _ in range(rounds):
        t = time.perf_counter()
        for _ in range(5):
            once()
        times.append((time.perf_counter() - t) / (5 * BATCH))
    return float(np.median(times))


def per_move_costs(cfg: Config, som, seeds: int = 5, td_moves: int = 10_000) -> dict[str, float]:
    """Wall seconds per robot-move, in this process, of the parts a run is made of: 1000 test episodes in
    one lock step (the graph and the mdp navigator after 1000 random-walk samples, the untrained TD), and
    TD's training of ``seeds`` seeds in one lock step (one robot, one map each), beside the kernels."""
    from watermaze_mj.experiments.training import (collect_transitions, evaluate, graph_of, mdp_of, td_navigator,
                                                   train_td_seeds)

    tr = collect_transitions(cfg, som, 1000, 0, FAST)
    out = {"kernels": kernel_cost(cfg, som)}
    for name, nav in (("graph", graph_of(cfg, tr)), ("mdp", mdp_of(cfg, tr)), ("td", td_navigator(cfg, som.n_nodes, 0))):
        t = time.perf_counter()
        eps = evaluate(cfg, som, nav, 1000, 0, FAST)
        out[f"evaluation, {name}"] = (time.perf_counter() - t) / sum(len(e.actions) for e in eps)
    soms = [som] + [train_sofm(cfg, s, "analytic") for s in range(1, seeds)]
    t = time.perf_counter()
    train_td_seeds(cfg, soms, td_moves, list(range(seeds)), FAST)
    out[f"TD training, {seeds} seeds"] = (time.perf_counter() - t) / (seeds * td_moves)
    return out


def robot_moves(out: Path) -> dict[str, int]:
    """The robot-moves a run made, from its files (module docstring)."""
    settings = json.loads((out / "settings.json").read_text())["settings"]
    sizes = settings.get("scale", settings.get("grid", {})).get("sizes") or [0]
    top = max(sizes)
    folders = [out, *sorted(out.glob("world-*"))]  # the sensitivity study's world readings: runs of their own
    tests = sum(json.loads(p.read_text())["moves_made"] for f in folders for p in (f / "results").glob("*.json"))
    walks = 0
    for p in (p for f in folders for p in f.glob("seed-*/transitions.npz")):
        with np.load(p, allow_pickle=False) as z:
            walks += len(z["actions"])
    td = top * sum(len(list(f.glob("seed-*/td*/done.json"))) for f in folders)
    return {"tests": tests, "walks": walks, "td": td, "total": tests + walks + td}


def run_one(name: str, cfg: Config, out: Path) -> float:
    """Make run ``name`` of ``cfg`` in ``out``; its wall seconds."""
    t = time.perf_counter()
    if name == "sensitivity":
        from watermaze_mj.pipelines.sensitivity import run_sensitivity

        run_sensitivity(cfg, out, seeds=10, backends=FAST, progress=False)
    else:
        from watermaze_mj.pipelines.reproduce import reproduce

        scale, seeds = {"quick": ("quick", 1), "paper-5": ("paper", 5), "paper-20": ("paper", 20)}[name]
        reproduce(cfg, SCALES[scale], out, seeds=seeds, backends=FAST, video=False, table1=False, progress=False)
    return time.perf_counter() - t


def measure(name: str, cfg: Config, som, keep: Path | None = None) -> dict:
    """Run ``name`` beside the kernels' cost (``som``: the map the kernels' winner uses)."""
    before = kernel_cost(cfg, som)
    tmp = Path(tempfile.mkdtemp(prefix=f"floor-{name}-"))
    try:
        wall = run_one(name, cfg, tmp / "run")
        moves = robot_moves(tmp / "run")
        timings = json.loads((tmp / "run" / "run.json").read_text()).get("timings_s", {})
        if keep is not None:
            shutil.copytree(tmp / "run", keep / name, dirs_exist_ok=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    after = kernel_cost(cfg, som)
    per_move = (before + after) / 2
    cores = os.cpu_count() or 1
    floor = moves["total"] * per_move / cores
    return {"run": name, "wall_s": wall, "moves": moves, "kernel_us": per_move * 1e6, "cores": cores,
            "floor_s": floor, "ratio": wall / floor, "timings_s": timings,
            "wall_us_per_move": wall * cores / moves["total"] * 1e6}


def table(rows: list[dict]) -> str:
    lines = ["| run | wall | robot-moves (tests + walks + TD) | kernels per move | floor | wall / floor |"
             " wall x cores per move |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        m = r["moves"]
        lines.append(f"| {r['run']} | {r['wall_s']:.1f} s | {m['total'] / 1e6:.2f} M ({m['tests'] / 1e6:.2f} + "
                     f"{m['walks'] / 1e6:.2f} + {m['td'] / 1e6:.2f}) | {r['kernel_us']:.2f} us | "
                     f"{r['floor_s']:.1f} s | {r['ratio']:.1f} | {r['wall_us_per_move']:.1f} us |")
    return "\n".join(lines)


SECTION = "## Whole runs beside their floor"


def section(costs: dict[str, float], rows: list[dict], load: float, cores: int, day: str) -> str:
    """The markdown section :func:`write_section` puts in docs/benchmarks.md."""
    per = "\n".join(f"| {k} | {v * 1e6:.1f} us | {v / costs['kernels']:.1f} |" for k, v in costs.items())
    return (f"{SECTION}\n\nWritten by `make bench` (`benchmarks/bench_floor.py --out docs/benchmarks.md`) on "
            f"{day}: {cores} cores, load average {load:.2f} when it started. Each run is made on "
            "the fast path without Table I or video; its floor is its robot-moves times the kernels' cost per "
            "robot-move in a batch of 2000, measured in the same process, divided by the cores "
            "(docs/speed.md says where the rest goes).\n\n"
            f"Per robot-move, one process:\n\n| part | cost | x the kernels |\n|---|---|---|\n{per}\n\n"
            f"{table(rows)}\n")


def write_section(path: Path, text: str) -> None:
    """Put ``text`` in ``path`` in place of its :data:`SECTION` (to the next ``## `` heading or the end), or
    at its end."""
    old = path.read_text() if path.exists() else ""
    start = old.find(SECTION)
    if start < 0:
        new = old.rstrip("\n") + ("\n\n" if old else "") + text
    else:
        end = old.find("\n## ", start + len(SECTION))
        new = old[:start] + text + (old[end:] if end >= 0 else "")
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(new)
    tmp.replace(path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", default=",".join(RUNS), help=f"comma-separated, of {', '.join(RUNS)}")
    ap.add_argument("--keep", type=Path, help="copy each run's folder here (for cmp with docs/results)")
    ap.add_argument("--json", type=Path, help="also write the rows as JSON here")
    ap.add_argument("--out", type=Path, help="write the results as the section of this markdown file "
                    "(docs/benchmarks.md in make bench)")
    ap.add_argument("--render", type=Path, help="make no runs: write --out from a file that --json wrote")
    args = ap.parse_args()
    if args.render is not None:
        if args.out is None:
            ap.error("--render needs --out")
        try:
            saved = json.loads(args.render.read_text())
            parts = [saved[k] for k in ("per_move_s", "runs", "load", "cores", "day")]
        except (OSError, ValueError, KeyError, TypeError) as e:
            ap.error(f"--render: {str(args.render)!r} is not a file that --json wrote ({type(e).__name__}: {e})")
        write_section(args.out, section(*parts))
        return
    names = [n.strip() for n in args.runs.split(",") if n.strip()]
    bad = [n for n in names if n not in RUNS]
    if bad:
        ap.error(f"--runs: unknown run {bad[0]!r}; choose from {', '.join(RUNS)}")
    load, day = os.getloadavg()[0], time.strftime("%Y-%m-%d")
    cfg = Config.default()
    som = train_sofm(cfg, 0, "analytic")
    costs = per_move_costs(cfg, som)
    print("per robot-move, one process:")
    for k, v in costs.items():
        print(f"  {k}: {v * 1e6:.1f} us ({v / costs['kernels']:.1f} x the kernels)")
    rows = []
    for name in names:
        rows.append(measure(name, cfg, som, args.keep))
        print(f"{name}: {rows[-1]['wall_s']:.1f} s wall, floor {rows[-1]['floor_s']:.1f} s, "
              f"ratio {rows[-1]['ratio']:.1f}", flush=True)
    print(f"\nload average {load:.2f} at the start, {os.cpu_count()} cores\n")
    print(table(rows))
    if args.json is not None:
        args.json.write_text(json.dumps({"per_move_s": costs, "runs": rows, "load": load, "cores": os.cpu_count(),
                                         "day": day}, indent=1))
    if args.out is not None:
        write_section(args.out, section(costs, rows, load, os.cpu_count(), day))


if __name__ == "__main__":
    main()

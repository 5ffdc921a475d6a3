"""How TD's settings were chosen (docs/navigation.md, "TD's settings, measured"), on the fast path.

    python benchmarks/td_settings.py lr            # the learning rate of each lambda
    python benchmarks/td_settings.py test-policy   # TD's test policy: untrained and trained, vs random

``lr``: for lambda in {0, 0.9, 1} and lr in {0.03, 0.1, 0.3}, 30,000 training moves on seeds 100
and 101 (outside the study's seeds 0..9); the score is the mean length of the training
episodes (exploring, epsilon 0.1) that end in the last third of the moves. Training
episodes, not test episodes: nothing of a Fig. 6 point is tuned on.

``test-policy``: one TD run of 100,000 moves per seed (the defaults, checkpoints 0, 1000,
3000, 10,000, 100,000), each checkpoint tested with 1000 episodes under each test policy,
paired by seed with the random policy (untrained) and with greedy (trained); 95 %
t-intervals over the seeds. ``--seeds 0,1,2,3,4`` (default) or any others.
Not a test: it takes minutes (lr: ~5, test-policy: ~7 on 2 cores).
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time

import numpy as np
from navigation import RandomNavigator
from scipy import stats

from watermaze_mj import Config
from watermaze_mj.analysis.episodes import summarise
from watermaze_mj.experiments.maps import train_sofm
from watermaze_mj.experiments.training import evaluate, train_td_seeds
from watermaze_mj.maze import FAST

POLICIES = [("greedy", {}), ("greedy-ties", {}), ("epsilon", {"test_epsilon": 0.1}), ("epsilon", {"test_epsilon": 0.3}),
            ("softmax", {"test_temperature": 0.02}), ("softmax", {"test_temperature": 0.05}),
            ("softmax", {"test_temperature": 0.1})]
SIZES = (0, 1000, 3000, 10_000, 100_000)


def interval(x) -> tuple[float, float, float]:
    x = np.asarray(x, float)
    h = stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x)) if len(x) > 1 else float("nan")
    return float(x.mean()), float(x.mean() - h), float(x.mean() + h)


def learning_rates(cfg: Config, seeds: list[int], moves: int) -> dict:
    soms = [train_sofm(cfg, s, "analytic") for s in seeds]
    out = {}
    print("| lambda | lr | late training episodes | mean moves | seconds |\n|---|---|---|---|---|")
    for lam in (0.0, 0.9, 1.0):
        for lr in (0.03, 0.1, 0.3):
            episodes = []
            t0 = time.perf_counter()
            train_td_seeds(cfg.replace(td={"lam": lam, "lr": lr}), soms, moves, seeds, FAST, on_episode=episodes.append)
            lengths = np.array([len(e.actions) for e in episodes])
            done = np.cumsum(lengths)
            late = lengths[(done > done[-1] * 2 / 3) & np.array([not e.truncated for e in episodes])]
            out[f"{lam:g},{lr:g}"] = {"lambda": lam, "lr": lr, "episodes": int(len(late)),
                                      "mean_moves": float(late.mean()), "seconds": time.perf_counter() - t0}
            print(f"| {lam:g} | {lr:g} | {len(late)} | {late.mean():.2f} | {time.perf_counter() - t0:.0f} |", flush=True)
    return out


def test_policies(cfg: Config, seeds: list[int], episodes: int) -> dict:
    soms = [train_sofm(cfg, s, "analytic") for s in seeds]
    runs = train_td_seeds(cfg, soms, max(SIZES), seeds, FAST, checkpoints=SIZES)
    random = [summarise(evaluate(cfg, m, RandomNavigator(m.n_nodes), episodes, s, FAST))["mean_moves"]
              for s, m in zip(seeds, soms)]
    out = {"random": random}
    for name, extra in POLICIES:
        label = name + "".join(f" {k}={v}" for k, v in extra.items())
        for size in SIZES:
            means = []
            for run, s, m in zip(runs, seeds, soms):
                nav = copy.deepcopy(run[size])
                nav.test_policy = name
                for key, value in extra.items():
                    setattr(nav, key, value)
                means.append(summarise(evaluate(cfg, m, nav, episodes, s, FAST))["mean_moves"])
            out[f"{label} @ {size}"] = means
            print(label, size, np.round(means, 2), file=sys.stderr, flush=True)
    r, lo, hi = interval(random)
    print(f"random: {r:.2f} [{lo:.2f}, {hi:.2f}] ({len(seeds)} seeds)\n")
    print("| test policy | untrained | - random (paired) | inside random's interval | "
          + " | ".join(f"{n:,} - greedy" for n in SIZES[1:]) + " |")
    print("|---|---|---|---|" + "---|" * (len(SIZES) - 1))
    for name, extra in POLICIES:
        label = name + "".join(f" {k}={v}" for k, v in extra.items())
        u = out[f"{label} @ 0"]
        d = interval(np.subtract(u, random))
        cells = []
        for n in SIZES[1:]:
            m, a, b = interval(np.subtract(out[f"{label} @ {n}"], out[f"greedy @ {n}"]))
            cells.append(f"{np.mean(out[f'{label} @ {n}']):.2f} ({m:+.2f} [{a:+.2f}, {b:+.2f}])")
        print(f"| {label} | {np.mean(u):.2f} | {d[0]:+.2f} [{d[1]:+.2f}, {d[2]:+.2f}] | "
              f"{'yes' if lo <= np.mean(u) <= hi else 'no'} | " + " | ".join(cells) + " |")
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("what", choices=("lr", "test-policy"))
    p.add_argument("--seeds", default=None, help="comma-separated (lr: 100,101; test-policy: 0,1,2,3,4)")
    p.add_argument("--moves", type=int, default=30_000, help="lr: training moves (default 30,000)")
    p.add_argument("--episodes", type=int, default=1000, help="test-policy: test episodes per point")
    p.add_argument("--json", default=None, help="also write the numbers to this JSON file")
    a = p.parse_args()
    cfg = Config.default()
    if a.what == "lr":
        out = learning_rates(cfg, [int(s) for s in (a.seeds or "100,101").split(",")], a.moves)
    else:
        out = test_policies(cfg, [int(s) for s in (a.seeds or "0,1,2,3,4").split(",")], a.episodes)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()

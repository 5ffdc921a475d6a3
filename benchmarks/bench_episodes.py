"""Test episodes on the maze: the fast path against the default path, and the cost of one
graph decision on the maze's own graph (decision table vs networkx replanning every move).

A 20 x 20 SOFM is trained on 10,000 analytic vectors; the graph navigator counts
``--transitions`` random-walk transitions (fast path). Then

1. ``--episodes`` test episodes (1000) on the fast path (kinematic + analytic,
   every episode's robot moved in lock step), in this process and with 2 workers;
2. ``--default-episodes`` (fewer) on the default path (physics + rendered), in
   this process; the per-move ratio of the two;
3. per decision, on the nodes the fast-path test episodes visited: the table's
   ``act`` vs ``plan_networkx`` (the paper's replanning), their ratio, and a check
   that both choose the same action on every node.

The same map serves both paths (what trained it does not change the timings).
Prints the figures and ratios measured in this one run; asserts nothing about speed.

    .venv/bin/python benchmarks/bench_episodes.py [--episodes 1000] [--default-episodes 50]
        [--transitions 20000] [--seed 0]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from navigation import GOAL
from watermaze_mj import Config
from watermaze_mj.analysis.episodes import summarise
from watermaze_mj.experiments.maps import train_sofm
from watermaze_mj.experiments.training import collect_transitions, evaluate, graph_of
from watermaze_mj.maze import FAST, Backends


def timed(call):
    """(result, wall seconds) of ``call()``."""
    t0 = time.perf_counter()
    out = call()
    return out, time.perf_counter() - t0


def run_path(cfg, som, graph, episodes: int, seed: int, backends: Backends, workers: int = 1) -> dict:
    """Wall time, moves and ms per move of ``episodes`` test episodes of ``graph``."""
    eps, wall = timed(lambda: evaluate(cfg, som, graph, episodes, seed, backends, workers=workers))
    moves = sum(len(e.actions) for e in eps)
    return {"episodes": eps, "wall": wall, "moves": moves, "ms_per_move": 1e3 * wall / moves,
            "mean": summarise(eps)["mean_moves"]}


def median_ms(call, items) -> float:
    """Median wall time (ms) of ``call(item)`` over ``items``."""
    times = []
    for item in items:
        t0 = time.perf_counter()
        call(item)
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def bench_decisions(graph, nodes: np.ndarray) -> dict:
    """Medians (ms) of one decision by the table and by networkx replanning; table rebuild."""
    rng = np.random.default_rng(0)
    graph.table  # built once, as `act` uses it
    table = median_ms(lambda k: graph.act(int(k), rng), nodes)
    graph.graph()  # networkx's graph is cached too; the search runs on every call
    replan = median_ms(lambda k: graph.plan_networkx(int(k)), nodes[:100])
    rebuild = median_ms(lambda _: (graph._invalidate(), graph.table), range(10))
    agree = bool(np.array_equal(graph.networkx_table(), graph.table.action))
    return {"table": table, "replan": replan, "rebuild": rebuild, "agree": agree}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=1000)
    p.add_argument("--default-episodes", type=int, default=50)
    p.add_argument("--transitions", type=int, default=20_000)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    cfg = Config.default()
    som, t_som = timed(lambda: train_sofm(cfg, a.seed, "analytic"))
    tr, t_collect = timed(lambda: collect_transitions(cfg, som, a.transitions, a.seed, FAST))
    graph = graph_of(cfg, tr)
    print(f"20x20 SOFM from 10,000 analytic vectors: {t_som:.1f} s; {a.transitions} transitions (fast path, "
          f"1 process): {t_collect:.1f} s = {1e3 * t_collect / a.transitions:.2f} ms each; "
          f"{graph.reachable_fraction():.0%} of nodes reach GOAL")
    fast = run_path(cfg, som, graph, a.episodes, a.seed, FAST)
    fast2 = run_path(cfg, som, graph, a.episodes, a.seed, FAST, workers=2)
    slow = run_path(cfg, som, graph, a.default_episodes, a.seed, Backends())
    print(f"\n{'path':38s} {'episodes':>8s} {'moves':>7s} {'wall s':>8s} {'ms/move':>8s} {'mean moves':>10s}")
    for name, r in (("fast (kinematic + analytic), 1 process", fast), ("fast, 2 workers", fast2),
                    ("default (physics + rendered), 1 proc.", slow)):
        print(f"{name:38s} {len(r['episodes']):8d} {r['moves']:7d} {r['wall']:8.1f} {r['ms_per_move']:8.2f} "
              f"{r['mean']:10.2f}")
    print(f"default / fast per move: {slow['ms_per_move'] / fast['ms_per_move']:.1f}x; "
          f"1000 episodes on the default path would take about "
          f"{slow['ms_per_move'] * fast['moves'] / 1e3:.0f} s in one process")
    nodes = np.concatenate([e.nodes[:-1] if e.success else e.nodes for e in fast["episodes"]])
    nodes = np.random.default_rng(0).choice(nodes[nodes != GOAL], 300)
    d = bench_decisions(graph, nodes)
    print(f"\none graph decision on the maze's graph ({a.transitions} transitions, nodes the test visited):")
    print(f"  decision table (act):        {d['table']:.4f} ms")
    print(f"  networkx replanning:         {d['replan']:.2f} ms   ({d['replan'] / d['table']:,.0f}x the table)")
    print(f"  table rebuild (one search):  {d['rebuild']:.2f} ms   (networkx replanning = "
          f"{d['replan'] / d['rebuild']:.1f} rebuilds)")
    print(f"  table and networkx choose the same action on every node: {d['agree']}")


if __name__ == "__main__":
    main()

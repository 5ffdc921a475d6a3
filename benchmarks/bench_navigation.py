"""Cost of one graph-navigator decision: the backward decision table vs networkx replanning.

A random graph of 400 nodes (a 20 x 20 SOFM) fed ~100,000 random transitions, about half
of them self-loops, the rest to grid neighbours chosen by the action, and GOAL from a
few nodes.  Prints medians (ms) and the ratios measured in this one run.

    .venv/bin/python benchmarks/bench_navigation.py [--transitions N] [--seed S]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from navigation import GOAL, GraphNavigator, TDNavigator
from navigation.graph import build_multigraph, decision_table

SIDE = 20
MOVES = np.array([(0, 1), (1, 1), (1, 0), (1, -1), (0, -1)])  # one grid step per action


def random_transitions(rng: np.random.Generator, n_transitions: int):
    """(nodes, actions, next_nodes) of a 20 x 20 grid world with GOAL near one corner.

    A hidden heading (one of four) turns each action's grid step, 30 % of moves are
    jittered by a cell, half are self-loops, and 15 % of moves from the corner reach GOAL.
    """
    n = SIDE * SIDE
    a = rng.integers(n, size=n_transitions)
    c = rng.integers(5, size=n_transitions)
    heading = rng.integers(4, size=n_transitions)  # hidden heading: the node does not know it
    rot = np.array([[[1, 0], [0, 1]], [[0, -1], [1, 0]], [[-1, 0], [0, -1]], [[0, 1], [-1, 0]]])
    delta = np.einsum("kij,kj->ki", rot[heading], MOVES[c])
    jitter = rng.integers(-1, 2, (n_transitions, 2))
    delta += np.where(rng.random((n_transitions, 1)) < 0.3, jitter, 0)
    row = np.clip(a // SIDE + delta[:, 0], 0, SIDE - 1)
    col = np.clip(a % SIDE + delta[:, 1], 0, SIDE - 1)
    b = row * SIDE + col
    b = np.where(rng.random(n_transitions) < 0.5, a, b)  # self-loops about half
    near_goal = (a // SIDE >= 15) & (a % SIDE >= 14)
    b = np.where(near_goal & (rng.random(n_transitions) < 0.15), GOAL, b)
    return a, c, b


def median_ms(call, repeats: int) -> float:
    """Median wall time of ``call()`` in milliseconds."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def bench_graph(nav: GraphNavigator, rng: np.random.Generator) -> dict[str, float]:
    """Medians (ms) of each way of deciding."""
    nodes = rng.integers(nav.n_nodes, size=200)
    act_rng = np.random.default_rng(0)
    nav.table  # build once
    it = iter(np.tile(nodes, 100))
    return {
        "table build (one backward search)": median_ms(
            lambda: decision_table(nav.counts, nav.normalisation), 7),
        "decision from the table (act)": median_ms(lambda: nav.act(next(it), act_rng), 2000),
        "networkx graph build": median_ms(
            lambda: build_multigraph(nav.counts, nav.normalisation), 3),
        "networkx replanning per move": median_ms(lambda: nav.plan_networkx(next(it)), 7),
        "networkx dijkstra_path, graph built fresh": median_ms(
            lambda: nav.plan_literal(next(it)), 5),
    }


def bench_td(rng: np.random.Generator) -> dict[str, float]:
    """Medians (ms) of TD act and observe (one move) in both update modes."""
    out = {}
    for update in ("episode", "online"):
        nav = TDNavigator(400, update=update)
        state = [0]

        def move():
            s = state[0]
            a = nav.act(s, rng)
            s2 = int(rng.integers(400))
            nav.observe(s, a, s2, 0.0)
            state[0] = s2
            if rng.random() < 0.02:
                nav.end_episode(False)
                state[0] = int(rng.integers(400))

        out[f"TD act + observe ({update})"] = median_ms(move, 5000)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--transitions", type=int, default=100_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    nav = GraphNavigator(SIDE * SIDE)
    nav.add_transitions(*random_transitions(rng, args.transitions))
    counts = nav.counts
    print(f"graph: {nav.n_nodes} nodes, {nav.n_transitions} transitions, "
          f"{np.count_nonzero(counts)} distinct edges, "
          f"{np.trace(counts.sum(axis=1)[:, :nav.n_nodes]) / nav.n_transitions:.0%} self-loops, "
          f"{nav.reachable_fraction():.0%} of nodes reach GOAL")
    results = bench_graph(nav, rng) | bench_td(rng)
    for name, ms in results.items():
        print(f"  {name:45s} {ms:10.4f} ms")
    table = results["decision from the table (act)"]
    replan = results["networkx replanning per move"]
    rebuild = results["table build (one backward search)"]
    print(f"ratio networkx replanning / table decision:           {replan / table:10.0f}x")
    both = replan / (rebuild + table)
    print(f"ratio networkx replanning / table rebuilt every move: {both:10.1f}x")


if __name__ == "__main__":
    main()

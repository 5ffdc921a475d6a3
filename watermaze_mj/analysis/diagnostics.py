"""Diagnostics of a Fig. 6 point: why a navigator does as it does at a training size.

- ``single_observation_share``: of the decisions, the share whose first move rests on one
  observation of (node, action) in the training data (the graph under Fig. 5's reading gives such
  an edge probability 1 and cost 0); for navigators that count transitions (graph, hybrid, mdp);
- ``trapped_share``: the share of episodes that repeat one (node, action) five times or more;
- ``avoidance_share``: the share of moves in which obstacle avoidance fired;
- ``training_self_share``: the share of the training data's moves that stayed in their node (the
  paper: "about half" of the transitions; it depends on the SOFM's size).
"""

from __future__ import annotations

import numpy as np

from navigation import GOAL

TRAPPED_REPEATS = 5


def _counts_of(nav) -> np.ndarray | None:
    for candidate in (nav, getattr(nav, "graph", None)):
        counts = getattr(candidate, "counts", None)
        if isinstance(counts, np.ndarray) and counts.ndim == 3:
            return counts
    return None


def diagnostics(episodes, nav, training_self_share: float | None = None) -> dict:
    """The diagnostics (module docstring) of test ``episodes`` of ``nav``."""
    nodes = np.concatenate([e.nodes[:-1] for e in episodes]) if episodes else np.empty(0, np.int64)
    actions = np.concatenate([e.actions for e in episodes]) if episodes else np.empty(0, np.int64)
    avoided = np.concatenate([e.avoided for e in episodes]) if episodes else np.empty(0, bool)
    counts = _counts_of(nav)
    single = None
    if counts is not None and len(nodes):
        known = nodes >= 0
        tried = counts.sum(axis=2)[nodes[known], actions[known]]
        single = float((tried == 1).mean()) if known.any() else None
    trapped = [_trapped(e.nodes[:-1], e.actions) for e in episodes]
    return {"single_observation_share": single,
            "trapped_share": float(np.mean(trapped)) if trapped else None,
            "avoidance_share": float(avoided.mean()) if len(avoided) else None,
            "training_self_share": training_self_share}


def _trapped(nodes: np.ndarray, actions: np.ndarray) -> bool:
    pairs = nodes[nodes != GOAL] * 5 + actions[nodes != GOAL]
    return bool(len(pairs) and np.bincount(pairs).max() >= TRAPPED_REPEATS)


def self_transition_share(nodes: np.ndarray, next_nodes: np.ndarray) -> float:
    """The share of moves (not onto the platform) that stayed in their node."""
    off = next_nodes != GOAL
    return float((nodes[off] == next_nodes[off]).mean()) if off.any() else float("nan")

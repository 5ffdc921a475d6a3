"""A hybrid of the two navigators: each acts where its own data vouch for it.

The paper's conclusion proposes combining the graph search (good with little,
evenly spread data) and TD (good where it has learned). At node ``s``:

1. the **graph**'s planned action, if it has a path to GOAL from ``s`` and has
   seen that first move ``(s, a)`` at least ``min_count`` times (a plan built on
   single observations is the graph's known failure with sparse data: an edge
   seen once has probability 1);
2. else **TD**'s greedy action, if TD's values at ``s`` have been updated in
   training (``learned[s]``: they differ from its initial random values);
3. else a uniform **random** action (what the graph does without a path).

Both parts keep their own training data: at training size N the graph has
counted the first N random-walk transitions and TD has made N training moves,
as in Fig. 6. The hybrid only tests (``learning`` is always False).
"""

from __future__ import annotations

import numpy as np

from navigation.base import N_ACTIONS, Navigator, check_node, check_nodes, check_rng
from navigation.graph import GraphNavigator
from navigation.td import TDNavigator
from navigation.errors import NavigatorError


class HybridNavigator(Navigator):
    kind = "hybrid"

    def __init__(self, graph: GraphNavigator, td: TDNavigator, learned: np.ndarray, min_count: int = 5) -> None:
        if graph.n_nodes != td.n_nodes:
            raise NavigatorError(f"the graph has {graph.n_nodes} nodes but TD has {td.n_nodes}; give parts of one SOFM")
        learned = np.asarray(learned, bool)
        if learned.shape != (td.n_nodes,):
            raise NavigatorError(f"learned must be ({td.n_nodes},) bools, got {learned.dtype} {learned.shape}")
        if isinstance(min_count, bool) or not isinstance(min_count, (int, np.integer)) or min_count < 1:
            raise NavigatorError(f"min_count must be an integer >= 1, got {min_count!r}")
        super().__init__(graph.n_nodes)
        self.graph, self.td, self.learned, self.min_count = graph, td, learned, int(min_count)
        self.graph.learning = self.td.learning = False
        self.learning = False
        table = graph.table
        tried = graph.counts.sum(axis=2)  # (n, 5): times each (node, action) was seen
        first = np.where(table.action >= 0, table.action, 0)
        self.use_graph = (table.action >= 0) & (tried[np.arange(graph.n_nodes), first] >= self.min_count)

    @classmethod
    def from_parts(cls, graph: GraphNavigator, td: TDNavigator, initial_q: np.ndarray, min_count: int = 5):
        """The hybrid of a graph and a trained TD, ``learned`` where TD's values left ``initial_q``."""
        return cls(graph, td, np.any(td.q != np.asarray(initial_q), axis=1), min_count)

    def act(self, node: int, rng: np.random.Generator) -> int:
        node = check_node(node, self.n_nodes)
        check_rng(rng)
        if self.use_graph[node]:
            return int(self.graph.table.action[node])
        if self.learned[node]:
            return self.td.act(node, rng)
        return int(rng.integers(N_ACTIONS))

    def act_many(self, nodes, rngs, **per_robot) -> np.ndarray:
        """:meth:`act` of many robots: the graph's look-ups in one gather, TD's nodes through its own
        ``act_many``, a uniform draw for the rest."""
        if per_robot:
            return super().act_many(nodes, rngs, **per_robot)
        nodes = check_nodes(nodes, self.n_nodes)
        out = self.graph.table.action[nodes].astype(np.int64)
        graph = self.use_graph[nodes]
        td = ~graph & self.learned[nodes]
        if td.any():
            k = np.flatnonzero(td)
            out[k] = self.td.act_many(nodes[k], [rngs[i] for i in k.tolist()])
        for i in np.flatnonzero(~graph & ~td).tolist():
            out[i] = int(check_rng(rngs[i]).integers(N_ACTIONS))
        return out

    def reset(self) -> None:
        self.td.reset()

    def end_episode(self, success: bool) -> None:
        self.td.end_episode(success)

    def shares(self) -> dict[str, float]:
        """Share of nodes decided by each part: graph, TD, random."""
        td = ~self.use_graph & self.learned
        return {"graph": float(self.use_graph.mean()), "td": float(td.mean()),
                "random": float((~self.use_graph & ~self.learned).mean())}

    def save(self, path: str) -> None:
        raise NavigatorError("a hybrid is not saved: save its graph and TD parts, and rebuild it with from_parts")

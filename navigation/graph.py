"""Navigator A of Busch et al. (2007): the attributed probabilistic graph.

Nodes are the SOFM nodes plus GOAL; an edge ``A --C--> B`` carries the probability of
reaching B from A by action C, counted from recorded transitions.  The robot takes the
first action of the most probable path to GOAL (Dijkstra on ``-log p``) and plans again
after every move; with no path to GOAL it acts at random.

The planners:

* the decision table (``plan``, used by ``act``): ONE backward search from GOAL gives,
  for every node, the best path probability and the first action; it is recomputed
  lazily after new data;
* per-move replanning with networkx (``plan_networkx``), the paper's method, using the
  same tie rule; and ``plan_literal``, ``networkx.dijkstra_path`` from the node on a
  freshly built graph (its path is most probable too, but its ties are networkx's own).

Tie rule (both planners): among the moves ``A --C--> B`` (``B != A``) that start a most
probable path -- ``cost(A, C, B) + dist(B) == dist(A)`` exactly, in float64, with
``dist`` the best ``-log`` probability to GOAL -- take the one whose ``B`` is the fewest
moves from GOAL along such moves, then the smallest action, then the smallest ``B``.
Following the rule from any node reaches GOAL (the move count drops by one per move),
even through edges of probability 1.

Internally GOAL is column ``n_nodes`` of the arrays; the public value is ``GOAL``.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import NamedTuple

import networkx as nx
import numpy as np

from navigation.base import (
    GOAL,
    N_ACTIONS,
    Navigator,
    check_action,
    check_choice,
    check_next_node,
    check_node,
    check_nodes,
    check_rng,
)
from navigation.errors import NavigatorError
from watermaze_common.artifacts import Array

UPDATES: tuple[str, ...] = ("move", "episode")
"""When observed moves are counted: ``"move"`` at once (default); ``"episode"`` when the episode
ends (``end_episode`` or the next ``reset``), so that the robot plans on a fixed map during a trial."""

NORMALISATIONS: tuple[str, ...] = ("state", "state-action", "pseudo-count")
"""How counts become edge probabilities (docs/navigation.md cites the paper for each):

- ``"state"`` (default): P = n(A,C,B) / n(A), n(A) "the total number of transitions from
  node A" -- the only formula the paper's text states;
- ``"state-action"``: P(B | A, C) = n(A,C,B) / n(A,C), the reading Fig. 5 suggests (an
  action seen once from A has probability 1);
- ``"pseudo-count"``: P = n(A,C,B) / (n(A,C) + alpha), Fig. 5's reading with a prior count
  ``alpha >= 0`` of unseen outcomes (``alpha = 0`` is ``"state-action"``)."""


class Plan(NamedTuple):
    """A planned path: ``(action, path, probability)``.

    ``action``: the first action (``0..4``), ``None`` when GOAL cannot be reached;
    ``path``: node ids from the start to ``GOAL`` inclusive (``[]`` when unreachable);
    ``probability``: the path's product of edge probabilities (``0.0`` when unreachable).
    """

    action: int | None
    path: list[int]
    probability: float


@dataclass(frozen=True)
class DecisionTable:
    """The result of one backward search; arrays indexed by node, GOAL at index n.

    ``dist`` (n+1,): ``-log`` of the best path probability to GOAL (inf: no path);
    ``hops`` (n+1,): moves of the path the tie rule follows (-1: no path);
    ``action`` (n,): first action (-1: no path);
    ``succ`` (n,): next node of that path, GOAL as index n (-1: no path).
    """

    dist: np.ndarray
    hops: np.ndarray
    action: np.ndarray
    succ: np.ndarray


# --- pure functions on count arrays -------------------------------------------------


@dataclass(frozen=True)
class Edges:
    """The observed moves ``A --C--> B`` as parallel arrays (m,), in (A, C, B) order.

    ``b`` is an array column (GOAL = n); ``prob`` = P(B | A, C) under the normalisation;
    ``cost`` = ``-log prob`` (+0.0 where prob is 1).  Every planner uses these floats.
    """

    n: int
    a: np.ndarray
    c: np.ndarray
    b: np.ndarray
    prob: np.ndarray
    cost: np.ndarray


def edge_list(counts: np.ndarray, normalisation: str, alpha: float = 1.0) -> Edges:
    """The edges of counts n(A, C, B), shape (n, 5, n+1), with probabilities and costs
    (``alpha``: the prior count of ``"pseudo-count"``)."""
    check_choice("normalisation", normalisation, NORMALISATIONS)
    a, c, b = np.unravel_index(np.flatnonzero(counts > 0), counts.shape)  # (A, C, B) order
    if normalisation == "state-action":
        denom = counts.sum(axis=2)[a, c]
    elif normalisation == "pseudo-count":
        denom = counts.sum(axis=2)[a, c] + alpha
    else:
        denom = counts.sum(axis=(1, 2))[a]
    prob = counts[a, c, b] / denom
    return Edges(counts.shape[0], a, c, b, prob, -np.log(prob) + 0.0)


def dense_probabilities(edges: Edges) -> np.ndarray:
    """(n, 5, n+1) P(B | A, C), zero where nothing was observed."""
    out = np.zeros((edges.n, N_ACTIONS, edges.n + 1))
    out[edges.a, edges.c, edges.b] = edges.prob
    return out


def backward_dijkstra(edges: Edges) -> np.ndarray:
    """(n+1,) best cost from every node to GOAL (index n): Dijkstra from GOAL, reversed edges.

    Over the cheapest action per (A, B), self-loops left out; each relaxation computes
    ``dist[B] + cost`` as networkx does, so both give bit-identical distances.
    """
    n = edges.n
    into = np.full((n + 1, n), np.inf)  # into[B, A]: cheapest move A -> B
    np.minimum.at(into, (edges.b, edges.a), edges.cost)
    into[np.arange(n), np.arange(n)] = np.inf
    heads, tails = np.nonzero(np.isfinite(into))
    costs, tails = into[heads, tails].tolist(), tails.tolist()
    starts = np.searchsorted(heads, np.arange(n + 2)).tolist()
    dist = [math.inf] * (n + 1)
    dist[n] = 0.0
    heap = [(0.0, n)]
    while heap:
        d, b = heapq.heappop(heap)
        if d > dist[b]:
            continue  # a stale entry
        for i in range(starts[b], starts[b + 1]):
            a, cand = tails[i], d + costs[i]
            if cand < dist[a]:
                dist[a] = cand
                heapq.heappush(heap, (cand, a))
    return np.array(dist)


def tight_moves(edges: Edges, dist: np.ndarray) -> np.ndarray:
    """(m,) bool: edge ``A --C--> B`` (B != A) starts a most probable path from A."""
    dist_a = dist[edges.a]
    return np.isfinite(dist_a) & (edges.a != edges.b) & (dist[edges.b] + edges.cost == dist_a)


def hops_to_goal(edges: Edges, tight: np.ndarray) -> np.ndarray:
    """(n+1,) fewest moves to GOAL along tight moves (breadth-first from GOAL); -1: none."""
    n = edges.n
    linked = np.zeros((n, n + 1), dtype=bool)
    linked[edges.a[tight], edges.b[tight]] = True
    hops = np.full(n + 1, -1, dtype=np.int64)
    hops[n] = 0
    frontier, level = np.array([n]), 0
    while frontier.size:
        level += 1
        frontier = np.flatnonzero(linked[:, frontier].any(axis=1) & (hops[:n] < 0))
        hops[frontier] = level
    return hops


def first_moves(edges: Edges, tight: np.ndarray, hops: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(action, succ), each (n,): the tight move minimising (hops[B], C, B); -1 where none."""
    a, c, b = edges.a[tight], edges.c[tight], edges.b[tight]
    order = np.lexsort((b, c, hops[b], a))  # last key sorts first
    nodes, first = np.unique(a[order], return_index=True)
    action = np.full(edges.n, -1, dtype=np.int64)
    succ = np.full(edges.n, -1, dtype=np.int64)
    action[nodes], succ[nodes] = c[order][first], b[order][first]
    return action, succ


def decision_table(counts: np.ndarray, normalisation: str, alpha: float = 1.0) -> DecisionTable:
    """Best path probability and first action for every node, from ONE backward search."""
    edges = edge_list(counts, normalisation, alpha)
    dist = backward_dijkstra(edges)
    tight = tight_moves(edges, dist)
    hops = hops_to_goal(edges, tight)
    action, succ = first_moves(edges, tight, hops)
    return DecisionTable(dist=dist, hops=hops, action=action, succ=succ)


# --- networkx planners ----------------------------------------------------------------


def _label(col: int, n: int) -> int:
    """Public node id of array column ``col`` (column n is GOAL)."""
    return GOAL if col == n else int(col)


def build_multigraph(counts: np.ndarray, normalisation: str, alpha: float = 1.0) -> nx.MultiDiGraph:
    """The attributed graph: one edge ``A -> B`` with key C per observed (A, C, B).

    Edge attributes: ``prob`` and ``cost`` (= -log prob, the same floats as the table's).
    Nodes: ``0..n-1`` and ``GOAL``.
    """
    e = edge_list(counts, normalisation, alpha)
    graph = nx.MultiDiGraph()
    graph.add_nodes_from([*range(e.n), GOAL])
    graph.add_edges_from(
        (int(a), _label(b, e.n), int(c), {"prob": float(p), "cost": float(w)})
        for a, c, b, p, w in zip(e.a, e.c, e.b, e.prob, e.cost)
    )
    return graph


def networkx_choices(graph: nx.MultiDiGraph) -> tuple[dict, dict]:
    """(dist, choice) by networkx, with the module's tie rule.

    ``dist[node]``: best cost to GOAL (reachable nodes only), from
    ``single_source_dijkstra_path_length`` on the reversed graph; ``choice[node]`` =
    ``(action, next_node)``.
    """
    dist = nx.single_source_dijkstra_path_length(graph.reverse(copy=False), GOAL, weight="cost")
    tight = [
        (u, v, c) for u, v, c, w in graph.edges(keys=True, data="cost")
        if u != v and u in dist and v in dist and dist[v] + w == dist[u]
    ]
    linked = nx.DiGraph()
    linked.add_node(GOAL)
    linked.add_edges_from((v, u) for u, v, _ in tight)  # reversed: GOAL -> ...
    hops = nx.single_source_shortest_path_length(linked, GOAL)
    last = graph.number_of_nodes()  # GOAL sorts after every node, as column n does
    choice: dict[int, tuple[int, int]] = {}
    best: dict[int, tuple[int, int, int]] = {}
    for u, v, c in tight:
        key = (hops[v], c, last if v == GOAL else v)
        if u not in best or key < best[u]:
            best[u], choice[u] = key, (c, v)
    return dist, choice


def _follow(start: int, step, n: int) -> list[int]:
    """Node ids from ``start`` to GOAL, ``step(node) -> next node`` (at most ``n`` moves)."""
    path = [start]
    while path[-1] != GOAL:
        if len(path) > n:
            raise RuntimeError(
                f"the planned path from node {start} does not reach GOAL: {path[:8]}..."
            )
        path.append(step(path[-1]))
    return path


def literal_plan(counts: np.ndarray, normalisation: str, node: int, alpha: float = 1.0) -> Plan:
    """``networkx.dijkstra_path`` from ``node`` to GOAL on a freshly built DiGraph.

    Parallel edges ``A -> B`` are merged keeping the most probable action (smallest
    action on ties); self-loops are left out.  The path is a most probable one; its
    ties are networkx's own.
    """
    e = edge_list(counts, normalisation, alpha)
    graph = nx.DiGraph()
    graph.add_nodes_from([*range(e.n), GOAL])
    for a, c, b, p, w in zip(e.a, e.c, e.b, e.prob, e.cost):
        u, v = int(a), _label(b, e.n)
        if u != v and (not graph.has_edge(u, v) or p > graph[u][v]["prob"]):
            graph.add_edge(u, v, action=int(c), prob=float(p), cost=float(w))
    try:
        path = nx.dijkstra_path(graph, node, GOAL, weight="cost")
    except nx.NetworkXNoPath:
        return Plan(None, [], 0.0)
    edges = list(zip(path, path[1:]))
    prob = math.prod(graph.edges[uv]["prob"] for uv in edges)
    return Plan(graph.edges[edges[0]]["action"], path, prob)


# --- the navigator ----------------------------------------------------------------------


class GraphNavigator(Navigator):
    """Navigator A: counts transitions, plans the most probable path to GOAL.

    ``n_nodes``: SOFM nodes; ``normalisation``: ``"state"`` (default), ``"state-action"`` or
    ``"pseudo-count"`` with the prior count ``alpha`` (see ``NORMALISATIONS``); ``update``:
    ``"move"`` (default) or ``"episode"`` (see ``UPDATES``).  Counts are a dense int64 array
    ``(n_nodes, 5, n_nodes + 1)`` (GOAL last): 6.4 MB for 400 nodes.
    ``act`` never explores: it takes the planned action, or a random one (from ``rng``)
    where no path exists.  ``learning = False`` freezes the counts.
    """

    kind = "graph"

    def __init__(self, n_nodes: int, normalisation: str = "state", update: str = "move", alpha: float = 1.0) -> None:
        super().__init__(n_nodes)
        self.normalisation = check_choice("normalisation", normalisation, NORMALISATIONS)
        if isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or not (math.isfinite(alpha) and alpha >= 0):
            raise NavigatorError(f"alpha (the prior count) must be a finite number >= 0, got {alpha!r}")
        self.alpha = float(alpha)
        self.update = check_choice("update", update, UPDATES)
        self._counts = np.zeros((self.n_nodes, N_ACTIONS, self.n_nodes + 1), dtype=np.int64)
        self._pending: list[tuple[int, int, int]] = []
        self._invalidate()

    # data

    @property
    def counts(self) -> np.ndarray:
        """Read-only view of n(A, C, B), shape (n_nodes, 5, n_nodes + 1), GOAL last."""
        view = self._counts.view()
        view.flags.writeable = False
        return view

    @property
    def n_transitions(self) -> int:
        """Number of recorded transitions."""
        return int(self._counts.sum())

    def _learn(self, node: int, action: int, next_node: int, reward: float) -> None:
        if self.update == "episode":
            self._pending.append((node, action, self._col(next_node)))
            return
        self._counts[node, action, self._col(next_node)] += 1
        self._invalidate()

    def end_episode(self, success: bool) -> None:
        """In ``"episode"`` mode, count the episode's observed moves now."""
        if self._pending:
            a, c, b = np.array(self._pending, dtype=np.int64).T
            np.add.at(self._counts, (a, c, b), 1)
            self._pending = []
            self._invalidate()

    def reset(self) -> None:
        """Start an episode (an unfinished one is counted first, in ``"episode"`` mode)."""
        self.end_episode(False)

    def add_transitions(self, nodes, actions, next_nodes) -> None:
        """Record many transitions at once (arrays of equal length; GOAL allowed in next_nodes).

        A bulk ``observe`` for training from stored data; it records whatever ``learning`` is.
        """
        a, c, b = (np.asarray(x).reshape(-1) for x in (nodes, actions, next_nodes))
        if not (a.shape == c.shape == b.shape):
            raise NavigatorError(
                "nodes, actions and next_nodes must have equal lengths, "
                f"got {a.size}, {c.size}, {b.size}"
            )
        self._check_bulk(a, c, b)
        np.add.at(self._counts, (a, c, np.where(b == GOAL, self.n_nodes, b)), 1)
        self._invalidate()

    def _check_bulk(self, a: np.ndarray, c: np.ndarray, b: np.ndarray) -> None:
        """Check each array with the scalar checks on its first bad entry."""
        for array in (a, c, b):
            if array.size and not np.issubdtype(array.dtype, np.integer):
                raise NavigatorError(f"transitions must be integer arrays, got {array.dtype}")
        bad_a = (a < 0) | (a >= self.n_nodes)
        bad_c = (c < 0) | (c >= N_ACTIONS)
        bad_b = ((b < 0) & (b != GOAL)) | (b >= self.n_nodes)
        for bad, values, check in ((bad_a, a, self._node), (bad_c, c, check_action),
                                   (bad_b, b, self._next)):
            if bad.any():
                check(int(values[np.argmax(bad)]))

    def _node(self, value: int) -> int:
        return check_node(value, self.n_nodes)

    def _next(self, value: int) -> int:
        return check_next_node(value, self.n_nodes)

    def _col(self, next_node: int) -> int:
        return self.n_nodes if next_node == GOAL else next_node

    def _invalidate(self) -> None:
        self._table: DecisionTable | None = None
        self._graph: nx.MultiDiGraph | None = None

    def probabilities(self) -> np.ndarray:
        """(n_nodes, 5, n_nodes + 1) edge probabilities under ``normalisation``."""
        return dense_probabilities(self.edges())

    def edges(self) -> Edges:
        """The observed moves with their probabilities and ``-log`` costs."""
        return edge_list(self._counts, self.normalisation, self.alpha)

    # planning

    @property
    def table(self) -> DecisionTable:
        """The decision table, recomputed after new data (one backward search)."""
        if self._table is None:
            self._table = decision_table(self._counts, self.normalisation, self.alpha)
        return self._table

    def act(self, node: int, rng: np.random.Generator) -> int:
        """The table's first action for ``node``; a uniform random action if no path."""
        node = self._node(node)
        check_rng(rng)
        action = int(self.table.action[node])
        return action if action >= 0 else int(rng.integers(N_ACTIONS))

    def act_many(self, nodes, rngs, **per_robot) -> np.ndarray:
        """:meth:`act` of many robots: one look-up in the table, a draw only where there is no path."""
        if per_robot:
            return super().act_many(nodes, rngs, **per_robot)
        out = self.table.action[check_nodes(nodes, self.n_nodes)].astype(np.int64)
        for i in np.flatnonzero(out < 0).tolist():
            out[i] = int(check_rng(rngs[i]).integers(N_ACTIONS))
        return out

    def plan(self, node: int) -> Plan:
        """The most probable path from ``node`` by the decision table (the tie rule's path)."""
        node = self._node(node)
        t = self.table
        if t.action[node] < 0:
            return Plan(None, [], 0.0)
        path = _follow(node, lambda a: _label(t.succ[a], self.n_nodes), self.n_nodes)
        return Plan(int(t.action[node]), path, math.exp(-t.dist[node]))

    def plan_networkx(self, node: int) -> Plan:
        """Per-move replanning with networkx (the paper's method), same tie rule as ``plan``.

        The graph is cached until new data; the search runs on every call.
        """
        node = self._node(node)
        dist, choice = networkx_choices(self.graph())
        if node not in choice:
            return Plan(None, [], 0.0)
        path = _follow(node, lambda a: choice[a][1], self.n_nodes)
        return Plan(choice[node][0], path, math.exp(-dist[node]))

    def networkx_table(self) -> np.ndarray:
        """(n_nodes,) first actions of networkx replanning for every node (-1: no path)."""
        _, choice = networkx_choices(self.graph())
        return np.array([choice.get(a, (-1, None))[0] for a in range(self.n_nodes)])

    def plan_literal(self, node: int) -> Plan:
        """``networkx.dijkstra_path`` from ``node`` on a graph built fresh for this call."""
        return literal_plan(self._counts, self.normalisation, self._node(node), self.alpha)

    def graph(self) -> nx.MultiDiGraph:
        """The attributed networkx multigraph (cached until new data)."""
        if self._graph is None:
            self._graph = build_multigraph(self._counts, self.normalisation, self.alpha)
        return self._graph

    # queries for reports

    def has_path(self, node: int) -> bool:
        """True when ``act`` plans from ``node``; False when it falls back to a random action."""
        return bool(self.table.action[self._node(node)] >= 0)

    def path_probability(self, node: int) -> float:
        """Probability of the best path from ``node`` to GOAL (0.0 when none)."""
        return math.exp(-self.table.dist[self._node(node)])

    def reachable_fraction(self) -> float:
        """Fraction of nodes with a path to GOAL (decisions by planning, not at random)."""
        return float(np.mean(self.table.action >= 0))

    # persistence

    def _meta(self) -> dict:
        return {"n_nodes": self.n_nodes, "normalisation": self.normalisation, "update": self.update,
                "alpha": self.alpha}

    def _arrays(self) -> dict[str, np.ndarray]:
        return {"counts": self._counts}

    ARRAYS = {"counts": Array(dtype=np.integer, nonnegative=True)}

    @classmethod
    def _from_header(cls, name: str, header: dict) -> "GraphNavigator":
        return cls(header["n_nodes"], header.get("normalisation", "state-action"), header.get("update", "move"),
                   header.get("alpha", 1.0))  # (files of version 1 before the normalisations: Fig. 5's reading)

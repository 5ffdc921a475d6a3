"""A model-based navigator beyond the paper: the learned transition model, solved exactly for the
fewest expected moves to GOAL under the episode's cap of moves.

The model is the graph navigator's counts with a prior: from node A, action C leads to B with

    P(B | A, C) = (n(A,C,B) + alpha q(B | A)) / (n(A,C) + alpha),

``q(B | A) = n(A,B) / n(A)`` being where any action from A was seen to lead (a never-tried action
is taken to behave like A's average), and a never-seen node staying where it is. The episode's
count is its moves on reaching GOAL, else the cap H (``horizon``, the 50 moves of an episode), so
with k moves left the expected count still to come is, by finite-horizon value iteration,

    J_0(A) = 0,    J_k(A) = min_C [ 1 + sum_{B != GOAL} P(B | A, C) J_{k-1}(B) ]

(a miss costs the moves that remain, which is what the cap makes it cost). ``act`` takes the
minimising action for the moves left in the episode from the precomputed table ``Q[k, A, C]``
(replanning after every move costs a lookup), ties broken at random; where the model knows
nothing (all actions equal) that is a random action, as the graph's fallback.
"""

from __future__ import annotations

import math

import numpy as np

from navigation.base import (GOAL, N_ACTIONS, Navigator, check_action, check_next_node, check_node, check_nodes,
                             check_rng)
from navigation.errors import NavigatorError
from watermaze_common.artifacts import Array

TIE = 1e-9
"""Expected counts closer than this are ties."""


def model(counts: np.ndarray, alpha: float) -> np.ndarray:
    """(n, 5, n+1) P(B | A, C) of counts n(A, C, B) (GOAL last) with prior count ``alpha`` (module
    docstring). Rows sum to 1."""
    n = counts.shape[0]
    counts = counts.astype(np.float64)
    by_node = counts.sum(axis=1)  # n(A, B)
    total = by_node.sum(axis=1, keepdims=True)  # n(A)
    q = np.where(total > 0, by_node / np.maximum(total, 1), 0.0)
    q[np.arange(n), np.arange(n)] += (total[:, 0] == 0)  # a never-seen node: it stays where it is
    tried = counts.sum(axis=2, keepdims=True)  # n(A, C)
    prior = np.broadcast_to(q[:, None, :], counts.shape)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = (counts + alpha * prior) / (tried + alpha)
    return np.where(tried + alpha > 0, p, prior)  # alpha = 0 and an untried action: the prior


def value_iteration(p: np.ndarray, horizon: int) -> np.ndarray:
    """Q[k, A, C] for k = 0..horizon moves left: the expected count still to come after taking C in A
    (Q[0] = 0: no move left). ``p``: (n, 5, n+1) transition probabilities, GOAL last."""
    n = p.shape[0]
    q = np.zeros((horizon + 1, n, N_ACTIONS))
    j = np.zeros(n)  # J_{k-1}(B) for B != GOAL; J(GOAL) = 0
    to_nodes = p[:, :, :n]
    for k in range(1, horizon + 1):
        q[k] = 1.0 + to_nodes @ j
        j = q[k].min(axis=1)
    return q


def _least(q: np.ndarray, rng: np.random.Generator) -> int:
    """The action of least expected moves ``q`` (5,), ties (within :data:`TIE`) broken with ``rng``."""
    best = np.flatnonzero(q <= q.min() + TIE)
    return int(best[0]) if len(best) == 1 else int(best[rng.integers(len(best))])


class MDPNavigator(Navigator):
    """The learned model solved by value iteration (module docstring).

    ``n_nodes``: SOFM nodes; ``horizon``: the most moves of an episode (50); ``alpha``: the prior
    count (>= 0; 0 is the counts alone). Learns by counting like the graph navigator (``observe``
    while ``learning``, or ``add_transitions``); the table is recomputed after new data.
    """

    kind = "mdp"
    uses_moves_left = True

    def __init__(self, n_nodes: int, horizon: int = 50, alpha: float = 1.0) -> None:
        super().__init__(n_nodes)
        if isinstance(horizon, bool) or not isinstance(horizon, (int, np.integer)) or horizon < 1:
            raise NavigatorError(f"horizon must be an integer >= 1 (the moves of an episode), got {horizon!r}")
        if isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or not (math.isfinite(alpha) and alpha >= 0):
            raise NavigatorError(f"alpha (the prior count) must be a finite number >= 0, got {alpha!r}")
        self.horizon, self.alpha = int(horizon), float(alpha)
        self._counts = np.zeros((self.n_nodes, N_ACTIONS, self.n_nodes + 1), dtype=np.int64)
        self._q: np.ndarray | None = None
        self._moves = 0

    # data

    @property
    def counts(self) -> np.ndarray:
        view = self._counts.view()
        view.flags.writeable = False
        return view

    def _learn(self, node: int, action: int, next_node: int, reward: float) -> None:
        self._counts[node, action, self.n_nodes if next_node == GOAL else next_node] += 1
        self._q = None

    def add_transitions(self, nodes, actions, next_nodes) -> None:
        """Count many transitions at once (arrays of equal length; GOAL allowed in next_nodes)."""
        a, c, b = (np.asarray(x).reshape(-1) for x in (nodes, actions, next_nodes))
        if not (a.shape == c.shape == b.shape):
            raise NavigatorError(f"nodes, actions and next_nodes must have equal lengths, got {a.size}, {c.size}, {b.size}")
        bad_a = (a < 0) | (a >= self.n_nodes)
        bad_c = (c < 0) | (c >= N_ACTIONS)
        bad_b = ((b < 0) & (b != GOAL)) | (b >= self.n_nodes)
        for bad, values, check in ((bad_a, a, lambda v: check_node(v, self.n_nodes)), (bad_c, c, check_action),
                                   (bad_b, b, lambda v: check_next_node(v, self.n_nodes))):
            if bad.any():
                check(int(values[np.argmax(bad)]))
        np.add.at(self._counts, (a, c, np.where(b == GOAL, self.n_nodes, b)), 1)
        self._q = None

    # planning

    @property
    def table(self) -> np.ndarray:
        """Q[k, A, C] (module docstring), recomputed after new data."""
        if self._q is None:
            self._q = value_iteration(model(self._counts, self.alpha), self.horizon)
        return self._q

    def expected_moves(self, node: int, moves_left: int | None = None) -> float:
        """The expected count still to come from ``node`` with ``moves_left`` (default the horizon)."""
        k = self.horizon if moves_left is None else int(moves_left)
        return float(self.table[k, check_node(node, self.n_nodes)].min())

    def reset(self) -> None:
        self._moves = 0

    def act(self, node: int, rng: np.random.Generator, moves_left: int | None = None) -> int:
        """The action with the fewest expected moves for the moves left in this episode:
        ``moves_left`` as the runner gives it (``uses_moves_left``), else counted here since
        ``reset`` (one episode at a time); clipped to ``1..horizon``."""
        node = check_node(node, self.n_nodes)
        check_rng(rng)
        if moves_left is None:
            moves_left = self.horizon - self._moves
        elif isinstance(moves_left, bool) or not isinstance(moves_left, (int, np.integer)):
            raise NavigatorError(f"moves_left must be an integer, got {moves_left!r}")
        k = min(max(1, int(moves_left)), self.horizon)
        self._moves += 1
        return _least(self.table[k, node], rng)

    def act_many(self, nodes, rngs, moves_left=None, **per_robot) -> np.ndarray:
        """:meth:`act` of many robots, each at its own ``moves_left``: their rows of the table in one
        gather, a draw only where actions tie."""
        if moves_left is None:  # the navigator's own clock, robot by robot
            return super().act_many(nodes, rngs, **per_robot)
        if per_robot:
            return super().act_many(nodes, rngs, moves_left=moves_left, **per_robot)
        nodes = check_nodes(nodes, self.n_nodes)
        k = np.clip(np.asarray(moves_left, np.int64), 1, self.horizon)
        self._moves += len(nodes)
        q = self.table[k, nodes]  # (m, 5)
        near = q <= q.min(axis=1, keepdims=True) + TIE
        out = near.argmax(axis=1).astype(np.int64)  # the one action where there is no tie
        ties = np.flatnonzero(near.sum(axis=1) > 1)
        for i, row in zip(ties.tolist(), near[ties].tolist()):  # _least's draw, from the same near row
            best = [a for a, b in enumerate(row) if b]
            out[i] = best[int(check_rng(rngs[i]).integers(len(best)))]
        return out

    # persistence

    def _meta(self) -> dict:
        return {"n_nodes": self.n_nodes, "horizon": self.horizon, "alpha": self.alpha}

    def _arrays(self) -> dict[str, np.ndarray]:
        return {"counts": self._counts}

    ARRAYS = {"counts": Array(dtype=np.integer, nonnegative=True)}

    @classmethod
    def _from_header(cls, name: str, header: dict) -> "MDPNavigator":
        return cls(header["n_nodes"], header["horizon"], header["alpha"])

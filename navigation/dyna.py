"""A navigator that learns from its own few trials: the mdp navigator's model, learned online from its
own moves, optimistic where it has not tried an action (R-max), re-planned after every move.

The model is :mod:`navigation.mdp`'s, from the navigator's own counts n(A, C, B) (GOAL counted like a
node, so the goal is learned when the platform is first found). Where a (node, action) has been tried
fewer than ``known`` times, the plan does not use the model but an optimistic guess, after R-max
(Brafman & Tennenholtz 2002): the action is taken to reach the platform within ``optimism`` moves (1:
at once, the most a move can earn), so with ``k`` moves left the expected count still to come is

    Q_k(A, C) = min(optimism, k)                                 (A, C) untried
    Q_k(A, C) = 1 + sum_{B != GOAL} P(B | A, C) J_{k-1}(B)       otherwise,   J_k(A) = min_C Q_k(A, C)

which makes the robot try what it has not tried, nearest first, until what it has tried leads to the
platform in fewer moves than the guess. Every move it learns from changes the counts, and the next
``act`` plans again on them (finite-horizon value iteration over the 50 moves of an episode: a few
milliseconds for a 20 x 20 map). It learns while ``learning`` (its own trials); tested with learning
off it acts on the counts it has, its untried actions still optimistic.
"""

from __future__ import annotations

import math

import numpy as np

from navigation.base import N_ACTIONS
from navigation.errors import NavigatorError
from navigation.mdp import MDPNavigator, model


def optimistic_value_iteration(p: np.ndarray, untried: np.ndarray, horizon: int, optimism: float) -> np.ndarray:
    """Q[k, A, C] for k = 0..horizon moves left (module docstring). ``p``: (n, 5, n+1) transition
    probabilities (GOAL last); ``untried``: (n, 5) bool, the pairs planned optimistically."""
    n = p.shape[0]
    q = np.zeros((horizon + 1, n, N_ACTIONS))
    j = np.zeros(n)
    to_nodes = p[:, :, :n]
    for k in range(1, horizon + 1):
        q[k] = 1.0 + to_nodes @ j
        q[k][untried] = min(optimism, k)
        j = q[k].min(axis=1)
    return q


class DynaNavigator(MDPNavigator):
    """The model of its own moves, optimistic where untried (module docstring).

    ``n_nodes``: SOFM nodes; ``horizon``: the most moves of an episode (50); ``alpha``: the model's prior
    count (:mod:`navigation.mdp`; 0: its counts alone); ``known``: the tries after which a (node, action)
    is planned by the model (>= 1); ``optimism``: the moves an untried action is taken to need to reach
    the platform (>= 1; 1 is R-max's "at once").
    """

    kind = "dyna"
    learns = "episodes"
    label = "dyna (own model, optimistic)"

    def __init__(self, n_nodes: int, horizon: int = 50, alpha: float = 0.0, known: int = 1,
                 optimism: float = 1.0) -> None:
        super().__init__(n_nodes, horizon, alpha)
        if isinstance(known, bool) or not isinstance(known, (int, np.integer)) or known < 1:
            raise NavigatorError(f"known (the tries after which an action is planned by the model) must be an "
                                 f"integer >= 1, got {known!r}")
        if isinstance(optimism, bool) or not isinstance(optimism, (int, float)) or not (
                math.isfinite(optimism) and optimism >= 1):
            raise NavigatorError(f"optimism (the moves an untried action is taken to need) must be a finite "
                                 f"number >= 1, got {optimism!r}")
        self.known, self.optimism = int(known), float(optimism)

    @property
    def untried(self) -> np.ndarray:
        """(n, 5) bool: the (node, action) pairs tried fewer than ``known`` times."""
        return self._counts.sum(axis=2) < self.known

    @property
    def table(self) -> np.ndarray:
        """Q[k, A, C] (module docstring), recomputed after new data."""
        if self._q is None:
            self._q = optimistic_value_iteration(model(self._counts, self.alpha), self.untried, self.horizon,
                                                 self.optimism)
        return self._q

    def _meta(self) -> dict:
        return {**super()._meta(), "known": self.known, "optimism": self.optimism}

    @classmethod
    def _from_header(cls, name: str, header: dict) -> "DynaNavigator":
        return cls(header["n_nodes"], header["horizon"], header["alpha"], header["known"], header["optimism"])

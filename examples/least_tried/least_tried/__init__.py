"""An example navigator from outside watermaze-mj (docs/extending.md).

It learns from the random-walk transitions a reproduction collects (``learns = "transitions"``):
per SOFM node and action it counts the tries and the moves that reached the platform. Tested
(learning off), it takes, in a node, the action that most often reached the platform from it;
where none did, the action it has tried least there (ties at random): it goes where the data
is thinnest, which a rat's exploration is sometimes said to do.
"""

from __future__ import annotations

import numpy as np

from navigation import GOAL, N_ACTIONS, Navigator
from navigation.base import check_node, check_rng


class LeastTriedNavigator(Navigator):
    """The action that reached the platform from a node most often, else the one tried least there."""

    kind = "least-tried"  # its name on the command line, in fig6.csv and in file names
    learns = "transitions"  # built from the first N random-walk transitions of each seed
    label = "least tried (example plug-in)"  # its name in fig6.png's legend
    colour = "#17becf"
    observes = "the SOFM node (random-walk tries and platform hits per node and action)"  # report.md's words

    def __init__(self, n_nodes: int, seed: int = 0) -> None:
        super().__init__(n_nodes)
        self.tries = np.zeros((self.n_nodes, N_ACTIONS), np.int64)
        self.hits = np.zeros((self.n_nodes, N_ACTIONS), np.int64)

    def _learn(self, node: int, action: int, next_node: int, reward: float) -> None:
        self.tries[node, action] += 1
        self.hits[node, action] += next_node == GOAL

    def act(self, node: int, rng: np.random.Generator) -> int:
        node, rng = check_node(node, self.n_nodes), check_rng(rng)
        if self.hits[node].any():
            return int(np.argmax(self.hits[node]))
        tries = self.tries[node]
        return int(rng.choice(np.flatnonzero(tries == tries.min())))

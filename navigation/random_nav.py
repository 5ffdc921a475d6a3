"""The baseline that ignores its state: a uniform random action."""

from __future__ import annotations


import numpy as np

from navigation.base import N_ACTIONS, NO_NODE, Navigator, check_node, check_nodes, check_rng


class RandomNavigator(Navigator):
    """Uniform random actions from ``rng``; learns nothing.

    ``n_nodes`` is only used to check node ids (None: any non-negative id).
    """

    kind = "random"

    def __init__(self, n_nodes: int | None = None) -> None:
        super().__init__(n_nodes)

    def act(self, node: int, rng: np.random.Generator) -> int:
        """A uniform action in ``0..4``."""
        if node != NO_NODE:  # NO_NODE: run without a SOFM (it reads no node)
            check_node(node, self.n_nodes)
        return int(check_rng(rng).integers(N_ACTIONS))

    def act_many(self, nodes, rngs, **per_robot) -> np.ndarray:
        """:meth:`act` of many robots: one uniform draw from each robot's generator."""
        nodes = np.asarray(nodes)
        check_nodes(nodes[nodes != NO_NODE], self.n_nodes)
        return np.array([check_rng(r).integers(N_ACTIONS) for r in rngs], np.int64)

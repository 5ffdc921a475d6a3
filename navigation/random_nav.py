"""The baseline that ignores its state: a uniform random action."""

from __future__ import annotations

import os

import numpy as np

from navigation import storage
from navigation.base import N_ACTIONS, Navigator, check_node, check_rng


class RandomNavigator(Navigator):
    """Uniform random actions from ``rng``; learns nothing.

    ``n_nodes`` is only used to check node ids (None: any non-negative id).
    """

    kind = "random"

    def __init__(self, n_nodes: int | None = None) -> None:
        super().__init__(n_nodes)

    def act(self, node: int, rng: np.random.Generator) -> int:
        """A uniform action in ``0..4``."""
        check_node(node, self.n_nodes)
        return int(check_rng(rng).integers(N_ACTIONS))

    @classmethod
    def load(cls, path: str | os.PathLike, expect_nodes: int | None = None) -> "RandomNavigator":
        """A navigator saved by ``save``."""
        name = os.fspath(path)
        header, _ = storage.read_navigator(name, cls.kind, expect_nodes)
        nav = cls(header.get("n_nodes"))
        nav.provenance = header.get("provenance")
        return nav

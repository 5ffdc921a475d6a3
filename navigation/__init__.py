"""Navigators: SOFM node -> action (numpy, networkx and the standard library only).

Protocol (``Navigator``), called by the experiment runner::

    nav.reset()                                   # start of an episode
    action = nav.act(node, rng)                   # 0 hard left .. 4 hard right
    nav.observe(node, action, next_node, reward)  # next_node is GOAL on the platform
    nav.end_episode(success)                      # end of an episode
    nav.learning = False                          # test: no learning, greedy

A navigator whose class sets ``uses_pose = True`` (the oracle) is also given the true
pose: ``act(node, rng, pose=(x, y, heading))``.
One that sets ``uses_moves_left = True`` (the mdp navigator) is given the moves left in
its episode: ``act(node, rng, moves_left=k)``; one whose ``uses_vector`` is true (a deep-RL
policy observing the panel heights) is given the episode's current 54-vector:
``act(node, rng, vector=v)``.

See docs/navigation.md.
"""

import os

from navigation import storage
from navigation.base import ACTION_NAMES, ACTION_TURNS, GOAL, N_ACTIONS, NO_NODE, STEP_M, Navigator, check_choice
from navigation.graph import NORMALISATIONS, GraphNavigator, Plan
from navigation.hybrid import HybridNavigator
from navigation.mdp import MDPNavigator
from navigation.oracle import OracleNavigator
from navigation.policy import POLICY_KINDS, PolicyNavigator
from navigation.random_nav import RandomNavigator
from navigation.td import TDNavigator
from navigation.errors import NavigatorError

REGISTRY: dict[str, type[Navigator]] = {c.kind: c for c in (GraphNavigator, TDNavigator, RandomNavigator,
                                                            OracleNavigator, MDPNavigator)}
REGISTRY.update({kind: PolicyNavigator for kind in POLICY_KINDS})  # one class, its kind per file
"""The navigators that can be saved, by the ``kind`` in their files."""


def load_navigator(path: str | os.PathLike, expect_nodes: int | None = None) -> Navigator:
    """Load any saved navigator, dispatching on the ``kind`` in its header (:data:`REGISTRY`).

    ``expect_nodes``: when given, a file made for another number of SOFM nodes is a
    one-line ValueError.
    """
    header, _ = storage.read_navigator(path)
    kind = header.get("kind")
    try:
        check_choice("navigator kind", kind, tuple(REGISTRY))
    except NavigatorError as exc:
        raise NavigatorError(f"{os.fspath(path)!r}: {exc}") from None
    return REGISTRY[kind].load(path, expect_nodes=expect_nodes)


__all__ = [
    "ACTION_NAMES",
    "ACTION_TURNS",
    "GOAL",
    "N_ACTIONS",
    "NO_NODE",
    "NORMALISATIONS",
    "NavigatorError",
    "STEP_M",
    "GraphNavigator",
    "HybridNavigator",
    "MDPNavigator",
    "POLICY_KINDS",
    "PolicyNavigator",
    "Navigator",
    "OracleNavigator",
    "Plan",
    "REGISTRY",
    "RandomNavigator",
    "TDNavigator",
    "load_navigator",
]

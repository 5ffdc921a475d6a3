"""Navigators: SOFM node -> action (numpy, networkx and the standard library only).

Protocol (``Navigator``), called by the experiment runner::

    nav.reset()                                   # start of an episode
    action = nav.act(node, rng)                   # 0 hard left .. 4 hard right
    nav.observe(node, action, next_node, reward)  # next_node is GOAL on the platform
    nav.end_episode(success)                      # end of an episode
    nav.learning = False                          # test: no learning, greedy

See docs/navigation.md.
"""

from navigation.base import ACTION_NAMES, ACTION_TURNS, GOAL, N_ACTIONS, STEP_M, Navigator
from navigation.graph import NORMALISATIONS, GraphNavigator, Plan
from navigation.hybrid import HybridNavigator
from navigation.oracle import OracleNavigator
from navigation.random_nav import RandomNavigator
from navigation.storage import load_navigator
from navigation.td import TDNavigator

__all__ = [
    "ACTION_NAMES",
    "ACTION_TURNS",
    "GOAL",
    "N_ACTIONS",
    "NORMALISATIONS",
    "STEP_M",
    "GraphNavigator",
    "HybridNavigator",
    "Navigator",
    "OracleNavigator",
    "Plan",
    "RandomNavigator",
    "TDNavigator",
    "load_navigator",
]

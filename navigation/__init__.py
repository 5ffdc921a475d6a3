"""Navigators: SOFM node -> action (numpy, networkx, numba and the standard library only).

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
``act(node, rng, vector=v)``; one that sets both flags (``fdm-coord``) both.

The names below are imported from their modules when first used (PEP 562), so that
``import navigation`` (or ``from navigation.errors import NavigatorError``) costs nothing until
a navigator is: ``navigation.GraphNavigator`` imports ``navigation.graph`` (and networkx).

See docs/navigation.md.
"""

import importlib

_WHERE = {
    "ACTION_NAMES": "base", "ACTION_TURNS": "base", "GOAL": "base", "N_ACTIONS": "base", "NO_NODE": "base",
    "STEP_M": "base", "Navigator": "base",
    "NORMALISATIONS": "graph", "GraphNavigator": "graph", "Plan": "graph",
    "HybridNavigator": "hybrid",
    "MDPNavigator": "mdp",
    "DynaNavigator": "dyna",
    "FDMNavigator": "fdm", "FDMCoordNavigator": "fdm",
    "OracleNavigator": "oracle",
    "POLICY_KINDS": "policy", "PolicyNavigator": "policy",
    "RandomNavigator": "random_nav",
    "TDNavigator": "td",
    "NavigatorError": "errors",
    "REGISTRY": "loading", "load_navigator": "loading",
}
"""Each public name and the module of this package that defines it."""


def __getattr__(name: str):
    """A public name, imported from its module (:data:`_WHERE`) when first used."""
    if name in _WHERE:
        return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = sorted(_WHERE)

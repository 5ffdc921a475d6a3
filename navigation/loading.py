"""Loading any saved navigator: :data:`REGISTRY` of the classes by the ``kind`` in their files,
and :func:`load_navigator` (both also ``navigation.REGISTRY`` and ``navigation.load_navigator``)."""

import os

from navigation import storage
from navigation.base import Navigator, check_choice
from navigation.errors import NavigatorError
from navigation.graph import GraphNavigator
from navigation.dyna import DynaNavigator
from navigation.fdm import FDMCoordNavigator, FDMNavigator
from navigation.mdp import MDPNavigator
from navigation.oracle import OracleNavigator
from navigation.policy import POLICY_KINDS, PolicyNavigator
from navigation.random_nav import RandomNavigator
from navigation.td import TDNavigator

REGISTRY: dict[str, type[Navigator]] = {c.kind: c for c in (GraphNavigator, TDNavigator, RandomNavigator,
                                                            OracleNavigator, MDPNavigator, DynaNavigator,
                                                            FDMNavigator, FDMCoordNavigator)}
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

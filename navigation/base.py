"""The navigator protocol, the action set and the argument checks shared by all navigators.

A navigator maps a discrete perceptual state (a SOFM node id, ``0..n_nodes-1``) to one
of five actions and may learn from the transitions the experiment runner reports.
The runner owns the loop (episodes, counting, rewards); navigators only answer
``act`` and listen to ``observe``.
"""

from __future__ import annotations

import abc
import dataclasses
import math
import operator
import os
from typing import ClassVar

import numpy as np

from navigation import storage
from navigation.errors import NavigatorError
from watermaze_common import checks
from watermaze_common.artifacts import Array

GOAL: int = -1
"""The extra GOAL node: ``next_node`` of a move that ended on the platform.

An ordinary ``int`` (never a valid SOFM node id), so it serialises everywhere.
"""

NO_NODE: int = -1
"""The node a navigator is given when it runs without a SOFM: one that reads no node (the random
policy, the oracle) accepts it; it equals ``GOAL``, which is never a state to act in."""

N_ACTIONS: int = 5
"""Actions ``0..4``: hard left, left, forward, right, hard right."""

ACTION_NAMES: tuple[str, ...] = ("hard left", "left", "forward", "right", "hard right")

UNLISTED = Array(finite=True)
"""What a saved array that a navigator's ``ARRAYS`` does not describe must be: no NaN or inf (its
shape is checked as every array's is)."""

ACTION_TURNS: tuple[float, ...] = tuple(math.radians(d) for d in (30.0, 15.0, 0.0, -15.0, -30.0))
"""Turn of each action, radians, counter-clockwise (left) positive, before the step."""

STEP_M: float = 0.5
"""Forward translation after each turn, metres."""


def _as_int(name: str, value: object) -> int:
    """``value`` as a Python int, or a one-line ValueError naming ``name``."""
    if isinstance(value, bool | np.bool_):
        raise NavigatorError(f"{name} must be an integer, got bool {value!r}")
    try:
        return operator.index(value)
    except TypeError:
        raise NavigatorError(
            f"{name} must be an integer, got {type(value).__name__} {value!r}"
        ) from None


def check_count(name: str, value: object) -> int:
    """A positive integer such as ``n_nodes``."""
    n = _as_int(name, value)
    if n < 1:
        raise NavigatorError(f"{name} must be a positive integer, got {n}")
    return n


def check_node(value: object, n_nodes: int | None, name: str = "node") -> int:
    """A SOFM node id in ``0..n_nodes-1`` (any non-negative int when ``n_nodes`` is None)."""
    node = _as_int(name, value)
    upper = "n_nodes-1" if n_nodes is None else str(n_nodes - 1)
    if node < 0 or (n_nodes is not None and node >= n_nodes):
        raise NavigatorError(f"{name} {node} is out of range; allowed 0..{upper}")
    return node


def check_nodes(nodes: object, n_nodes: int | None) -> np.ndarray:
    """Many node ids at once, as int64 (m,): :func:`check_node` of each (the first bad one named)."""
    arr = np.asarray(nodes)
    if arr.ndim != 1 or not (arr.dtype.kind in "iu" or arr.size == 0):
        for i, value in enumerate(np.asarray(nodes, dtype=object).reshape(-1).tolist()):
            check_node(value, n_nodes, f"nodes[{i}]")
        raise NavigatorError(f"nodes must be one integer per robot, got shape {arr.shape}")
    bad = (arr < 0) | (arr >= n_nodes) if n_nodes is not None else arr < 0
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        check_node(int(arr[i]), n_nodes, f"nodes[{i}]")
    return arr.astype(np.int64, copy=False)


def check_next_node(value: object, n_nodes: int | None) -> int:
    """A node id in ``0..n_nodes-1`` or ``GOAL``."""
    node = _as_int("next_node", value)
    if node == GOAL:
        return GOAL
    upper = "n_nodes-1" if n_nodes is None else str(n_nodes - 1)
    if node < 0 or (n_nodes is not None and node >= n_nodes):
        raise NavigatorError(
            f"next_node {node} is out of range; allowed 0..{upper} or GOAL ({GOAL})"
        )
    return node


def check_action(value: object, name: str = "action") -> int:
    """An action id in ``0..4``."""
    action = _as_int(name, value)
    if not 0 <= action < N_ACTIONS:
        raise NavigatorError(
            f"{name} {action} is out of range; allowed 0..{N_ACTIONS - 1} "
            "(0 hard left, 1 left, 2 forward, 3 right, 4 hard right)"
        )
    return action


def check_reward(value: object) -> float:
    """A finite float reward."""
    try:
        reward = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise NavigatorError(f"reward must be a number, got {type(value).__name__} {value!r}") from None
    if not math.isfinite(reward):
        raise NavigatorError(f"reward must be finite, got {reward}")
    return reward


def check_choice(name: str, value: object, choices: tuple[str, ...]) -> str:
    """A named option looked up in ``choices``; the error (a NavigatorError) lists them
    (``watermaze_common.checks.check_choice``)."""
    return checks.check_choice(name, value, choices, NavigatorError)


def check_rng(rng: object) -> np.random.Generator:
    """The generator passed to ``act``; the global ``np.random`` is never used."""
    if not isinstance(rng, np.random.Generator):
        raise NavigatorError(
            f"rng must be a numpy.random.Generator, got {type(rng).__name__}; "
            "use np.random.default_rng(seed)"
        )
    return rng


class Navigator(abc.ABC):
    """What the experiment runner talks to.

    Per episode the runner calls ``reset()``; then, per move, ``act(node, rng)``,
    performs the action, and reports ``observe(node, action, next_node, reward)``
    (``next_node`` is ``GOAL`` when the move ended on the platform); finally
    ``end_episode(success)``.  ``learning`` switches training on (default) and off:
    with ``learning = False`` ``observe`` changes nothing and learners act greedily.
    """

    kind: ClassVar[str] = ""
    """The name stored in saved files; ``load_navigator`` dispatches on it."""

    uses_pose: ClassVar[bool] = False
    """True for a navigator that is given the true pose (``act(node, rng, pose=...)``): the oracle."""
    uses_vector: ClassVar[bool] = False
    """True for a navigator that observes the 54 panel heights (``act(node, rng, vector=...)``):
    the deep-RL policies."""

    uses_moves_left: ClassVar[bool] = False
    """True for a navigator whose decision depends on the moves left in the episode
    (``act(node, rng, moves_left=k)``): the mdp navigator. The runner passes it, so one
    navigator can serve many episodes at once (lock step) without keeping their clocks."""

    def __init__(self, n_nodes: int | None) -> None:
        self.n_nodes: int | None = None if n_nodes is None else check_count("n_nodes", n_nodes)
        self.learning: bool = True

    @abc.abstractmethod
    def act(self, node: int, rng: np.random.Generator) -> int:
        """The action (``0..4``) to take in ``node``; any randomness comes from ``rng``."""

    def act_many(self, nodes: np.ndarray, rngs: list, **per_robot) -> np.ndarray:
        """The actions of many robots that this navigator drives at once (lock step), robot ``i`` in
        ``nodes[i]`` with its own generator ``rngs[i]`` (and ``per_robot`` keyword arrays, e.g.
        ``moves_left``): ``[act(nodes[i], rngs[i], ...) for i]`` as an int64 array, which is what this
        default does. A navigator may answer with array operations instead, if it gives the same
        actions and draws the same numbers from each generator (the runner calls this once per step
        for the robots of one navigator; a navigator that keeps per-episode state while acting, as a
        learning one may, is given one robot at a time)."""
        cols = {k: np.asarray(v).tolist() for k, v in per_robot.items()}
        return np.array([self.act(n, r, **{k: c[i] for k, c in cols.items()})
                         for i, (n, r) in enumerate(zip(np.asarray(nodes).tolist(), rngs))], np.int64)

    def observe(self, node: int, action: int, next_node: int, reward: float = 0.0) -> None:
        """Report one move: ``node --action--> next_node`` with ``reward``.

        Arguments are checked whether or not the navigator is learning.
        """
        args = self._check_transition(node, action, next_node, reward)
        if self.learning:
            self._learn(*args)

    def reset(self) -> None:
        """Start of an episode."""

    def end_episode(self, success: bool) -> None:
        """End of an episode: ``success`` is True when the robot reached the platform."""

    def _learn(self, node: int, action: int, next_node: int, reward: float) -> None:
        """Learn from one checked transition (learners override)."""

    def _check_transition(
        self, node: object, action: object, next_node: object, reward: object
    ) -> tuple[int, int, int, float]:
        return (
            check_node(node, self.n_nodes),
            check_action(action),
            check_next_node(next_node, self.n_nodes),
            check_reward(reward),
        )

    provenance: dict | None = None
    """Where a loaded navigator comes from, as saved with it (``save(path, provenance=...)``):
    e.g. the SOFM it was trained on and the world it was trained in; None if not recorded."""

    def save(self, path: str, provenance: dict | None = None) -> None:
        """Write the navigator to ``path`` (npz with a JSON header; see ``storage``); ``provenance``
        (JSON-ready) is kept in the header and comes back as ``provenance`` on load."""
        meta = self._meta()
        if provenance is not None:
            meta["provenance"] = provenance
        storage.write_navigator(path, self.kind, meta, self._arrays())

    def _meta(self) -> dict:
        """JSON-serialisable settings written with the arrays."""
        return {"n_nodes": self.n_nodes}

    def _arrays(self) -> dict[str, np.ndarray]:
        """Learned state written to the npz: the navigator's own arrays, which ``load`` fills."""
        return {}

    ARRAYS: ClassVar[dict[str, Array]] = {}
    """What each array of ``_arrays()`` must be in a file (dtype, values); its shape is the one
    of a navigator made from the file's header. An array not listed must hold finite values
    (:data:`UNLISTED`): a file of NaN weights is refused, not acted on."""

    @classmethod
    def load(cls, path: str | os.PathLike, expect_nodes: int | None = None) -> "Navigator":
        """A navigator saved by ``save`` (settings, learned arrays, provenance; not an unfinished
        episode); ``expect_nodes`` checks the SOFM size. Any problem is one NavigatorError line."""
        name = os.fspath(path)
        header, arrays = storage.read_navigator(name, cls.kind, expect_nodes)
        nav = cls._from_header(name, header)
        for key, live in nav._arrays().items():
            spec = dataclasses.replace(cls.ARRAYS.get(key, UNLISTED), shape=live.shape)
            live[...] = storage.check_array(name, arrays, key, spec)
        nav.provenance = header.get("provenance")
        return nav

    @classmethod
    def _from_header(cls, name: str, header: dict) -> "Navigator":
        """A fresh navigator of the settings the header of the file ``name`` records."""
        return cls(header.get("n_nodes"))

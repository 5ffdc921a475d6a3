"""A method's navigator at a training size: the one method dispatch (watermaze_mj/methods.py).

``navigator(method, cfg, som, seed, size, sources)`` builds what every consumer tests: the
reproduction's evaluation tasks, ``watermaze evaluate`` and ``watermaze video``, the
sensitivity study and the protocols. ``sources`` (:class:`Sources`) says where the
training products are: the seed's random-walk transitions, the TD run's checkpoints,
the method's own checkpoint files. Built-in methods name their builder in their record
(the functions below); a method of another package is built by the generic rule of its
``learns`` (:func:`generic`).
"""

from __future__ import annotations

import copy
import inspect
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from navigation import HybridNavigator, RandomNavigator, load_navigator

from ..config import Config
from ..errors import InputError
from ..methods import Method, resolve
from ..task import Task
from .training import Transitions, check_nodes, graph_of, load_transitions, mdp_of, oracle_navigator, td_navigator


@dataclass
class Sources:
    """Where a method's training products lie (each loaded on first use, then kept).

    ``transitions``: the seed's one collection of random-walk transitions (npz of
    ``watermaze collect``); ``td``: the TD checkpoint at a size (a function of the size, or
    one file for every size); ``checkpoint(name, size)``: the file of method ``name``'s own
    checkpoint (its own episodes, Stable-Baselines3)."""

    transitions_file: Path | None = None
    td: Callable[[int], Path] | None = None
    checkpoint: Callable[[str, int], Path] | None = None
    cfg: Config | None = None  # checked against the transitions' file when given
    _transitions: Transitions | None = field(default=None, repr=False)
    trained: dict = field(default_factory=dict)  # (name, size) -> a navigator trained in this process

    @classmethod
    def in_memory(cls, transitions: Transitions | None, trained: dict) -> "Sources":
        """Products made in this process: the transitions, and trained navigators by (method name, size),
        ``("td", N)`` for TD's (the protocols, which train before they run)."""
        return cls(_transitions=transitions, trained=dict(trained))

    @classmethod
    def of_seed(cls, seed_dir: Path, td_dir: Path | None = None) -> "Sources":
        """The layout of a reproduction's ``seed-S/`` folder (pipelines/reproduce.py)."""
        seed_dir = Path(seed_dir)
        td_dir = Path(td_dir) if td_dir is not None else seed_dir / "td"
        return cls(seed_dir / "transitions.npz", lambda n: td_dir / f"td-{n}.npz",
                   lambda name, n: seed_dir / name / f"{name}-{n}.npz")

    def transitions(self, som) -> Transitions:
        if self._transitions is None:
            if self.transitions_file is None:
                raise InputError("this method learns from random-walk transitions: give a transitions file "
                                 "(`watermaze collect`, --transitions FILE.npz)")
            self._transitions = load_transitions(self.transitions_file, som, self.cfg)
        return self._transitions

    def loaded(self, name: str, size: int, path: Callable[[], Path], expect_nodes: int | None):
        """A copy of the navigator trained in this process, or the one saved in the file ``path()``."""
        if (name, size) in self.trained:
            return copy.deepcopy(self.trained[(name, size)])
        return load_navigator(path(), expect_nodes=expect_nodes)

    def td_file(self, size: int) -> Path:
        if self.td is None:
            raise InputError("this method is built from a TD checkpoint: give one (`watermaze train-td`, --load FILE.npz)")
        return self.td(size)

    def own_file(self, name: str, size: int) -> Path:
        if self.checkpoint is None:
            raise InputError(f"the {name} method is built from its own checkpoint: give one (--load FILE.npz)")
        return self.checkpoint(name, size)


def navigator(method: Method, cfg: Config, som, seed: int, size: int | None, sources: Sources):
    """``method``'s navigator after ``size`` training samples (None: all the sources hold), for tests."""
    build = resolve(method.builder, f"method {method.name!r}") if method.builder else generic
    nav = build(method, cfg, som, seed, size, sources)
    if som is not None:
        check_nodes(nav, som)
    return nav


def _nodes(som) -> int | None:
    return None if som is None else som.n_nodes


# --------------------------------------------------------------------------- the built-in methods' builders


def build_graph(method: Method, cfg: Config, som, seed: int, size: int | None, sources: Sources):
    return graph_of(cfg, sources.transitions(som), size)


def build_mdp(method: Method, cfg: Config, som, seed: int, size: int | None, sources: Sources):
    return mdp_of(cfg, sources.transitions(som), size)


def build_td(method: Method, cfg: Config, som, seed: int, size: int | None, sources: Sources):
    """TD after ``size`` training moves, acting in tests by ``cfg``'s test policy (a test setting)."""
    nav = sources.loaded("td", size, lambda: sources.td_file(size), _nodes(som))
    if nav.kind != "td":
        raise InputError(f"{str(sources.td_file(size))!r} holds a {nav.kind} navigator, not a td one")
    nav.test_policy, nav.test_temperature, nav.test_epsilon = \
        cfg.td.test_policy, cfg.td.test_temperature, cfg.td.test_epsilon
    return nav


def build_hybrid(method: Method, cfg: Config, som, seed: int, size: int | None, sources: Sources):
    graph = build_graph(method, cfg, som, seed, size, sources)
    td = build_td(method, cfg, som, seed, size, sources)
    initial = td_navigator(cfg, som.n_nodes, seed).q  # TD's initial values, rebuilt from its seed
    return HybridNavigator.from_parts(graph, td, initial, cfg.graph.hybrid_min_count)


def build_policy(method: Method, cfg: Config, som, seed: int, size: int | None, sources: Sources):
    nav = sources.loaded(method.name, size, lambda: sources.own_file(method.name, size),
                         _nodes(som) if method.reads_node else None)
    if nav.kind != method.name:
        raise InputError(f"{str(sources.own_file(method.name, size))!r} holds a {nav.kind} policy (it observes {nav.observation}), not a "
                         f"{method.name} one; use --navigator {nav.kind}")
    return nav


def build_random(method: Method, cfg: Config, som, seed: int, size: int | None, sources: Sources):
    return RandomNavigator(_nodes(som))


def build_oracle(method: Method, cfg: Config, som, seed: int, size: int | None, sources: Sources):
    return oracle_navigator(cfg)


# --------------------------------------------------------------------------- methods of other packages


def fresh(method: Method, som, seed: int):
    """A new navigator of ``method``'s class: ``cls(n_nodes)``, or ``cls(n_nodes, seed=seed)`` where its
    constructor takes a seed."""
    cls = method.navigator_class()
    try:
        takes_seed = "seed" in inspect.signature(cls).parameters
    except (TypeError, ValueError):  # a class whose signature cannot be read: called with the node count alone
        takes_seed = False
    return cls(_nodes(som), seed=seed) if takes_seed else cls(_nodes(som))


def generic(method: Method, cfg: Config, som, seed: int, size: int | None, sources: Sources):
    """The navigator of a method without a builder of its own, by how it learns (watermaze_mj/methods.py)."""
    if method.learns == "nothing":
        return fresh(method, som, seed)
    if method.learns == "transitions":
        nav = fresh(method, som, seed)
        tell_transitions(nav, sources.transitions(som), size, Task(cfg))
        return nav
    if method.learns == "episodes":
        if (method.name, size) in sources.trained:
            return copy.deepcopy(sources.trained[(method.name, size)])
        return method.navigator_class().load(sources.own_file(method.name, size), expect_nodes=_nodes(som))
    raise InputError(f"method {method.name!r} learns {method.learns!r} and has no builder")


def tell_transitions(nav, tr: Transitions, size: int | None, task: Task) -> None:
    """Report the first ``size`` transitions (all: None) to ``nav`` by ``observe``, in collection order,
    each with the reward the task gives that move (a random walk has no cap, so no timeout). The walks'
    episodes are framed as the runner frames them: ``reset()`` before the first move, ``end_episode``
    when a move reaches the platform (the walk restarts) or the walk ends."""
    t = tr if size is None else tr.head(size)
    rewards = task.rewards(t.on_platform, t.avoided, np.zeros(len(t), bool))
    last = np.ones(len(t), bool)
    last[:-1] = t.on_platform[:-1] | (t.walk[1:] != t.walk[:-1])
    nav.learning = True
    nav.reset()
    for node, action, nxt, r, end in zip(t.nodes.tolist(), t.actions.tolist(), t.next_nodes.tolist(),
                                         rewards.tolist(), last.tolist()):
        nav.observe(node, action, nxt, r)
        if end:
            nav.end_episode(nxt < 0)
            nav.reset()
    nav.learning = False

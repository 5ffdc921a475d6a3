"""The one registry of navigation methods: every consumer reads its records.

A method is one :class:`Method` record: its name, its navigator class (an entry point
string, ``"module:Class"``, resolved only when the method is used, so that listing a
method that needs torch imports no torch), how it learns, what it reads each move,
its config section, how it is drawn and whether the report counts it as a learner.
``reproduce --methods``, ``evaluate --navigator``, ``video --navigator``, the
sensitivity study, the protocols, ``fig6.png`` and ``report.md`` all read it: adding a
built-in method is its navigator module plus one :func:`register` call below.

Methods from other packages (docs/extending.md) join the same way, without a line of
this project changed:

- an entry point of the group ``watermaze_mj.methods`` in the package's own
  ``pyproject.toml``, naming a :class:`Method` or a navigator class::

      [project.entry-points."watermaze_mj.methods"]
      least-tried = "mypkg.nav:LeastTriedNavigator"

- or a ``module:Class`` name wherever a method name is taken
  (``watermaze reproduce --methods graph,mypkg.nav:LeastTriedNavigator``).

A navigator class describes itself by class attributes (:func:`from_class`): ``kind``
(its name), ``learns`` (one of :data:`LEARNS`; default ``"nothing"``), ``label`` and
``colour`` (optional), and the ``uses_pose``, ``uses_vector``, ``uses_moves_left`` flags
of docs/navigation.md (what it reads besides the node).

How a method learns (``learns``), i.e. what its navigator at training size N is made of:

- ``"nothing"``: nothing to learn; built once (``cls(n_nodes)``);
- ``"transitions"``: the first N random-walk transitions of the seed's one collection
  (the graph's data); a class of another package is built with ``cls(n_nodes)`` and told
  the N transitions by ``observe``, then tested with ``learning = False``;
- ``"episodes"``: N moves of its own training episodes from random starts (learning on),
  checkpointed at every training size; a navigator of another package must then have
  ``save(path, provenance=...)`` and ``load(path, expect_nodes=...)`` (docs/navigation.md);
- ``"td"``: built from the TD run's checkpoint at N (and, for the hybrid, the transitions);
- ``"sb3"``: trained by Stable-Baselines3 (the ``[rl]`` extra, docs/rl.md).

This module imports neither the simulator nor any navigator (layer 1 of
docs/ARCHITECTURE.md): classes are resolved by :meth:`Method.navigator_class`.
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Mapping
from dataclasses import dataclass, replace
from importlib import metadata

from watermaze_common.checks import check_choice, listed

from .errors import InputError

ENTRY_POINT_GROUP = "watermaze_mj.methods"
"""The entry-point group through which other packages register methods."""

LEARNS = ("nothing", "transitions", "episodes", "td", "sb3")
"""How a method learns (module docstring)."""

READS = ("node", "vector", "pose", "moves_left")
"""What a navigator may read each move: the SOFM node, the 54-vector, the privileged pose, the moves left."""

NEEDS = {"nothing": (), "transitions": ("transitions",), "episodes": ("own",), "td": ("td",), "sb3": ("sb3",)}
"""The training products (a reproduction's training tasks) a method is built from, by how it learns:
the seed's random-walk transitions, the TD run's checkpoints, its own run's checkpoints, a Stable-Baselines3 run's."""

_NAME = re.compile(r"[a-z][a-z0-9]*(?:[-_][a-z0-9]+)*\Z")
_PALETTE = ("#17becf", "#bcbd22", "#7f7f7f", "#aec7e8", "#ffbb78", "#98df8a", "#c5b0d5", "#c49c94")
"""Colours for methods that bring none, in order of registration."""


@dataclass(frozen=True)
class Method:
    """One navigation method (module docstring)."""

    name: str  # the name on the command line, in fig6.csv and in file names: lower case, digits, '-' or '_'
    entry_point: str  # "module:Class" of its navigator, resolved when used
    learns: str = "nothing"  # one of LEARNS
    reads: tuple[str, ...] = ("node",)  # what it reads each move, from READS
    section: str | None = None  # its section of the config (docs/config), if any
    label: str = ""  # its name in figures (default: the name)
    colour: str = ""  # its matplotlib colour in figures (default: one of a palette)
    learner: bool = True  # counted as a learner in the report's tables (False: the random and oracle baselines)
    default: bool = False  # run by `reproduce` unless --methods says otherwise
    observes: str = ""  # what it acts on, in words (the report's "What each method observes")
    budget: str = ""  # what its training size N counts, in words
    builder: str | None = None  # "module:function" building its navigator (experiments/navigators.py); None: generic
    extra: str | None = None  # the pip extra it needs ([rl]), checked before a run starts
    origin: str = "built-in"  # "built-in", "entry point PKG" or "named on the command line"
    needs: tuple[str, ...] | None = None  # the training products it is built from (default: by `learns`, NEEDS)

    def __post_init__(self) -> None:
        if not _NAME.match(self.name):
            raise InputError(f"method name {self.name!r} must be lower case letters, digits, '-' or '_', "
                             "starting with a letter")
        check_choice(f"learns of method {self.name!r}:", self.learns, LEARNS, InputError)
        for r in self.reads:
            check_choice(f"reads of method {self.name!r}:", r, READS, InputError)
        if self.needs is None:
            object.__setattr__(self, "needs", NEEDS[self.learns])

    @property
    def reads_node(self) -> bool:
        """Whether its navigator reads the SOFM node (else no map is needed to run it on its own)."""
        return "node" in self.reads

    @property
    def display(self) -> str:
        """Its name in figures."""
        return self.label or self.name

    def navigator_class(self) -> type:
        """The navigator class (imported now)."""
        return resolve(self.entry_point, f"method {self.name!r}")


def resolve(entry_point: str, what: str) -> object:
    """The object ``"module:attr"`` names, or one line saying why it cannot be had."""
    module, sep, attr = entry_point.partition(":")
    if not sep or not module or not attr:
        raise InputError(f"{what}: expected 'module:attribute', got {entry_point!r}")
    try:
        obj = importlib.import_module(module)
    except ImportError as exc:
        raise InputError(f"{what}: cannot import {module!r} ({exc})") from None
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise InputError(f"{what}: module {module!r} has no {attr!r}") from None
    return obj


_BUILT_IN: dict[str, Method] = {}
_REGISTRY: dict[str, Method] = {}
_plugins_loaded = False


def register(method: Method, *, replace_existing: bool = False) -> Method:
    """Add ``method`` to the registry (a second method of one name is refused unless ``replace_existing``)."""
    if method.name in _REGISTRY and not replace_existing and _REGISTRY[method.name] != method:
        raise InputError(f"method {method.name!r} is registered twice ({_REGISTRY[method.name].origin}, "
                         f"{method.origin}); rename one")
    if not method.colour:
        used = {m.colour for m in _REGISTRY.values()}
        method = replace(method, colour=next((c for c in _PALETTE if c not in used), _PALETTE[0]))
    _REGISTRY[method.name] = method
    return method


def _built_in(**kw) -> None:
    _BUILT_IN[kw["name"]] = register(Method(**kw))


_B = "watermaze_mj.experiments.navigators"
_SB3_WORDS = "N environment steps of its own (Stable-Baselines3, docs/rl.md)"
_VECTOR_WORDS = "the 54 panel heights / image height, in [0, 1] (its own training episodes)"

_built_in(name="graph", entry_point="navigation.graph:GraphNavigator", learns="transitions", section="graph",
          label="graph search", colour="#1f77b4", default=True, builder=f"{_B}:build_graph",
          observes="the SOFM node (random-walk transitions counted per node and action)",
          budget="N random-walk transitions")
_built_in(name="td", entry_point="navigation.td:TDNavigator", learns="td", section="td", label="TD learning",
          colour="#d62728", default=True, builder=f"{_B}:build_td",
          observes="the SOFM node (its own training episodes)", budget="N moves of its own training episodes")
_built_in(name="hybrid", entry_point="navigation.hybrid:HybridNavigator", learns="td", section="graph",
          label="hybrid (graph + TD)", colour="#2ca02c", default=True, builder=f"{_B}:build_hybrid",
          needs=("transitions", "td"),
          observes="the SOFM node (the graph's counts and TD's values)",
          budget="N transitions and the N-move TD checkpoint")
_built_in(name="mdp", entry_point="navigation.mdp:MDPNavigator", learns="transitions", reads=("node", "moves_left"),
          section="mdp", label="mdp (learned model, value iteration)", colour="#9467bd", default=True,
          builder=f"{_B}:build_mdp", observes="the SOFM node (the graph's counts, read as a model)",
          budget="N random-walk transitions")
_built_in(name="dyna", entry_point="navigation.dyna:DynaNavigator", learns="episodes", reads=("node", "moves_left"),
          label="dyna (own model, optimistic)", colour="#bcbd22",
          observes="the SOFM node (its own moves, counted as a model; untried actions optimistic)",
          budget="N moves of its own training episodes")
_built_in(name="fdm", entry_point="navigation.fdm:FDMNavigator", learns="episodes", reads=("node", "vector"),
          label="fdm (actor-critic, view cells)", colour="#17becf",
          observes="the 54 panel heights, as place cells recruited from its views (its own moves)",
          budget="N moves of its own training episodes")
_built_in(name="fdm-coord", entry_point="navigation.fdm:FDMCoordNavigator", learns="episodes",
          reads=("node", "vector", "pose"), label="fdm-coord (+ coordinates from odometry)", colour="#aec7e8",
          observes="the 54 panel heights as view cells, and each move's displacement and heading "
                   "(odometry and compass, which the paper's robot lacks; never the position)",
          budget="N moves of its own training episodes")
_built_in(name="ppo", entry_point="navigation.policy:PolicyNavigator", learns="sb3", reads=("vector",), section="rl",
          label="PPO (SB3, 54-vector)", colour="#ff7f0e", builder=f"{_B}:build_policy", extra="rl",
          observes=_VECTOR_WORDS, budget=_SB3_WORDS)
_built_in(name="dqn", entry_point="navigation.policy:PolicyNavigator", learns="sb3", reads=("vector",), section="rl",
          label="DQN (SB3, 54-vector)", colour="#8c564b", builder=f"{_B}:build_policy", extra="rl",
          observes=_VECTOR_WORDS, budget=_SB3_WORDS)
_built_in(name="ppo-node", entry_point="navigation.policy:PolicyNavigator", learns="sb3", section="rl",
          label="PPO (SB3, SOFM node)", colour="#e377c2", builder=f"{_B}:build_policy", extra="rl",
          observes="the SOFM node, one-hot (its own training episodes)", budget=_SB3_WORDS)
_built_in(name="random", entry_point="navigation.random_nav:RandomNavigator", learner=False, reads=(),
          label="random", colour="#555555", builder=f"{_B}:build_random", observes="nothing", budget="-")
_built_in(name="oracle", entry_point="navigation.oracle:OracleNavigator", learner=False, reads=("pose",),
          label="oracle", colour="#000000", builder=f"{_B}:build_oracle",
          observes="the true pose (privileged)", budget="-")

BASELINES = ("random", "oracle")
"""The baselines every reproduction runs beside its learners."""


def from_class(cls: type, origin: str, name: str | None = None) -> Method:
    """The record of a navigator class that describes itself (module docstring)."""
    if not isinstance(cls, type):
        raise InputError(f"{origin}: expected a navigator class or a Method, got {type(cls).__name__}")
    name = name or getattr(cls, "kind", "") or cls.__name__.lower()
    reads = getattr(cls, "reads", None) or tuple(r for r, flag in (("node", not getattr(cls, "uses_vector", False)),
                                    ("vector", getattr(cls, "uses_vector", False)),
                                    ("pose", getattr(cls, "uses_pose", False)),
                                    ("moves_left", getattr(cls, "uses_moves_left", False))) if flag is True)
    learns = getattr(cls, "learns", "nothing")
    if learns in ("td", "sb3"):
        raise InputError(f"{origin}: learns {learns!r} is the built-in TD's and Stable-Baselines3's; a navigator of "
                         "another package learns 'nothing', 'transitions' or 'episodes'")
    return Method(name=name, entry_point=f"{cls.__module__}:{cls.__qualname__}", learns=learns,
                  reads=tuple(reads), label=getattr(cls, "label", "") or "", colour=getattr(cls, "colour", "") or "",
                  learner=bool(getattr(cls, "learner", True)),
                  observes=getattr(cls, "observes", "") or _first_line(cls.__doc__),
                  budget={"transitions": "N random-walk transitions", "episodes": "N moves of its own training episodes",
                          "nothing": "-"}[learns], origin=origin)


def _first_line(doc: str | None) -> str:
    lines = (doc or "").strip().splitlines()
    return lines[0].strip() if lines else ""


def _record_of(obj: object, origin: str, name: str | None = None) -> Method:
    if isinstance(obj, Method):
        return replace(obj, origin=origin) if obj.origin == "built-in" else obj
    return from_class(obj, origin, name)


def load_plugins() -> None:
    """Register the methods of every installed package's ``watermaze_mj.methods`` entry points (once)."""
    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        origin = f"entry point {ep.name!r} of {ep.dist.name if ep.dist else '?'}"
        try:
            obj = ep.load()
        except Exception as exc:  # a broken plug-in is named, not a traceback from inside importlib
            raise InputError(f"{origin}: cannot load {ep.value!r} ({type(exc).__name__}: {exc})") from None
        register(_record_of(obj, origin, ep.name))


def methods() -> dict[str, Method]:
    """Every registered method by name, built-ins first, in the order of registration."""
    load_plugins()
    return dict(_REGISTRY)


def names(*, learners: bool | None = None, plugins: bool = True) -> tuple[str, ...]:
    """The registered names (``learners``: only the learners, or only the baselines; ``plugins=False``:
    without loading other packages' entry points, e.g. for help texts)."""
    table = methods() if plugins else _REGISTRY
    return tuple(n for n, m in table.items() if learners is None or m.learner == learners)


def built_in(learns: str) -> tuple[Method, ...]:
    """The built-in methods that learn as ``learns`` (one of :data:`LEARNS`), in the order of registration:
    e.g. ``"sb3"``, the deep-RL agents of ``experiments/rl.py``, whose seeds follow this order."""
    check_choice("way of learning", learns, LEARNS, InputError)
    return tuple(m for m in _BUILT_IN.values() if m.learns == learns)


def plugin_note() -> str:
    """``" (and from installed packages: a, b)"`` for the entry points of other packages, found without
    importing them; empty when there are none."""
    found = sorted(ep.name for ep in metadata.entry_points(group=ENTRY_POINT_GROUP) if ep.name not in _BUILT_IN)
    return f" (and from installed packages: {', '.join(found)})" if found else ""


def default_methods(*, plugins: bool = True) -> tuple[str, ...]:
    """The learners `reproduce` runs unless told otherwise."""
    return tuple(n for n, m in (methods() if plugins else _REGISTRY).items() if m.default)


def get(name: str) -> Method:
    """The method ``name``: a registered name, or ``module:Class`` (registered then)."""
    if ":" in name:
        cls = resolve(name, f"method {name!r}")
        record = _record_of(cls, "named on the command line")
        known = _REGISTRY.get(record.name)
        if known is not None and known.entry_point == record.entry_point:
            return known
        return register(record)
    table = methods()
    if name not in table:
        raise InputError(f"unknown method {name!r}; choose from {listed(table)}, "
                         "or name a navigator class as module:Class")
    return table[name]


def order_key(name: str) -> tuple[int, int]:
    """Sort key of method names: learners in registry order, then the baselines, then unknown names."""
    table = methods()
    if name not in table:
        return (2, 0)
    return (0 if table[name].learner else 1, list(table).index(name))


def colour(name: str) -> str:
    """The figure colour of ``name`` (grey for a name not registered, e.g. a reading of the study)."""
    m = methods().get(name)
    return m.colour if m is not None else "#7f7f7f"


def label(name: str) -> str:
    """The figure label of ``name`` (the name itself when not registered)."""
    m = methods().get(name)
    return m.display if m is not None else name


class _Column(Mapping):
    """A read-only view of one field of every registered method, by name (e.g. the figures' colours)."""

    def __init__(self, field_name: str):
        self._field = field_name

    def __getitem__(self, name: str) -> str:
        return getattr(methods()[name], self._field)

    def __iter__(self):
        return iter(methods())

    def __len__(self) -> int:
        return len(methods())


colours = _Column("colour")
"""name -> figure colour of every registered method."""


__all__ = ["colours", "BASELINES", "ENTRY_POINT_GROUP", "LEARNS", "READS", "Method", "colour", "default_methods", "from_class",
           "get", "label", "load_plugins", "methods", "names", "order_key", "register", "resolve"]

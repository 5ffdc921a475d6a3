"""Typed, validated settings: TOML in, frozen dataclasses out.

Every setting is declared once, as a field of a frozen dataclass of this module: its type, and in
``Annotated[...]`` metadata (a :class:`Spec`) its range or choices, its unit and its one-line doc.
From that one declaration come the parsing of TOML and ``--set`` values (:func:`from_dict`), the
per-key checks with their one-line errors (:func:`check`), and the table of docs/config.md
(:func:`settings_markdown`; a test keeps the committed file equal to it). :func:`validate` holds
only the rules that relate several keys. The segmentation's :class:`perception.blobs.SegmentParams`
(layer 0, which imports nothing of this package) carries the same metadata as a plain mapping, read
here: the ``[segment]`` section is that dataclass itself.

Defaults: the sections of the world and of the learners live in ``default.toml`` beside this file
(the one source of truth; a user TOML overrides any subset of its keys). The run-level sections
(``[scale.quick]``, ``[scale.paper]``, ``[protocol]``, ``[sensitivity]``) and the analysis and
perception sections (``[metrics]``, ``[strategy]``, ``[pathfinder]``, ``[segment]``) default to
their dataclasses' defaults and may be left out of a TOML file. Unknown keys, wrong types and
impossible set-ups raise :class:`ConfigError`, one line that names the key, the value and what is
allowed.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Mapping

DEFAULT_PATH = Path(__file__).with_name("default.toml")

from perception.blobs import SegmentParams  # the [segment] section (its fields' metadata read here)
from perception.colours import BINS_PER_COLOUR  # the most panels a colour may have
from watermaze_common import checks, limits
from . import methods as registry
from .errors import InputError

WALLS = ("north", "east", "south", "west")


class ConfigError(InputError):
    """A setting that is unknown, mistyped or makes the set-up impossible."""


def check_choice(name: str, value, choices) -> str:
    """``value`` if it is one of ``choices``, else a one-line InputError that lists them
    (``unknown camera 'fast'; choose from 'rendered', 'analytic'``; ``watermaze_common.checks``)."""
    return checks.check_choice(name, value, choices, InputError)


# --------------------------------------------------------------------------- the declaration of a setting


@dataclass(frozen=True)
class Spec:
    """What a setting allows, and its one-line doc: ``Annotated[float, Spec("x extent", "m", gt=0)]``.

    Bounds and choices apply to a number or string, and to each item of a list; ``length`` /
    ``min_len`` / ``max_len`` to a list itself; ``why`` is added to the error in parentheses. A
    dataclass of layer 0 (which cannot import this) gives the same fields as a mapping."""

    doc: str
    unit: str = ""
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None
    choices: tuple = ()
    even: bool = False
    length: int | None = None
    min_len: int | None = None
    max_len: int | None = None
    why: str = ""

    def allowed(self, integer: bool) -> str:
        """What the bounds allow, as the errors and docs/config.md say it: ``in (0, 100] m``, ``in 1..100``,
        ``>= 0``, ``an even number of pixels in [8, 4096]``."""
        closed_lo, closed_hi = self.ge is not None, self.le is not None
        lo = self.ge if closed_lo else self.gt
        hi = self.le if closed_hi else self.lt
        if self.even:
            return f"an even number{' of ' + self.unit if self.unit else ''} in [{_num(lo)}, {_num(hi)}]"
        if lo is not None and hi is not None:
            if integer and closed_lo and closed_hi:
                return f"in {_num(lo)}..{_num(hi)}"
            span = f"{'[' if closed_lo else '('}{_num(lo)}, {_num(hi)}{']' if closed_hi else ')'}"
            return f"in {span}" + (f" {self.unit}" if self.unit else "")
        if lo is not None:
            return f"{'>=' if closed_lo else '>'} {_num(lo)}"
        if hi is not None:
            return f"{'<=' if closed_hi else '<'} {_num(hi)}"
        return ""

    def outside(self, v: float) -> bool:
        return ((self.ge is not None and v < self.ge) or (self.gt is not None and v <= self.gt)
                or (self.le is not None and v > self.le) or (self.lt is not None and v >= self.lt)
                or (self.even and v % 2 != 0))

    def count(self) -> str:
        """How many items a list must have: ``3 values``, ``at least 1 value``, ``1 to 8 values``."""
        if self.length is not None:
            text = str(self.length)
        elif self.max_len is None:
            text = f"at least {self.min_len}"
        else:
            text = f"{self.min_len or 0} to {self.max_len}"
        return text + (" value" if text.endswith(" 1") or text == "1" else " values")


def _num(v) -> str:
    return str(v) if isinstance(v, int) else f"{v:g}"


def _why(spec: Spec) -> str:
    return f" ({spec.why})" if spec.why else ""


def _error(message: str, key: str, problem: str = "") -> ConfigError:
    """A :class:`ConfigError` that also carries ``key`` (the setting) and ``problem`` (the message without
    the key), for callers that name the setting otherwise (a command-line flag)."""
    err = ConfigError(message)
    err.key, err.problem = key, problem or message
    return err


def _fail(key: str, problem: str) -> typing.NoReturn:
    raise _error(f"config key {checks.shown(key)} {problem}", key, problem)


def _split(hint: Any) -> tuple[Any, Spec | None]:
    """(the type, its Spec) of an ``Annotated`` hint; (hint, None) otherwise."""
    if typing.get_origin(hint) is not Annotated:
        return hint, None
    base, *meta = typing.get_args(hint)
    for m in meta:
        if isinstance(m, Spec):
            return base, m
        if isinstance(m, Mapping) and "doc" in m:
            return base, Spec(**m)
    return base, None


def check(spec: Spec, value: Any, key: str, integer: bool) -> None:
    """The one checker: ``value`` (already of its type) against ``spec``; else a one-line ConfigError."""
    if isinstance(value, (tuple, list)):
        n = len(value)
        if ((spec.length is not None and n != spec.length) or (spec.min_len is not None and n < spec.min_len)
                or (spec.max_len is not None and n > spec.max_len)):
            _fail(key, f"must list {spec.count()}{_why(spec)}, got {checks.shown(_plain(value))}")
        for i, v in enumerate(value):
            check(dataclasses.replace(spec, length=None, min_len=None, max_len=None), v, f"{key}[{i}]", integer)
        return
    if spec.choices and value not in spec.choices:
        _fail(key, f"is {checks.shown(value)}; choose from {checks.listed(spec.choices)}")
    if isinstance(value, (int, float)) and not isinstance(value, bool) and spec.outside(value):
        _fail(key, f"must be {spec.allowed(integer)}{_why(spec)}, got {checks.shown(value)}")


def check_fields(obj: Any, where: str) -> None:
    """Every field of the dataclass ``obj`` (made in Python, not read from TOML) against its type and Spec."""
    for name, hint in _hints(type(obj)).items():
        _convert(hint, getattr(obj, name), _join(where, name))


_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls, include_extras=True)
    return _HINTS[cls]


def _build(cls: type, data: Any, where: str) -> Any:
    """``cls`` from a table: every key known, each converted and checked; a field with a default may be
    left out (a dataclass field's default is merged under what the table gives)."""
    if not isinstance(data, Mapping):
        raise _error(f"[{where}] must be a table, got {checks.shown(data)}", where)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        if key not in fields:
            raise _error(f"unknown config key {checks.shown(_join(where, key))}; allowed keys here: "
                         f"{', '.join(fields)}", _join(where, key))
    values = {}
    for name, f in fields.items():
        key, hint = _join(where, name), _hints(cls)[name]
        if name in data:
            value = data[name]
            if dataclasses.is_dataclass(f.default) and isinstance(value, Mapping):
                value = deep_merge(to_dict(f.default), value)
            values[name] = _convert(hint, value, key)
        elif f.default is dataclasses.MISSING:
            raise _error(f"missing config key {checks.shown(key)}", key)
    return cls(**values)


def _convert(hint: Any, value: Any, key: str) -> Any:
    """``value`` as the type of ``hint``, checked against its Spec."""
    base, spec = _split(hint)
    if dataclasses.is_dataclass(base):
        return value if isinstance(value, base) else _build(base, value, key)
    if typing.get_origin(base) is tuple:
        args = typing.get_args(base)
        if not isinstance(value, (list, tuple)):
            _fail(key, f"must be a list, got {checks.shown(value)}")
        if Ellipsis not in args and len(value) != len(args):
            _fail(key, f"must list {len(args)} values, got {checks.shown(_plain(value))}")
        out = tuple(_convert(args[0], v, f"{key}[{i}]") for i, v in enumerate(value))
    else:
        out = _scalar(base, value, key)
    if spec is not None:
        check(spec, out, key, _is_int(base))
    return out


def _scalar(hint: type, value: Any, key: str) -> Any:
    if hint is bool:
        if not isinstance(value, bool):
            _fail(key, f"must be true or false, got {checks.shown(value)}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            _fail(key, f"must be a finite number, got {checks.shown(value)}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            _fail(key, f"must be an integer, got {checks.shown(value)}")
        return value
    if hint is str:
        if not isinstance(value, str):
            _fail(key, f"must be a string, got {checks.shown(value)}")
        return value
    raise TypeError(f"unsupported config type {hint}")


def _is_int(base: Any) -> bool:
    while typing.get_origin(base) is tuple:
        base = typing.get_args(base)[0]
    return base is int


def _join(where: str, name: str) -> str:
    return f"{where}.{name}" if where else name


# --------------------------------------------------------------------------- the world

MAX_ROOM = 100.0
"""The largest room side and wall height, m (MuJoCo's overhead camera and the analytic paths stay exact)."""
MAX_RAYS = 360
"""The most range finder rays (one sensor each in the model: the model build grows with them)."""
MAX_MAP_SIDE = 100
"""The most rows or columns of a SOFM (10,000 nodes; the paper's largest is 20 x 20)."""
MAX_INT = 10_000_000
"""The largest count of the deep-RL settings and of the run-level sizes."""
_SIZE_RE = re.compile(r"^\s*(\d+)\s*[xX]\s*(\d+)\s*$")


def parse_size(text: str) -> tuple[int, int]:
    """``"20x20"`` -> ``(20, 20)``; a ValueError names the allowed form ``ROWSxCOLS``."""
    m = _SIZE_RE.match(text)
    if not m or int(m[1]) < 1 or int(m[2]) < 1:
        raise InputError(f"expected ROWSxCOLS with positive integers (e.g. 20x20), got {checks.shown(text)}")
    if max(int(m[1]), int(m[2])) > MAX_MAP_SIDE:
        raise InputError(f"expected ROWSxCOLS of at most {MAX_MAP_SIDE} each (10,000 nodes), got {checks.shown(text)}")
    return int(m[1]), int(m[2])


def parse_sizes(text: str) -> list[tuple[int, int]]:
    """``"4x4,8x8"`` -> ``[(4, 4), (8, 8)]``, in the given order, each size once."""
    try:
        sizes = [parse_size(part) for part in text.split(",")]
    except ValueError as exc:
        if "at most" in str(exc):  # a size too large: say that, not that the list is malformed
            raise
        raise InputError("expected a comma-separated list of ROWSxCOLS with positive integers "
                         f"(e.g. 4x4,8x8), got {checks.shown(text)}") from None
    if len(set(sizes)) != len(sizes):
        raise InputError(f"expected each ROWSxCOLS once, got {checks.shown(text)}")
    return sizes


@dataclass(frozen=True)
class RoomConfig:
    width: Annotated[float, Spec("x extent (east): the north and south walls", "m", gt=0, le=MAX_ROOM)]
    depth: Annotated[float, Spec("y extent (north): the east and west walls", "m", gt=0, le=MAX_ROOM)]
    wall_height: Annotated[float, Spec("wall height", "m", gt=0, le=MAX_ROOM)]


@dataclass(frozen=True)
class WallPanels:
    colour: Annotated[str, Spec("the wall's panel colour", choices=tuple(BINS_PER_COLOUR))]
    centres: Annotated[tuple[float, ...], Spec("panel centres along the wall (x for north/south, y for east/west)", "m")]
    widths: Annotated[tuple[float, ...], Spec("panel widths", "m", gt=0)]


@dataclass(frozen=True)
class PanelsConfig:
    bottom: Annotated[float, Spec("z of a panel's lower edge", "m", ge=0)]
    top: Annotated[float, Spec("z of a panel's upper edge", "m", gt=0)]
    thickness: Annotated[float, Spec("panel thickness (panels stand 1 mm off the wall)", "m", gt=0)]
    north: WallPanels
    east: WallPanels
    south: WallPanels
    west: WallPanels

    def walls(self) -> dict[str, WallPanels]:
        """The four walls' panel tables, keyed by wall name."""
        return {w: getattr(self, w) for w in WALLS}


DETECTIONS = ("centre", "body")
"""``platform.detection``: when the robot is on the platform (docs/task.md)."""
ROBOT_RADIUS = 0.17
"""The robot's footprint (m): the chassis cylinder of models/robot.xml (tests/test_platform.py holds them
equal)."""
RECORDINGS = ("move", "half-move")
"""``graph.record``: what one recorded transition of the random walks is (experiments/recording.py)."""
LATER_KEYS = {"platform": {"detection": "centre"}, "graph": {"record": "move"}}
"""Keys added after runs were recorded: :func:`to_dict` records each only where it differs from this
default, so that the record of a config, and every fingerprint made from it, stays what it was."""


@dataclass(frozen=True)
class PlatformConfig:
    x: Annotated[float, Spec("centre", "m")]
    y: Annotated[float, Spec("centre", "m")]
    radius: Annotated[float, Spec("the platform's radius", "m", gt=0)]
    detection: Annotated[str, Spec('"centre": on the platform when the robot\'s centre is over it (the text); '
                                   '"body": when any part of its footprint is (radius + ROBOT_RADIUS)',
                                   choices=DETECTIONS)] = "centre"

    @property
    def reach(self) -> float:
        """How far from the platform's centre the robot's centre is on it (m): the radius, plus the
        robot's (:data:`ROBOT_RADIUS`) under ``detection = "body"``."""
        return self.radius + (ROBOT_RADIUS if self.detection == "body" else 0.0)


@dataclass(frozen=True)
class CamerasConfig:
    height: Annotated[float, Spec("above the floor, at the robot's centre (below room.wall_height)", "m", gt=0)]
    yaws: Annotated[tuple[float, ...], Spec("left, forward, right; counter-clockwise from the heading", "degrees",
                                            length=3, why="left, forward, right")]
    fov: Annotated[float, Spec("HORIZONTAL field of view (MuJoCo's fovy is derived from it)", "degrees", gt=0, lt=180)]
    width: Annotated[int, Spec("image width", "pixels", ge=8, le=4096, even=True)]
    height_px: Annotated[int, Spec("image height", "pixels", ge=8, le=4096, even=True)]

    @property
    def fovy(self) -> float:
        """MuJoCo's VERTICAL field of view (degrees) giving ``fov`` horizontally."""
        half = math.radians(self.fov) / 2
        return math.degrees(2 * math.atan(math.tan(half) * self.height_px / self.width))


@dataclass(frozen=True)
class RangefinderConfig:
    rays: Annotated[int, Spec("rays in the fan", ge=3, le=MAX_RAYS)]
    fan: Annotated[float, Spec("total angle of the fan, centred on the heading", "degrees", gt=0, le=360)]
    height: Annotated[float, Spec("above the floor", "m", gt=0)]

    def angles(self) -> tuple[float, ...]:
        """Ray directions in the robot frame, radians, right (-) to left (+)."""
        if self.rays == 1:
            return (0.0,)
        half = math.radians(self.fan) / 2
        step = 2 * half / (self.rays - 1)
        return tuple(-half + i * step for i in range(self.rays))


@dataclass(frozen=True)
class MotionConfig:
    turns: Annotated[tuple[float, ...], Spec("turn per action, CCW positive: hard left, left, forward, right, hard right",
                                             "degrees", gt=-180, lt=180, length=5, why="one per action")]
    step: Annotated[float, Spec("forward translation after the turn", "m", gt=0)]
    avoid_distance: Annotated[float, Spec("the range finder sees a wall this close (from the robot's centre): "
                                          "stop and turn", "m", gt=0)]
    avoid_beyond: Annotated[float, Spec("after avoidance the heading points this far beyond parallel with the wall",
                                        "degrees", ge=0, lt=90)]
    timestep: Annotated[float, Spec("MuJoCo timestep", "s", gt=0)]
    control_every: Annotated[int, Spec("physics steps per control update", ge=1)]
    drive_speed: Annotated[float, Spec("cruise speed", "m/s", gt=0)]
    drive_accel: Annotated[float, Spec("acceleration and braking used to plan the drive", "m/s^2", gt=0)]
    turn_rate: Annotated[float, Spec("maximum turn rate in place", "rad/s", gt=0)]
    max_move_time: Annotated[float, Spec("a move that has not ended after this simulated time is stopped and flagged",
                                         "s", gt=0)]


@dataclass(frozen=True)
class StartConfig:
    wall_margin: Annotated[float, Spec("random starts are at least this far from every wall "
                                       "(>= motion.avoid_distance)", "m", ge=0)]


@dataclass(frozen=True)
class EpisodeConfig:
    max_moves: Annotated[int, Spec("an episode ends at the platform or after this many moves", ge=1)]


@dataclass(frozen=True)
class RewardConfig:
    goal: Annotated[float, Spec("reward of the move that reaches the platform")]
    timeout: Annotated[float, Spec("added to the last allowed move of an episode that missed the platform")]
    avoid: Annotated[float, Spec("added to a move in which obstacle avoidance engaged")]


# --------------------------------------------------------------------------- the learners (docs/experiments.md)

NORMALISATIONS = ("state", "state-action", "pseudo-count")  # = navigation.NORMALISATIONS (a test keeps them equal)
TD_UPDATES = ("episode", "online")  # = navigation.td.UPDATES
TD_EXPLORATIONS = ("epsilon", "softmax")  # = navigation.td.EXPLORATIONS
TD_TRACES = ("replacing", "accumulating")  # = navigation.td.TRACES
TD_TEST_POLICIES = ("softmax", "greedy", "greedy-ties", "epsilon")  # = navigation.td.TEST_POLICIES

def _unit(doc: str) -> Spec:
    return Spec(doc, ge=0, le=1)


@dataclass(frozen=True)
class SOFMConfig:
    rows: Annotated[int, Spec("map rows (the paper's Experiment 1: 20)", ge=1, le=MAX_MAP_SIDE)]
    cols: Annotated[int, Spec("map columns (20)", ge=1, le=MAX_MAP_SIDE)]
    train_samples: Annotated[int, Spec("random poses whose 54-vectors train a map (the paper: 10,000)", ge=1)]


@dataclass(frozen=True)
class GraphConfig:
    normalisation: Annotated[str, Spec('edge probabilities: "state" n(A,C,B) / n(A) (the text); "state-action" '
                                       '/ n(A,C) (Fig. 5); "pseudo-count" / (n(A,C) + alpha)', choices=NORMALISATIONS)]
    alpha: Annotated[float, Spec('the prior count of "pseudo-count" and of the mdp navigator\'s model', ge=0)]
    walk_block: Annotated[int, Spec("transitions per independent random walk (the unit of parallel collection; "
                                    "changing it changes which transitions are collected)", ge=1)]
    hybrid_min_count: Annotated[int, Spec("the hybrid follows the graph's plan where its first move was seen "
                                          "this often", ge=1)]
    record: Annotated[str, Spec('a transition of the random walks: "move" (one per move, the default) or '
                                '"half-move" (three: the turn, then each half of the drive; '
                                "experiments/recording.py)", choices=RECORDINGS)] = "move"


@dataclass(frozen=True)
class TDConfig:
    gamma: Annotated[float, _unit("discount per move")]
    lam: Annotated[float, _unit("eligibility trace decay")]
    lr: Annotated[float, Spec("learning rate", gt=0, le=1)]
    init_scale: Annotated[float, Spec("initial weights uniform in [-init_scale, init_scale]", ge=0)]
    exploration: Annotated[str, Spec("how TD explores while training", choices=TD_EXPLORATIONS)]
    epsilon: Annotated[float, _unit("probability of a uniform random action while training (epsilon exploration)")]
    temperature: Annotated[float, Spec("softmax temperature while training", gt=0)]
    update: Annotated[str, Spec('"episode": after each episode (the paper), or "online"', choices=TD_UPDATES)]
    traces: Annotated[str, Spec("eligibility traces", choices=TD_TRACES)]
    test_policy: Annotated[str, Spec("how TD acts in tests (learning off)", choices=TD_TEST_POLICIES)]
    test_temperature: Annotated[float, Spec("the test softmax's temperature", gt=0)]
    test_epsilon: Annotated[float, _unit('probability of a uniform action in tests ("epsilon")')]


@dataclass(frozen=True)
class EvaluationConfig:
    episodes: Annotated[int, Spec("test episodes from uniformly random starts, learning off (the paper: 1000)", ge=1)]
    chunk: Annotated[int, Spec("test episodes per parallel task (the results do not depend on it)", ge=1)]
    strategy_episodes: Annotated[int, Spec("the first this many test episodes of each point get a search-strategy "
                                           "label", ge=1)]


def _count(doc: str, low: int = 1) -> Spec:
    return Spec(doc, ge=low, le=MAX_INT)


@dataclass(frozen=True)
class PPOConfig:
    envs: Annotated[int, _count("robots stepped in lock step (env steps per vectorised step)")]
    n_steps: Annotated[int, _count("steps per robot per rollout (rollout = envs x n_steps; SB3's default 2048)")]
    batch_size: Annotated[int, _count("minibatch size")]
    epochs: Annotated[int, _count("passes over each rollout")]
    learning_rate: Annotated[float, Spec("Adam step size", gt=0)]
    gamma: Annotated[float, _unit("discount")]
    gae_lambda: Annotated[float, _unit("GAE lambda")]
    clip_range: Annotated[float, Spec("PPO's clip", gt=0)]
    ent_coef: Annotated[float, Spec("entropy bonus", ge=0)]
    vf_coef: Annotated[float, Spec("value loss weight", ge=0)]
    max_grad_norm: Annotated[float, Spec("gradient clip", gt=0)]


@dataclass(frozen=True)
class DQNConfig:
    envs: Annotated[int, _count("robots stepped in lock step")]
    learning_rate: Annotated[float, Spec("Adam step size", gt=0)]
    buffer_size: Annotated[int, _count("replay buffer transitions")]
    learning_starts: Annotated[int, _count("transitions before learning starts", 0)]
    batch_size: Annotated[int, _count("minibatch size")]
    tau: Annotated[float, Spec("target network soft update", gt=0, le=1)]
    gamma: Annotated[float, _unit("discount")]
    train_freq: Annotated[int, _count("vectorised steps between updates")]
    gradient_steps: Annotated[int, _count("gradient steps per update")]
    target_update_interval: Annotated[int, _count("env steps between target network updates")]
    exploration_fraction: Annotated[float, Spec("share of the training steps over which epsilon falls", gt=0, le=1)]
    exploration_initial_eps: Annotated[float, _unit("epsilon at the start")]
    exploration_final_eps: Annotated[float, _unit("epsilon at the end")]
    max_grad_norm: Annotated[float, Spec("gradient clip", gt=0)]


@dataclass(frozen=True)
class RLConfig:
    net_arch: Annotated[tuple[int, ...], Spec("hidden layer widths of every policy (SB3's default: 64, 64)",
                                              ge=1, le=4096, min_len=1, max_len=8)]
    ppo: PPOConfig
    dqn: DQNConfig


# --------------------------------------------------------------------------- the runs (their own sections)


@dataclass(frozen=True)
class Scale:
    """One scale of ``watermaze reproduce``: ``[scale.quick]`` and ``[scale.paper]`` (pipelines/reproduce.py)."""

    sizes: Annotated[tuple[int, ...], Spec("training data sizes of Fig. 6", ge=0, le=MAX_INT, min_len=1)]
    episodes: Annotated[int, Spec("test episodes per point", ge=1, le=MAX_INT)]
    table1_vectors: Annotated[int, Spec("random poses of Table I", ge=0, le=MAX_INT)]
    table1_sizes: Annotated[tuple[tuple[int, int], ...], Spec("the SOFMs of Table I, [rows, cols] each", ge=1,
                                                              le=MAX_MAP_SIDE, min_len=1)] = (
        (4, 4), (8, 8), (12, 12), (14, 14), (16, 16), (20, 20))
    video_episodes: Annotated[int, Spec("episodes filmed in trial.mp4", ge=1, le=1000)] = 3
    table1_own_poses: Annotated[bool, Spec("true: Table I on random poses of its own; false: on the first seed's "
                                           "SOFM training poses (no extra rendering)")] = True


SCALES = {
    "quick": Scale(sizes=(0, 10, 100, 1000, 10_000), episodes=40, table1_vectors=10_000, table1_own_poses=False),
    "paper": Scale(sizes=(0, 10, 30, 100, 300, 1000, 3000, 10_000, 30_000, 100_000), episodes=1000,
                   table1_vectors=300_000),
}
"""The defaults of ``[scale.quick]`` and ``[scale.paper]``."""


@dataclass(frozen=True)
class ScaleSections:
    quick: Scale = SCALES["quick"]
    paper: Scale = SCALES["paper"]


def _episodes(doc: str, low: int = 1, why: str = "") -> Spec:
    return Spec(doc, ge=low, why=why)


@dataclass(frozen=True)
class ProtocolSettings:
    """``watermaze experiment reversal|probe|dmp|acquisition``: ``[protocol]`` (pipelines/protocols.py)."""

    train: Annotated[int, _episodes("graph transitions and TD training moves before the protocol (not for "
                                    "acquisition: naive robots)", 0)] = 30_000
    baseline: Annotated[int, _episodes("reversal: learning-on episodes at the first platform")] = 50
    after: Annotated[int, _episodes("reversal: episodes after the move")] = 1000
    window: Annotated[int, _episodes("reversal: episodes averaged for the re-acquisition test")] = 10
    criterion: Annotated[float, Spec("reversal: re-acquired within this factor of the pre-move mean", ge=1)] = 1.2
    probe_moves: Annotated[int, _episodes("probe: moves per trial")] = 50
    days: Annotated[int, _episodes("dmp: days (a new platform each); acquisition: days")] = 8
    trials: Annotated[int, _episodes("dmp, acquisition: trials per day", 2,
                                     "savings compare the first and the last")] = 4
    reversal_days: Annotated[int, _episodes("acquisition: days after its probe trials with the platform in the "
                                            "opposite quadrant", 0)] = 4
    methods: Annotated[tuple[str, ...], Spec("registered methods run beside the protocol's own navigators, "
                                             "each after train samples (watermaze_mj/methods.py)")] = ()

    def __post_init__(self):
        object.__setattr__(self, "methods", tuple(self.methods))
        check_fields(self, "protocol")
        for ref in self.methods:
            registry.get(ref)  # a one-line error naming an unknown method


WORLD_READINGS = {"body": {"platform": {"detection": "body"}}, "half-move": {"graph": {"record": "half-move"}}}
"""The readings of the world that the two gaps to the paper turn on (docs/results.md, "The two gaps"): name
-> config overrides. The sensitivity study runs its default reading in each (``[sensitivity] worlds``)."""


@dataclass(frozen=True)
class Grid:
    """``watermaze experiment sensitivity``: ``[sensitivity]`` (pipelines/sensitivity.py)."""

    sizes: Annotated[tuple[int, ...], Spec("training sizes", ge=0, le=MAX_INT, min_len=1)] = SCALES["paper"].sizes
    episodes: Annotated[int, _episodes("test episodes per point")] = 1000
    graph: Annotated[tuple[str, ...], Spec("the graph's readings (graph.normalisation)", choices=NORMALISATIONS,
                                           min_len=1)] = NORMALISATIONS
    lambdas: Annotated[tuple[float, ...], Spec("TD's trace decays, each with its learning rate "
                                               "(pipelines/sensitivity.py TD_LAMBDAS)", ge=0, le=1, min_len=1)] = (
        0.0, 0.9, 1.0)
    policies: Annotated[tuple[str, ...], Spec("TD's test policies", choices=TD_TEST_POLICIES, min_len=1)] = (
        "greedy-ties", "softmax")
    reversal_days: Annotated[int, _episodes("acquisition: days after its probe trials with the platform in the "
                                            "opposite quadrant", 0)] = 4
    methods: Annotated[tuple[str, ...], Spec("registered methods run beside the readings, at the defaults "
                                             "(watermaze_mj/methods.py)")] = ()
    worlds: Annotated[tuple[str, ...], Spec("world readings, each a study of the default reading in that world "
                                            "(WORLD_READINGS)", choices=tuple(WORLD_READINGS))] = tuple(WORLD_READINGS)

    def recorded(self) -> dict:
        """The grid as ``settings.json`` records it (``methods`` only where some are added, so that a study
        without them keeps the fingerprint it had before the field existed)."""
        d = dict(self.__dict__)
        if not d["methods"]:
            del d["methods"]
        return d



# --------------------------------------------------------------------------- the analysis (analysis/metrics.py)


def _m(doc: str) -> Spec:
    return Spec(doc, "m", gt=0)


@dataclass(frozen=True)
class MetricSettings:
    """The water-maze measures of a track: ``[metrics]`` (analysis/metrics.py)."""

    dt: Annotated[float, Spec("resampling step for time shares", "s", gt=0)] = 0.05
    heading_distance: Annotated[float, _m("the initial heading is taken this far from the start (a move: 0.5 m)")] = 0.45
    corridor_width: Annotated[float, _m("Whishaw's corridor (default: the platform's diameter)")] = 1.6
    wall_zone: Annotated[float, _m("thigmotaxis zone (the robot stops 0.38-0.40 m from a wall)")] = 1.0
    near_wall_zone: Annotated[float, _m("the thigmotaxis zone's inner part")] = 0.7
    annulus_half_width: Annotated[float, _m("chaining annulus about the goal's distance from the centre")] = 0.6
    cell: Annotated[float, _m("grid for coverage (80 cells in the 10 x 8 m room)")] = 1.0
    heading_corridor: Annotated[float, Spec('"moving towards the goal" within this angle', "degrees", gt=0,
                                            le=180)] = 30.0
    chord: Annotated[float, _m("straightness compares the headings of successive chords this long (one move)")] = 0.5


def _share(doc: str) -> Spec:
    return Spec(doc, ge=0, le=1)


def _r(doc: str) -> Spec:
    return Spec(doc + ", in units of R (the radius of a circle of the room's area)", ge=0)


@dataclass(frozen=True)
class StrategyRules:
    """Thresholds of the robot-scaled search-strategy rules: ``[strategy]`` (analysis/metrics.py
    ``classify``); lengths in units of the arena's R."""

    direct_cse: Annotated[float, Spec("direct path: cumulative search error <=, of R^2 / drive speed", ge=0)] = 0.2
    direct_heading: Annotated[float, Spec("direct path: initial heading error <=", "degrees", ge=0, le=180)] = 40.0
    focal_centroid: Annotated[float, _r("focal search: distance to the track's centroid <=")] = 0.3
    focal_proximity: Annotated[float, _r("focal search: mean distance to the goal <=")] = 0.35
    focal_length: Annotated[tuple[float, float], _r("focal search: path length within [low, high]")] = (0.5, 5.0)
    directed_share: Annotated[float, _share("directed search: share of the path heading to the goal >=")] = 0.7
    directed_length: Annotated[float, _r("directed search: path length <=")] = 4.4
    chaining_share: Annotated[float, _share("chaining: time share in the annulus >=")] = 0.8
    chaining_quadrants: Annotated[int, Spec("chaining: quadrants visited >=", ge=0, le=4)] = 3
    chaining_coverage: Annotated[float, _share("chaining: coverage <")] = 0.4
    thigmotaxis_share: Annotated[float, _share("thigmotaxis: time share in the wall zone >=")] = 0.65
    thigmotaxis_near_share: Annotated[float, _share("thigmotaxis: time share in the near-wall zone >=")] = 0.35
    scanning_coverage: Annotated[tuple[float, float], _share("scanning: coverage within [low, high)")] = (0.05, 0.5)
    scanning_centre: Annotated[float, _r("scanning: mean distance to the centre <=")] = 0.7
    scanning_straightness: Annotated[float, _share("scanning: straightness >=")] = 0.6
    random_coverage: Annotated[float, _share("random: coverage >=")] = 0.1

    @classmethod
    def from_dict(cls, data: dict) -> "StrategyRules":
        known = {f.name for f in dataclasses.fields(cls)}
        for key in data:
            check_choice("strategy rule", key, sorted(known))
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def _pct(doc: str) -> Spec:
    return Spec(doc, "%", ge=0, le=100)


def _units(doc: str) -> Spec:
    return Spec(doc + " (Pathfinder's units: a pool of diameter 300)", ge=0)


@dataclass(frozen=True)
class PathfinderRules:
    """jsl-pathfinder 1.5.0's ``defaultParams``: ``[pathfinder]`` (analysis/pathfinder.py); lengths in tool
    units, ``*_pct`` in percent (of the radius, of the points or of the lattice cells), angles in degrees."""

    ipe_max: Annotated[float, _units("direct path: IPE <=")] = 125.0
    heading_max: Annotated[float, Spec("direct path: mean heading error <=", "degrees", ge=0, le=180)] = 40.0
    centroid_max_pct: Annotated[float, _pct("focal: mean distance to the centroid < this % of R")] = 30.0
    goal_distance_max_pct: Annotated[float, _pct("focal: mean distance to the goal < this % of R")] = 30.0
    focal_min_distance: Annotated[float, _units("focal: path length >")] = 100.0
    focal_max_distance: Annotated[float, _units("focal: path length <")] = 400.0
    corridor_min_pct: Annotated[float, _pct("directed: share of points in the angular corridor >=")] = 70.0
    corridor_ipe_max: Annotated[float, _units("directed: IPE <=")] = 1500.0
    directed_max_distance: Annotated[float, _units("directed: path length <")] = 400.0
    ipe_indirect_max: Annotated[float, _units("indirect: IPE <")] = 300.0
    heading_indirect_max: Annotated[float, Spec("indirect: mean heading error <", "degrees", ge=0, le=180)] = 70.0
    semi_centroid_max_pct: Annotated[float, _pct("semi-focal: mean distance to the centroid < this % of R")] = 50.0
    semi_goal_distance_max_pct: Annotated[float, _pct("semi-focal: mean distance to the goal < this % of R")] = 50.0
    semi_focal_min_distance: Annotated[float, _units("semi-focal: path length >")] = 0.0
    semi_focal_max_distance: Annotated[float, _units("semi-focal: path length <")] = 500.0
    annulus_min_pct: Annotated[float, _pct("chaining: share of points in the annulus >")] = 90.0
    chaining_quadrants: Annotated[int, Spec("chaining: quadrants visited >=", ge=0, le=4)] = 4
    chaining_max_coverage: Annotated[float, _pct("chaining: coverage <")] = 40.0
    scanning_coverage: Annotated[tuple[float, float], _pct("scanning: min <= coverage < max")] = (5.0, 20.0)
    scanning_centre_max_pct: Annotated[float, _pct("scanning: mean distance to the centre <= this % of R")] = 60.0
    thigmo_full_min_pct: Annotated[float, _pct("thigmotaxis: share of points beyond R - zone >=")] = 65.0
    thigmo_small_min_pct: Annotated[float, _pct("thigmotaxis: share beyond R - ceil(zone / 2) >=")] = 35.0
    thigmo_min_distance: Annotated[float, _units("thigmotaxis: path length >")] = 400.0
    random_min_coverage: Annotated[float, _pct("random: coverage >=")] = 10.0
    use_direct: Annotated[bool, Spec("apply the direct path rule")] = True
    use_focal: Annotated[bool, Spec("apply the focal search rule")] = True
    use_directed: Annotated[bool, Spec("apply the directed search rule")] = True
    use_indirect: Annotated[bool, Spec("apply the indirect search rule")] = True
    use_semi_focal: Annotated[bool, Spec("apply the semi-focal search rule (off in Pathfinder)")] = False
    use_chaining: Annotated[bool, Spec("apply the chaining rule")] = True
    use_scanning: Annotated[bool, Spec("apply the scanning rule")] = True
    use_thigmotaxis: Annotated[bool, Spec("apply the thigmotaxis rule")] = True
    use_random: Annotated[bool, Spec("apply the random search rule")] = True


# --------------------------------------------------------------------------- the whole


@dataclass(frozen=True)
class Config:
    room: RoomConfig
    panels: PanelsConfig
    platform: PlatformConfig
    cameras: CamerasConfig
    rangefinder: RangefinderConfig
    motion: MotionConfig
    start: StartConfig
    episode: EpisodeConfig
    reward: RewardConfig
    sofm: SOFMConfig
    graph: GraphConfig
    td: TDConfig
    evaluation: EvaluationConfig
    rl: RLConfig
    scale: ScaleSections = ScaleSections()
    protocol: ProtocolSettings = ProtocolSettings()
    sensitivity: Grid = Grid()
    metrics: MetricSettings = MetricSettings()
    strategy: StrategyRules = StrategyRules()
    pathfinder: PathfinderRules = PathfinderRules()
    segment: SegmentParams = SegmentParams()

    @classmethod
    def default(cls) -> "Config":
        """The defaults of ``default.toml``."""
        return load_config(None)

    def replace(self, **overrides: Mapping[str, Any]) -> "Config":
        """A new, validated config with some keys changed: ``cfg.replace(platform={"x": 2.5})``."""
        return from_dict(deep_merge(to_dict(self, full=True), overrides))

    def to_dict(self, full: bool = False) -> dict[str, Any]:
        return to_dict(self, full)


RUN_SECTIONS = ("scale", "protocol", "sensitivity")
"""The run-level sections: each run that uses one records it itself (reproduce its scale, a protocol its
settings, the sensitivity study its grid), so :func:`to_dict` leaves them out of a config's record."""
OPTIONAL_SECTIONS = (*RUN_SECTIONS, "metrics", "strategy", "pathfinder", "segment")
"""The sections a TOML file may leave out (their defaults are their dataclasses'); :func:`to_dict` records
the last four only where they differ from their defaults."""


# --------------------------------------------------------------------------- loading


def load_config(path: str | Path | None = None, overrides: Mapping[str, Any] | None = None) -> Config:
    """The defaults, overlaid by the TOML at ``path`` and then by ``overrides``."""
    data = _defaults_table()
    if path is not None:
        data = deep_merge(data, _read_toml(Path(path)))
    if overrides:
        data = deep_merge(data, overrides)
    return from_dict(data)


def _defaults_table() -> dict[str, Any]:
    """``default.toml`` as read last, read again only where the file changed (read-only: callers merge
    over it, never into it)."""
    st = DEFAULT_PATH.stat()
    stamp = (st.st_mtime_ns, st.st_size)
    if _DEFAULTS_READ.get("stamp") != stamp:
        _DEFAULTS_READ.update(stamp=stamp, table=_read_toml(DEFAULT_PATH))
    return _DEFAULTS_READ["table"]


_DEFAULTS_READ: dict[str, Any] = {}


def _read_toml(path: Path) -> dict[str, Any]:
    """The TOML file ``path``, read whole only if it is at most ``limits.MAX_TOML_BYTES`` and parsed only if
    it nests at most ``limits.MAX_TOML_DEPTH`` deep (watermaze_common/limits.py); else one ConfigError."""
    what = f"config file {str(path)!r}"
    try:
        with open(path, "rb") as fh:
            raw = fh.read(limits.MAX_TOML_BYTES + 1)
    except FileNotFoundError:
        raise ConfigError(f"{what} does not exist") from None
    except IsADirectoryError:
        raise ConfigError(f"{what} is a folder, not a TOML file") from None
    except OSError as exc:
        raise ConfigError(f"{what} cannot be read: {exc.strerror or exc}") from None
    if len(raw) > limits.MAX_TOML_BYTES:
        raise ConfigError(f"{what} is larger than {limits.MAX_TOML_BYTES:,} bytes (1 MiB), the most a config "
                          "file may be")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{what} is not text (TOML is UTF-8)") from None
    try:
        return limits.parse_toml(text, what, ConfigError)
    except ConfigError:
        raise
    except ValueError as exc:  # TOMLDecodeError, or an integer too long to convert
        raise ConfigError(f"{what} is not valid TOML: {' '.join(str(exc).split())}") from None


def deep_merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with the keys of ``over`` replaced, recursively for tables."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def from_dict(data: Mapping[str, Any]) -> Config:
    """Build and validate a :class:`Config` from nested dicts (as TOML gives).

    A config is immutable, so the same data (and the same methods registered so far, which the
    protocol's ``methods`` are checked against; no plug-in is loaded for the key) gives the config built
    the first time: a task rebuilds its config from the dict it was sent, and building one takes ~2.3 ms,
    its memo's key ~0.1 ms. Data that JSON cannot hold is built each time; what fails is not remembered."""
    try:
        key = json.dumps([data, registry.names(plugins=False)], sort_keys=True, allow_nan=False)
    except (TypeError, ValueError):
        key = None
    cfg = _BUILT.get(key) if key is not None else None
    if cfg is None:
        cfg = _build(Config, data, "")
        validate(cfg)
        if key is not None:
            if len(_BUILT) >= _BUILT_MAX:
                del _BUILT[next(iter(_BUILT))]  # the oldest
            _BUILT[key] = cfg
    return cfg


_BUILT: dict[str, Config] = {}
_BUILT_MAX = 256


_DEFAULTS = {name: getattr(Config, name) for name in OPTIONAL_SECTIONS}


def to_dict(obj: Any, full: bool = False) -> Any:
    """Nested plain dicts / lists of a config dataclass (JSON- and TOML-ready).

    Of a :class:`Config`, unless ``full``: what its runs and files record (settings.json, provenance,
    fingerprints), i.e. without the run-level sections (:data:`RUN_SECTIONS`, recorded by the runs that
    use them) and without the other optional sections where they hold their defaults, so that the record
    of a config, and every fingerprint made from it, is the one it was before those sections existed; nor
    the keys of :data:`LATER_KEYS` where they hold theirs, for the same reason."""
    out = _plain(obj)
    if isinstance(obj, Config) and not full:
        for name in OPTIONAL_SECTIONS:
            if name in RUN_SECTIONS or getattr(obj, name) == _DEFAULTS[name]:
                del out[name]
        for section, keys in LATER_KEYS.items():
            for key, default in keys.items():
                if out[section][key] == default:
                    del out[section][key]
    return out


def _plain(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj):
        return {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (tuple, list)):
        return [_plain(v) for v in obj]
    return obj


# --------------------------------------------------------------------------- what relates several keys

RULES = (
    "`panels.bottom` < `panels.top` <= `room.wall_height`",
    "each wall's `centres` and `widths` have the same length; every panel lies within its wall "
    "(`room.width` for north and south, `room.depth` for east and west) and no two panels of a wall overlap",
    "a colour has at most as many panels in the room as perception has bins for it per camera "
    + "(" + ", ".join(f"{n} {c}" for c, n in BINS_PER_COLOUR.items()) + ")",
    "the platform lies inside the room: `platform.radius` <= `platform.x` <= `room.width` - `platform.radius`, "
    "the same for `y` and `room.depth`",
    "`cameras.height` < `room.wall_height`",
    "`motion.avoid_distance` <= `start.wall_margin` < half the shorter room side, and the platform does not "
    "cover the whole start region",
    "`rl.ppo.envs` x `rl.ppo.n_steps` (the rollout) >= 2",
    "`protocol.train` >= 1 where `protocol.methods` adds methods",
)
"""The rules of :func:`validate`, as docs/config.md lists them."""


def validate(cfg: Config) -> None:
    """Raise :class:`ConfigError` where keys that are each allowed make an impossible set-up together
    (:data:`RULES`; each key's own range is checked as it is read)."""
    _validate_panels(cfg)
    pl, room = cfg.platform, cfg.room
    for axis, side in (("x", room.width), ("y", room.depth)):
        value = getattr(pl, axis)
        if not pl.radius <= value <= side - pl.radius:
            raise _error(
                f"config key 'platform.{axis}' = {value} puts the platform outside the room: "
                f"allowed {pl.radius:g} <= {axis} <= {side - pl.radius:g} (radius {pl.radius:g})", f"platform.{axis}")
    if not cfg.cameras.height < room.wall_height:
        _fail("cameras.height", f"must be in (0, room.wall_height) = (0, {room.wall_height:g}) m, "
                                f"got {cfg.cameras.height}")
    _validate_start(cfg)
    if cfg.rl.ppo.envs * cfg.rl.ppo.n_steps < 2:
        raise _error("config keys 'rl.ppo.envs' x 'rl.ppo.n_steps' (the rollout) must be >= 2", "rl.ppo.n_steps")


def _validate_panels(cfg: Config) -> None:
    p = cfg.panels
    if not p.bottom < p.top <= cfg.room.wall_height:
        raise _error(
            f"config keys 'panels.bottom'/'panels.top' must satisfy 0 <= bottom < top <= room.wall_height "
            f"({cfg.room.wall_height}), got {p.bottom} / {p.top}", "panels.top")
    counts = dict.fromkeys(BINS_PER_COLOUR, 0)
    for wall, table in p.walls().items():
        key, length = f"panels.{wall}", cfg.room.width if wall in ("north", "south") else cfg.room.depth
        counts[table.colour] += len(table.centres)
        if len(table.centres) != len(table.widths):
            raise _error(f"config keys '{key}.centres' and '{key}.widths' must have the same length, "
                              f"got {len(table.centres)} and {len(table.widths)}", f"{key}.widths")
        spans = []
        for i, (c, w) in enumerate(zip(table.centres, table.widths)):
            if c - w / 2 < 0 or c + w / 2 > length:
                _fail(f"{key}.centres[{i}]", f"= {c} with width {w} leaves the wall: the panel must lie within "
                                             f"[0, {length}] m")
            spans.append((c - w / 2, c + w / 2, i))
        spans.sort()
        for (lo0, hi0, i0), (lo1, hi1, i1) in zip(spans, spans[1:]):
            if lo1 < hi0:
                raise _error(f"config key '{key}.centres': panels {i0} and {i1} overlap ({lo0:g} to {hi0:g} m "
                                  f"and {lo1:g} to {hi1:g} m); panels must not overlap", f"{key}.centres")
    for colour, n in counts.items():
        if n > BINS_PER_COLOUR[colour]:
            raise _error(f"config key 'panels': {n} {colour} panels, but perception has only "
                              f"{BINS_PER_COLOUR[colour]} {colour} bins per camera", "panels")


def _validate_start(cfg: Config) -> None:
    margin, W, D = cfg.start.wall_margin, cfg.room.width, cfg.room.depth
    if not margin < min(W, D) / 2:
        _fail("start.wall_margin", f"must be in [0, {min(W, D) / 2:g}) m (half the shorter room side), got {margin}")
    if margin < cfg.motion.avoid_distance:
        _fail("start.wall_margin", f"= {margin} must be >= motion.avoid_distance ({cfg.motion.avoid_distance}): "
                                   "a start may not begin inside obstacle avoidance")
    pl = cfg.platform
    corners = [(x, y) for x in (margin, W - margin) for y in (margin, D - margin)]
    if all(math.hypot(x - pl.x, y - pl.y) <= pl.reach for x, y in corners):  # the disc is convex
        _fail("start.wall_margin", f"= {margin} leaves a start region ({margin:g}..{W - margin:g} x {margin:g}.."
                                   f"{D - margin:g} m) that the platform (reach {pl.reach:g} at {pl.x:g}, "
                                   f"{pl.y:g}) covers whole: no start exists off the platform")


# --------------------------------------------------------------------------- docs/config.md


def settings_markdown() -> str:
    """docs/config.md: every setting of every section (its type, default, what is allowed, its doc), from the
    declarations above and default.toml; tests/test_config.py keeps the committed file equal to this."""
    cfg = Config.default()
    lines = ["# Settings", "",
             "<!-- Generated by watermaze_mj.config.settings_markdown(); tests/test_config.py keeps it equal. -->", "",
             "Every setting, by section, as `watermaze_mj/config.py` declares it. A TOML file (`--config FILE`) "
             "sets any subset of these keys; `--set SECTION.KEY=VALUE` sets one (a TOML value). The sections of "
             "the world and of the learners take their defaults from `watermaze_mj/default.toml`; the run-level "
             "sections (`scale.quick`, `scale.paper`, `protocol`, `sensitivity`) and the analysis and perception "
             "sections (`metrics`, `strategy`, `pathfinder`, `segment`) from their dataclasses. A command-line "
             "flag that sets the same value (`experiment --train`, `--sizes`, `--episodes`, ...) overrides the "
             "config.", "",
             "A bad value stops the command with one line that names the key, the value and what is allowed "
             "(exit code 2). Besides each key's own range, these rules relate several keys:", ""]
    lines += [f"- {rule}" for rule in RULES]
    lines += ["", "A run records the settings that decide its results in `settings.json` (its fingerprint): "
              "the run-level section it uses (as `scale`, `settings` or `grid`), and the config without the "
              "run-level sections and without `metrics`, `strategy`, `pathfinder` and `segment` where they hold "
              "their defaults; `segment` counts among the sections that decide a SOFM's vectors.", ""]
    for where, cls, value in _sections(Config, cfg, ""):
        doc = cls.__doc__ or ""
        doc = "" if doc.startswith(cls.__name__ + "(") else doc.split("\n\n")[0]  # not dataclass's own signature
        if cls.__module__ != __name__:
            doc += f" `{cls.__name__}` of {cls.__module__.replace('.', '/')}.py."
        lines += [f"## [{where}]", ""] + ([" ".join(doc.replace("``", "`").split()), ""] if doc else [])
        lines += ["| key | type | default | allowed | meaning |", "|---|---|---|---|---|"]
        for name, hint in _hints(cls).items():
            base, spec = _split(hint)
            if dataclasses.is_dataclass(base):
                continue
            spec = spec or Spec("")
            allowed = ", ".join(f"`{c}`" for c in spec.choices) if spec.choices else spec.allowed(_is_int(base))
            if spec.length is not None or spec.min_len is not None or spec.max_len is not None:
                allowed = spec.count() + (f", each {allowed}" if allowed else "")
            unit = f" ({spec.unit})" if spec.unit and spec.unit not in allowed else ""
            meaning = spec.doc + unit + (f"; {spec.why}" if spec.why and spec.why not in spec.doc else "")
            lines.append(f"| `{name}` | {_type_name(base)} | `{_toml(getattr(value, name))}` | {allowed or 'any'} "
                         f"| {meaning.replace('|', '/')} |")
        lines.append("")
    return "\n".join(lines)


def _sections(cls: type, value: Any, where: str):
    """(key, dataclass, value) of every table under ``cls`` that holds settings, in declaration order."""
    own = [n for n, h in _hints(cls).items() if not dataclasses.is_dataclass(_split(h)[0])]
    if own:
        yield where, cls, value
    for name, hint in _hints(cls).items():
        base = _split(hint)[0]
        if dataclasses.is_dataclass(base):
            yield from _sections(base, getattr(value, name), _join(where, name))


def _type_name(base: Any) -> str:
    if typing.get_origin(base) is tuple:
        args = typing.get_args(base)
        inner = _type_name(args[0])
        return f"list of {inner}" if Ellipsis in args else f"[{', '.join(_type_name(a) for a in args)}]"
    return {float: "number", int: "integer", str: "string", bool: "boolean"}[base]


def _toml(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value)

"""Typed, validated settings: TOML in, frozen dataclasses out.

Every default lives in ``default.toml`` beside this file (the one source of
truth); a user TOML overrides any subset of its keys. Unknown keys, wrong
types and impossible set-ups raise :class:`ConfigError`, one line that names
the key, the value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

DEFAULT_PATH = Path(__file__).with_name("default.toml")

from perception.colours import BINS_PER_COLOUR  # the most panels a colour may have
from watermaze_common import checks
from .errors import InputError

WALLS = ("north", "east", "south", "west")


class ConfigError(InputError):
    """A setting that is unknown, mistyped or makes the set-up impossible."""


def check_choice(name: str, value, choices) -> str:
    """``value`` if it is one of ``choices``, else a one-line InputError that lists them
    (``unknown camera 'fast'; choose from 'rendered', 'analytic'``; ``watermaze_common.checks``)."""
    return checks.check_choice(name, value, choices, InputError)


@dataclass(frozen=True)
class RoomConfig:
    width: float  # x extent, m
    depth: float  # y extent, m
    wall_height: float  # m


@dataclass(frozen=True)
class WallPanels:
    colour: str  # one of BINS_PER_COLOUR
    centres: tuple[float, ...]  # along the wall, m
    widths: tuple[float, ...]  # m


@dataclass(frozen=True)
class PanelsConfig:
    bottom: float  # z of the lower edge, m
    top: float  # z of the upper edge, m
    thickness: float  # m
    north: WallPanels
    east: WallPanels
    south: WallPanels
    west: WallPanels

    def walls(self) -> dict[str, WallPanels]:
        """The four walls' panel tables, keyed by wall name."""
        return {w: getattr(self, w) for w in WALLS}


@dataclass(frozen=True)
class PlatformConfig:
    x: float  # centre, m
    y: float  # centre, m
    radius: float  # m


@dataclass(frozen=True)
class CamerasConfig:
    height: float  # m above the floor
    yaws: tuple[float, ...]  # degrees, left / forward / right
    fov: float  # horizontal, degrees
    width: int  # pixels
    height_px: int  # pixels

    @property
    def fovy(self) -> float:
        """MuJoCo's VERTICAL field of view (degrees) giving ``fov`` horizontally."""
        half = math.radians(self.fov) / 2
        return math.degrees(2 * math.atan(math.tan(half) * self.height_px / self.width))


@dataclass(frozen=True)
class RangefinderConfig:
    rays: int  # rays in the fan
    fan: float  # total angle, degrees
    height: float  # m

    def angles(self) -> tuple[float, ...]:
        """Ray directions in the robot frame, radians, right (-) to left (+)."""
        if self.rays == 1:
            return (0.0,)
        half = math.radians(self.fan) / 2
        step = 2 * half / (self.rays - 1)
        return tuple(-half + i * step for i in range(self.rays))


@dataclass(frozen=True)
class MotionConfig:
    turns: tuple[float, ...]  # degrees per action, CCW positive
    step: float  # m
    avoid_distance: float  # m
    avoid_beyond: float  # degrees
    timestep: float  # s
    control_every: int  # physics steps per control update
    drive_speed: float  # m/s
    drive_accel: float  # m/s^2
    turn_rate: float  # rad/s
    max_move_time: float  # s


@dataclass(frozen=True)
class StartConfig:
    wall_margin: float  # m


@dataclass(frozen=True)
class EpisodeConfig:
    max_moves: int


@dataclass(frozen=True)
class RewardConfig:
    goal: float  # reward of the move that reaches the platform
    timeout: float  # added to the last allowed move of an episode that missed the platform
    avoid: float  # added to a move in which obstacle avoidance engaged


# --- the experiment layer's settings (SOFM, navigators, test runs); see docs/experiments.md

NORMALISATIONS = ("state", "state-action", "pseudo-count")  # = navigation.NORMALISATIONS (a test keeps them equal)
TD_UPDATES = ("episode", "online")  # = navigation.td.UPDATES
TD_EXPLORATIONS = ("epsilon", "softmax")  # = navigation.td.EXPLORATIONS
TD_TRACES = ("replacing", "accumulating")  # = navigation.td.TRACES
TD_TEST_POLICIES = ("softmax", "greedy", "greedy-ties", "epsilon")  # = navigation.td.TEST_POLICIES


@dataclass(frozen=True)
class SOFMConfig:
    rows: int  # map rows (the paper's Experiment 1: 20)
    cols: int  # map columns (20)
    train_samples: int  # random poses whose 54-vectors train a map (the paper: 10,000)


@dataclass(frozen=True)
class GraphConfig:
    normalisation: str  # "state": n(A,C,B) / n(A) (the text); "state-action": / n(A,C) (Fig. 5); "pseudo-count"
    alpha: float  # the prior count of "pseudo-count" (and of the mdp navigator's model), >= 0
    walk_block: int  # transitions per independent random walk (the unit of parallel collection)
    hybrid_min_count: int  # the hybrid follows the graph's plan where its first move was seen this often


@dataclass(frozen=True)
class TDConfig:
    gamma: float  # discount per move, [0, 1]
    lam: float  # eligibility trace decay, [0, 1]
    lr: float  # learning rate, (0, 1]
    init_scale: float  # initial weights uniform in [-init_scale, init_scale], >= 0
    exploration: str  # "epsilon" or "softmax", while training only
    epsilon: float  # probability of a uniform random action (epsilon exploration), [0, 1]
    temperature: float  # softmax temperature, > 0
    update: str  # "episode" (after each episode, the paper) or "online"
    traces: str  # "replacing" or "accumulating"
    test_policy: str  # how TD acts in tests: "softmax" (default), "greedy", "greedy-ties", "epsilon"
    test_temperature: float  # softmax temperature in tests, > 0
    test_epsilon: float  # probability of a uniform action in tests ("epsilon"), [0, 1]


@dataclass(frozen=True)
class EvaluationConfig:
    episodes: int  # test episodes from uniformly random starts, learning off (the paper: 1000)
    chunk: int  # test episodes per parallel task (the results do not depend on it)
    strategy_episodes: int  # the first this many test episodes of each point get a search-strategy label


@dataclass(frozen=True)
class PPOConfig:
    envs: int  # robots stepped in lock step (env steps per vectorised step), >= 1
    n_steps: int  # steps per robot per rollout (rollout = envs x n_steps; SB3's default rollout is 2048)
    batch_size: int  # minibatch size, >= 1
    epochs: int  # passes over each rollout, >= 1
    learning_rate: float  # Adam step size, > 0
    gamma: float  # discount, [0, 1]
    gae_lambda: float  # GAE lambda, [0, 1]
    clip_range: float  # PPO's clip, > 0
    ent_coef: float  # entropy bonus, >= 0
    vf_coef: float  # value loss weight, >= 0
    max_grad_norm: float  # gradient clip, > 0


@dataclass(frozen=True)
class DQNConfig:
    envs: int  # robots stepped in lock step, >= 1
    learning_rate: float  # Adam step size, > 0
    buffer_size: int  # replay buffer transitions, >= 1
    learning_starts: int  # transitions before learning starts, >= 0
    batch_size: int  # minibatch size, >= 1
    tau: float  # target network soft update, (0, 1]
    gamma: float  # discount, [0, 1]
    train_freq: int  # vectorised steps between updates, >= 1
    gradient_steps: int  # gradient steps per update, >= 1
    target_update_interval: int  # env steps between target network updates, >= 1
    exploration_fraction: float  # share of the training steps over which epsilon falls, (0, 1]
    exploration_initial_eps: float  # [0, 1]
    exploration_final_eps: float  # [0, 1]
    max_grad_norm: float  # gradient clip, > 0


@dataclass(frozen=True)
class RLConfig:
    net_arch: tuple[int, ...]  # hidden layer widths of every policy (SB3's default: 64, 64)
    ppo: PPOConfig
    dqn: DQNConfig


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

    @classmethod
    def default(cls) -> "Config":
        """The defaults of ``default.toml``."""
        return load_config(None)

    def replace(self, **overrides: Mapping[str, Any]) -> "Config":
        """A new, validated config with some keys changed: ``cfg.replace(platform={"x": 2.5})``."""
        return from_dict(deep_merge(to_dict(self), overrides))

    def to_dict(self) -> dict[str, Any]:
        return to_dict(self)


# --------------------------------------------------------------------------- loading


def load_config(path: str | Path | None = None, overrides: Mapping[str, Any] | None = None) -> Config:
    """The defaults, overlaid by the TOML at ``path`` and then by ``overrides``."""
    data = _read_toml(DEFAULT_PATH)
    if path is not None:
        data = deep_merge(data, _read_toml(Path(path)))
    if overrides:
        data = deep_merge(data, overrides)
    return from_dict(data)


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"config file {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise ConfigError(f"config file {str(path)!r} is a folder, not a TOML file") from None
    except OSError as exc:
        raise ConfigError(f"config file {str(path)!r} cannot be read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"config file {str(path)!r} is not text (TOML is UTF-8)") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config file {str(path)!r} is not valid TOML: {' '.join(str(exc).split())}") from None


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
    """Build and validate a :class:`Config` from nested dicts (as TOML gives)."""
    cfg = _build(Config, data, "")
    validate(cfg)
    return cfg


def to_dict(obj: Any) -> Any:
    """Nested plain dicts / lists of a config dataclass (JSON- and TOML-ready)."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple):
        return [to_dict(v) for v in obj]
    return obj


def _build(cls: type, data: Any, where: str) -> Any:
    if not isinstance(data, Mapping):
        raise ConfigError(f"[{where}] must be a table, got {data!r}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    for key in data:
        if key not in names:
            raise ConfigError(
                f"unknown config key {_join(where, key)!r}; allowed keys here: {', '.join(names)}"
            )
    values = {}
    for name in names:
        key = _join(where, name)
        if name not in data:
            raise ConfigError(f"missing config key {key!r}")
        values[name] = _convert(hints[name], data[name], key)
    return cls(**values)


def _convert(hint: Any, value: Any, key: str) -> Any:
    if dataclasses.is_dataclass(hint):
        return _build(hint, value, key)
    origin = typing.get_origin(hint)
    if origin is tuple:
        (item,) = {a for a in typing.get_args(hint) if a is not Ellipsis}
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"config key {key!r} must be a list, got {value!r}")
        return tuple(_convert(item, v, f"{key}[{i}]") for i, v in enumerate(value))
    if origin in (typing.Union, types.UnionType):
        raise TypeError(f"unsupported config type {hint}")
    return _scalar(hint, value, key)


def _scalar(hint: type, value: Any, key: str) -> Any:
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"config key {key!r} must be a finite number, got {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"config key {key!r} must be an integer, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"config key {key!r} must be a string, got {value!r}")
        return value
    raise TypeError(f"unsupported config type {hint}")


def _join(where: str, name: str) -> str:
    return f"{where}.{name}" if where else name


# --------------------------------------------------------------------------- validation


def validate(cfg: Config) -> None:
    """Raise :class:`ConfigError` where the set-up is impossible."""
    for key in ("width", "depth", "wall_height"):
        value = getattr(cfg.room, key)
        if not 0 < value <= MAX_ROOM:
            raise ConfigError(f"config key 'room.{key}' must be in (0, {MAX_ROOM:g}] m, got {value!r}")
    _validate_panels(cfg)
    _validate_platform(cfg)
    _validate_cameras(cfg.cameras, cfg.room)
    _validate_rangefinder(cfg.rangefinder)
    _validate_motion(cfg.motion)
    _validate_start(cfg)
    if cfg.episode.max_moves < 1:
        raise ConfigError(f"config key 'episode.max_moves' must be >= 1, got {cfg.episode.max_moves}")
    _validate_experiments(cfg)
    _validate_rl(cfg)


def _positive(value: float, key: str) -> None:
    if value <= 0:
        raise ConfigError(f"config key {key!r} must be > 0, got {value!r}")


def _wall_length(cfg: Config, wall: str) -> float:
    return cfg.room.width if wall in ("north", "south") else cfg.room.depth


def _validate_panels(cfg: Config) -> None:
    p = cfg.panels
    _positive(p.thickness, "panels.thickness")
    if not 0 <= p.bottom < p.top <= cfg.room.wall_height:
        raise ConfigError(
            f"config keys 'panels.bottom'/'panels.top' must satisfy 0 <= bottom < top <= room.wall_height "
            f"({cfg.room.wall_height}), got {p.bottom} / {p.top}"
        )
    counts = dict.fromkeys(BINS_PER_COLOUR, 0)
    for wall, table in p.walls().items():
        _validate_wall(table, wall, _wall_length(cfg, wall))
        counts[table.colour] += len(table.centres)
    for colour, n in counts.items():
        if n > BINS_PER_COLOUR[colour]:
            raise ConfigError(
                f"config key 'panels': {n} {colour} panels, but perception has only "
                f"{BINS_PER_COLOUR[colour]} {colour} bins per camera"
            )


def _validate_wall(table: WallPanels, wall: str, length: float) -> None:
    key = f"panels.{wall}"
    _choice(table.colour, f"{key}.colour", tuple(BINS_PER_COLOUR))
    if len(table.centres) != len(table.widths):
        raise ConfigError(
            f"config keys '{key}.centres' and '{key}.widths' must have the same length, "
            f"got {len(table.centres)} and {len(table.widths)}"
        )
    spans = []
    for i, (c, w) in enumerate(zip(table.centres, table.widths)):
        if w <= 0:
            raise ConfigError(f"config key '{key}.widths[{i}]' must be > 0, got {w}")
        lo, hi = c - w / 2, c + w / 2
        if lo < 0 or hi > length:
            raise ConfigError(
                f"config key '{key}.centres[{i}]' = {c} with width {w} leaves the wall: "
                f"the panel must lie within [0, {length}] m"
            )
        spans.append((lo, hi, i))
    spans.sort()
    for (lo0, hi0, i0), (lo1, _hi1, i1) in zip(spans, spans[1:]):
        if lo1 < hi0:
            raise ConfigError(
                f"config key '{key}.centres': panels {i0} and {i1} overlap "
                f"({lo0:g} to {hi0:g} m and {lo1:g} to {_hi1:g} m); panels must not overlap"
            )


def _validate_platform(cfg: Config) -> None:
    pl, room = cfg.platform, cfg.room
    _positive(pl.radius, "platform.radius")
    if not (pl.radius <= pl.x <= room.width - pl.radius):
        raise ConfigError(
            f"config key 'platform.x' = {pl.x} puts the platform outside the room: "
            f"allowed {pl.radius:g} <= x <= {room.width - pl.radius:g} (radius {pl.radius:g})"
        )
    if not (pl.radius <= pl.y <= room.depth - pl.radius):
        raise ConfigError(
            f"config key 'platform.y' = {pl.y} puts the platform outside the room: "
            f"allowed {pl.radius:g} <= y <= {room.depth - pl.radius:g} (radius {pl.radius:g})"
        )


def _validate_cameras(cam: CamerasConfig, room: RoomConfig) -> None:
    if len(cam.yaws) != 3:
        raise ConfigError(f"config key 'cameras.yaws' must list 3 yaws (left, forward, right), got {list(cam.yaws)}")
    if not 0 < cam.fov < 180:
        raise ConfigError(f"config key 'cameras.fov' must be in (0, 180) degrees, got {cam.fov}")
    if not 0 < cam.height < room.wall_height:
        raise ConfigError(f"config key 'cameras.height' must be in (0, room.wall_height), got {cam.height}")
    for key, value in (("cameras.width", cam.width), ("cameras.height_px", cam.height_px)):
        if not 8 <= value <= 4096 or value % 2:
            raise ConfigError(f"config key {key!r} must be an even number of pixels in [8, 4096], got {value}")


MAX_ROOM = 100.0
"""The largest room side and wall height, m (MuJoCo's overhead camera and the analytic paths stay exact)."""
MAX_RAYS = 360
"""The most range finder rays (one sensor each in the model: the model build grows with them)."""
MAX_MAP_SIDE = 100
"""The most rows or columns of a SOFM (10,000 nodes; the paper's largest is 20 x 20)."""


def _validate_rangefinder(rf: RangefinderConfig) -> None:
    if not 3 <= rf.rays <= MAX_RAYS:
        raise ConfigError(f"config key 'rangefinder.rays' must be in 3..{MAX_RAYS}, got {rf.rays}")
    if not 0 < rf.fan <= 360:
        raise ConfigError(f"config key 'rangefinder.fan' must be in (0, 360] degrees, got {rf.fan}")
    _positive(rf.height, "rangefinder.height")


def _validate_motion(m: MotionConfig) -> None:
    if len(m.turns) != 5:
        raise ConfigError(f"config key 'motion.turns' must list 5 turns (one per action), got {list(m.turns)}")
    for i, t in enumerate(m.turns):
        if abs(t) >= 180:
            raise ConfigError(f"config key 'motion.turns[{i}]' must be in (-180, 180) degrees, got {t}")
    for key in ("step", "avoid_distance", "timestep", "drive_speed", "drive_accel", "turn_rate", "max_move_time"):
        _positive(getattr(m, key), f"motion.{key}")
    if not 0 <= m.avoid_beyond < 90:
        raise ConfigError(f"config key 'motion.avoid_beyond' must be in [0, 90) degrees, got {m.avoid_beyond}")
    if m.control_every < 1:
        raise ConfigError(f"config key 'motion.control_every' must be >= 1, got {m.control_every}")


def _validate_start(cfg: Config) -> None:
    margin = cfg.start.wall_margin
    if not 0 <= margin < min(cfg.room.width, cfg.room.depth) / 2:
        raise ConfigError(
            f"config key 'start.wall_margin' must be in [0, {min(cfg.room.width, cfg.room.depth) / 2:g}) m, got {margin}"
        )
    if margin < cfg.motion.avoid_distance:
        raise ConfigError(
            f"config key 'start.wall_margin' = {margin} must be >= motion.avoid_distance "
            f"({cfg.motion.avoid_distance}): a start may not begin inside obstacle avoidance"
        )
    pl, W, D = cfg.platform, cfg.room.width, cfg.room.depth
    corners = [(x, y) for x in (margin, W - margin) for y in (margin, D - margin)]
    if all(math.hypot(x - pl.x, y - pl.y) <= pl.radius for x, y in corners):  # the disc is convex
        raise ConfigError(
            f"config key 'start.wall_margin' = {margin} leaves a start region ({margin:g}..{W - margin:g} x "
            f"{margin:g}..{D - margin:g} m) that the platform (radius {pl.radius:g} at {pl.x:g}, {pl.y:g}) covers "
            "whole: no start exists off the platform"
        )


def _validate_experiments(cfg: Config) -> None:
    """The [sofm], [graph], [td] and [evaluation] sections."""
    for key in ("sofm.rows", "sofm.cols"):
        section, name = key.split(".")
        value = getattr(getattr(cfg, section), name)
        if not 1 <= value <= MAX_MAP_SIDE:
            raise ConfigError(f"config key {key!r} must be in 1..{MAX_MAP_SIDE}, got {value}")
    for key in ("sofm.train_samples", "graph.walk_block", "graph.hybrid_min_count",
                "evaluation.episodes", "evaluation.strategy_episodes",
                "evaluation.chunk"):
        section, name = key.split(".")
        value = getattr(getattr(cfg, section), name)
        if value < 1:
            raise ConfigError(f"config key {key!r} must be >= 1, got {value}")
    _choice(cfg.graph.normalisation, "graph.normalisation", NORMALISATIONS)
    if cfg.graph.alpha < 0:
        raise ConfigError(f"config key 'graph.alpha' must be >= 0, got {cfg.graph.alpha}")
    td = cfg.td
    for name in ("gamma", "lam", "epsilon"):
        if not 0 <= getattr(td, name) <= 1:
            raise ConfigError(f"config key 'td.{name}' must be in [0, 1], got {getattr(td, name)}")
    if not 0 < td.lr <= 1:
        raise ConfigError(f"config key 'td.lr' must be in (0, 1], got {td.lr}")
    if td.init_scale < 0:
        raise ConfigError(f"config key 'td.init_scale' must be >= 0, got {td.init_scale}")
    _positive(td.temperature, "td.temperature")
    _choice(td.exploration, "td.exploration", TD_EXPLORATIONS)
    _choice(td.update, "td.update", TD_UPDATES)
    _choice(td.traces, "td.traces", TD_TRACES)
    _choice(td.test_policy, "td.test_policy", TD_TEST_POLICIES)
    _positive(td.test_temperature, "td.test_temperature")
    if not 0 <= td.test_epsilon <= 1:
        raise ConfigError(f"config key 'td.test_epsilon' must be in [0, 1], got {td.test_epsilon}")


def _validate_rl(cfg: Config) -> None:
    """The [rl] section (Stable-Baselines3's hyperparameters; docs/rl.md)."""
    rl = cfg.rl
    if not rl.net_arch or any(not 1 <= w <= 4096 for w in rl.net_arch) or len(rl.net_arch) > 8:
        raise ConfigError(f"config key 'rl.net_arch' must be 1 to 8 layer widths in 1..4096, got {list(rl.net_arch)}")
    for section in ("ppo", "dqn"):
        sub = getattr(rl, section)
        for field in dataclasses.fields(sub):
            name, value = field.name, getattr(sub, field.name)
            key = f"rl.{section}.{name}"
            if name in ("gamma", "gae_lambda", "exploration_initial_eps", "exploration_final_eps"):
                if not 0 <= value <= 1:
                    raise ConfigError(f"config key {key!r} must be in [0, 1], got {value}")
            elif name in ("tau", "exploration_fraction"):
                if not 0 < value <= 1:
                    raise ConfigError(f"config key {key!r} must be in (0, 1], got {value}")
            elif name in ("ent_coef", "vf_coef"):
                if not (math.isfinite(value) and value >= 0):
                    raise ConfigError(f"config key {key!r} must be a finite number >= 0, got {value}")
            elif name == "learning_starts":
                if value < 0:
                    raise ConfigError(f"config key {key!r} must be >= 0, got {value}")
            elif isinstance(value, int):
                if not 1 <= value <= 10_000_000:
                    raise ConfigError(f"config key {key!r} must be in 1..10000000, got {value}")
            else:
                _positive(value, key)
    if rl.ppo.envs * rl.ppo.n_steps < 2:
        raise ConfigError("config keys 'rl.ppo.envs' x 'rl.ppo.n_steps' (the rollout) must be >= 2")


def _choice(value: str, key: str, choices: tuple[str, ...]) -> None:
    try:
        check_choice(key, value, choices)
    except ValueError:
        raise ConfigError(f"config key {key!r} is {value!r}; choose from {checks.listed(choices)}") from None

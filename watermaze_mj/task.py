"""The water-maze task: where episodes start, what a move earns, when an episode ends.

One :class:`Task` serves the episode runner (``experiments/runner.py``), the
Gymnasium environments (``gym_env.py``) and Stable-Baselines3's vectorised
environment (``experiments/rl.py``), through :class:`~watermaze_mj.steps.Steps`,
so that all give the same rewards and the same ends (docs/task.md):

- **starts**: uniform positions at least ``start.wall_margin`` from every
  wall and off the platform, uniform heading in [-pi, pi);
- **reward** of a move (``[reward]``): ``goal`` when it reaches the platform,
  plus ``avoid`` when obstacle avoidance engaged, plus ``timeout`` on the
  last allowed move of an episode that missed the platform;
- **termination**: the move ended on the platform; **truncation**: the
  ``episode.max_moves``-th move (50), or an episode's own cap, ended off it
  (:meth:`Task.outcomes`; ``steps.py`` counts the moves and ends the episodes
  of every loop with it);
- the **privileged pose**: what a navigator that may know the truth (the
  oracle) is told before each decision.
"""

from __future__ import annotations

import math

import numpy as np

from .config import Config
from .errors import InputError

NO_LIMIT = int(np.iinfo(np.int64).max)
"""A cap (or a budget) that no episode reaches: an uncapped random walk, a job without a budget."""

MAX_START_TRIES = 10_000
"""Rejection sampling of a start gives up after this many draws (the config forbids a start
region the platform covers, so this is never reached with a valid config)."""


def random_start(cfg: Config, rng: np.random.Generator) -> tuple[float, float, float]:
    """A uniform start: at least ``start.wall_margin`` from every wall, off the platform,
    uniform heading in [-pi, pi). Draws (x, y) until off the platform, then the heading."""
    m, pl = cfg.start.wall_margin, cfg.platform
    for _ in range(MAX_START_TRIES):
        x = rng.uniform(m, cfg.room.width - m)
        y = rng.uniform(m, cfg.room.depth - m)
        if math.hypot(x - pl.x, y - pl.y) > pl.reach:
            return (float(x), float(y), float(rng.uniform(-math.pi, math.pi)))
    raise InputError(f"no start found off the platform in {MAX_START_TRIES} tries: the region "
                     f"start.wall_margin = {m} leaves is covered by the platform")


def random_starts(cfg: Config, rngs, robots: np.ndarray) -> np.ndarray:
    """(m, 3) float64 starts of ``robots``, robot ``i`` drawing :func:`random_start` from its own
    generator ``rngs[i]`` (as a single environment draws from its ``np_random``)."""
    return np.array([random_start(cfg, rngs[i]) for i in robots.tolist()], np.float64)


def random_poses(cfg: Config, rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 3) poses drawn as :func:`random_start` draws one, vectorised (rejection in batches)."""
    m, pl = cfg.start.wall_margin, cfg.platform
    out = np.empty((0, 3))
    for _ in range(MAX_START_TRIES):
        if len(out) >= n:
            return out[:n]
        k = max(1024, int((n - len(out)) * 1.1))
        x = rng.uniform(m, cfg.room.width - m, k)
        y = rng.uniform(m, cfg.room.depth - m, k)
        h = rng.uniform(-math.pi, math.pi, k)
        keep = np.hypot(x - pl.x, y - pl.y) > pl.reach
        out = np.concatenate([out, np.column_stack([x, y, h])[keep]])
    raise InputError(f"could not draw {n} starts off the platform: the start region is (almost) covered by it")


class Task:
    """The task of ``cfg`` (see the module docstring)."""

    def __init__(self, cfg: Config):
        self.cfg = cfg
        self.max_moves = cfg.episode.max_moves
        self._reward = cfg.reward

    def start(self, rng: np.random.Generator) -> tuple[float, float, float]:
        """A random start (x m, y m, heading rad)."""
        return random_start(self.cfg, rng)

    def reward(self, on_platform: bool, avoided: bool = False, timed_out: bool = False) -> float:
        """What one move earns: ``goal``, plus ``avoid``, plus ``timeout`` (``timed_out``: it was the
        episode's last allowed move and missed the platform)."""
        return float(self.rewards(on_platform, avoided, timed_out))

    def rewards(self, on_platform: np.ndarray, avoided: np.ndarray, timed_out: np.ndarray) -> np.ndarray:
        """:meth:`reward` of many moves, elementwise (float64 sums in that order)."""
        r = self._reward
        return (np.where(on_platform, r.goal, 0.0) + np.where(avoided, r.avoid, 0.0)
                + np.where(timed_out, r.timeout, 0.0))

    def outcome(self, on_platform: bool, avoided: bool, moves_made: int,
                cap: int | None) -> tuple[float, bool, bool]:
        """(reward, terminated, truncated) of the move after which the episode has made
        ``moves_made`` moves. ``cap``: the episode's most moves (``episode.max_moves`` for the
        paper's episodes; None: uncapped, as a random walk): the move that reaches it off the
        platform truncates the episode and is punished as a timeout (:meth:`outcomes` of one move)."""
        reward, terminated, truncated = self.outcomes(np.array([on_platform], bool), np.array([avoided], bool),
                                                      np.array([moves_made], np.int64),
                                                      np.array([NO_LIMIT if cap is None else cap], np.int64))
        return float(reward[0]), bool(terminated[0]), bool(truncated[0])

    def outcomes(self, on_platform: np.ndarray, avoided: np.ndarray, moves_made: np.ndarray,
                 caps: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(reward, terminated, truncated) of many moves, elementwise: the one rule of an episode's
        end. ``caps``: each episode's most moves (:data:`NO_LIMIT`: uncapped; default
        ``episode.max_moves``). Terminated: the move ended on the platform; truncated: it reached
        the cap off the platform, and is punished as a timeout."""
        on = np.asarray(on_platform, bool)
        truncated = ~on & (np.asarray(moves_made) >= (self.max_moves if caps is None else caps))
        return self.rewards(on, avoided, truncated), on.copy(), truncated

    def privileged(self, pose) -> tuple[float, float, float]:
        """The true pose (x m, y m, heading rad), for navigators with ``uses_pose`` (the oracle)."""
        return tuple(float(v) for v in pose)

"""The water-maze task: where episodes start, what a move earns, when an episode ends.

One :class:`Task` serves the episode runner (``experiments/runner.py``) and
the Gymnasium environments (``gym_env.py``), so that both give the same
rewards and the same ends (docs/task.md):

- **starts**: uniform positions at least ``start.wall_margin`` from every
  wall and off the platform, uniform heading in [-pi, pi);
- **reward** of a move (``[reward]``): ``goal`` when it reaches the platform,
  plus ``avoid`` when obstacle avoidance engaged, plus ``timeout`` on the
  last allowed move of an episode that missed the platform;
- **termination**: the move ended on the platform; **truncation**: the
  ``episode.max_moves``-th move (50) ended off it;
- the **privileged pose**: what a navigator that may know the truth (the
  oracle) is told before each decision.
"""

from __future__ import annotations

import math

import numpy as np

from .config import Config
from .errors import InputError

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
        if math.hypot(x - pl.x, y - pl.y) > pl.radius:
            return (float(x), float(y), float(rng.uniform(-math.pi, math.pi)))
    raise InputError(f"no start found off the platform in {MAX_START_TRIES} tries: the region "
                     f"start.wall_margin = {m} leaves is covered by the platform")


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
        keep = np.hypot(x - pl.x, y - pl.y) > pl.radius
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
        r = self._reward
        return (r.goal if on_platform else 0.0) + (r.avoid if avoided else 0.0) + (r.timeout if timed_out else 0.0)

    def rewards(self, on_platform: np.ndarray, avoided: np.ndarray, timed_out: np.ndarray) -> np.ndarray:
        """:meth:`reward` of many moves, elementwise (the same float64 sums)."""
        r = self._reward
        return (np.where(on_platform, r.goal, 0.0) + np.where(avoided, r.avoid, 0.0)
                + np.where(timed_out, r.timeout, 0.0))

    def outcome(self, on_platform: bool, avoided: bool, moves_made: int,
                cap: int | None) -> tuple[float, bool, bool]:
        """(reward, terminated, truncated) of the move after which the episode has made
        ``moves_made`` moves. ``cap``: the episode's most moves (``episode.max_moves`` for the
        paper's episodes; None: uncapped, as a random walk): the move that reaches it off the
        platform truncates the episode and is punished as a timeout."""
        truncated = not on_platform and cap is not None and moves_made >= cap
        return self.reward(on_platform, avoided, truncated), bool(on_platform), bool(truncated)

    def outcomes(self, on_platform: np.ndarray, avoided: np.ndarray,
                 moves_made: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`outcome` of many episodes capped at ``episode.max_moves``, elementwise."""
        on = np.asarray(on_platform, bool)
        truncated = ~on & (np.asarray(moves_made) >= self.max_moves)
        return self.rewards(on, avoided, truncated), on.copy(), truncated

    def privileged(self, pose) -> tuple[float, float, float]:
        """The true pose (x m, y m, heading rad), for navigators with ``uses_pose`` (the oracle)."""
        return tuple(float(v) for v in pose)

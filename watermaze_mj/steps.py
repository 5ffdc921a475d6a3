"""The one step of the task's episodes: move robots of a batched maze, count their moves, end their episodes.

Every loop that runs episodes steps through a :class:`Steps`: the episode runner
(``experiments/runner.py``), the Gymnasium environments, single and vector
(``gym_env.py``), and Stable-Baselines3's vectorised environment
(``experiments/rl.py``). So the rule of an episode is written here once
(docs/task.md):

- an episode begins at a pose (:meth:`Steps.begin`) with its cap of moves
  (``episode.max_moves`` unless given; :data:`~watermaze_mj.task.NO_LIMIT`:
  none, as a random walk's) and its budget (the moves it may make before its
  job's budget is spent; ``NO_LIMIT``: none, as in the environments);
- each move (:meth:`Steps.step`) is counted and earns the task's reward
  (:meth:`~watermaze_mj.task.Task.outcomes`);
- the episode ends on the platform (``terminated``), at its cap off the platform
  (``truncated``: that move is punished as a timeout), or when its budget is
  spent (``cut``: neither terminated nor truncated, not punished).

What a loop does around it is its own: the runner asks navigators and records
the episodes, the Gymnasium vector environment restarts an ended robot at the
next step, Stable-Baselines3's at once.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .maze import BatchedMaze
from .robot import Moves
from .task import NO_LIMIT, Task


class Step(NamedTuple):
    """One move of each of ``m`` robots and what it did to their episodes (arrays, robot by robot;
    a named tuple, cheaper to make than a dataclass at every move of a single environment)."""

    moves: Moves  # the maze's move: poses, on_platform, avoided, sim_time
    made: np.ndarray  # (m,) int64: moves made in the episode, this one included
    reward: np.ndarray  # (m,) float64: the task's reward of the move
    terminated: np.ndarray  # (m,) bool: the move ended on the platform
    truncated: np.ndarray  # (m,) bool: it was the episode's capped move and ended off the platform (punished)
    cut: np.ndarray  # (m,) bool: the budget is spent, the episode neither terminated nor truncated
    ended: np.ndarray  # (m,) bool: terminated, truncated or cut


class Steps:
    """The episodes of the robots of ``maze``: each robot's moves, cap and budget (module docstring)."""

    def __init__(self, maze: BatchedMaze, task: Task):
        n = maze.n
        self.maze, self.task = maze, task
        self.moves = np.zeros(n, np.int64)  # moves made in each robot's episode
        self.caps = np.full(n, task.max_moves, np.int64)
        self.budgets = np.full(n, NO_LIMIT, np.int64)
        self.ended = np.ones(n, bool)  # no episode under way: not begun yet, or ended
        self._all = np.arange(n, dtype=np.int64)

    def begin(self, robots: np.ndarray, poses, caps=None, budgets=None) -> None:
        """Start an episode on each of ``robots`` (int64 indices) at ``poses`` (m, 3); ``caps``
        and ``budgets``: (m,) or one value for all (default ``episode.max_moves`` and
        :data:`~watermaze_mj.task.NO_LIMIT`)."""
        self.maze.reset(poses, robots)
        self.moves[robots] = 0
        self.caps[robots] = self.task.max_moves if caps is None else caps
        self.budgets[robots] = NO_LIMIT if budgets is None else budgets
        self.ended[robots] = False

    def step(self, actions: np.ndarray, robots: np.ndarray | None = None) -> Step:
        """Move ``robots`` (int64 indices; default all, in order) by ``actions`` (m,) and end the
        episodes that are over (module docstring). A robot without an episode under way is a
        RuntimeError: begin one first."""
        idx = self._all if robots is None else robots
        if np.count_nonzero(self.ended[idx]):
            raise RuntimeError(f"robots {idx[self.ended[idx]].tolist()} have no episode under way "
                               "(it ended, or none began): begin one before stepping them")
        moves = self.maze.move(actions, robots)
        self.moves[idx] += 1
        made = self.moves[idx]
        reward, terminated, truncated = self.task.outcomes(moves.on_platform, moves.avoided, made, self.caps[idx])
        over = terminated | truncated
        cut = (made >= self.budgets[idx]) & ~over
        ended = over | cut
        self.ended[idx] = ended
        return Step(moves, made, reward, terminated, truncated, cut, ended)

    def moves_left(self, robot: int) -> int | None:
        """The moves left before ``robot``'s episode reaches its cap (None: uncapped)."""
        cap = int(self.caps[robot])
        return None if cap == NO_LIMIT else cap - int(self.moves[robot])

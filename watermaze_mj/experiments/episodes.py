"""Episodes: the loop lives here, outside the simulator and the navigators.

An episode starts at a random pose (or a given one) and ends on the platform
or after ``episode.max_moves`` moves; a failed episode counts ``max_moves``.
Per move it records the pose, the node, the action, whether avoidance fired
and whether the robot is on the platform.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Protocol

import numpy as np

from ..maze import WaterMaze

NO_NODE = -1  # the node recorded when no state function is used


class Policy(Protocol):
    def act(self, node: int, rng: np.random.Generator) -> int: ...


@dataclass
class Episode:
    """One episode's record; arrays are per pose (n + 1) or per move (n)."""

    poses: np.ndarray  # (n + 1, 3) x m, y m, heading rad: the start, then after each move
    nodes: np.ndarray  # (n + 1,) int64 state before each move and after the last
    actions: np.ndarray  # (n,) int64
    avoided: np.ndarray  # (n,) bool
    on_platform: np.ndarray  # (n,) bool, after each move
    sim_time: np.ndarray  # (n,) simulated seconds of each move
    max_moves: int = field(default=50)

    @property
    def success(self) -> bool:
        return bool(len(self.on_platform) and self.on_platform[-1])

    @property
    def moves(self) -> int:
        """Moves to the platform; ``max_moves`` for a failed episode."""
        return len(self.actions) if self.success else self.max_moves


StateFn = Callable[[WaterMaze], int]


def run_episode(
    maze: WaterMaze,
    policy: Policy,
    rng: np.random.Generator,
    state: StateFn | None = None,
    start: tuple[float, float, float] | None = None,
    max_moves: int | None = None,
    on_move: Callable[[int, int, int, "MoveInfo"], None] | None = None,
) -> Episode:
    """Run one episode of ``policy`` from ``start`` (or a random start of ``maze.rng``).

    ``state(maze)`` gives the node the policy acts on (perception + SOFM); without
    it the node is :data:`NO_NODE`. ``on_move(node, action, next_node, info)`` is
    called after every move (the hook navigators learn through).
    """
    max_moves = maze.config.episode.max_moves if max_moves is None else max_moves
    maze.reset(pose=start, observe=False)
    node = state(maze) if state else NO_NODE
    poses, nodes, actions, avoided, on, times = [maze.pose], [node], [], [], [], []
    for _ in range(max_moves):
        action = int(policy.act(node, rng))
        res = maze.move(action)
        next_node = state(maze) if state and not res.on_platform else NO_NODE
        if on_move is not None:
            on_move(node, action, next_node, MoveInfo(res.on_platform, res.avoided, len(actions) + 1 == max_moves))
        poses.append(res.pose)
        nodes.append(next_node)
        actions.append(action)
        avoided.append(res.avoided)
        on.append(res.on_platform)
        times.append(res.sim_time)
        node = next_node
        if res.on_platform:
            break
    return Episode(np.array(poses), np.array(nodes, np.int64), np.array(actions, np.int64),
                   np.array(avoided, bool), np.array(on, bool), np.array(times), max_moves)


@dataclass(frozen=True)
class MoveInfo:
    on_platform: bool
    avoided: bool
    last: bool  # the episode's last allowed move


class UniformRandom:
    """The random policy: each of the five actions with probability 1/5."""

    def act(self, node: int, rng: np.random.Generator) -> int:
        return int(rng.integers(5))


EPISODE_COLUMNS = ("episode", "step", "x", "y", "heading", "action", "node", "avoided", "on_platform", "sim_time")


def write_episodes_csv(path: Path, episodes: Iterable[Episode]) -> None:
    """A tidy CSV, one row per pose: step 0 is the start (no action)."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(EPISODE_COLUMNS)
        for e, ep in enumerate(episodes):
            for s, (x, y, h) in enumerate(ep.poses):
                if s == 0:
                    w.writerow([e, 0, repr(float(x)), repr(float(y)), repr(float(h)), "", int(ep.nodes[0]), "", "", ""])
                else:
                    w.writerow([e, s, repr(float(x)), repr(float(y)), repr(float(h)), int(ep.actions[s - 1]), int(ep.nodes[s]),
                                int(ep.avoided[s - 1]), int(ep.on_platform[s - 1]), repr(float(ep.sim_time[s - 1]))])


def mean_interval(values: np.ndarray, z: float = 1.96) -> tuple[float, float, float]:
    """Mean and its normal-approximation 95 % interval (low, high)."""
    v = np.asarray(values, float)
    m = float(v.mean())
    half = z * float(v.std(ddof=1)) / np.sqrt(len(v)) if len(v) > 1 else float("nan")
    return m, m - half, m + half

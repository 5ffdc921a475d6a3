"""Episodes: the loop lives here, outside the simulator and the navigators.

An episode starts at a given pose (or a random start of ``maze.rng``) and ends
on the platform or after ``episode.max_moves`` moves (50); a failed episode
counts ``max_moves``. Per move it records the pose, the node, the action,
whether avoidance fired and whether the robot is on the platform.

The runner talks to a navigator (``navigation.Navigator``) through its
protocol (docs/navigation.md): ``reset()``; per move ``act(node, rng)``, the
move, and -- while the navigator is ``learning`` -- ``observe(node, action,
next_node, reward)`` with ``next_node = GOAL`` on the platform and the reward
from ``nav.reward(on_platform, avoided, timed_out)`` where the navigator has
one (TD); finally ``end_episode(success)``. An :class:`OracleNavigator` is
given the true pose before each decision. Any object with ``act(node, rng)``
also works as a policy (it is only asked to act).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Protocol

import numpy as np

from navigation import GOAL, Navigator, OracleNavigator

from ..maze import MoveResult, WaterMaze

NO_NODE = -1
"""The node recorded when no state function is used; also the node after the move onto
the platform (``navigation.GOAL`` is -1 too)."""


class Policy(Protocol):
    def act(self, node: int, rng: np.random.Generator) -> int: ...


@dataclass
class Episode:
    """One episode's record; arrays are per pose (n + 1) or per move (n)."""

    poses: np.ndarray  # (n + 1, 3) x m, y m, heading rad: the start, then after each move
    nodes: np.ndarray  # (n + 1,) int64 state before each move and after the last (GOAL on the platform)
    actions: np.ndarray  # (n,) int64
    avoided: np.ndarray  # (n,) bool
    on_platform: np.ndarray  # (n,) bool, after each move
    sim_time: np.ndarray  # (n,) simulated seconds of each move
    max_moves: int = field(default=50)
    truncated: bool = False  # ended by a training budget before the platform or max_moves

    @property
    def success(self) -> bool:
        """The episode ended on the platform."""
        return bool(len(self.on_platform) and self.on_platform[-1])

    @property
    def moves(self) -> int:
        """Moves to the platform; ``max_moves`` for a failed episode (the moves made if truncated)."""
        return len(self.actions) if self.success or self.truncated else self.max_moves


StateFn = Callable[[WaterMaze], int]


@dataclass(frozen=True)
class MoveInfo:
    on_platform: bool
    avoided: bool
    last: bool  # the episode's last allowed move (max_moves)


def run_episode(
    maze: WaterMaze,
    policy: Policy,
    rng: np.random.Generator,
    state: StateFn | None = None,
    start: tuple[float, float, float] | None = None,
    max_moves: int | None = None,
    budget: int | None = None,
    on_move: Callable[[int, int, int, MoveInfo], None] | None = None,
) -> Episode:
    """Run one episode of ``policy`` from ``start`` (x m, y m, heading rad; or a random start of ``maze.rng``).

    ``state(maze)`` gives the node the policy acts on (e.g. a
    :class:`~watermaze_mj.experiments.perceiver.Perceiver`); without it the node is
    :data:`NO_NODE` and a navigator is not told its moves. ``rng`` serves the policy's
    decisions (exploration, ties, random actions). ``budget`` cuts the episode after
    that many moves (a training budget; the cut episode is ``truncated`` and is not
    punished as a timeout). ``on_move(node, action, next_node, info)`` is called after
    every move, once the navigator has observed it.
    """
    max_moves = maze.config.episode.max_moves if max_moves is None else max_moves
    limit = max_moves if budget is None else min(max_moves, budget)
    nav = policy if isinstance(policy, Navigator) else None
    learns = nav is not None and nav.learning and state is not None
    if nav is not None:
        nav.reset()
    maze.reset(pose=start, observe=False)
    node = state(maze) if state else NO_NODE
    rec = EpisodeRecorder(maze.pose, node)
    res = None
    for t in range(limit):
        if isinstance(policy, OracleNavigator):
            policy.set_pose(maze.pose)
        action = int(policy.act(node, rng))
        res = maze.move(action)
        next_node = GOAL if res.on_platform else state(maze) if state else NO_NODE
        last = t == max_moves - 1
        if learns:
            nav.observe(node, action, next_node, move_reward(nav, res, last))
        rec.add(res, action, next_node)
        if on_move is not None:
            on_move(node, action, next_node, MoveInfo(res.on_platform, res.avoided, last))
        node = next_node
        if res.on_platform:
            break
    success = res is not None and res.on_platform
    if nav is not None:
        nav.end_episode(success)
    return rec.episode(max_moves, truncated=not success and limit < max_moves)


def move_reward(nav: Navigator, res: MoveResult, last: bool) -> float:
    """The reward of one move for ``nav``: ``nav.reward(on_platform, avoided, timed_out)`` where it
    has one (TD), else 0. ``timed_out``: the episode's last allowed move missed the platform."""
    reward = getattr(nav, "reward", None)
    return float(reward(res.on_platform, res.avoided, last and not res.on_platform)) if reward else 0.0


class EpisodeRecorder:
    """Collects the per-move records of one episode."""

    def __init__(self, pose, node: int):
        self.poses, self.nodes = [pose], [node]
        self.actions, self.avoided, self.on, self.times = [], [], [], []

    def add(self, res: MoveResult, action: int, next_node: int) -> None:
        self.poses.append(res.pose)
        self.nodes.append(next_node)
        self.actions.append(action)
        self.avoided.append(res.avoided)
        self.on.append(res.on_platform)
        self.times.append(res.sim_time)

    def episode(self, max_moves: int, truncated: bool = False) -> Episode:
        return Episode(np.array(self.poses, np.float64).reshape(-1, 3), np.array(self.nodes, np.int64),
                       np.array(self.actions, np.int64), np.array(self.avoided, bool), np.array(self.on, bool),
                       np.array(self.times, np.float64), max_moves, truncated)


class UniformRandom:
    """The random policy without a state: each of the five actions with probability 1/5.

    (``navigation.RandomNavigator`` is the same policy for runs with a SOFM; it draws
    the same actions from the same generator.)
    """

    def act(self, node: int, rng: np.random.Generator) -> int:
        return int(rng.integers(5))


EPISODE_COLUMNS = ("episode", "step", "t", "x", "y", "heading", "action", "node", "on_platform", "avoided", "move_time")
"""The trajectory CSV's columns: the generic (x, y, time) track that Pathfinder and Rtrack read, and ours."""


def write_episodes_csv(path: Path, episodes: Iterable[Episode]) -> None:
    """A tidy trajectory CSV, one row per pose (:data:`EPISODE_COLUMNS`).

    ``step`` 0 is the start (``action`` -1, ``move_time`` 0); then one row after each
    move. ``t`` is the simulated time since the episode's start (the sum of the moves'
    ``move_time``), s; ``x``, ``y`` m; ``heading`` rad; ``node`` is the state at that pose
    (-1 on the platform or when no state is computed); ``on_platform`` and ``avoided``
    are 0/1 for the move that ended there. Floats are written exactly (``repr``), so
    :func:`read_episodes_csv` gives back the same arrays.
    """
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(EPISODE_COLUMNS)
        for e, ep in enumerate(episodes):
            t = np.concatenate([[0.0], np.cumsum(ep.sim_time)])
            for s, (x, y, h) in enumerate(ep.poses):
                move = s - 1
                w.writerow([e, s, repr(float(t[s])), repr(float(x)), repr(float(y)), repr(float(h)),
                            int(ep.actions[move]) if s else -1, int(ep.nodes[s]),
                            int(ep.on_platform[move]) if s else 0, int(ep.avoided[move]) if s else 0,
                            repr(float(ep.sim_time[move])) if s else "0.0"])


def read_episodes_csv(path: Path) -> dict[str, np.ndarray]:
    """The columns of a trajectory CSV (:func:`write_episodes_csv`) as arrays: int64 for
    ``episode, step, action, node``, bool for ``on_platform, avoided``, float64 for the rest.
    A file without these columns is a one-line ValueError naming the first one missing."""
    ints, bools = {"episode", "step", "action", "node"}, {"on_platform", "avoided"}
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, [])
        missing = [c for c in EPISODE_COLUMNS if c not in header]
        if missing:
            raise ValueError(f"{str(path)!r} is not a trajectory CSV: it has no {missing[0]!r} column")
        rows = list(reader)
    cols = {c: [r[header.index(c)] for r in rows] for c in EPISODE_COLUMNS}
    out = {}
    for c, v in cols.items():
        try:
            out[c] = (np.array([int(x) for x in v], np.int64) if c in ints else
                      np.array([bool(int(x)) for x in v], bool) if c in bools else np.array([float(x) for x in v]))
        except ValueError as exc:
            raise ValueError(f"{str(path)!r} column {c!r}: {exc}") from None
    return out


def episodes_from_csv(path: Path, max_moves: int = 50) -> list[Episode]:
    """The episodes of a trajectory CSV (``truncated`` is not stored: False)."""
    a = read_episodes_csv(path)
    out = []
    for e in np.unique(a["episode"]):
        rows = np.flatnonzero(a["episode"] == e)
        rows = rows[np.argsort(a["step"][rows], kind="stable")]
        moves = rows[1:]
        out.append(Episode(np.column_stack([a["x"][rows], a["y"][rows], a["heading"][rows]]), a["node"][rows],
                           a["action"][moves], a["avoided"][moves], a["on_platform"][moves], a["move_time"][moves],
                           max_moves))
    return out


def mean_interval(values: np.ndarray, z: float = 1.96) -> tuple[float, float, float]:
    """Mean and its normal-approximation 95 % interval (low, high)."""
    v = np.asarray(values, float)
    m = float(v.mean())
    half = z * float(v.std(ddof=1)) / np.sqrt(len(v)) if len(v) > 1 else float("nan")
    return m, m - half, m + half


def summarise(episodes: list[Episode]) -> dict:
    """Mean moves per episode (a failure counts ``max_moves``) with its 95 % interval, the
    share that reached the platform, the number of episodes and of moves made."""
    moves = np.array([e.moves for e in episodes])
    m, lo, hi = mean_interval(moves)
    return {"mean_moves": m, "ci_low": float(lo), "ci_high": float(hi),
            "success_rate": float(np.mean([e.success for e in episodes])),
            "episodes": len(episodes), "moves_made": int(sum(len(e.actions) for e in episodes))}

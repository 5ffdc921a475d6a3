"""Episode records: what the runner (``runner.py``) keeps of each episode, and the trajectory CSV.

An episode starts at a pose and ends on the platform or after its cap of moves
(``episode.max_moves``, 50); a failed episode counts the cap. Per move it
records the pose, the node, the action, whether avoidance fired and whether
the robot is on the platform.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

import numpy as np

from .. import io
from ..errors import InputError

from navigation.base import NO_NODE  # noqa: E402  the node recorded when no SOFM is used (navigation/base.py);
# also the node after the move onto the platform (``navigation.GOAL`` is -1 too)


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


FEW = 4
"""Up to this many robots a step, :meth:`EpisodeBuffers.add` writes item by item (six numpy assignments by
index arrays cost more than the items of a few robots)."""


class EpisodeBuffers:
    """The episodes under way on ``n`` robots, recorded as rows of arrays (robot, move): one call per
    lock step records every robot's move (:meth:`add`), one copy per episode makes its record
    (:meth:`episode`). A row holds ``length`` moves; an episode longer than that (a random walk) moves
    each full row's moves to that robot's own list of pieces."""

    FIELDS = ("poses", "nodes", "actions", "avoided", "on", "times")

    def __init__(self, n: int, length: int = 64):
        self.length = length
        self.count = np.zeros(n, np.int64)  # moves in each robot's row
        self.poses, self.nodes = np.zeros((n, length + 1, 3)), np.zeros((n, length + 1), np.int64)  # index 0: the start
        self.actions, self.times = np.zeros((n, length), np.int64), np.zeros((n, length))
        self.avoided, self.on = np.zeros((n, length), bool), np.zeros((n, length), bool)
        self._pieces: dict[int, list[tuple]] = {}  # robot -> full rows of its episode, in order

    def begin(self, robots: np.ndarray, poses: np.ndarray, nodes: np.ndarray) -> None:
        """Episodes start on ``robots`` at ``poses`` (m, 3) in ``nodes`` (m,)."""
        self.count[robots] = 0
        self.poses[robots, 0] = poses
        self.nodes[robots, 0] = nodes
        for r in robots.tolist():
            self._pieces.pop(r, None)

    def add(self, robots: np.ndarray, poses: np.ndarray, on_platform: np.ndarray, avoided: np.ndarray,
            sim_time: np.ndarray, actions: np.ndarray, next_nodes: np.ndarray) -> None:
        """One move of each of ``robots`` (arrays, robot by robot)."""
        if len(robots) <= FEW:  # a few robots (one per seed of a TD lock step): item by item is cheaper
            for i, r in enumerate(robots.tolist()):
                k = int(self.count[r])
                if k >= self.length:
                    self._shelve(r)
                    k = 0
                self.poses[r, k + 1] = poses[i]
                self.nodes[r, k + 1] = next_nodes[i]
                self.actions[r, k] = actions[i]
                self.avoided[r, k] = avoided[i]
                self.on[r, k] = on_platform[i]
                self.times[r, k] = sim_time[i]
                self.count[r] = k + 1
            return
        k = self.count[robots]
        full = k >= self.length
        if full.any():
            for r in robots[full].tolist():
                self._shelve(r)
            k = self.count[robots]
        self.poses[robots, k + 1] = poses
        self.nodes[robots, k + 1] = next_nodes
        self.actions[robots, k] = actions
        self.avoided[robots, k] = avoided
        self.on[robots, k] = on_platform
        self.times[robots, k] = sim_time
        self.count[robots] = k + 1

    def _shelve(self, r: int) -> None:
        """Move robot ``r``'s full row to its pieces; the row goes on from its last pose."""
        n = self.length
        self._pieces.setdefault(r, []).append((self.poses[r, :n].copy(), self.nodes[r, :n].copy(),
                                               *(getattr(self, f)[r].copy() for f in self.FIELDS[2:])))
        self.poses[r, 0], self.nodes[r, 0] = self.poses[r, n], self.nodes[r, n]
        self.count[r] = 0

    def episode(self, robot: int, max_moves: int, truncated: bool = False) -> Episode:
        """The record of ``robot``'s episode (copies: the rows are the next episode's)."""
        n = int(self.count[robot])
        last = (self.poses[robot, : n + 1], self.nodes[robot, : n + 1],
                *(getattr(self, f)[robot, :n] for f in self.FIELDS[2:]))
        parts = [*self._pieces.pop(robot, []), last]
        arrays = [np.concatenate(a) for a in zip(*parts)] if len(parts) > 1 else [a.copy() for a in last]
        return Episode(*arrays, max_moves, truncated)


EPISODE_COLUMNS = ("episode", "step", "t", "x", "y", "heading", "action", "node", "on_platform", "avoided", "move_time")
"""The trajectory CSV's columns (``watermaze export`` turns them into Pathfinder's and Rtrack's layouts:
:mod:`~watermaze_mj.analysis.export`)."""


def write_episodes_csv(path: Path, episodes: Iterable[Episode]) -> None:
    """A tidy trajectory CSV, one row per pose (:data:`EPISODE_COLUMNS`).

    ``step`` 0 is the start (``action`` -1, ``move_time`` 0); then one row after each
    move. ``t`` is the simulated time since the episode's start (the sum of the moves'
    ``move_time``), s; ``x``, ``y`` m; ``heading`` rad; ``node`` is the state at that pose
    (-1 on the platform or when no state is computed); ``on_platform`` and ``avoided``
    are 0/1 for the move that ended there. Floats are written exactly (``repr``), so
    :func:`read_episodes_csv` gives back the same arrays.
    """
    def rows():
        for e, ep in enumerate(episodes):
            t = np.concatenate([[0.0], np.cumsum(ep.sim_time)])
            for s, (x, y, h) in enumerate(ep.poses):
                move = s - 1
                yield [e, s, repr(float(t[s])), repr(float(x)), repr(float(y)), repr(float(h)),
                       int(ep.actions[move]) if s else -1, int(ep.nodes[s]),
                       int(ep.on_platform[move]) if s else 0, int(ep.avoided[move]) if s else 0,
                       repr(float(ep.sim_time[move])) if s else "0.0"]

    io.write_csv(path, EPISODE_COLUMNS, rows())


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
            raise InputError(f"{str(path)!r} is not a trajectory CSV: it has no {missing[0]!r} column")
        rows = list(reader)
    cols = {c: [r[header.index(c)] for r in rows] for c in EPISODE_COLUMNS}
    out = {}
    for c, v in cols.items():
        try:
            out[c] = (np.array([int(x) for x in v], np.int64) if c in ints else
                      np.array([bool(int(x)) for x in v], bool) if c in bools else np.array([float(x) for x in v]))
        except ValueError as exc:
            raise InputError(f"{str(path)!r} column {c!r}: {exc}") from None
    return out


def episodes_from_csv(path: Path, max_moves: int = 50) -> list[Episode]:
    """The episodes of a trajectory CSV (``truncated`` is not stored: False)."""
    return episodes_from_columns(read_episodes_csv(path), max_moves)


def episodes_from_columns(a: dict[str, np.ndarray], max_moves: int = 50) -> list[Episode]:
    """The episodes of a trajectory CSV's columns (:func:`read_episodes_csv`), in the order of their
    ``episode`` values (``np.unique``), each's rows in the order of ``step``."""
    out = []
    for e in np.unique(a["episode"]):
        rows = np.flatnonzero(a["episode"] == e)
        rows = rows[np.argsort(a["step"][rows], kind="stable")]
        moves = rows[1:]
        out.append(Episode(np.column_stack([a["x"][rows], a["y"][rows], a["heading"][rows]]), a["node"][rows],
                           a["action"][moves], a["avoided"][moves], a["on_platform"][moves], a["move_time"][moves],
                           max_moves))
    return out


def mean_interval(values: np.ndarray, z: float = 1.96, low: float = -np.inf,
                  high: float = np.inf) -> tuple[float, float | None, float | None]:
    """Mean and its normal-approximation 95 % interval (low, high), clipped to [low, high] (what is
    possible); the bounds are None (absent) with fewer than two values."""
    v = np.asarray(values, float)
    m = float(v.mean())
    if len(v) < 2:
        return m, None, None
    half = z * float(v.std(ddof=1)) / np.sqrt(len(v))
    return m, float(max(m - half, low)), float(min(m + half, high))


def summarise(episodes: list[Episode]) -> dict:
    """Mean moves per episode (a failure counts ``max_moves``) with its 95 % interval (within
    0..max_moves; None with one episode), the share that reached the platform, the number of
    episodes and of moves made."""
    moves = np.array([e.moves for e in episodes])
    m, lo, hi = mean_interval(moves, low=0.0, high=float(max(e.max_moves for e in episodes)))
    return {"mean_moves": m, "ci_low": lo, "ci_high": hi,
            "success_rate": float(np.mean([e.success for e in episodes])),
            "episodes": len(episodes), "moves_made": int(sum(len(e.actions) for e in episodes))}

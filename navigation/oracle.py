"""A near-optimal baseline that knows the true pose and the platform.

Policy: choose the action that minimises the number of moves to reach the platform,
estimated by an exact search over the next ``lookahead`` moves (turn, then ``step``
forward; a move reaches the platform when its straight segment passes within the
platform radius of the centre) plus a cost-to-go table ``V(d, phi)`` at the leaves.
``V`` is the minimum number of moves from a platform at distance ``d`` (m) and bearing
``phi`` (rad, counter-clockwise from the heading), computed once by value iteration
on a polar grid with bilinear interpolation; it knows the turning limits, so the
oracle does not circle a platform that lies inside its turning circle.
Walls and obstacle avoidance are ignored (the room is convex and the runner avoids).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from navigation.base import ACTION_TURNS, N_ACTIONS, NO_NODE, STEP_M, Navigator, check_node, check_rng
from navigation.errors import NavigatorError

D_STEP = 0.1
"""Grid spacing of ``V`` in distance, m."""
N_PHI = 120
"""Grid points of ``V`` in bearing (3 degrees apart)."""
D_MAX = 16.0
"""Largest tabulated distance, m (beyond it ``V`` grows by one move per step)."""
TIE_MOVES = 1e-3
"""Estimated move counts closer than this count as a tie."""


def _wrap(angle: np.ndarray | float) -> np.ndarray | float:
    """Angle in [-pi, pi)."""
    return (np.asarray(angle) + math.pi) % (2 * math.pi) - math.pi


def move_relative(d: np.ndarray, phi: np.ndarray, turn: float, step: float, radius: float):
    """One move seen from the robot: platform (d, phi) -> (hit, d', phi').

    ``hit``: the segment of the move passes within ``radius`` of the centre.
    """
    phi = phi - turn
    x, y = d * np.cos(phi), d * np.sin(phi)
    t = np.clip(x / step, 0.0, 1.0)
    hit = np.hypot(x - t * step, y) <= radius
    x = x - step
    return hit, np.hypot(x, y), np.arctan2(y, x)


def _interp(table: np.ndarray, d: np.ndarray, phi: np.ndarray, step: float) -> np.ndarray:
    """Bilinear ``V(d, phi)`` on the grid; periodic in phi, linear growth beyond ``D_MAX``."""
    beyond = np.maximum(d - D_MAX, 0.0) / step
    fd = np.minimum(d, D_MAX) / D_STEP
    i0 = np.minimum(fd.astype(np.int64), table.shape[0] - 2)
    wd = fd - i0
    fp = (_wrap(phi) + math.pi) / (2 * math.pi) * N_PHI
    j0 = np.floor(fp).astype(np.int64) % N_PHI
    wp = fp - np.floor(fp)
    j1 = (j0 + 1) % N_PHI
    top = table[i0, j0] * (1 - wp) + table[i0, j1] * wp
    bottom = table[i0 + 1, j0] * (1 - wp) + table[i0 + 1, j1] * wp
    return top * (1 - wd) + bottom * wd + beyond


@functools.lru_cache(maxsize=8)
def cost_to_go(radius: float, step: float, turns: tuple[float, ...]) -> np.ndarray:
    """``V`` on the grid (D_MAX / D_STEP + 1, N_PHI): moves to reach the platform.

    Value iteration ``V = min_a (1 if the move hits else 1 + V(next))`` from V = 0.
    """
    d = np.arange(0.0, D_MAX + D_STEP / 2, D_STEP)[:, None] * np.ones((1, N_PHI))
    phi = (np.arange(N_PHI) / N_PHI * 2 * math.pi - math.pi)[None, :] * np.ones_like(d)
    moves = [move_relative(d, phi, turn, step, radius) for turn in turns]
    inside = d <= radius
    table = np.zeros_like(d)
    for _ in range(10 * int(D_MAX / step) + 100):
        options = [np.where(hit, 1.0, 1.0 + _interp(table, d2, p2, step)) for hit, d2, p2 in moves]
        new = np.where(inside, 0.0, np.min(options, axis=0))
        if np.max(np.abs(new - table)) < 1e-9:
            break
        table = new
    return new


def _check_platform(platform) -> tuple[float, float, float]:
    try:
        x, y, r = (float(v) for v in platform)
    except (TypeError, ValueError):
        raise NavigatorError(f"platform must be (x m, y m, radius m), got {platform!r}") from None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(r) and r > 0):
        raise NavigatorError(f"platform must be finite with radius > 0, got {platform!r}")
    return x, y, r


def _check_pose(pose) -> tuple[float, float, float]:
    try:
        x, y, heading = (float(v) for v in pose)
    except (TypeError, ValueError):
        raise NavigatorError(f"pose must be (x m, y m, heading rad), got {pose!r}") from None
    if not all(math.isfinite(v) for v in (x, y, heading)):
        raise NavigatorError(f"pose must be finite, got {pose!r}")
    return x, y, heading


class OracleNavigator(Navigator):
    """Steers at the platform from the true pose (an upper bound for the learners).

    The runner gives the pose before each decision, either ``set_pose(pose)`` then
    ``act(node, rng)``, or ``act(node, rng, pose=pose)``; a pose is used for one
    decision only (``act`` without a fresh pose is an error).  ``pose`` =
    ``(x m, y m, heading rad)``, heading counter-clockwise from east.
    ``platform`` = ``(x m, y m, radius m)``; ``turns`` (rad, CCW positive) and ``step``
    (m) describe the five moves; ``lookahead`` = moves searched exactly (1..4).
    """

    kind = "oracle"
    uses_pose = True

    def __init__(
        self,
        platform: tuple[float, float, float],
        n_nodes: int | None = None,
        turns: tuple[float, ...] = ACTION_TURNS,
        step: float = STEP_M,
        lookahead: int = 2,
    ) -> None:
        super().__init__(n_nodes)
        self.platform = _check_platform(platform)
        self.turns = tuple(float(t) for t in turns)
        if len(self.turns) != N_ACTIONS:
            raise NavigatorError(f"turns must have {N_ACTIONS} angles (rad), got {len(self.turns)}")
        self.step = float(step)
        if not (math.isfinite(self.step) and self.step > 0):
            raise NavigatorError(f"step must be a positive length (m), got {step!r}")
        if lookahead not in (1, 2, 3, 4):
            raise NavigatorError(f"lookahead must be 1, 2, 3 or 4 moves, got {lookahead!r}")
        self.lookahead = int(lookahead)
        self._pose: tuple[float, float, float] | None = None

    def set_pose(self, pose: tuple[float, float, float]) -> None:
        """The true pose ``(x m, y m, heading rad)`` for the next ``act``."""
        self._pose = _check_pose(pose)

    def act(self, node: int, rng: np.random.Generator, pose=None) -> int:
        """The action with the fewest estimated moves to the platform.

        Ties (within ``TIE_MOVES``) go to the action whose new heading points most nearly
        at the platform centre, then to the smaller action.
        """
        if node != NO_NODE:  # NO_NODE: run without a SOFM (it reads no node)
            check_node(node, self.n_nodes)
        check_rng(rng)
        if pose is not None:
            self.set_pose(pose)
        if self._pose is None:
            raise NavigatorError(
                "OracleNavigator needs the pose: call set_pose(pose) or act(node, rng, pose=pose)"
            )
        pose, self._pose = self._pose, None
        return self._choose(pose)

    def act_many(self, nodes: np.ndarray, rngs: list, pose=None) -> np.ndarray:
        """:meth:`act` of each robot, robot ``i`` at ``pose[i]`` ((m, 3) poses; the runner passes them, as
        it passes ``pose=`` to ``act``): the same actions, the searches of all robots as one set of array
        operations (each element computed as :meth:`act` computes it; the scalar steps stay Python's)."""
        if pose is None:
            raise NavigatorError("OracleNavigator.act_many needs pose=, the robots' (x m, y m, heading rad)")
        poses = [_check_pose(p) for p in np.asarray(pose, np.float64).reshape(-1, 3).tolist()]
        nodes = np.asarray(nodes).tolist()
        if len(nodes) != len(poses) or len(rngs) != len(poses):
            raise NavigatorError(f"act_many needs one pose and one generator per node, got {len(nodes)} nodes, "
                                 f"{len(poses)} poses and {len(rngs)} generators")
        for node, rng in zip(nodes, rngs):
            if node != NO_NODE:
                check_node(node, self.n_nodes)
            check_rng(rng)
        px, py, radius = self.platform
        d = np.array([math.hypot(px - x, py - y) for x, y, _ in poses])
        bearing = np.array([math.atan2(py - y, px - x) - h for x, y, h in poses])
        costs = np.zeros((len(poses), N_ACTIONS))
        off = d > radius
        if off.any():
            costs[off] = self._search(d[off], _wrap(bearing[off]))
        aim = np.abs(_wrap(bearing[:, None] - np.array(self.turns)[None, :]))
        near = costs <= costs.min(axis=1, keepdims=True) + TIE_MOVES
        return np.where(near, aim, np.inf).argmin(axis=1).astype(np.int64)

    def _choose(self, pose: tuple[float, float, float]) -> int:
        """Fewest moves (within ``TIE_MOVES``); then the heading nearest the centre; then index."""
        costs = self.action_costs(pose)
        x, y, heading = pose
        bearing = math.atan2(self.platform[1] - y, self.platform[0] - x) - heading
        aim = [abs(float(_wrap(bearing - turn))) for turn in self.turns]
        near = [a for a in range(N_ACTIONS) if costs[a] <= costs.min() + TIE_MOVES]
        return min(near, key=lambda a: (aim[a], a))

    def action_costs(self, pose: tuple[float, float, float]) -> np.ndarray:
        """(5,) estimated moves to the platform after taking each action first."""
        x, y, heading = _check_pose(pose)
        px, py, radius = self.platform
        d = np.array([math.hypot(px - x, py - y)])
        phi = np.array([_wrap(math.atan2(py - y, px - x) - heading)])
        if d[0] <= radius:
            return np.zeros(N_ACTIONS)
        return self._search(d, phi)[0]

    def _search(self, d: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """(m, 5): for platforms at (d, phi) (m,) and each first action, the fewest moves over all
        5**lookahead sequences.

        A sequence costs the index of its first move that reaches the platform, or
        ``lookahead + V`` at its end.  Sequence i starts with action i // 5**(lookahead-1).
        """
        table = cost_to_go(self.platform[2], self.step, self.turns)
        turns = np.array(self.turns)
        m = len(d)
        cost = np.full(m, np.inf)
        for depth in range(1, self.lookahead + 1):
            d, phi, cost = (np.repeat(v, N_ACTIONS) for v in (d, phi, cost))
            hit, d, phi = move_relative(d, phi, np.tile(turns, cost.size // N_ACTIONS),
                                        self.step, self.platform[2])
            cost = np.where(np.isinf(cost) & hit, float(depth), cost)
        leaf = self.lookahead + _interp(table, d, phi, self.step)
        return np.where(np.isinf(cost), leaf, cost).reshape(m, N_ACTIONS, -1).min(axis=2)

    def _meta(self) -> dict:
        return {"n_nodes": self.n_nodes, "platform": list(self.platform),
                "turns": list(self.turns), "step": self.step, "lookahead": self.lookahead}

    @classmethod
    def _from_header(cls, name: str, header: dict) -> "OracleNavigator":
        return cls(header["platform"], header.get("n_nodes"), tuple(header["turns"]), header["step"],
                   header["lookahead"])

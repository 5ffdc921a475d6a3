"""The actor-critic of Foster, Morris & Dayan (Hippocampus 2000) on place cells made from the perception.

Foster, Morris and Dayan model a rat's reference-memory learning in the water maze by an actor-critic
over place cells. Here, without odometry, a place cell is a radial basis function over what the robot
sees, the 54 panel heights scaled to [0, 1] (``x = vector / scale``):

    f_i(x) = exp(-|x - c_i|^2 / (2 width^2)),   normalised to sum 1 over the cells

The cells are recruited as the robot goes: while learning, a view farther than ``width`` from every
centre becomes a new centre (up to ``max_cells``), as novelty recruits place cells. The critic is
``V(x) = w . f(x)``, the actor's preferences ``a_j(x) = z_j . f(x)`` with the action drawn from
``P(j) ~ exp(beta a_j)`` (untrained: all equal, a random policy). After each move from ``x`` by
action ``j`` with reward ``r`` to ``x'``:

    delta = r + gamma V(x') - V(x)      (V(x') = 0 on the platform and when the episode ends)
    w += critic_lr delta f(x),    z_j += actor_lr delta f(x)

which is the model's one-step rule; its rewards are the task's (``watermaze_mj/task.py``). The update
of a move waits for the next view (``act``) or the episode's end, since ``observe`` is told the nodes,
not the views. The model's goal-independent coordinate system, learned from self-motion, is not part
of this navigator: the robot has no odometry (a variant that took the commanded moves as self-motion
would have to say so in its name).
"""

from __future__ import annotations

import math

import numpy as np

from navigation.base import ACTION_TURNS, GOAL, N_ACTIONS, STEP_M, Navigator, check_node, check_rng
from navigation.errors import NavigatorError
from watermaze_common.artifacts import Array

VECTOR_SIZE = 54


def _positive(name: str, value, upper: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0 or (
            upper is not None and value > upper):
        bound = f"in (0, {upper:g}]" if upper is not None else "> 0"
        raise NavigatorError(f"{name} must be a finite number {bound}, got {value!r}")
    return float(value)


class FDMNavigator(Navigator):
    """Foster-Morris-Dayan actor-critic on perception place cells (module docstring).

    ``scale``: the image height the panel heights are divided by (pixels); ``width``: the cells'
    width and the distance that recruits a new one (scaled units; 0.3 is about half a metre or 15
    degrees of turn here, docs/navigation.md); ``max_cells``; ``gamma``; ``critic_lr``, ``actor_lr``;
    ``beta``: the softmax's inverse temperature (the model's 2).
    """

    kind = "fdm"
    uses_vector = True
    learns = "episodes"
    label = "fdm (actor-critic, view cells)"

    def __init__(self, n_nodes: int, scale: float = 120.0, width: float = 0.3, max_cells: int = 2000,
                 gamma: float = 0.98, critic_lr: float = 0.1, actor_lr: float = 0.1, beta: float = 2.0) -> None:
        super().__init__(n_nodes)
        self.scale, self.width = _positive("scale", scale), _positive("width", width)
        if isinstance(max_cells, bool) or not isinstance(max_cells, (int, np.integer)) or max_cells < 1:
            raise NavigatorError(f"max_cells must be an integer >= 1, got {max_cells!r}")
        self.max_cells = int(max_cells)
        self.gamma = _positive("gamma", gamma, 1.0)
        self.critic_lr, self.actor_lr = _positive("critic_lr", critic_lr), _positive("actor_lr", actor_lr)
        self.beta = _positive("beta", beta)
        self._cells(0)
        self._last: np.ndarray | None = None  # the features of the view acted on last
        self._pending: tuple | None = None  # (features, action, reward) of a move awaiting its next view

    n_choices = N_ACTIONS
    """The actor's choices: the five moves (a subclass may add its own, as ``fdm-coord`` does)."""

    def _cells(self, n: int) -> None:
        self.centres = np.zeros((n, VECTOR_SIZE))
        self.w = np.zeros(n)
        self.z = np.zeros((n, self.n_choices))

    def _grow(self, x: np.ndarray) -> None:
        """Recruit the view ``x`` (scaled) as a new cell, its weights zero."""
        self.centres = np.vstack([self.centres, x])
        self.w, self.z = np.append(self.w, 0.0), np.vstack([self.z, np.zeros(self.n_choices)])

    @property
    def n_cells(self) -> int:
        return len(self.centres)

    def features(self, vector) -> np.ndarray:
        """f(x) of a view (module docstring); while learning, a novel view is recruited as a cell first."""
        if vector is None:
            raise NavigatorError("the fdm navigator observes the panel heights: act(node, rng, vector=...)")
        x = np.asarray(vector, np.float64).reshape(-1)
        if x.shape != (VECTOR_SIZE,) or not np.all(np.isfinite(x)):
            raise NavigatorError(f"vector must be {VECTOR_SIZE} finite panel heights, got shape {np.shape(vector)}")
        x = x / self.scale
        d2 = ((self.centres - x) ** 2).sum(axis=1)
        if self.learning and self.n_cells < self.max_cells and (not len(d2) or d2.min() > self.width ** 2):
            self._grow(x)
            d2 = np.append(d2, 0.0)
        if not len(d2):
            return d2
        f = np.exp(-(d2 - d2.min()) / (2 * self.width ** 2))  # shifted: the normalised values are the same
        return f / f.sum()

    def _pad(self, f: np.ndarray) -> np.ndarray:
        return np.pad(f, (0, self.n_cells - len(f)))

    def _update(self, value_next: float) -> None:
        f, action, reward = self._pending
        self._pending = None
        f = self._pad(f)
        delta = reward + self.gamma * value_next - float(self.w @ f)
        self.w += self.critic_lr * delta * f
        self.z[:, action] += self.actor_lr * delta * f

    def probabilities(self, f: np.ndarray) -> np.ndarray:
        """The actor's action probabilities at features ``f``."""
        a = self.beta * (self.z.T @ f) if len(f) else np.zeros(N_ACTIONS)
        e = np.exp(a - a.max())
        return e / e.sum()

    def act(self, node: int, rng: np.random.Generator, vector=None) -> int:
        check_node(node, self.n_nodes)
        check_rng(rng)
        f = self.features(vector)
        if self._pending is not None and self.learning:
            self._update(float(self.w @ f) if len(f) else 0.0)
        self._last = f
        p = self.probabilities(f)
        return int(np.searchsorted(np.cumsum(p), rng.random() * p.sum(), side="right").clip(0, N_ACTIONS - 1))

    def _learn(self, node: int, action: int, next_node: int, reward: float) -> None:
        if self._last is None:
            raise NavigatorError("observe before act: the fdm navigator learns from the view it acted on")
        if self._pending is not None:  # a move whose next view never came (no act between): end it
            self._update(0.0)
        self._pending = (self._last, action, reward)
        if next_node == GOAL:
            self._update(0.0)

    def end_episode(self, success: bool) -> None:
        if self._pending is not None and self.learning:
            self._update(0.0)
        self._pending, self._last = None, None

    def reset(self) -> None:
        self.end_episode(False)

    # persistence

    def _meta(self) -> dict:
        return {"n_nodes": self.n_nodes, "scale": self.scale, "width": self.width, "max_cells": self.max_cells,
                "gamma": self.gamma, "critic_lr": self.critic_lr, "actor_lr": self.actor_lr, "beta": self.beta,
                "cells": self.n_cells}

    def _arrays(self) -> dict[str, np.ndarray]:
        return {"centres": self.centres, "w": self.w, "z": self.z}

    ARRAYS = {"centres": Array(dtype=np.floating), "w": Array(dtype=np.floating), "z": Array(dtype=np.floating)}

    @classmethod
    def _from_header(cls, name: str, header: dict) -> "FDMNavigator":
        nav = cls(header["n_nodes"], header["scale"], header["width"], header["max_cells"], header["gamma"],
                  header["critic_lr"], header["actor_lr"], header["beta"])
        cells = header.get("cells")
        if isinstance(cells, bool) or not isinstance(cells, int) or not 0 <= cells <= nav.max_cells:
            raise NavigatorError(f"{name!r}: header key 'cells' must be an integer in 0..{nav.max_cells}, got {cells!r}")
        nav._cells(cells)
        return nav


class FDMCoordNavigator(FDMNavigator):
    """``fdm`` plus the model's goal-independent coordinate system, learned from self-motion.

    Foster, Morris and Dayan add to the actor-critic two coordinate estimates per place cell, ``X(x) =
    u . f(x)`` and ``Y(x) = v . f(x)``, learned by temporal differences of self-motion: after a move of
    room displacement ``(dx, dy)`` from view ``x`` to ``x'``,

        delta_X = X(x') - dx - X(x),   u += coord_lr delta_X e,   e = coord_lambda e + f(x)

    (and so for ``Y``; ``e`` is an eligibility trace over the episode), so that the estimates' differences
    come to match the moves. Where the platform is found, its coordinates are stored (the estimate at
    the last view plus the last move as commanded), and the actor gains a sixth choice, the coordinate
    action: the move whose turn points the robot most nearly at the stored goal (the five moves turn
    at most 30 degrees). Its preference is learned as the others' are; it is offered only once a goal
    is stored. Each new finding replaces the goal, so the coordinates carry a new platform's place
    from the trial that finds it to the next (the model's one-trial learning of delayed
    matching-to-place).

    Self-motion: the paper's robot uses no odometry. This navigator is given the true pose
    (``uses_pose``) and reads from it only what odometry with a compass would give, the displacement
    of each move in room axes and the heading; it never reads the position itself, so moving the
    whole room's coordinates leaves every decision the same (tests/test_fdm.py). The name says so:
    ``fdm-coord``, beside ``fdm`` without it.
    """

    kind = "fdm-coord"
    uses_pose = True
    label = "fdm-coord (+ coordinates from odometry)"
    n_choices = N_ACTIONS + 1
    COORD = N_ACTIONS
    """The index of the coordinate action among the actor's choices."""

    def __init__(self, n_nodes: int, scale: float = 120.0, width: float = 0.3, max_cells: int = 2000,
                 gamma: float = 0.98, critic_lr: float = 0.1, actor_lr: float = 0.1, beta: float = 2.0,
                 coord_lr: float = 1.0, coord_lambda: float = 0.9) -> None:
        super().__init__(n_nodes, scale, width, max_cells, gamma, critic_lr, actor_lr, beta)
        self.coord_lr = _positive("coord_lr", coord_lr)
        if isinstance(coord_lambda, bool) or not isinstance(coord_lambda, (int, float)) or not 0 <= coord_lambda <= 1:
            raise NavigatorError(f"coord_lambda must be a number in [0, 1], got {coord_lambda!r}")
        self.coord_lambda = float(coord_lambda)
        self.goal = np.full(2, np.nan)  # the stored platform's coordinates (NaN: none found yet)
        self._end_of_move()

    def _cells(self, n: int) -> None:
        super()._cells(n)
        self.uv = np.zeros((n, 2))  # each cell's weights of X and Y

    def _grow(self, x: np.ndarray) -> None:
        super()._grow(x)
        self.uv = np.vstack([self.uv, np.zeros(2)])
        if self._trace is not None:
            self._trace = np.append(self._trace, 0.0)

    def _end_of_move(self) -> None:
        self._trace: np.ndarray | None = None  # the coordinates' eligibility trace over the episode
        self._where: tuple | None = None  # (features, x, y, heading) of the view acted on last
        self._choice: int | None = None  # the actor's choice there (COORD: the coordinate action)

    def coordinates(self, f: np.ndarray) -> np.ndarray:
        """(X, Y) at features ``f``."""
        return self._pad(f) @ self.uv if len(f) else np.zeros(2)

    @property
    def has_goal(self) -> bool:
        return bool(np.all(np.isfinite(self.goal)))

    def probabilities(self, f: np.ndarray) -> np.ndarray:
        """The actor's probabilities of its six choices at ``f`` (the coordinate action's 0 without a goal)."""
        a = self.beta * (self.z.T @ self._pad(f)) if len(f) else np.zeros(self.n_choices)
        if not self.has_goal:
            a[self.COORD] = -np.inf
        e = np.exp(a - a.max())
        return e / e.sum()

    def toward_goal(self, f: np.ndarray, heading: float) -> int:
        """The move whose turn points the robot most nearly at the stored goal from the estimate at ``f``."""
        dx, dy = self.goal - self.coordinates(f)
        want = math.remainder(math.atan2(dy, dx) - heading, math.tau)
        return int(np.argmin([abs(math.remainder(want - t, math.tau)) for t in ACTION_TURNS]))

    def act(self, node: int, rng: np.random.Generator, vector=None, pose=None) -> int:
        check_node(node, self.n_nodes)
        check_rng(rng)
        if pose is None:
            raise NavigatorError("the fdm-coord navigator reads self-motion: act(node, rng, vector=..., pose=...)")
        px, py, heading = (float(v) for v in pose)
        f = self.features(vector)
        if self.learning:
            if self._pending is not None:
                self._update(float(self.w @ self._pad(f)))
            if self._where is not None:
                self._learn_coordinates(f, px, py)
        p = self.probabilities(f)
        choice = int(np.searchsorted(np.cumsum(p), rng.random() * p.sum(), side="right").clip(0, self.n_choices - 1))
        self._last, self._where, self._choice = f, (f, px, py, heading), choice
        return self.toward_goal(f, heading) if choice == self.COORD else choice

    def _learn_coordinates(self, f: np.ndarray, px: float, py: float) -> None:
        f0, x0, y0, _ = self._where
        f0 = self._pad(f0)
        self._trace = f0 if self._trace is None else self.coord_lambda * self._pad(self._trace) + f0
        delta = self.coordinates(f) - np.array([px - x0, py - y0]) - f0 @ self.uv
        self.uv += self.coord_lr * np.outer(self._trace, delta)

    def _learn(self, node: int, action: int, next_node: int, reward: float) -> None:
        if self._where is None:
            raise NavigatorError("observe before act: the fdm-coord navigator learns from the view it acted on")
        super()._learn(node, self._choice, next_node, reward)  # the actor credits its choice, not the move
        if next_node == GOAL:
            f, _, _, heading = self._where
            turn = heading + ACTION_TURNS[action]
            self.goal = self.coordinates(f) + STEP_M * np.array([math.cos(turn), math.sin(turn)])

    def end_episode(self, success: bool) -> None:
        super().end_episode(success)
        self._end_of_move()

    # persistence

    def _meta(self) -> dict:
        return {**super()._meta(), "coord_lr": self.coord_lr, "coord_lambda": self.coord_lambda,
                "goal": [float(g) for g in self.goal] if self.has_goal else None}

    def _arrays(self) -> dict[str, np.ndarray]:
        return {**super()._arrays(), "uv": self.uv}

    ARRAYS = {**FDMNavigator.ARRAYS, "uv": Array(dtype=np.floating)}

    @classmethod
    def _from_header(cls, name: str, header: dict) -> "FDMCoordNavigator":
        nav = cls(header["n_nodes"], header["scale"], header["width"], header["max_cells"], header["gamma"],
                  header["critic_lr"], header["actor_lr"], header["beta"], header["coord_lr"], header["coord_lambda"])
        cells = header.get("cells")
        if isinstance(cells, bool) or not isinstance(cells, int) or not 0 <= cells <= nav.max_cells:
            raise NavigatorError(f"{name!r}: header key 'cells' must be an integer in 0..{nav.max_cells}, got {cells!r}")
        nav._cells(cells)
        goal = header.get("goal")
        if goal is not None:
            if not (isinstance(goal, list) and len(goal) == 2 and all(isinstance(g, (int, float)) and
                                                                     not isinstance(g, bool) and math.isfinite(g)
                                                                     for g in goal)):
                raise NavigatorError(f"{name!r}: header key 'goal' must be null or two finite numbers, got {goal!r}")
            nav.goal = np.array(goal, np.float64)
        return nav

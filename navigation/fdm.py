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

from navigation.base import GOAL, N_ACTIONS, Navigator, check_node, check_rng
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

    def _cells(self, n: int) -> None:
        self.centres = np.zeros((n, VECTOR_SIZE))
        self.w = np.zeros(n)
        self.z = np.zeros((n, N_ACTIONS))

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
            self.centres = np.vstack([self.centres, x])
            self.w, self.z = np.append(self.w, 0.0), np.vstack([self.z, np.zeros(N_ACTIONS)])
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

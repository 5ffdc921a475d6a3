"""Navigator B of Busch et al. (2007): temporal-difference learning, WMtk-style.

One weight per (SOFM node, action) -- a table ``q`` of shape (n_nodes, 5), randomly
initialised from ``seed`` -- learned by SARSA(lambda) with eligibility traces.

Per move (``t``), with ``Q(GOAL, .) = 0`` and the end of an episode terminal::

    delta = r + gamma * Q(s', a') - Q(s, a)      # a' = the action taken next in s'
    e(s, a) = 1 (replacing) or e(s, a) + 1 (accumulating)
    Q += lr * delta * e ;  e *= gamma * lam

``update="episode"`` (the paper): the episode's moves are stored and these updates are
applied, in time order, when the episode ends (a move onto GOAL, ``end_episode`` or the
next ``reset``).  ``update="online"``: the update of a move is applied as soon as the
next action is known (the next ``observe``), or at the end of the episode.
Rewards come from the runner in ``observe(..., reward)``: the task decides what a move
earns (``watermaze_mj.task.Task.reward``), the navigator only learns from it.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from navigation.base import (
    GOAL,
    N_ACTIONS,
    Navigator,
    check_choice,
    check_node,
    check_nodes,
    check_rng,
)
from navigation.errors import NavigatorError
from watermaze_common.artifacts import Array

UPDATES: tuple[str, ...] = ("episode", "online")
EXPLORATIONS: tuple[str, ...] = ("epsilon", "softmax")
TEST_POLICIES: tuple[str, ...] = ("softmax", "greedy", "greedy-ties", "epsilon")
"""How the navigator acts when not learning (tests): ``"softmax"`` (default) over the preferences
with ``test_temperature``; ``"greedy"``, the first best action (deterministic); ``"greedy-ties"``,
a best action, ties broken at random; ``"epsilon"``, greedy with ties broken at random, a uniform
action with probability ``test_epsilon``. With random initial preferences the greedy policies are
deterministic and loop; softmax makes the untrained navigator random-like (the paper's untrained
TD, 36.4 moves, is as good as its random baseline)."""
TRACES: tuple[str, ...] = ("replacing", "accumulating")

WMTK_DEFAULTS = {"gamma": 0.99, "lam": 0.0, "lr": 1e-4}
"""The Working Memory Toolkit's defaults (they learn little in 100,000 moves)."""


def _as_float(name: str, value: object) -> float:
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise NavigatorError(f"{name} must be a number, got {type(value).__name__} {value!r}") from None


def _check_unit(name: str, value: float, low_open: bool = False) -> float:
    """A float in [0, 1] (or (0, 1] with ``low_open``)."""
    value = _as_float(name, value)
    if not (0.0 < value <= 1.0 if low_open else 0.0 <= value <= 1.0):
        allowed = "(0, 1]" if low_open else "[0, 1]"
        raise NavigatorError(f"{name} must be in {allowed}, got {value}")
    return value


def _check_positive(name: str, value: float, allow_zero: bool = False) -> float:
    """A finite float > 0 (>= 0 with ``allow_zero``)."""
    value = _as_float(name, value)
    if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        allowed = ">= 0" if allow_zero else "> 0"
        raise NavigatorError(f"{name} must be finite and {allowed}, got {value}")
    return value


def greedy_action(values: np.ndarray, rng: np.random.Generator) -> int:
    """Index of the largest of ``values`` (5,), ties broken uniformly with ``rng``
    (``flatnonzero(values == values.max())[rng.integers(size)]``, on Python floats: five values cost
    less so than through numpy's calls). One best action is returned without the call: numpy's
    ``integers(1)`` draws nothing (tests/test_navigation.py), and it costs 3 us."""
    v = values.tolist()
    top = max(v)
    best = [i for i, x in enumerate(v) if x == top]
    return best[0] if len(best) == 1 else best[int(rng.integers(len(best)))]


def softmax_action(values: np.ndarray, temperature: float, rng: np.random.Generator) -> int:
    """An action drawn with probability proportional to ``exp(values / temperature)``: what
    ``rng.choice(5, p=z / z.sum())`` draws, bit for bit and from the same one uniform (numpy's
    ``choice``: ``cdf = p.cumsum(); cdf /= cdf[-1]; cdf.searchsorted(rng.random(), side="right")``),
    with the sums and the search on Python floats (numpy's calls on five values cost ~4x more;
    tests/test_navigation.py compares the two). Only the exponentials are numpy's (its own exp)."""
    z = np.exp((values - values.max()) / temperature).tolist()
    total = 0.0
    for x in z:
        total += x
    cdf, acc = [], 0.0
    for x in z:
        acc += x / total
        cdf.append(acc)
    last, u = cdf[-1], rng.random()
    for i, c in enumerate(cdf):
        if c / last > u:
            return i
    return len(cdf) - 1


@numba.njit(cache=True, error_model="numpy")
def _replay_kernel(q, trace, nodes, actions, rewards, gamma, lam, lr, replacing):
    """An episode's updates on ``q`` (flat, n_nodes * 5) and ``trace`` (zero at the start): for each move,
    ``delta = r + gamma * q_next - q[s, a]``, its pair traced (in first-touch order), then
    ``q[traced] += lr * delta * trace[traced]`` and ``trace[traced] *= gamma * lam``, as
    :meth:`TDNavigator._td_step` computes them."""
    steps = nodes.shape[0]
    traced = np.empty(steps, np.int64)
    seen = np.zeros(q.shape[0], np.bool_)
    count = 0
    for t in range(steps):
        q_next = 0.0 if t + 1 == steps else q[nodes[t + 1] * N_ACTIONS + actions[t + 1]]
        flat = nodes[t] * N_ACTIONS + actions[t]
        delta = rewards[t] + gamma * q_next - q[flat]
        if not seen[flat]:
            seen[flat] = True
            traced[count] = flat
            count += 1
        trace[flat] = 1.0 if replacing else trace[flat] + 1.0
        step = lr * delta
        for j in range(count):
            k = traced[j]
            q[k] += step * trace[k]
        decay = gamma * lam
        for j in range(count):
            trace[traced[j]] *= decay


def softmax_actions(values: np.ndarray, temperature: float, rngs: list) -> np.ndarray:
    """:func:`softmax_action` of each row of ``values`` (m, 5) with its generator ``rngs[i]``: numpy's
    exponentials are elementwise, the sums and the cumulative sums along a row of five are the
    sequential ones :func:`softmax_action` makes, and ``cdf.searchsorted(u, "right")`` is the count of
    the row's ``cdf <= u``."""
    z = np.exp((values - values.max(axis=1, keepdims=True)) / temperature)
    p = z / z.sum(axis=1, keepdims=True)
    cdf = np.cumsum(p, axis=1)
    cdf /= cdf[:, -1:]
    u = np.array([check_rng(r).random() for r in rngs], np.float64)
    return np.minimum((cdf <= u[:, None]).sum(axis=1), values.shape[1] - 1).astype(np.int64)


class TDNavigator(Navigator):
    """SARSA(lambda) on a (node, action) table; see the module docstring.

    Arguments: ``n_nodes``; ``seed`` (initial weights, uniform in
    ``[-init_scale, init_scale]``); ``gamma`` discount; ``lam`` trace decay; ``lr``
    learning rate; ``exploration`` ``"epsilon"`` (random action with probability
    ``epsilon``) or ``"softmax"`` (``temperature``), used only while ``learning``;
    ``update`` ``"episode"`` or ``"online"``; ``traces`` ``"replacing"`` or
    ``"accumulating"``; ``test_policy`` (see ``TEST_POLICIES``) with ``test_temperature`` and
    ``test_epsilon``, used when not ``learning``.
    """

    kind = "td"

    def __init__(
        self,
        n_nodes: int,
        seed: int = 0,
        gamma: float = 0.99,
        lam: float = 0.0,
        lr: float = 0.3,
        init_scale: float = 0.01,
        exploration: str = "epsilon",
        epsilon: float = 0.1,
        temperature: float = 0.05,
        update: str = "episode",
        traces: str = "replacing",
        test_policy: str = "softmax",
        test_temperature: float = 0.02,
        test_epsilon: float = 0.1,
    ) -> None:
        super().__init__(n_nodes)
        self.seed = int(seed)
        self.gamma = _check_unit("gamma", gamma)
        self.lam = _check_unit("lam", lam)
        self.lr = _check_unit("lr", lr, low_open=True)
        self.init_scale = _check_positive("init_scale", init_scale, allow_zero=True)
        self.exploration = check_choice("exploration", exploration, EXPLORATIONS)
        self.epsilon = _check_unit("epsilon", epsilon)
        self.temperature = _check_positive("temperature", temperature)
        self.update = check_choice("update", update, UPDATES)
        self.traces = check_choice("traces", traces, TRACES)
        self.test_policy = check_choice("test_policy", test_policy, TEST_POLICIES)
        self.test_temperature = _check_positive("test_temperature", test_temperature)
        self.test_epsilon = _check_unit("test_epsilon", test_epsilon)
        rng = np.random.default_rng(self.seed)
        self.q = rng.uniform(-self.init_scale, self.init_scale, (self.n_nodes, N_ACTIONS))
        self._clear_episode()

    # acting

    def act(self, node: int, rng: np.random.Generator) -> int:
        """Explore while ``learning``; otherwise by ``test_policy``."""
        values = self.q[check_node(node, self.n_nodes)]
        check_rng(rng)
        if not self.learning:
            return self._test_action(values, rng)
        if self.exploration == "softmax":
            return softmax_action(values, self.temperature, rng)
        if rng.random() < self.epsilon:
            return int(rng.integers(N_ACTIONS))
        return greedy_action(values, rng)

    def act_many(self, nodes, rngs, **per_robot) -> np.ndarray:
        """:meth:`act` of many robots while testing (``learning`` off): the softmax test policy as array
        operations over the robots' rows of preferences (what :func:`softmax_action` computes for each,
        the same exponentials, sums and one uniform of each robot's generator), the others robot by
        robot."""
        if per_robot or self.learning or self.test_policy != "softmax":
            return super().act_many(nodes, rngs, **per_robot)
        return softmax_actions(self.q[check_nodes(nodes, self.n_nodes)], self.test_temperature, rngs)

    def _test_action(self, values: np.ndarray, rng: np.random.Generator) -> int:
        if self.test_policy == "softmax":
            return softmax_action(values, self.test_temperature, rng)
        if self.test_policy == "greedy":
            return int(values.argmax())
        if self.test_policy == "epsilon" and rng.random() < self.test_epsilon:
            return int(rng.integers(N_ACTIONS))
        return greedy_action(values, rng)

    def greedy_policy(self) -> np.ndarray:
        """(n_nodes,) the first best action of each node (ties: smallest action)."""
        return self.q.argmax(axis=1)

    # learning

    def _learn(self, node: int, action: int, next_node: int, reward: float) -> None:
        self._check_continues(node)
        self._expect = None if next_node == GOAL else next_node
        if self.update == "online":
            self._learn_online(node, action, next_node, reward)
            return
        self._episode.append((node, action, reward))
        if next_node == GOAL:
            self._finish()

    def _check_continues(self, node: int) -> None:
        """A move of an episode starts where the previous one ended."""
        if self._expect is not None and node != self._expect:
            raise NavigatorError(
                f"node {node} does not continue the episode: the last move ended in node "
                f"{self._expect}; call reset() or end_episode() between episodes"
            )

    def _learn_online(self, node: int, action: int, next_node: int, reward: float) -> None:
        """Update the previous move now that its next action is known."""
        if self._pending is not None:
            self._td_step(*self._pending, float(self.q[node, action]))
        self._pending = (node, action, reward)
        if next_node == GOAL:
            self._finish()

    def _finish(self) -> None:
        """Apply what the episode still owes (its end is terminal) and clear it."""
        if self.update == "episode":
            self._replay(self._episode)
        elif self._pending is not None:
            self._td_step(*self._pending, 0.0)
        self._clear_episode()

    def _replay(self, moves: list[tuple[int, int, float]]) -> None:
        """The SARSA(lambda) updates of a stored episode, in time order: :meth:`_td_step` of each move
        with the next move's value (0 after the last), compiled (:func:`_replay_kernel`, the same
        operations in the same order; tests/test_navigation.py compares it with the loop of
        ``_td_step`` calls it replaces)."""
        if not moves:
            return
        nodes, actions, rewards = (np.array(c) for c in zip(*moves))
        if not self.q.flags.c_contiguous:  # the kernel updates a flat view of it
            self.q = np.ascontiguousarray(self.q)
        _replay_kernel(self.q.reshape(-1), self._trace, nodes.astype(np.int64), actions.astype(np.int64),
                       rewards.astype(np.float64), self.gamma, self.lam, self.lr, self.traces == "replacing")

    def _td_step(self, node: int, action: int, reward: float, q_next: float) -> None:
        """One TD(lambda) update for the move (node, action) with target r + gamma q_next."""
        delta = reward + self.gamma * q_next - self.q[node, action]
        flat = node * N_ACTIONS + action
        if flat not in self._touched:  # the traced (node, action) pairs of this episode
            self._touched.add(flat)
            self._trace_idx.append(flat)
        replace = self.traces == "replacing"
        self._trace[flat] = 1.0 if replace else self._trace[flat] + 1.0
        idx = np.array(self._trace_idx)
        self.q.flat[idx] += self.lr * delta * self._trace[idx]
        self._trace[idx] *= self.gamma * self.lam

    def _clear_episode(self) -> None:
        self._episode: list[tuple[int, int, float]] = []
        self._pending: tuple[int, int, float] | None = None
        self._expect: int | None = None
        self._trace = np.zeros(self.n_nodes * N_ACTIONS)
        self._touched: set[int] = set()
        self._trace_idx: list[int] = []

    def reset(self) -> None:
        """Start an episode; an episode left unfinished is finished first (its end terminal)."""
        self._finish()

    def end_episode(self, success: bool) -> None:
        """Apply the episode's updates (``"episode"`` mode) or the last one (``"online"``).

        ``success`` is not needed (rewards arrive in ``observe``); it is accepted for the
        protocol.
        """
        self._finish()

    # persistence

    SETTINGS = ("n_nodes", "seed", "gamma", "lam", "lr", "init_scale", "exploration",
                "epsilon", "temperature", "update", "traces", "test_policy", "test_temperature", "test_epsilon")
    """The constructor arguments, saved with the weights."""
    DEFAULTS = {"test_policy": "greedy-ties", "test_temperature": 0.02, "test_epsilon": 0.1}
    """What files written before a setting existed meant by it (their navigators acted greedily, ties at random)."""

    def _meta(self) -> dict:
        return {name: getattr(self, name) for name in self.SETTINGS}

    def _arrays(self) -> dict[str, np.ndarray]:
        return {"q": self.q}

    ARRAYS = {"q": Array(dtype=np.floating, finite=True)}

    @classmethod
    def _from_header(cls, name: str, header: dict) -> "TDNavigator":
        header = {**cls.DEFAULTS, **header}
        missing = [k for k in cls.SETTINGS if k not in header]
        if missing:
            raise NavigatorError(f"{name!r} lacks the TD settings {', '.join(missing)}")
        return cls(**{k: header[k] for k in cls.SETTINGS})

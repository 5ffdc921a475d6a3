"""Deep-RL policies as navigators: a multilayer perceptron evaluated with numpy.

The policies are trained elsewhere (Stable-Baselines3, ``watermaze_mj/experiments/rl.py``);
what is kept is their weights, as plain arrays, and what they observe, so that a saved
policy needs neither torch nor pickle to act. It acts greedily: the action of the largest
output (PPO's logits, DQN's Q-values; the first on ties, as ``torch.argmax``).

Observations (``observation``):

- ``"normalised"``: the 54 panel heights divided by the image height (``scale``, pixels),
  in [0, 1]; the runner passes each episode's current vector (``uses_vector``);
- ``"node"``: the SOFM node, one-hot over ``n_nodes`` (what SB3 makes of a ``Discrete``
  observation), so the policy sees only what the graph and TD see.

The network: ``Linear -> act -> ... -> Linear`` over ``weights`` / ``biases`` (``W_k`` has
shape (out, in), as torch's), ``act`` being ``"tanh"`` (SB3's actor-critic default) or
``"relu"`` (its DQN default). ``kind`` names the algorithm that trained it: ``"ppo"``,
``"dqn"`` or ``"ppo-node"``.
"""

from __future__ import annotations

import os

import numpy as np

from navigation import storage
from navigation.base import N_ACTIONS, Navigator, check_choice, check_node, check_rng
from navigation.errors import NavigatorError
from watermaze_common.artifacts import Array

POLICY_KINDS: tuple[str, ...] = ("ppo", "dqn", "ppo-node")
OBSERVATIONS: tuple[str, ...] = ("normalised", "node")
ACTIVATIONS: tuple[str, ...] = ("tanh", "relu")
VECTOR_SIZE = 54


class PolicyNavigator(Navigator):
    """A trained MLP policy, greedy (module docstring)."""

    kind = "ppo"  # per instance: ppo, dqn or ppo-node (the registry lists each)

    def __init__(self, kind: str, observation: str, weights: list[np.ndarray], biases: list[np.ndarray],
                 activation: str, n_nodes: int | None = None, scale: float = 120.0) -> None:
        super().__init__(n_nodes)
        check_choice("policy kind", kind, POLICY_KINDS)
        check_choice("observation", observation, OBSERVATIONS)
        check_choice("activation", activation, ACTIVATIONS)
        if observation == "node" and n_nodes is None:
            raise NavigatorError("a policy that observes the node needs n_nodes")
        if not (isinstance(scale, (int, float)) and np.isfinite(scale) and scale > 0):
            raise NavigatorError(f"scale must be a finite number > 0, got {scale!r}")
        self.kind, self.observation, self.activation, self.scale = kind, observation, activation, float(scale)
        self.weights = [np.asarray(w, np.float64) for w in weights]
        self.biases = [np.asarray(b, np.float64) for b in biases]
        self._check_shapes()
        self.learning = False

    @property
    def uses_vector(self) -> bool:
        """True where it observes the panel heights: the runner passes them (``act(..., vector=)``)."""
        return self.observation == "normalised"

    @property
    def inputs(self) -> int:
        return VECTOR_SIZE if self.observation == "normalised" else int(self.n_nodes)

    def _check_shapes(self) -> None:
        if len(self.weights) != len(self.biases) or not self.weights:
            raise NavigatorError(f"a policy needs as many weight matrices as bias vectors (>= 1), got "
                                 f"{len(self.weights)} and {len(self.biases)}")
        width = self.inputs
        for k, (w, b) in enumerate(zip(self.weights, self.biases)):
            if w.ndim != 2 or w.shape[1] != width or b.shape != (w.shape[0],):
                raise NavigatorError(f"layer {k}: weights {w.shape} and biases {b.shape} do not take {width} inputs")
            if not (np.isfinite(w).all() and np.isfinite(b).all()):  # NaN weights would give action 0 always
                raise NavigatorError(f"layer {k}: the weights or biases hold NaN or inf")
            width = w.shape[0]
        if width != N_ACTIONS:
            raise NavigatorError(f"the last layer gives {width} outputs; a policy needs {N_ACTIONS} (the actions)")

    def features(self, node: int, vector=None) -> np.ndarray:
        """The network's input for one decision."""
        if self.observation == "node":
            x = np.zeros(self.inputs)
            x[check_node(node, self.n_nodes)] = 1.0
            return x
        if vector is None:
            raise NavigatorError(f"a {self.kind} policy observes the panel heights: act(node, rng, vector=...)")
        v = np.asarray(vector, np.float64).reshape(-1)
        if v.shape != (VECTOR_SIZE,):
            raise NavigatorError(f"vector must have {VECTOR_SIZE} panel heights, got shape {np.shape(vector)}")
        return v / self.scale

    def outputs(self, x: np.ndarray) -> np.ndarray:
        """The last layer's values (logits or Q-values) for inputs ``x`` (..., inputs)."""
        h = np.asarray(x, np.float64)
        last = len(self.weights) - 1
        for k, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = h @ w.T + b
            if k < last:
                h = np.tanh(h) if self.activation == "tanh" else np.maximum(h, 0.0)
        return h

    def act(self, node: int, rng: np.random.Generator, vector=None) -> int:
        """The greedy action (``rng`` unused: a trained policy's test is deterministic)."""
        check_rng(rng)
        if self.observation == "normalised" and node is not None and node >= 0 and self.n_nodes is not None:
            check_node(node, self.n_nodes)
        return int(np.argmax(self.outputs(self.features(node, vector))))

    # persistence

    def _meta(self) -> dict:
        return {"n_nodes": self.n_nodes, "observation": self.observation, "activation": self.activation,
                "scale": self.scale, "layers": len(self.weights)}

    def _arrays(self) -> dict[str, np.ndarray]:
        out = {}
        for k, (w, b) in enumerate(zip(self.weights, self.biases)):
            out[f"W{k}"], out[f"b{k}"] = w, b
        return out

    @classmethod
    def load(cls, path: str | os.PathLike, expect_nodes: int | None = None) -> "PolicyNavigator":
        name = os.fspath(path)
        header, arrays = storage.read_navigator(name)
        kind = header.get("kind")
        if kind not in POLICY_KINDS:
            raise NavigatorError(f"{name!r} holds a {kind!r} navigator, not a policy ({', '.join(POLICY_KINDS)})")
        if header.get("observation") == "node":
            storage.check_nodes(name, header, expect_nodes)
        layers = header.get("layers")
        if not isinstance(layers, int) or layers < 1:
            raise NavigatorError(f"{name!r}: 'layers' must be a positive integer, got {layers!r}")
        layer = [[storage.check_array(name, arrays, f"{p}{k}", Array(dtype=np.floating, finite=True))
                  for k in range(layers)] for p in ("W", "b")]
        try:
            nav = cls(kind, header.get("observation"), layer[0], layer[1], header.get("activation"),
                      header.get("n_nodes"), header.get("scale", 120.0))
        except NavigatorError as exc:
            raise NavigatorError(f"{name!r}: {exc}") from None
        nav.provenance = header.get("provenance")
        return nav

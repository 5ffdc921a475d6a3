"""Deep-RL baselines: Stable-Baselines3's PPO and DQN trained on the maze, saved as numpy policies.

Three agents (:data:`RL_ALGOS`; docs/rl.md):

- ``ppo``: PPO (SB3's ``MlpPolicy``) on the normalised 54-vector (panel heights / image height);
- ``dqn``: DQN (SB3's ``MlpPolicy``) on the same observation;
- ``ppo-node``: PPO on the SOFM node, one-hot: the graph's and TD's state, so that what the
  discretisation costs is told apart from what the learner does.

Training goes through :class:`MazeVecEnv`, SB3's vectorised-environment interface over one
:class:`~watermaze_mj.maze.BatchedMaze` of ``[rl.ppo|dqn].envs`` robots moving in lock step,
with the task's rewards and episode ends (the :class:`~watermaze_mj.steps.Steps` that the
episode runner and the Gymnasium environments step through) and SB3's same-step autoreset.
It gives exactly what SB3's ``DummyVecEnv`` of as many ``WaterMaze-v0`` environments gives
(``tests/test_rl.py``).
Hyperparameters: the ``[rl]`` section (SB3 2.9's defaults, the rollout and the gradient steps
per transition kept at theirs).

Checkpoints follow TD's budgets: checkpoint ``N`` is the policy that took the ``N``-th
environment step (counted over all robots), so it has learned from the steps before it and
no others; ``N = 0`` is the initial policy. A checkpoint is a
:class:`~navigation.PolicyNavigator`: the weights as numpy arrays, greedy, evaluated on the
same test starts as every method (``training.evaluate``).

Stable-Baselines3 and torch come with the ``[rl]`` extra (``pip install 'watermaze-mj[rl]'``);
without them, training is a one-line error and everything else works. They are imported by
:func:`require_sb3` alone, when an agent is trained or built, never when this module is: a
command, or a pool worker, that trains no deep-RL agent imports no torch. Each training
process uses one torch thread.
"""

from __future__ import annotations

import functools
import time
import types
from typing import Callable, NamedTuple, Sequence

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from tqdm import tqdm

from navigation import PolicyNavigator
from navigation.base import GOAL, N_ACTIONS, Navigator, check_node, check_rng
from navigation.errors import NavigatorError
from perception.sofm import SOFM

from .. import methods as registry
from .. import seeds
from ..config import Config, check_choice, to_dict
from ..errors import InputError
from ..fingerprint import world
from ..gym_env import env_parts, observation_space_of
from ..maze import Backends
from ..task import random_starts
from .training import sofm_id

RL_ALGOS = tuple(m.name for m in registry.built_in("sb3"))
"""The deep-RL methods (``reproduce --methods``, ``train-rl --algo``): the registry's methods that
Stable-Baselines3 trains (``methods.py``), in its order (ppo, dqn, ppo-node), which their seeds follow."""
OBSERVATION = {m.name: "node" if "node" in m.reads else "normalised" for m in registry.built_in("sb3")}
"""What each agent observes (the Gymnasium observation kinds of ``gym_env``): the SOFM node where its
record reads the node, else the normalised 54-vector."""
FORMAT_VERSION = 1
"""The version of the policies' provenance (``rl`` in their headers)."""


class SB3(NamedTuple):
    """The ``[rl]`` extra's modules and classes, as :func:`require_sb3` hands them out."""

    torch: types.ModuleType
    PPO: type
    DQN: type
    BaseCallback: type
    VecEnv: type
    DummyVecEnv: type
    Logger: type


@functools.cache
def require_sb3() -> SB3:
    """torch and Stable-Baselines3, imported here, on first use, and nowhere else in the project:
    importing them costs about 1.6 s and 250 MB a process, which no command, and no pool worker,
    that trains no deep-RL agent pays (``tests/test_imports.py``). A one-line error where the
    ``[rl]`` extra is not installed."""
    try:
        import torch  # the [rl] extra, here only (module docstring)
        from stable_baselines3 import DQN, PPO
        from stable_baselines3.common.callbacks import BaseCallback
        from stable_baselines3.common.logger import Logger
        from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv
    except ImportError:
        raise InputError("the deep-RL methods need Stable-Baselines3 and torch: pip install 'watermaze-mj[rl]'") \
            from None
    return SB3(torch, PPO, DQN, BaseCallback, VecEnv, DummyVecEnv, Logger)


def check_algo(algo: str) -> str:
    return check_choice("algo", algo, RL_ALGOS)


class _MazeVecEnv:
    """SB3's ``VecEnv`` over one batched maze: ``n`` robots, one vectorised move per step.

    As SB3's ``DummyVecEnv``: rewards float32, ``dones`` = terminated or truncated, a done
    robot restarts at once from its own random starts (seed ``seed + i`` for robot ``i``, as
    ``WaterMaze-v0``'s ``reset(seed=...)``) and its info holds ``terminal_observation`` and
    ``TimeLimit.truncated``. ``observation``: ``"normalised"`` or ``"node"`` (with ``som``).
    """

    def __init__(self, cfg: Config, n: int, backends: Backends, observation: str, som: SOFM | None = None):
        self.cfg = cfg
        som, self.maze, self.task, self._observe, self._steps = env_parts(cfg, n, backends, observation, som)
        self.render_mode = None
        super().__init__(n, observation_space_of(cfg, observation, som), spaces.Discrete(5))
        self._rngs = [seeding.np_random(None)[0] for _ in range(n)]
        self._actions: np.ndarray | None = None
        self.steps = 0  # environment steps made (all robots)

    def reset(self):
        for i, s in enumerate(self._seeds):
            if s is not None:
                self._rngs[i] = seeding.np_random(s)[0]
        self._reset_seeds()
        self._reset_options()
        self._start(np.arange(self.num_envs))
        return self._observe()

    def _start(self, robots: np.ndarray) -> None:
        self._steps.begin(robots, random_starts(self.cfg, self._rngs, robots))

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, np.int64).reshape(self.num_envs)

    def step_wait(self):
        s = self._steps.step(self._actions)
        self.steps += self.num_envs
        obs = self._observe()
        infos: list[dict] = [{} for _ in range(self.num_envs)]
        ended = np.flatnonzero(s.ended)
        if len(ended):
            for i in ended.tolist():
                infos[i]["terminal_observation"] = np.array(obs[i])
                infos[i]["TimeLimit.truncated"] = bool(s.truncated[i])  # the cap, off the platform
            self._start(ended)
            obs = self._observe()  # the others have not moved: their observations are as they were
        return obs, s.reward.astype(np.float32), s.ended, infos

    def close(self) -> None:
        self.maze.close()

    def get_attr(self, attr_name: str, indices=None) -> list:
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        return [getattr(self, method_name)(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


def _split(infos: dict, n: int) -> list[dict]:
    """A Gymnasium vector env's infos (each key an array over the environments and its ``_key``
    mask) as one dict per environment, as SB3 takes them: the keys whose mask is set, numpy
    scalars as Python numbers."""
    out: list[dict] = [{} for _ in range(n)]
    for key, value in infos.items():
        if key.startswith("_") or f"_{key}" not in infos:
            continue
        mask = infos[f"_{key}"]
        parts = _split(value, n) if isinstance(value, dict) else None
        for i in np.flatnonzero(mask).tolist():
            v = parts[i] if parts is not None else value[i]
            out[i][key] = v.item() if isinstance(v, np.generic) else v
    return out


class _SB3VecEnv:
    """SB3's ``VecEnv`` over a Gymnasium vector environment of same-step autoreset, such as
    ``gym.make_vec("WaterMaze-v0", vectorization_mode="vector_entry_point", autoreset_mode="same_step")``
    (any ``gymnasium.vector.VectorEnv`` in that mode: ``SyncVectorEnv`` too).

    As SB3's ``DummyVecEnv`` of the single environments: rewards float32, ``dones`` = terminated or
    truncated, each info holds ``TimeLimit.truncated`` and a done environment's (its last
    step's) ``terminal_observation``, the observation is its new episode's first, and ``reset_infos`` the
    infos of the resets. ``seed(s)`` seeds environment ``i`` with ``s + i`` at the next reset,
    and ``set_options`` hands each its reset options (``"pose"``). SB3's ``VecMonitor`` adds the
    episode statistics. Next-step autoreset is refused: SB3 needs the new episode's observation in
    the step that ended the last one.
    """

    def __init__(self, envs):
        mode = envs.metadata.get("autoreset_mode")
        if mode != AutoresetMode.SAME_STEP:
            raise InputError("Stable-Baselines3 restarts an ended episode in the step that ended it: make the "
                             f"vector env with autoreset_mode='same_step' (AutoresetMode.SAME_STEP), got {mode}")
        self.envs = envs
        super().__init__(envs.num_envs, envs.single_observation_space, envs.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self):
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        keys = sorted({k for o in self._options for k in o})
        options = {k: [o.get(k) for o in self._options] for k in keys} or None
        obs, infos = self.envs.reset(seed=seeds, options=options)
        self.reset_infos = _split(infos, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs)

    def step_wait(self):
        obs, reward, terminated, truncated, infos = self.envs.step(self._actions)
        dones = terminated | truncated
        out = _split({k: v for k, v in infos.items() if k.lstrip("_") not in ("final_obs", "final_info")},
                     self.num_envs)
        final = _split(infos["final_info"], self.num_envs) if dones.any() else None
        for i in range(self.num_envs):
            if dones[i]:
                self.reset_infos[i] = out[i]
                out[i] = {**final[i], "terminal_observation": infos["final_obs"][i]}
            out[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, np.asarray(reward, np.float32), dones, out

    def close(self) -> None:
        self.envs.close()

    def get_images(self) -> list:
        return list(self.envs.render()) if self.envs.render_mode == "rgb_array" else [None] * self.num_envs

    def get_attr(self, attr_name: str, indices=None) -> list:
        return [getattr(self.envs, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        setattr(self.envs, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        return [getattr(self.envs, method_name)(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


@functools.cache
def _sb3_adapter() -> type:
    """``SB3VecEnv``: :class:`_SB3VecEnv` on SB3's ``VecEnv``, made when first used (no torch before)."""
    cls = type("SB3VecEnv", (_SB3VecEnv, require_sb3().VecEnv), {"__doc__": _SB3VecEnv.__doc__,
                                                                  "__module__": __name__})
    cls.__qualname__ = "SB3VecEnv"
    return cls


@functools.cache
def _sb3_classes() -> tuple[type, type]:
    """(MazeVecEnv, the checkpoint callback): the classes above on SB3's ``VecEnv`` and
    ``BaseCallback``, made when first used, so that importing this module imports no torch."""
    sb3 = require_sb3()

    class MazeVecEnv(_MazeVecEnv, sb3.VecEnv):
        __doc__ = _MazeVecEnv.__doc__

    class Checkpoints(_Checkpoints, sb3.BaseCallback):
        __doc__ = _Checkpoints.__doc__

    MazeVecEnv.__module__ = Checkpoints.__module__ = __name__
    MazeVecEnv.__qualname__ = "MazeVecEnv"
    return MazeVecEnv, Checkpoints


def __getattr__(name: str):
    """``MazeVecEnv`` and ``SB3VecEnv``, the SB3 classes, made on first use (:func:`_sb3_classes`,
    :func:`_sb3_adapter`; PEP 562)."""
    if name == "MazeVecEnv":
        return _sb3_classes()[0]
    if name == "SB3VecEnv":
        return _sb3_adapter()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def sb3_seed(seed: int, algo: str) -> int:
    """The integer seed SB3 gets for ``algo`` at run seed ``seed`` (``seeds.RL``)."""
    return int(seeds.generator(seed, seeds.RL, RL_ALGOS.index(algo)).integers(2**31 - 1))


def make_model(cfg: Config, algo: str, env: "MazeVecEnv", seed: int):
    """The SB3 model of ``algo`` with the ``[rl]`` hyperparameters, on ``env``, logging nowhere: SB3's
    ``learn`` otherwise makes a logger whose folder, ``$SB3_LOGDIR`` or a new ``SB3-<date>`` folder in
    the system's temporary folder, is made (empty) by every training."""
    sb3 = require_sb3()
    model = _model(sb3, cfg, algo, env, seed)
    model.set_logger(sb3.Logger(None, []))
    return model


def _model(sb3: "SB3", cfg: Config, algo: str, env: "MazeVecEnv", seed: int):
    arch = list(cfg.rl.net_arch)
    if algo in ("ppo", "ppo-node"):
        p = cfg.rl.ppo
        return sb3.PPO("MlpPolicy", env, learning_rate=p.learning_rate, n_steps=p.n_steps, batch_size=p.batch_size,
                       n_epochs=p.epochs, gamma=p.gamma, gae_lambda=p.gae_lambda, clip_range=p.clip_range,
                       ent_coef=p.ent_coef, vf_coef=p.vf_coef, max_grad_norm=p.max_grad_norm,
                       policy_kwargs={"net_arch": {"pi": arch, "vf": arch}}, seed=sb3_seed(seed, algo), device="cpu",
                       verbose=0)
    d = cfg.rl.dqn
    return sb3.DQN("MlpPolicy", env, learning_rate=d.learning_rate, buffer_size=d.buffer_size,
                   learning_starts=d.learning_starts, batch_size=d.batch_size, tau=d.tau, gamma=d.gamma,
                   train_freq=d.train_freq, gradient_steps=d.gradient_steps,
                   target_update_interval=d.target_update_interval, exploration_fraction=d.exploration_fraction,
                   exploration_initial_eps=d.exploration_initial_eps, exploration_final_eps=d.exploration_final_eps,
                   max_grad_norm=d.max_grad_norm, policy_kwargs={"net_arch": arch}, seed=sb3_seed(seed, algo),
                   device="cpu", verbose=0)


def _speed_settings(model) -> None:
    """Two settings that change how fast training runs, not what it computes (``benchmarks/bench_rl.py``
    measures them; the trained weights are equal with and without, ``tests/test_rl.py``): Adam's
    ``foreach`` implementation (one kernel per step for all the parameters; torch picks the
    per-tensor loop on the CPU), and no argument checks in ``torch.distributions`` (PPO builds a
    categorical distribution for every minibatch; the checks only validate the logits' shape)."""
    for group in model.policy.optimizer.param_groups:
        group["foreach"] = True
    require_sb3().torch.distributions.Distribution.set_default_validate_args(False)


def _linears(module) -> tuple[list[np.ndarray], list[np.ndarray], set[str]]:
    """The Linear layers' weights and biases of a torch module, in order, and its activations."""
    torch = require_sb3().torch
    weights, biases, acts = [], [], set()
    for m in module.modules():
        if isinstance(m, torch.nn.Linear):
            weights.append(m.weight.detach().cpu().numpy().astype(np.float64))
            biases.append(m.bias.detach().cpu().numpy().astype(np.float64))
        elif isinstance(m, (torch.nn.Tanh, torch.nn.ReLU)):
            acts.add(type(m).__name__.lower())
    return weights, biases, acts


def policy_navigator(model, algo: str, cfg: Config, som: SOFM | None) -> PolicyNavigator:
    """The greedy policy of ``model`` now, as a numpy navigator (its weights copied)."""
    if algo == "dqn":
        weights, biases, acts = _linears(model.policy.q_net.q_net)
    else:
        weights, biases, acts = _linears(model.policy.mlp_extractor.policy_net)
        w, b, _ = _linears(model.policy.action_net)
        weights, biases = weights + w, biases + b
    if len(acts) != 1:
        raise RuntimeError(f"expected one activation in the {algo} policy, found {sorted(acts)}")
    observation = OBSERVATION[algo]
    return PolicyNavigator(algo, observation, weights, biases, acts.pop(),
                           som.n_nodes if som is not None else None, float(cfg.cameras.height_px))


def policy_provenance(cfg: Config, algo: str, som: SOFM | None, backends: Backends, steps: int,
                      fingerprint: str | None = None) -> dict:
    """What a saved policy records of its making: the world, the backends, the observation, the
    SOFM where it observes the node, the hyperparameters, the training steps."""
    out = {"world": world(cfg), "backends": {"sim": backends.sim, "camera": backends.camera},
           "rl": {"version": FORMAT_VERSION, "algo": algo, "observation": OBSERVATION[algo], "steps": int(steps),
                  "hyperparameters": to_dict(cfg.rl)}}
    if OBSERVATION[algo] == "node":
        out["sofm"] = sofm_id(som)
    return out if fingerprint is None else {**out, "fingerprint": fingerprint}


class _Checkpoints:
    """Snapshots the policy that takes the N-th environment step, for each mark N; stops at the last."""

    def __init__(self, marks: Sequence[int], take: Callable[[int], None], bar):
        super().__init__()
        self.marks, self.take, self.bar, self.k, self.last = sorted(marks), take, bar, 0, 0

    def _on_step(self) -> bool:
        t = self.num_timesteps
        self.bar.update(t - self.last)
        self.last = t
        while self.k < len(self.marks) and self.marks[self.k] <= t:
            self.take(self.marks[self.k])
            self.k += 1
        return self.k < len(self.marks)


def envs_of(cfg: Config, algo: str) -> int:
    return cfg.rl.dqn.envs if algo == "dqn" else cfg.rl.ppo.envs


def check_rl_checkpoints(steps: int, checkpoints: Sequence[int]) -> list[int]:
    """The marks of a run: ``checkpoints`` and ``steps``, each in 0..steps (module docstring: the
    policy that took the N-th step; with several robots, the policy of the vectorised step that
    held it, which neither PPO nor DQN changes within a step)."""
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise InputError(f"steps must be a positive integer, got {steps!r}")
    late = [c for c in checkpoints if not 0 <= c <= steps]
    if late:
        raise InputError(f"checkpoints must be in 0..{steps} (the training steps), got {late[0]}")
    return sorted(set(int(c) for c in checkpoints) | {int(steps)})


def train_rl(cfg: Config, som: SOFM | None, algo: str, steps: int, seed: int, backends: Backends = Backends(),
             checkpoints: Sequence[int] = (), progress: bool = False) -> dict[int, PolicyNavigator]:
    """Train ``algo`` for ``steps`` environment steps: ``{checkpoint: greedy policy}`` (module
    docstring); each policy's ``training`` attribute holds its steps, episodes and seconds."""
    torch = require_sb3().torch
    vec_env, callback = _sb3_classes()
    check_algo(algo)
    marks = check_rl_checkpoints(steps, checkpoints)
    torch.set_num_threads(1)
    node_som = som if OBSERVATION[algo] == "node" else None
    if OBSERVATION[algo] == "node" and som is None:
        raise InputError(f"{algo} observes the SOFM node: give a SOFM")
    env = vec_env(cfg, envs_of(cfg, algo), backends, OBSERVATION[algo], node_som)
    snaps: dict[int, PolicyNavigator] = {}
    t0 = time.perf_counter()
    validate = torch.distributions.Distribution._validate_args
    try:
        model = make_model(cfg, algo, env, seed)
        _speed_settings(model)

        def take(n: int) -> None:
            nav = policy_navigator(model, algo, cfg, node_som)
            nav.training = {"steps": n, "vectorised_steps": int(model.num_timesteps // env.num_envs),
                            "seconds": time.perf_counter() - t0}
            snaps[n] = nav

        if 0 in marks:
            take(0)
        with tqdm(total=steps, desc=f"{algo} training", unit="step", disable=not progress) as bar:
            model.learn(total_timesteps=steps, callback=callback([m for m in marks if m > 0], take, bar))
    finally:
        torch.distributions.Distribution.set_default_validate_args(validate)
        env.close()
    missing = [m for m in marks if m not in snaps]
    if missing:
        raise RuntimeError(f"{algo} training stopped before the checkpoints {missing}")
    return dict(sorted(snaps.items()))


ONLINE = ("ppo", "ppo-node")
"""The deep-RL methods that can learn from the trials they make (:class:`OnlinePPO`): the PPO agents.
DQN is not one: its replay and target network are made for SB3's own loop, not a trial protocol."""


class _Spaces:
    """The observation and action spaces alone: what SB3 reads of an environment to build a model that
    :class:`OnlinePPO` feeds itself (nothing steps it)."""

    def __init__(self, observation_space):
        import gymnasium

        class SpacesOnly(gymnasium.Env):
            def __init__(self):
                self.observation_space, self.action_space = observation_space, spaces.Discrete(N_ACTIONS)

            def reset(self, *, seed=None, options=None):
                raise RuntimeError("OnlinePPO's environment holds the spaces only; the runner steps the robot")

            def step(self, action):
                raise RuntimeError("OnlinePPO's environment holds the spaces only; the runner steps the robot")

        self.env = SpacesOnly


class OnlinePPO(Navigator):
    """PPO (Stable-Baselines3, the ``[rl.ppo]`` settings) learning from the trials it makes, for the
    protocols of naive robots (``experiment acquisition --methods ppo``): a navigator of the runner's
    protocol whose ``act`` samples SB3's policy and whose ``observe`` fills SB3's rollout buffer, as
    SB3's own ``collect_rollouts`` does, and whose buffer, once it holds ``n_steps`` moves (one robot:
    256, about six trials), is learned from by SB3's ``PPO.train`` (``n_epochs`` passes of minibatches
    of ``batch_size``). The action is drawn from the policy's probabilities with the runner's ``rng``
    (learning on; greedy with learning off, as the trained policies are tested). The advantage of a
    rollout's last move bootstraps on the value of the next view; where a trial ended there, on none:
    a trial's end at its cap is taken as terminal, since the runner gives a navigator no view after
    its last move (SB3's own loop would add gamma V of that view to the timeout's reward). Not saved:
    it lives for one protocol run."""

    learns = "sb3"

    def __init__(self, cfg: Config, algo: str, som: SOFM, seed: int) -> None:
        super().__init__(som.n_nodes)
        if algo not in ONLINE:
            raise InputError(f"method {algo!r} cannot learn from its own trials; of the deep-RL methods "
                             f"only {', '.join(ONLINE)} can")
        sb3 = require_sb3()
        self.torch = sb3.torch
        self.torch.set_num_threads(1)
        self.kind, self.observation = algo, OBSERVATION[algo]
        self.scale = float(cfg.cameras.height_px)
        env = sb3.DummyVecEnv([_Spaces(observation_space_of(cfg, self.observation, som)).env])
        self.model = make_model(cfg, algo, env, seed)
        _speed_settings(self.model)
        self.updates = 0
        self._step: tuple | None = None  # (obs, action, value, log_prob) of the move awaiting observe
        self._starts = True  # the next move is the first of an episode
        self._train_pending = False

    @property
    def uses_vector(self) -> bool:
        return self.observation == "normalised"

    def _obs(self, node: int, vector) -> np.ndarray:
        if self.observation == "node":
            return np.array([node], np.int64)
        if vector is None:
            raise NavigatorError(f"{self.kind} observes the panel heights: act(node, rng, vector=...)")
        return (np.asarray(vector, np.float32).reshape(1, -1) / self.scale).astype(np.float32)

    def _policy(self, obs: np.ndarray):
        """(action probabilities (5,), the value tensor) of the policy at ``obs``."""
        policy = self.model.policy
        with self.torch.no_grad():
            t = policy.obs_to_tensor(obs)[0]
            probs = policy.get_distribution(t).distribution.probs[0].cpu().numpy().astype(np.float64)
            return probs, policy.predict_values(t)

    def act(self, node: int, rng: np.random.Generator, vector=None) -> int:
        check_node(node, self.n_nodes)
        check_rng(rng)
        obs = self._obs(node, vector)
        probs, value = self._policy(obs)
        if self._train_pending and self.learning:
            self._train(value, done=False)  # the rollout's last move bootstraps on this view's value
        if not self.learning:
            return int(np.argmax(probs))
        action = int(np.searchsorted(np.cumsum(probs), rng.random() * probs.sum(), side="right").clip(0, N_ACTIONS - 1))
        log_prob = self.torch.tensor([float(np.log(max(probs[action], 1e-30)))])
        self._step = (obs, action, value, log_prob)
        return action

    def _learn(self, node: int, action: int, next_node: int, reward: float) -> None:
        if self._step is None:
            raise NavigatorError("observe before act: OnlinePPO learns from the move it chose")
        obs, chosen, value, log_prob = self._step
        self._step = None
        buffer = self.model.rollout_buffer
        buffer.add(obs, np.array([[chosen]]), np.array([reward], np.float32), np.array([self._starts]), value, log_prob)
        self._starts = next_node == GOAL
        if buffer.full:
            if next_node == GOAL:
                self._train(None, done=True)
            else:
                self._train_pending = True

    def end_episode(self, success: bool) -> None:
        self._step = None
        self._starts = True
        if self._train_pending and self.learning:
            self._train(None, done=True)

    def reset(self) -> None:
        self._step = None

    def _train(self, last_value, done: bool) -> None:
        buffer = self.model.rollout_buffer
        if last_value is None:
            last_value = self.torch.zeros(1)
        buffer.compute_returns_and_advantage(last_values=last_value, dones=np.array([done]))
        self.model._current_progress_remaining = 1.0
        self.model.train()
        buffer.reset()
        self.updates += 1
        self._train_pending = False

    def save(self, path: str, provenance: dict | None = None) -> None:
        raise NavigatorError(f"an online {self.kind} navigator lives for one protocol run and is not saved")

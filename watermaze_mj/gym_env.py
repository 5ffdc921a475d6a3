"""``WaterMaze-v0``: the maze as a Gymnasium environment, one robot or many in lock step.

    import gymnasium as gym
    env = gym.make("watermaze_mj:WaterMaze-v0", render_mode="rgb_array")   # imports and registers
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(2)

    fast = gym.make("watermaze_mj:WaterMazeFast-v0", observation="normalised")  # kinematic + analytic
    envs = gym.make_vec("watermaze_mj:WaterMaze-v0", num_envs=256, vectorization_mode="vector_entry_point",
                        sim="kinematic", camera="analytic")   # n robots of one batched maze

The ids need ``watermaze_mj`` imported: ``gym.make("watermaze_mj:WaterMaze-v0")`` does it
(in a worker process too); after ``import watermaze_mj`` plain ``"WaterMaze-v0"`` works.
``WaterMazeFast-v0`` is the same environment on the fast path (``sim="kinematic"``,
``camera="analytic"``).

Actions: ``Discrete(5)`` (hard left, left, forward, right, hard right).
Observations (``observation``, :data:`OBSERVATIONS`):

- ``"vector"`` (default): the 54 panel heights, float32 pixels in [0, image height];
- ``"normalised"``: the same divided by the image height, float32 in [0, 1] (what
  Stable-Baselines3's defaults expect of a Box);
- ``"images"``: the three camera images side by side, uint8 (H, 3W, 3) (left, forward,
  right), an image layout CNN policies take;
- ``"both"``: a Dict of ``"vector"`` and ``"images"``;
- ``"node"``: the SOFM node, ``Discrete(n_nodes)`` (needs ``som``; SB3 one-hot encodes it).

``som`` (a :class:`~perception.sofm.SOFM` or the path of a saved one) adds the node to
``info`` and to the rendered caption. Rewards, termination and truncation are the task's
(``watermaze_mj/task.py``, the ``[reward]`` section), counted and decided by the same
:class:`~watermaze_mj.steps.Steps` as the episode runner's: the move onto the platform
terminates, the 50th move off it truncates. ``render()`` returns the video frame
(top-down map, trajectory, the three cameras, a caption with the move, the action and
the node). ``sim`` and ``camera`` choose the backends as elsewhere (``camera="analytic"``
gives vectors only). ``info`` holds the pose (x m, y m, heading rad), ``avoided``,
``moves`` and, with a SOFM, ``node``.

``reset(options=...)`` takes ``"pose"``: 3 numbers x, y, heading (m, m, rad) with the robot
inside the room; a bad pose or an unknown option is a one-line error, never ignored.

The vector environment (:class:`WaterMazeVectorEnv`) moves all its robots in
one call and keeps the contract of Gymnasium 1.x's ``SyncVectorEnv`` of single
environments, output for output (``tests/test_vector_env.py``):

- ``autoreset_mode`` (a kwarg of ``gym.make_vec``; ``metadata["autoreset_mode"]``):
  ``"next_step"`` (Gymnasium's default: the step after an episode ended resets that
  robot, its action ignored, reward 0, neither terminated nor truncated),
  ``"same_step"`` (the ended robot restarts in the step that ended it; its last
  observation and info are in ``infos["final_obs"]`` and ``infos["final_info"]``:
  what Stable-Baselines3 expects, ``experiments/rl.SB3VecEnv``), or ``"disabled"``
  (an ended robot waits for ``reset(options={"reset_mask": mask})``);
- infos: each key an array over the robots with its ``_key`` bool mask;
- seeding: ``reset(seed=s)`` seeds robot ``i`` with ``s + i`` (its starts are those of a
  single environment reset with seed ``s + i``), a list seeds each robot (None: its
  stream goes on), and a reset without a seed, like the autoresets, goes on with the
  seeded streams;
- options: ``"pose"`` (one pose for every robot, as ``SyncVectorEnv`` hands its options to
  each, or one per robot: an (n, 3) array or n poses, None for a random start) and
  ``"reset_mask"`` (reset those robots only); anything else is refused.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from perception import perceive
from perception.sofm import SOFM
from watermaze_common.checks import listed

from .config import Config, check_choice
from .frames import Caption, FrameMaker
from .maze import Backends, BatchedMaze, camera_backend
from .steps import Steps
from .task import Task, random_start
from .errors import InputError
from .registration import ENV_ID, FAST_ENV_ID, register  # noqa: F401  (the ids, registered by watermaze_mj)

OBSERVATIONS = ("vector", "normalised", "images", "both", "node")
VECTOR_KINDS = ("vector", "normalised", "node")  # what the analytic camera can give
_ONE = np.zeros(1, np.int64)  # the single environment's robot


def observation_space_of(cfg: Config, observation: str, som: SOFM | None = None) -> spaces.Space:
    """The observation space of one robot for ``observation`` (module docstring)."""
    cam = cfg.cameras
    vector = spaces.Box(0.0, float(cam.height_px), shape=(54,), dtype=np.float32)
    images = spaces.Box(0, 255, shape=(cam.height_px, 3 * cam.width, 3), dtype=np.uint8)
    if observation == "normalised":
        return spaces.Box(0.0, 1.0, shape=(54,), dtype=np.float32)
    if observation == "node":
        return spaces.Discrete(som.n_nodes)
    return {"vector": vector, "images": images, "both": spaces.Dict({"vector": vector, "images": images})}[observation]


def _som(som) -> SOFM | None:
    """``som`` as a SOFM: given, or loaded from its path, or None."""
    if som is None or isinstance(som, SOFM):
        return som
    return SOFM.load(som)


def _check(observation: str, backends: Backends, render_mode, som: SOFM | None) -> None:
    check_choice("observation", observation, OBSERVATIONS)
    check_choice("render_mode", render_mode, (None, "rgb_array"))
    if not camera_backend(backends.camera).from_images and observation not in VECTOR_KINDS:
        raise InputError(f"camera {backends.camera!r} gives vectors only; use observation='vector', 'normalised' "
                         "or 'node', or camera='rendered'")
    if observation == "node" and som is None:
        raise InputError("observation 'node' needs a SOFM: som=SOFM or the path of a saved one")


def env_parts(cfg: Config, n: int, backends: Backends, observation: str, som=None,
              render_mode: str | None = None) -> tuple:
    """What an environment over ``n`` robots is made of, its arguments checked: (the SOFM, the
    :class:`~watermaze_mj.maze.BatchedMaze`, its :class:`~watermaze_mj.task.Task`, the
    :class:`Observer`, the :class:`~watermaze_mj.steps.Steps` it steps through). Both
    environments here and ``experiments/rl.MazeVecEnv`` are made so."""
    som = _som(som)
    _check(observation, backends, render_mode, som)
    maze = BatchedMaze(cfg, n, backends)
    task = Task(cfg)
    return som, maze, task, Observer(maze, observation, som), Steps(maze, task)


POSE_ALLOWED = "3 numbers x, y, heading (m, m, rad) inside the room"


def _quote(value) -> str:
    """``repr(value)``, at most about 80 characters of it."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _pose_of(value, maze: BatchedMaze, name: str) -> tuple[float, float, float]:
    """``value`` as a start pose: 3 finite real numbers (x, y, heading) with the robot inside the
    room; else a one-line InputError naming ``name`` (``options['pose']``), the value and what is allowed."""
    pose = None
    if not isinstance(value, (str, bytes, dict)):
        try:
            a = np.asarray(value)
        except (TypeError, ValueError):  # ragged
            a = None
        if a is not None and a.shape == (3,) and a.dtype.kind in "iuf" and np.isfinite(a).all():
            pose = tuple(float(v) for v in a.tolist())
    room, r = maze.config.room, maze.radius
    if pose is None or not (r <= pose[0] <= room.width - r and r <= pose[1] <= room.depth - r):
        raise InputError(f"{name} must be {POSE_ALLOWED} ({r:g} <= x <= {room.width - r:g}, "
                         f"{r:g} <= y <= {room.depth - r:g}), got {_quote(value)}")
    return pose


def _options(options, allowed: tuple[str, ...]) -> dict:
    """The reset ``options`` as a dict, every key one of ``allowed`` (none is silently ignored)."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise InputError(f"reset(options=...) must be a dict, got {_quote(options)}")
    for key in options:
        check_choice("reset option", key, allowed)
    return dict(options)


def _start_pose(options: dict, maze: BatchedMaze):
    """The ``pose`` of the single environment's reset options, checked, or None."""
    pose = options.get("pose")
    return None if pose is None else _pose_of(pose, maze, "options['pose']")


def _start_poses(options: dict, maze: BatchedMaze) -> list | None:
    """The vector environment's ``options['pose']``: one pose for every robot (as ``SyncVectorEnv``
    hands the same options to each of its environments), or one per robot (an (n, 3) array or a
    sequence of n poses, None where the robot draws its random start); each checked. None: no pose."""
    value, n = options.get("pose"), maze.n
    if value is None:
        return None
    if isinstance(value, (list, tuple, np.ndarray)) and len(value) == n and all(
            v is None or isinstance(v, (list, tuple, np.ndarray)) for v in value):
        return [None if v is None else _pose_of(v, maze, f"options['pose'][{i}]") for i, v in enumerate(value)]
    try:
        return [_pose_of(value, maze, "options['pose']")] * n
    except InputError:
        room, r = maze.config.room, maze.radius
        raise InputError(f"options['pose'] must be {POSE_ALLOWED} ({r:g} <= x <= {room.width - r:g}, "
                         f"{r:g} <= y <= {room.depth - r:g}) for every robot, or {n} such poses (None: a random "
                         f"start), one per robot, got {_quote(value)}") from None


def _action(action) -> int:
    """An action exactly as ``WaterMaze.move`` takes it: an integer 0..4 (not a bool, float or string)."""
    if isinstance(action, np.ndarray) and action.shape == () and action.dtype.kind in "iu":
        action = action.item()
    if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)) or not 0 <= action <= 4:
        raise InputError(f"action must be an integer in 0..4, got {action!r}")
    return int(action)


class Observer:
    """The observation of robots of a maze, of the kind asked for, and their nodes (with a SOFM)."""

    def __init__(self, maze: BatchedMaze, kind: str, som: SOFM | None):
        self.maze, self.kind, self.som = maze, kind, som
        self.scale = float(maze.config.cameras.height_px)
        self.nodes: np.ndarray | None = None  # of the robots of the last call

    def __call__(self, robots=None):
        # a camera that segments images renders them anyway: its vectors come from them
        needs_images = self.kind in ("images", "both") or camera_backend(self.maze.backends.camera).from_images
        images = self.maze.images(robots) if needs_images else None
        vectors = None
        if self.kind != "images" or self.som is not None:
            segment = self.maze.config.segment
            vectors = (np.stack([perceive(im, segment) for im in images]) if images is not None
                       else self.maze.vectors(robots))
        self.nodes = self.som.winner(vectors).astype(np.int64) if self.som is not None else None
        if images is not None:
            images = np.concatenate([images[:, 0], images[:, 1], images[:, 2]], axis=2)  # (m, H, 3W, 3)
        if self.kind == "images":
            return images
        if self.kind == "normalised":
            return (vectors / self.scale).astype(np.float32)
        if self.kind == "node":
            return self.nodes.copy()
        return vectors if self.kind == "vector" else {"vector": vectors, "images": images}


class WaterMazeEnv(gym.Env):
    """One robot (module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, config: Config | None = None, observation: str = "vector", sim: str = "physics",
                 camera: str = "rendered", render_mode: str | None = None, som=None):
        backends = Backends(sim, camera)
        self.cfg = config or Config.default()
        self.som, self.maze, self.task, self._observe, self._steps = env_parts(self.cfg, 1, backends, observation,
                                                                              som, render_mode)
        self.observation_kind, self.camera, self.render_mode = observation, camera, render_mode
        self.observation_space = observation_space_of(self.cfg, observation, self.som)
        self.action_space = spaces.Discrete(5)
        self._last, self._episodes = None, -1
        self._frames: FrameMaker | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        pose = _start_pose(_options(options, ("pose",)), self.maze)  # checked before anything changes
        super().reset(seed=seed)
        pose = pose or random_start(self.cfg, self.np_random)
        self._steps.begin(_ONE, [pose])
        self._last = None
        self._episodes += 1
        if self._frames is not None:
            self._frames.new_episode()
        return self._observation(), self._info(avoided=False)

    def step(self, action):
        if self._steps.ended[0]:
            raise RuntimeError("the episode has ended (terminated or truncated): call reset() before step()")
        a = _action(action)
        s = self._steps.step(np.array([a]))
        avoided, terminated, truncated = bool(s.moves.avoided[0]), bool(s.terminated[0]), bool(s.truncated[0])
        self._last = (a, avoided, terminated)
        return self._observation(), float(s.reward[0]), terminated, truncated, self._info(avoided)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._frames is None:
            self._frames = FrameMaker(self.maze)
        return self._frames.frame(self.caption())

    def caption(self) -> str:
        """The rendered frame's caption: episode, move, the last action, the node (``-`` without a SOFM)."""
        action, avoided, on = self._last if self._last is not None else (None, False, False)
        node = -1 if self._observe.nodes is None or on else int(self._observe.nodes[0])
        return Caption(max(self._episodes, 0), int(self._steps.moves[0]), action, node, avoided, on, ENV_ID).text()

    def close(self):
        if self._frames is not None:
            self._frames.close()
            self._frames = None
        self.maze.close()

    def _observation(self):
        obs = self._observe()
        return {k: v[0] for k, v in obs.items()} if isinstance(obs, dict) else obs[0]

    def _info(self, avoided: bool) -> dict:
        info = {"pose": np.array(self.maze.pose(0)), "avoided": bool(avoided), "moves": int(self._steps.moves[0])}
        if self._observe.nodes is not None:
            info["node"] = int(self._observe.nodes[0])
        return info


AUTORESET_MODES = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP,
                   "disabled": AutoresetMode.DISABLED}
"""The vector environment's autoreset modes by name (its ``autoreset_mode``; module docstring)."""


def check_autoreset_mode(mode) -> AutoresetMode:
    """``mode`` as Gymnasium's :class:`~gymnasium.vector.AutoresetMode`: the enum, its value
    (``"NextStep"``, as ``SyncVectorEnv`` takes it) or a name of :data:`AUTORESET_MODES`."""
    if isinstance(mode, AutoresetMode):
        return mode
    for m in AutoresetMode:
        if isinstance(mode, str) and mode in (m.value, m.name.lower()):
            return m
    raise InputError(f"unknown autoreset_mode {_quote(mode)}; choose from {listed(AUTORESET_MODES)} "
                     "(or a gymnasium.vector.AutoresetMode)")


class WaterMazeVectorEnv(VectorEnv):
    """``num_envs`` robots of one :class:`~watermaze_mj.maze.BatchedMaze` (module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, config: Config | None = None, observation: str = "vector",
                 sim: str = "physics", camera: str = "rendered", render_mode: str | None = None, som=None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP):
        backends = Backends(sim, camera)
        self.autoreset_mode = check_autoreset_mode(autoreset_mode)
        self.cfg = config or Config.default()
        self.som, self.maze, self.task, self._observe, self._steps = env_parts(self.cfg, num_envs, backends,
                                                                              observation, som, render_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        self.num_envs, self.render_mode = self.maze.n, render_mode
        self.single_observation_space = observation_space_of(self.cfg, observation, self.som)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.single_action_space = spaces.Discrete(5)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator] | None = None  # each robot's, made by the first reset
        self._last = np.full(self.num_envs, -1, np.int64)  # the last action of each robot (-1: none yet)
        self._episodes = np.full(self.num_envs, -1, np.int64)
        self._frames: list[FrameMaker] | None = None

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        """Start new episodes, as ``SyncVectorEnv.reset``: ``seed`` an int (robot ``i`` seeded
        ``seed + i``), a list of one seed or None per robot, or None; a robot given no seed goes on
        with its generator (seeded from OS entropy at the first reset). ``options``: ``"pose"`` (one
        pose for all, or one per robot, :func:`_start_poses`) and ``"reset_mask"`` (a bool array:
        reset only those robots; the infos hold only theirs). Checked before anything changes."""
        options = _options(options, ("pose", "reset_mask"))
        mask = self._reset_mask(options.get("reset_mask"))
        seeds = self._seeds(seed)
        poses = _start_poses(options, self.maze)
        if self._rngs is None and not mask.all():
            raise InputError("the first reset() starts every robot: options['reset_mask'] must wait for a later one")
        super().reset(seed=seed if isinstance(seed, int) else None)
        if self._rngs is None:
            self._rngs = [None] * self.num_envs
        robots = np.flatnonzero(mask)
        for i in robots.tolist():
            if seeds[i] is not None or self._rngs[i] is None:  # unseeded: the stream goes on (SyncVectorEnv)
                self._rngs[i] = seeding.np_random(seeds[i])[0]
        self._start(robots, poses)
        return self._observe(), self._infos(np.zeros(self.num_envs, bool), robots)

    def step(self, actions):
        if self._rngs is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(actions)
        if a.shape != (self.num_envs,) or a.dtype.kind not in "iu" or a.min() < 0 or a.max() > 4:
            raise InputError(f"actions must be {self.num_envs} integers in 0..4, got {_quote(actions)}")
        mode, ended = self.autoreset_mode, self._steps.ended
        if mode is AutoresetMode.DISABLED and ended.any():
            raise RuntimeError(f"robots {np.flatnonzero(ended).tolist()} have ended their episodes (autoreset_mode "
                               "'disabled'): reset them with reset(options={'reset_mask': ...}) before step()")
        restart = np.flatnonzero(ended)  # next-step: ended at the last step, reset now, the action ignored
        going = np.flatnonzero(~ended)
        reward = np.zeros(self.num_envs, np.float64)
        terminated = np.zeros(self.num_envs, bool)
        truncated = np.zeros(self.num_envs, bool)
        avoided = np.zeros(self.num_envs, bool)
        if len(going):
            s = self._steps.step(a[going].astype(np.int64), going)
            self._last[going] = a[going]
            reward[going], terminated[going], truncated[going] = s.reward, s.terminated, s.truncated
            avoided[going] = s.moves.avoided
        if len(restart):
            self._start(restart)
        obs = self._observe()
        over = np.flatnonzero(terminated | truncated)
        if mode is not AutoresetMode.SAME_STEP or not len(over):
            return obs, reward, terminated, truncated, self._infos(avoided)
        # same-step: the ended robots' last observations and infos go into final_obs / final_info, and
        # they start again at once (as SyncVectorEnv: the infos are those of the new episodes' resets)
        final_obs = np.full(self.num_envs, None, dtype=object)
        for i in over.tolist():
            final_obs[i] = {k: v[i].copy() for k, v in obs.items()} if isinstance(obs, dict) else obs[i].copy()
        final_info = self._infos(avoided, over)
        nodes = self._observe.nodes
        self._start(over)
        fresh = self._observe(over)
        if isinstance(obs, dict):
            for k in obs:
                obs[k][over] = fresh[k]
        else:
            obs[over] = fresh
        if nodes is not None:
            nodes[over] = self._observe.nodes
            self._observe.nodes = nodes
        avoided[over] = False
        mask = np.zeros(self.num_envs, bool)
        mask[over] = True
        infos = {"final_obs": final_obs, "_final_obs": mask, "final_info": final_info, "_final_info": mask.copy(),
                 **self._infos(avoided)}
        return obs, reward, terminated, truncated, infos

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._frames is None:
            self._frames = [FrameMaker(self.maze, i) for i in range(self.num_envs)]
        nodes = self._observe.nodes

        def caption(i: int) -> str:
            action = None if self._last[i] < 0 else int(self._last[i])
            node = -1 if nodes is None else int(nodes[i])
            return Caption(int(self._episodes[i]), int(self._steps.moves[i]), action, node, False, False,
                           ENV_ID).text()

        return tuple(f.frame(caption(i)) for i, f in enumerate(self._frames))

    def close_extras(self, **kwargs):
        for f in self._frames or []:
            f.close()
        self._frames = None
        self.maze.close()

    def _seeds(self, seed) -> list:
        """One seed (or None) per robot, as ``SyncVectorEnv`` spreads ``reset(seed=...)``."""
        n = self.num_envs
        if seed is None:
            return [None] * n
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
            return [int(seed) + i for i in range(n)]
        if isinstance(seed, (list, tuple)) and len(seed) == n and all(
                s is None or (isinstance(s, (int, np.integer)) and not isinstance(s, (bool, np.bool_))) for s in seed):
            return [None if s is None else int(s) for s in seed]
        raise InputError(f"reset(seed=...) must be an integer, None, or {n} integers or None (one per robot), "
                         f"got {_quote(seed)}")

    def _reset_mask(self, mask) -> np.ndarray:
        """``options['reset_mask']`` (the robots to reset), checked as ``SyncVectorEnv`` checks it; all: none given."""
        n = self.num_envs
        if mask is None:
            return np.ones(n, bool)
        if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (n,) or not mask.any():
            raise InputError(f"options['reset_mask'] must be a numpy bool array of shape ({n},) with a True, "
                             f"got {_quote(mask)}")
        return mask.copy()

    def _start(self, robots: np.ndarray, poses: list | None = None) -> None:
        """Begin episodes on ``robots``: at ``poses[i]`` where given, else at random starts drawn
        from each robot's generator (as a single environment's reset draws them)."""
        starts = [poses[i] if poses is not None and poses[i] is not None else random_start(self.cfg, self._rngs[i])
                  for i in robots.tolist()]
        self._steps.begin(robots, np.array(starts, np.float64).reshape(len(starts), 3))
        self._last[robots] = -1
        self._episodes[robots] += 1
        for i in robots.tolist() if self._frames else ():
            self._frames[i].new_episode()

    def _infos(self, avoided: np.ndarray, robots: np.ndarray | None = None) -> dict:
        """The infos of ``robots`` (default all) as ``SyncVectorEnv`` gathers those of its environments:
        each key an array over all robots (zeros where a robot gives none) and its ``_key`` mask."""
        values = {"pose": self.maze.poses, "avoided": avoided, "moves": self._steps.moves}
        if self._observe.nodes is not None:
            values["node"] = self._observe.nodes
        if robots is None:
            mask = np.ones(self.num_envs, bool)
        else:
            mask = np.zeros(self.num_envs, bool)
            mask[robots] = True
        info = {}
        for key, value in values.items():
            array = np.zeros_like(value)
            array[mask] = value[mask]
            info[key], info[f"_{key}"] = array, mask.copy()
        return info

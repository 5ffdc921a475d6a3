"""The maze: robots in the room, behind one interface, whichever backends move and see them.

:class:`BatchedMaze` holds ``n`` robots: ``reset(poses)``, ``move(actions)``,
``vectors()`` (the 54 panel heights) and ``images()`` (the three cameras),
all on robot indices and arrays. How the robots move and how their vectors
are computed are two backends, chosen once from :class:`Backends`:

=============  ==========================================  ============================================
``sim``        ``"physics"`` (default)                     ``"kinematic"``
               the wheel servos under MuJoCo               the primitive computed exactly, vectorised
``camera``     ``"rendered"`` (default)                    ``"analytic"``
               MuJoCo renders, OpenCV segments             the panels projected from the pose
=============  ==========================================  ============================================

:class:`WaterMaze` is the public single-robot face (``n = 1``)::

    maze = WaterMaze(seed=0)        # physics + rendered
    obs = maze.reset()              # a random start; or reset(pose=(x, y, heading))
    res = maze.move(2)              # forward
    maze.close()

Readers of the MuJoCo state go through :meth:`BatchedMaze.data` (or
``WaterMaze.data``), the one place that brings an ``MjData`` up to date with a
robot's pose (the kinematic backend writes it only when asked).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import mujoco
import numpy as np

from .analytic import AnalyticCamera
from .cameras import RenderedCamera
from .config import Config, check_choice, load_config
from .robot import LOCOMOTION, Moves, SimulationError
from .task import random_start
from .world import build_model
from .errors import InputError

ACTION_NAMES = ("hard left", "left", "forward", "right", "hard right")


@dataclass(frozen=True)
class CameraBackend:
    """One way of seeing: how a maze computes the 54 panel heights of its robots' poses.

    ``make(config, rendered)`` returns the maze's camera, an object with ``vectors_at(locomotion,
    robots) -> (m, 54) float32`` (``rendered`` is the maze's :class:`~watermaze_mj.cameras.RenderedCamera`,
    or None where no maze holds one); a ``batched`` camera also has ``vectors(poses)`` and computes many
    poses in one call for little more than one (lock step and in-process sampling pay)."""

    name: str
    make: Callable[[Config, "RenderedCamera | None"], object]
    batched: bool
    from_images: bool  # its vectors are segmented from the rendered images (so images cost nothing more)
    help: str = ""


def _rendered_camera(config: Config, rendered: "RenderedCamera | None") -> RenderedCamera:
    cam = config.cameras
    return rendered if rendered is not None else RenderedCamera(build_model(config), cam.width, cam.height_px,
                                                                  config.segment)


CAMERA_BACKENDS: dict[str, CameraBackend] = {
    "rendered": CameraBackend("rendered", _rendered_camera, batched=False, from_images=True,
                              help="MuJoCo renders the three images, OpenCV segments them"),
    "analytic": CameraBackend("analytic", lambda config, rendered: AnalyticCamera(config), batched=True, from_images=False,
                              help="the panels projected from the pose (fast; chosen explicitly)"),
}
"""The camera backends by ``camera`` name, the default first; another package adds one by an entry point
of the group ``watermaze_mj.cameras`` naming a :class:`CameraBackend` (:func:`camera_backends`)."""

SIMS = tuple(LOCOMOTION)
"""The built-in locomotion backends (``sim``), the default first."""
CAMERAS = tuple(CAMERA_BACKENDS)
"""The built-in camera backends (``camera``), the default first."""
_PLUGINS_LOADED = False


def _load_backend_plugins() -> None:
    global _PLUGINS_LOADED
    if _PLUGINS_LOADED:
        return
    _PLUGINS_LOADED = True
    from importlib import metadata

    for group, table in (("watermaze_mj.cameras", CAMERA_BACKENDS), ("watermaze_mj.locomotion", LOCOMOTION)):
        for ep in metadata.entry_points(group=group):
            try:
                table.setdefault(ep.name, ep.load())
            except Exception as exc:  # a broken plug-in is named in one line
                raise InputError(f"entry point {ep.name!r} of {group}: cannot load {ep.value!r} "
                                 f"({type(exc).__name__}: {exc})") from None


def camera_backends() -> dict[str, CameraBackend]:
    """Every camera backend, those of installed packages included."""
    _load_backend_plugins()
    return CAMERA_BACKENDS


def locomotion_backends() -> dict[str, type]:
    """Every locomotion backend (``robot.LOCOMOTION``), those of installed packages included."""
    _load_backend_plugins()
    return LOCOMOTION


def camera_backend(name: str) -> CameraBackend:
    """The camera backend ``name``, or a one-line error listing them."""
    return camera_backends()[check_choice("camera", name, tuple(camera_backends()))]

__all__ = ["ACTION_NAMES", "CAMERAS", "CAMERA_BACKENDS", "CameraBackend", "SIMS", "Backends", "camera_backend",
           "camera_backends", "locomotion_backends", "BatchedMaze", "MoveResult", "Observation",
           "SimulationError", "WaterMaze"]


@dataclass(frozen=True)
class Backends:
    """Which locomotion (``sim``) and camera backends a maze uses: chosen once, at the edge (the
    command line, ``gym.make``), and passed down as this one object."""

    sim: str = "physics"
    camera: str = "rendered"

    def __post_init__(self):
        check_choice("sim", self.sim, tuple(locomotion_backends()))
        check_choice("camera", self.camera, tuple(camera_backends()))

    @property
    def fast(self) -> bool:
        """Both backends batched (the fast path, kinematic + analytic): no physics, no rendering."""
        return bool(LOCOMOTION[self.sim].batched and CAMERA_BACKENDS[self.camera].batched)

    @property
    def lockstep(self) -> bool:
        """Whether one process moving many robots in lock step beats spreading them over
        processes: on the fast path one vectorised step serves every robot; under physics or
        rendering each robot costs its own work, and processes run it in parallel."""
        return self.fast

    def __str__(self) -> str:
        return f"{self.sim} + {self.camera}"

    def maze(self, config: Config, n: int = 1) -> "BatchedMaze":
        """A maze of ``n`` robots on these backends."""
        return BatchedMaze(config, n, self)


FAST = Backends("kinematic", "analytic")
"""The fast path on both counts."""


@dataclass(frozen=True)
class Observation:
    """What the robot senses at a pose."""

    images: np.ndarray  # (3, H, W, 3) uint8: cameras left, forward, right
    ranges: np.ndarray  # (n_rays,) float64, metres from the robot's centre, right to left
    on_platform: bool


@dataclass(frozen=True)
class MoveResult:
    """The outcome of one move (one action)."""

    pose: tuple[float, float, float]  # (x m, y m, heading rad) after the move
    on_platform: bool  # the move ended on the platform
    avoided: bool  # obstacle avoidance engaged during the move
    sim_time: float  # simulated seconds the move took
    timed_out: bool = False  # the move hit motion.max_move_time (should never happen)


class BatchedMaze:
    """``n`` robots in the room of ``config``, moved and seen by ``backends`` (module docstring).

    Methods take ``robots``, an array of robot indices (default: all, in order), and return
    one row per robot. Poses are (x m, y m, heading rad) float64; heading counter-clockwise
    from east, in [-pi, pi).
    """

    def __init__(self, config: Config | None = None, n: int = 1, backends: Backends = Backends()):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise InputError(f"n (robots) must be an integer >= 1, got {n!r}")
        if not isinstance(backends, Backends):
            raise InputError(f"backends must be a Backends(sim, camera), got {backends!r}")
        self.config = config if config is not None else Config.default()
        self.n, self.backends = int(n), backends
        self.model = build_model(self.config)
        self.locomotion = LOCOMOTION[backends.sim](self.config, self.model, self.n)
        cam = self.config.cameras
        self._rendered = RenderedCamera(self.model, cam.width, cam.height_px, self.config.segment)
        self._camera = CAMERA_BACKENDS[backends.camera].make(self.config, self._rendered)
        self._all = np.arange(self.n)
        self._radius = float(self.model.geom("chassis").size[0])
        self._closed = False

    # ------------------------------------------------------------------ state
    @property
    def poses(self) -> np.ndarray:
        """(n, 3) the robots' poses (a copy)."""
        return np.array(self.locomotion.poses(self._all), np.float64)

    @property
    def radius(self) -> float:
        """The robot's radius (m): a pose keeps the robot inside the room (:meth:`checked_poses`)."""
        return self._radius

    def pose(self, robot: int = 0) -> tuple[float, float, float]:
        """One robot's pose as a tuple of floats."""
        one = self._all[robot : robot + 1] if type(robot) is int and 0 <= robot < self.n else self._robots([robot])
        x, y, h = self.locomotion.poses(one)[0].tolist()
        return (x, y, h)

    def on_platform(self, robots=None) -> np.ndarray:
        """(m,) bool: the robots' centres are within the platform's reach (the infrared sensor; ``platform.detection``)."""
        p = self.locomotion.poses(self._robots(robots))
        pl = self.config.platform
        return (p[:, 0] - pl.x) ** 2 + (p[:, 1] - pl.y) ** 2 <= pl.reach**2

    def data(self, robot: int = 0) -> mujoco.MjData:
        """An ``MjData`` that shows robot ``robot`` (sensors computed): its own under physics, a scratch
        state written now under the kinematic backend (valid until the next call)."""
        self._check_open()
        return self.locomotion.data(int(self._robots([robot])[0]))

    # ------------------------------------------------------------------ acting
    def reset(self, poses, robots=None) -> None:
        """Place ``robots`` at rest at ``poses`` (m, 3); a pose outside the room is a ValueError."""
        self._check_open()
        robots = self._robots(robots)
        self.locomotion.place(robots, self.checked_poses(poses, len(robots)))

    def move(self, actions, robots=None) -> Moves:
        """One move of each of ``robots``: ``actions`` (m,) integers 0..4 (hard left, left, forward,
        right, hard right). Returns their :class:`~watermaze_mj.robot.Moves`."""
        self._check_open()
        robots = self._robots(robots)
        return self.locomotion.move(robots, self.checked_actions(actions, len(robots)))

    # ------------------------------------------------------------------ sensing
    def vectors(self, robots=None) -> np.ndarray:
        """(m, 54) float32 perception vectors of ``robots`` by the camera backend."""
        self._check_open()
        return self._camera.vectors_at(self.locomotion, self._robots(robots))

    def images(self, robots=None) -> np.ndarray:
        """(m, 3, H, W, 3) uint8: the three rendered camera images of each robot (any backends)."""
        self._check_open()
        return np.stack([self._rendered.images(self.locomotion.data(i)) for i in self._robots(robots).tolist()])

    def ranges(self, robot: int = 0) -> np.ndarray:
        """MuJoCo's range finder readings (n_rays,) of one robot, metres, right to left; -1 for no hit."""
        self._check_open()
        return self.locomotion.ranges(int(self._robots([robot])[0]))

    def close(self) -> None:
        """Release the renderer (safe to call twice); the maze cannot be used afterwards."""
        self._rendered.close()
        self._closed = True

    def __enter__(self) -> "BatchedMaze":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ checks
    def _check_open(self) -> None:
        if self._closed:
            raise InputError("this maze is closed; make a new one")

    def _robots(self, robots) -> np.ndarray:
        if robots is None:
            return self._all
        if isinstance(robots, np.ndarray) and robots.dtype == np.int64 and robots.ndim == 1 and len(robots) == 1:
            if not 0 <= int(robots[0]) < self.n:  # one robot: a Python comparison, not two reductions
                raise InputError(f"robot indices must be in 0..{self.n - 1}, got {robots.tolist()}")
            return robots
        idx = np.asarray(robots)
        if idx.ndim != 1 or (idx.size and idx.dtype.kind not in "iu"):
            raise InputError(f"robots must be a 1-d array of robot indices, got {robots!r}")
        idx = idx.astype(np.int64)
        if idx.size and (idx.min() < 0 or idx.max() >= self.n):
            raise InputError(f"robot indices must be in 0..{self.n - 1}, got {idx.tolist()}")
        return idx

    def checked_actions(self, actions, m: int) -> np.ndarray:
        """``actions`` as (m,) int64 in 0..4, or a one-line ValueError."""
        if m == 1 and type(actions) is np.ndarray and actions.shape == (1,) and actions.dtype == np.int64 \
                and 0 <= int(actions[0]) <= 4:  # one robot: Python comparisons, not two reductions
            return actions.copy()
        a = np.asarray(actions)
        if a.shape != (m,) or (m and (a.dtype.kind not in "iu")):
            raise InputError(f"actions must be {m} integers in 0..4 ({', '.join(ACTION_NAMES)}), got {actions!r}")
        a = a.astype(np.int64)
        if m and (a.min() < 0 or a.max() > 4):
            raise InputError(f"actions must be integers in 0..4 ({', '.join(ACTION_NAMES)}), got {a.tolist()}")
        return a

    def checked_poses(self, poses, m: int) -> np.ndarray:
        """(m, 3) float64 poses inside the room (the robot must fit), headings wrapped to [-pi, pi)."""
        try:
            p = np.array(poses, np.float64).reshape(m, 3)
        except (TypeError, ValueError):
            raise InputError(f"poses must be {m} x (x m, y m, heading rad), got {poses!r}") from None
        if not np.isfinite(p).all():
            raise InputError(f"pose must be finite, got {tuple(p[~np.isfinite(p).all(axis=1)][0].tolist())!r}")
        room, r = self.config.room, self._radius
        inside = (p[:, 0] >= r) & (p[:, 0] <= room.width - r) & (p[:, 1] >= r) & (p[:, 1] <= room.depth - r)
        if not inside.all():
            bad = tuple(p[np.argmin(inside)].tolist())
            allowed = (f"allowed {r:g} <= x <= {room.width - r:g}, {r:g} <= y <= {room.depth - r:g} "
                       f"(m; the robot's radius is {r:g} m)")
            err = InputError(f"pose {bad!r} is outside the room: {allowed}")
            err.allowed = allowed  # for a caller that words the pose otherwise (`render --pose`, in degrees)
            raise err
        p[:, 2] = (p[:, 2] + math.pi) % (2 * math.pi) - math.pi
        return p


class WaterMaze:
    """The simulated robot water maze of Busch et al. (ICRA 2007): one robot.

    >>> maze = WaterMaze(seed=0)
    >>> obs = maze.reset()                 # a random start
    >>> res = maze.move(2)                 # forward
    >>> maze.close()

    ``seed`` seeds the random starts (one ``np.random.Generator``). ``sim="physics"`` (the
    default) drives the wheels under MuJoCo physics; ``sim="kinematic"`` is the fast path
    that computes the same moves exactly (``tests/test_kinematic.py`` states how closely
    they agree). ``camera`` chooses how :meth:`vector` computes the 54 panel heights:
    ``"rendered"`` (default) or ``"analytic"``. Rendering is lazy: the renderer is made at
    the first :meth:`observe`.
    """

    def __init__(self, config: Config | None = None, seed: int | None = 0, sim: str = "physics",
                 camera: str = "rendered"):
        self._maze = BatchedMaze(config, 1, Backends(sim, camera))
        self.config, self.model, self.sim = self._maze.config, self._maze.model, sim
        self.rng = np.random.default_rng(seed)

    @classmethod
    def from_config(cls, path: str | Path, seed: int | None = 0, sim: str = "physics",
                    camera: str = "rendered") -> "WaterMaze":
        """A maze from a TOML file overriding the defaults."""
        return cls(load_config(path), seed=seed, sim=sim, camera=camera)

    @property
    def backends(self) -> Backends:
        return self._maze.backends

    @property
    def batch(self) -> BatchedMaze:
        """The underlying one-robot :class:`BatchedMaze`."""
        return self._maze

    # ------------------------------------------------------------------ state
    @property
    def pose(self) -> tuple[float, float, float]:
        """(x m, y m, heading rad in [-pi, pi))."""
        return self._maze.pose(0)

    @property
    def platform(self) -> tuple[float, float, float]:
        """(x m, y m, radius m) of the hidden platform."""
        p = self.config.platform
        return (p.x, p.y, p.radius)

    @property
    def on_platform(self) -> bool:
        """The infrared sensor, read from the ``platform_pos`` sensor."""
        xy = self.data.sensor("platform_pos").data[:2]
        return bool(math.hypot(xy[0], xy[1]) <= self.config.platform.reach)

    @property
    def data(self) -> mujoco.MjData:
        """The ``mujoco.MjData`` showing the robot, up to date (see :meth:`BatchedMaze.data`)."""
        return self._maze.data(0)

    @property
    def ranges(self) -> np.ndarray:
        """The range finder's readings (n_rays,), metres from the robot's centre, right to left."""
        return self._maze.ranges(0)

    # ------------------------------------------------------------------ episode
    def random_pose(self) -> tuple[float, float, float]:
        """A uniform start: at least ``start.wall_margin`` from every wall, off the platform."""
        return random_start(self.config, self.rng)

    def reset(self, pose: tuple[float, float, float] | None = None, observe: bool = True) -> Observation | None:
        """Place the robot at ``pose`` (x, y, heading rad) or a random start; return what it sees."""
        pose = self.random_pose() if pose is None else _pose_tuple(pose)
        self._maze.reset([pose])
        return self.observe() if observe else None

    def move(self, action: int) -> MoveResult:
        """One of the five actions: 0 hard left, 1 left, 2 forward, 3 right, 4 hard right."""
        if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)) or not 0 <= action <= 4:
            raise InputError(f"action must be an integer in 0..4 ({', '.join(ACTION_NAMES)}), got {action!r}")
        m = self._maze.move(np.array([int(action)]))
        x, y, h = m.poses[0].tolist()
        return MoveResult((x, y, h), bool(m.on_platform[0]), bool(m.avoided[0]), float(m.sim_time[0]),
                          bool(m.timed_out[0]))

    def observe(self) -> Observation:
        """Render the three cameras and read the range finder and platform sensor."""
        return Observation(self._maze.images()[0], self.ranges, self.on_platform)

    def vector(self) -> np.ndarray:
        """(54,) float32: the panel heights at the current pose, by the maze's camera backend."""
        return self._maze.vectors()[0]

    def close(self) -> None:
        """Release the renderer (safe to call twice)."""
        self._maze.close()

    def __enter__(self) -> "WaterMaze":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _pose_tuple(pose) -> tuple[float, float, float]:
    try:
        x, y, h = (float(v) for v in pose)
    except (TypeError, ValueError):
        raise InputError(f"pose must be (x m, y m, heading rad), got {pose!r}") from None
    return (x, y, h)

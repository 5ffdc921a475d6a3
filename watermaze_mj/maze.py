"""WaterMaze: the public face of the simulator (reset / move / observe)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from . import _gl  # noqa: F401
import mujoco
import numpy as np

from .cameras import CameraRig
from .config import Config, load_config
from .fastsim import KinematicRobot
from .robot import Robot, wrap
from .world import build_model

ACTION_NAMES = ("hard left", "left", "forward", "right", "hard right")
SIMS = {"physics": Robot, "kinematic": KinematicRobot}


def random_start(cfg: Config, rng: np.random.Generator) -> tuple[float, float, float]:
    """A uniform start (SPEC section 2): at least ``start.wall_margin`` from every wall,
    off the platform, uniform heading in [-pi, pi)."""
    m, pl = cfg.start.wall_margin, cfg.platform
    while True:
        x = rng.uniform(m, cfg.room.width - m)
        y = rng.uniform(m, cfg.room.depth - m)
        if math.hypot(x - pl.x, y - pl.y) > pl.radius:
            return (float(x), float(y), float(rng.uniform(-math.pi, math.pi)))


def random_poses(cfg: Config, rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 3) poses drawn as :func:`random_start` draws one, vectorised (rejection in batches)."""
    m, pl = cfg.start.wall_margin, cfg.platform
    out = np.empty((0, 3))
    while len(out) < n:
        k = max(1024, int((n - len(out)) * 1.1))
        x = rng.uniform(m, cfg.room.width - m, k)
        y = rng.uniform(m, cfg.room.depth - m, k)
        h = rng.uniform(-math.pi, math.pi, k)
        keep = np.hypot(x - pl.x, y - pl.y) > pl.radius
        out = np.concatenate([out, np.column_stack([x, y, h])[keep]])
    return out[:n]


class SimulationError(RuntimeError):
    """MuJoCo reported an instability (a warning counter went up)."""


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


class WaterMaze:
    """The simulated robot water maze of Busch et al. (ICRA 2007).

    >>> maze = WaterMaze(seed=0)
    >>> obs = maze.reset()                 # a random start
    >>> res = maze.move(2)                 # forward
    >>> maze.close()

    ``seed`` seeds the random starts (one ``np.random.Generator``).
    ``sim="physics"`` (the default) drives the wheels under MuJoCo physics;
    ``sim="kinematic"`` is the fast path that sets poses directly (see
    :class:`watermaze_mj.fastsim.KinematicRobot`; it writes poses into
    ``data`` lazily, when :meth:`observe`, :attr:`on_platform` or the range
    finder read it). Rendering is lazy: the renderer is made at the first
    :meth:`observe`.
    """

    def __init__(self, config: Config | None = None, seed: int | None = 0, sim: str = "physics"):
        if sim not in SIMS:
            raise ValueError(f"unknown sim {sim!r}; choose from {', '.join(map(repr, SIMS))}")
        self.config = config if config is not None else Config.default()
        self.sim = sim
        self.model = build_model(self.config)
        self.data = mujoco.MjData(self.model)
        self.robot = SIMS[sim](self.config, self.model, self.data)
        self.rng = np.random.default_rng(seed)
        self._rig: CameraRig | None = None
        self._settle()

    @classmethod
    def from_config(cls, path: str | Path, seed: int | None = 0, sim: str = "physics") -> "WaterMaze":
        """A maze from a TOML file overriding the defaults."""
        return cls(load_config(path), seed=seed, sim=sim)

    # ------------------------------------------------------------------ state
    @property
    def pose(self) -> tuple[float, float, float]:
        """(x m, y m, heading rad in [-pi, pi)) from the simulation state."""
        return self.robot.pose

    @property
    def platform(self) -> tuple[float, float, float]:
        """(x m, y m, radius m) of the hidden platform."""
        p = self.config.platform
        return (p.x, p.y, p.radius)

    @property
    def on_platform(self) -> bool:
        """The infrared sensor, read from the ``platform_pos`` sensor."""
        self.robot.sync()
        xy = self.data.sensor("platform_pos").data[:2]
        return bool(math.hypot(xy[0], xy[1]) <= self.config.platform.radius)

    # ------------------------------------------------------------------ episode
    def random_pose(self) -> tuple[float, float, float]:
        """A uniform start: at least ``start.wall_margin`` from every wall, off the platform."""
        return random_start(self.config, self.rng)

    def reset(self, pose: tuple[float, float, float] | None = None, observe: bool = True) -> Observation | None:
        """Place the robot at ``pose`` (x, y, heading rad) or a random start; return what it sees."""
        pose = self.random_pose() if pose is None else self._checked_pose(pose)
        self.robot.place(*pose)
        return self.observe() if observe else None

    def move(self, action: int) -> MoveResult:
        """One of the five actions: 0 hard left, 1 left, 2 forward, 3 right, 4 hard right."""
        if isinstance(action, bool) or not isinstance(action, (int, np.integer)) or not 0 <= action <= 4:
            raise ValueError(f"action must be an integer in 0..4 ({', '.join(ACTION_NAMES)}), got {action!r}")
        out = self.robot.move(int(action))
        if self.sim == "physics":  # the kinematic robot sets its pose and sensors itself
            mujoco.mj_forward(self.model, self.data)
            self._check_stable()
            out.on_platform = out.on_platform or self.on_platform
        return MoveResult(self.pose, out.on_platform, out.avoided, out.sim_time, out.timed_out)

    def observe(self) -> Observation:
        """Render the three cameras and read the range finder and platform sensor."""
        if self._rig is None:
            cam = self.config.cameras
            self._rig = CameraRig(self.model, cam.width, cam.height_px)
        self.robot.sync()
        return Observation(self._rig.render(self.data), self.robot.ranges, self.on_platform)

    def close(self) -> None:
        """Release the renderer (safe to call twice)."""
        if self._rig is not None:
            self._rig.close()
            self._rig = None

    def __enter__(self) -> "WaterMaze":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ helpers
    def _check_stable(self) -> None:
        """MuJoCo counts instabilities in ``data.warning``; a move that caused one is an error."""
        counts = self.data.warning.number
        if counts.any():
            bad = [mujoco.mjtWarning(i).name for i in range(len(counts)) if counts[i]]
            raise SimulationError(f"the simulation became unstable ({', '.join(bad)}) at pose {self.pose}; "
                                  f"try a smaller motion.timestep (now {self.config.motion.timestep} s)")

    def _settle(self) -> None:
        cfg = self.config
        self.robot.place(cfg.room.width / 2, cfg.room.depth / 2, 0.0)
        self.robot.rest_height = self.robot.settle(1.0)

    def _checked_pose(self, pose) -> tuple[float, float, float]:
        try:
            x, y, h = (float(v) for v in pose)
        except (TypeError, ValueError):
            raise ValueError(f"pose must be (x m, y m, heading rad), got {pose!r}") from None
        room = self.config.room
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(h)):
            raise ValueError(f"pose must be finite, got {pose!r}")
        r = float(self.model.geom("chassis").size[0])  # the robot must fit between the walls
        if not (r <= x <= room.width - r and r <= y <= room.depth - r):
            raise ValueError(
                f"pose {tuple(pose)!r} is outside the room: allowed {r:g} <= x <= {room.width - r:g}, "
                f"{r:g} <= y <= {room.depth - r:g} (m; the robot's radius is {r:g} m)"
            )
        return (x, y, wrap(h))

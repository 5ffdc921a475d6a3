"""The physics locomotion backend: motion primitives through the wheel actuators under MuJoCo.

A move is the paper's primitive: turn in place by the action's angle, then
drive 0.5 m, both closed-loop on the simulated state (the free joint's pose).
While driving, the robot watches its range finder: when a wall is within
``avoid_distance`` it brakes, estimates the wall's direction from the range
readings alone (:func:`~watermaze_mj.robot.walls.estimate_walls`), and turns
in place until its forward axis points ``avoid_beyond`` degrees beyond
parallel with the wall, away from it. The platform is checked at every
control step: the move ends the moment the robot's centre is on it.

Event-driven control (the default; ``WheelRobot.event_driven = False``, or
``PhysicsLocomotion.event_driven = False``, gives the per-step controller, one
loop per control period of ``motion.control_every`` physics steps, kept as the
reference the tests compare with). Each loop computes the per-step law from
the state, then holds it for a block of ``n`` control periods, one
``mujoco.mj_step(model, data, nstep=n * control_every)`` call (the same physics
as ``n`` single calls; the sensors, the range finder included, are computed in
every step as before and read at the block's end). ``n`` is the largest count
such that:

- the block lasts at most ``MAX_BLOCK`` (0.1 s) and ends within
  ``max_move_time``;
- it is at most ``BLOCK_SHARE`` (half) of the time the primitive still needs at
  its speed bound: the angle left / the turn rate (turns), the room left (the
  goal, or the planned stop before a wall) / the speed (drives), the speed /
  twice the planned deceleration (braking). Near the end of a turn, a drive or
  a brake, ``n`` falls to 1: the loop steps one period at a time there;
- while driving and braking, no event can occur within it: at the speed bound
  (the larger of the speed and the command, plus ``SPEED_MARGIN``) the robot
  cannot reach the platform's circle (its centre's distance minus the radius),
  and the nearest forward range reading cannot fall within ``WALL_MARGIN`` of
  ``avoid_distance`` (a reading falls by at most the distance driven / cos(half
  the widest gap between rays + 3 degrees)). So the platform and the walls are
  detected by the loop stepping one period at a time, as by the per-step one.

Lazy sensors (the default with the event-driven controller;
``WheelRobot.lazy_sensors = False`` computes them in every physics step, as
MuJoCo does by default). The range finder's 19 rays cost about half of a
physics step, and the event-driven loops read only the forward half of them,
only at a drive loop's start. So during a move the model's sensors are
disabled (``mjDSBL_SENSOR``; they are outputs only, the physics is the same)
and the drive loop casts the forward rays itself (from the lasers' point along
each site's z axis, as MuJoCo's sensor stage does, in one ``mj_multiRay``
call) from the kinematics the last physics step left in ``data``: those of the
state before its integration, which is what that step's own sensor stage
computed. The readings, and so every move, are the same bit for bit
(``tests/test_motion.py``); the flag is restored when the move ends, so
``mj_forward`` (which :class:`PhysicsLocomotion` calls after each move) and the
cameras see the model as it was.

The event-driven loops are compiled (``event_loops.py``: numba kernels that
call MuJoCo's ``mj_step`` and its ray casts through its C API, one call a turn
and one a drive), the per-step controller stays Python. ``WheelRobot.blocks``, a
list, records each block's steps, end position and held commands under
either (what the tests watch between blocks).

The command held is the law at the block's middle, the state there predicted
from the present speeds (the mean of what the per-step loop would command over
the block); where the law is saturated (top speed, top turn rate) the block is
the per-step loop exactly. ``tests/test_motion.py``, ``tests/test_avoidance.py``
and ``tests/test_platform.py`` compare the two controllers (turns, drives,
avoidance stops, platform detection, the random policy's level).

:class:`WheelRobot` drives one ``MjData``; :class:`PhysicsLocomotion` is the
backend of :class:`~watermaze_mj.maze.BatchedMaze`: ``n`` robots, each with
its own ``MjData`` of one shared model, moved one after the other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ..config import Config
from ..world import quat_of_yaw, yaw_of_quat
from . import event_loops
from .common import Moves, SimulationError
from .walls import avoidance_heading, estimate_walls, wrap

TURN_TOLERANCE = math.radians(0.05)  # rad: a turn ends this close to its target ...
STILL_RATE = 0.02  # rad/s: ... turning slower than this
DRIVE_TOLERANCE = 0.001  # m: a drive ends this close to its goal

# event-driven control (the module docstring)
MAX_BLOCK = 0.1  # s: the longest block of held command
BLOCK_SHARE = 0.5  # a block lasts at most this share of the time the primitive still needs
SPEED_MARGIN = 0.05  # m/s (and rad/s) added to the speed bound of a block
WALL_MARGIN = 0.06  # m: the last stretch before the avoidance distance is driven one period at a time
SENSORS_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)  # lazy sensors (the module docstring)


@dataclass
class MoveOutcome:
    """What one primitive did (filled in by :class:`WheelRobot`)."""

    on_platform: bool = False
    avoided: bool = False
    timed_out: bool = False
    sim_time: float = 0.0  # s
    steps: int = 0


class WheelRobot:
    """Drives the robot of ``model``/``data`` with the wheel velocity servos (one robot, one ``MjData``).

    The control loops run once per ``motion.control_every`` physics steps and
    read the state through numpy views of ``data`` (no copies in the loop).
    """

    def __init__(self, cfg: Config, model: mujoco.MjModel, data: mujoco.MjData, event_driven: bool = True,
                 lazy_sensors: bool = True):
        self.cfg, self.model, self.data = cfg, model, data
        self.event_driven = event_driven  # False: the per-step controller (one control period per loop)
        self.lazy_sensors = lazy_sensors  # False: the sensors in every physics step (the module docstring)
        mc = cfg.motion
        self.turns = np.radians(mc.turns)
        self.step_length = mc.step
        self.wheel_radius = float(model.geom("left_wheel").size[0])
        self.half_track = abs(float(model.body("left_wheel").pos[1]))
        qadr = int(model.jnt_qposadr[model.joint("root").id])
        vadr = int(model.jnt_dofadr[model.joint("root").id])
        self._qadr = qadr
        self._q = data.qpos[qadr : qadr + 7]  # views into the simulation state
        self._v = data.qvel[vadr : vadr + 6]
        self._ctrl_l = int(model.actuator("left_wheel").id)
        self._ctrl_r = int(model.actuator("right_wheel").id)
        n = cfg.rangefinder.rays
        adr = int(model.sensor("laser_00").adr[0])
        self._ranges = data.sensordata[adr : adr + n]
        self.ray_angles = np.array(cfg.rangefinder.angles())
        fwd = np.flatnonzero(np.abs(self.ray_angles) <= math.pi / 2 + 1e-9)
        self._fwd = slice(int(fwd[0]), int(fwd[-1]) + 1)  # the forward half of the fan, contiguous
        self.platform_xy = (cfg.platform.x, cfg.platform.y)
        self.platform_r2 = cfg.platform.reach**2
        self._max_steps = int(math.ceil(mc.max_move_time / mc.timestep))
        self.rest_height = 0.0
        # event-driven control: the forward half of the fan as a view, the control period, the longest block
        self._ranges_fwd = self._ranges[self._fwd]
        self._period = mc.control_every * float(model.opt.timestep)
        self._max_block = max(1, int(MAX_BLOCK / self._period + 1e-9))
        # the nearest forward reading of a wall shrinks by at most travel / cos(half the widest gap between
        # rays, plus 3 degrees for the heading's wobble) (the module docstring)
        fan = self.ray_angles[self._fwd]
        gap = float(np.max(np.diff(fan))) / 2 if len(fan) > 1 else math.pi / 2
        self._wall_shrink = 1.0 / math.cos(min(gap + math.radians(3.0), math.radians(80.0)))
        # the compiled loops (event_loops.py): MuJoCo's functions and structs, the flags, the settings
        self._ptrs = event_loops.pointers(model, data)
        sites = [int(model.sensor(f"laser_{i:02d}").objid[0]) for i in range(n)][self._fwd]
        one_point = len({(int(model.site_bodyid[s]), *model.site_pos[s].tolist()) for s in sites}) == 1
        self._rays = np.array([[s, int(model.site_bodyid[s]), int(one_point)] for s in sites],
                              np.int64).reshape(-1, 3)  # (site, body, all at one point): event_loops.drive
        self._P, self._I = event_loops.settings(
            dict(max_rate=mc.turn_rate, alpha2=2 * mc.drive_accel / self.half_track, period=self._period,
                 share=BLOCK_SHARE, r=self.wheel_radius, b=self.half_track, turn_tolerance=TURN_TOLERANCE,
                 still_rate=STILL_RATE, speed_margin=SPEED_MARGIN, px=cfg.platform.x, py=cfg.platform.y,
                 r2=self.platform_r2, radius=math.sqrt(self.platform_r2), avoid=mc.avoid_distance,
                 stop_at=mc.avoid_distance - 0.02, speed=mc.drive_speed, accel2=2 * mc.drive_accel,
                 shrink=self._wall_shrink, wall_margin=WALL_MARGIN, drive_tolerance=DRIVE_TOLERANCE,
                 decel=2 * mc.drive_accel),
            dict(left=self._ctrl_l, right=self._ctrl_r, max_block=self._max_block, max_steps=self._max_steps,
                 every=mc.control_every))
        self.blocks: list[tuple[int, float, float, float, float]] | None = None
        """None, or a list to which each block is appended as (the move's steps at its end, x and y there, the
        left and right wheel commands held in it): what the tests watch between blocks."""
        self._no_trace = np.zeros((0, 5))

    # ------------------------------------------------------------------ read-outs
    @property
    def pose(self) -> tuple[float, float, float]:
        """(x m, y m, heading rad) of the chassis from the simulation state."""
        q = self._q
        return float(q[0]), float(q[1]), yaw_of_quat(q[3:7])

    def _heading(self) -> float:
        w, x, y, z = self._q[3:7].tolist()
        return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))

    @property
    def ranges(self) -> np.ndarray:
        """The range finder's readings (n,), metres from the robot's centre; -1 for no hit."""
        return self._ranges.copy()

    def on_platform(self) -> bool:
        """The infrared sensor: the robot's centre is within the platform's radius."""
        dx = self._q[0] - self.platform_xy[0]
        dy = self._q[1] - self.platform_xy[1]
        return dx * dx + dy * dy <= self.platform_r2

    def _wall_ahead(self) -> float:
        """The nearest reading of the forward half of the fan (m); inf when nothing is hit."""
        r = self._ranges[self._fwd]
        nearest = float(r.min())
        if nearest < 0:  # some ray hit nothing
            hits = r[r >= 0]
            nearest = float(hits.min()) if len(hits) else math.inf
        return nearest

    # ------------------------------------------------------------------ placing
    def place(self, x: float, y: float, heading: float) -> None:
        """Put the robot at rest at a pose (wheels on the floor) and recompute sensors."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self._q[0:3] = (x, y, self.rest_height)
        self._q[3:7] = quat_of_yaw(heading)
        mujoco.mj_forward(m, d)

    def settle(self, seconds: float = 1.0) -> float:
        """Let the robot rest on the floor; returns the chassis height it settles at (m)."""
        self.set_wheels(0.0, 0.0)
        for _ in range(int(seconds / self.model.opt.timestep)):
            mujoco.mj_step(self.model, self.data)
        return float(self._q[2])

    # ------------------------------------------------------------------ actuation
    def set_wheels(self, left: float, right: float) -> None:
        """Wheel angular velocity targets, rad/s."""
        ctrl = self.data.ctrl
        ctrl[self._ctrl_l] = left
        ctrl[self._ctrl_r] = right

    def _command(self, v: float, omega: float) -> None:
        """Chassis forward speed v (m/s) and turn rate omega (rad/s, CCW)."""
        r, b = self.wheel_radius, self.half_track
        self.set_wheels((v - omega * b) / r, (v + omega * b) / r)

    def _step(self, out: MoveOutcome, periods: int = 1) -> None:
        """``periods`` control periods (at least one) with the command held: one ``mj_step`` call (the same
        physics as ``periods`` calls of one period)."""
        k = self.cfg.motion.control_every * max(periods, 1)
        mujoco.mj_step(self.model, self.data, nstep=k)
        out.steps += k
        if self.blocks is not None:
            ctrl = self.data.ctrl
            self.blocks.append((out.steps, float(self._q[0]), float(self._q[1]), float(ctrl[self._ctrl_l]),
                                float(ctrl[self._ctrl_r])))

    def _speed(self) -> float:
        v = self._v
        return math.hypot(v[0], v[1])

    # ------------------------------------------------------------------ primitives
    def move(self, action: int) -> MoveOutcome:
        """Turn by the action's angle, then drive ``step`` metres (see the module docstring)."""
        opt = self.model.opt
        flags = opt.disableflags
        if not (self.event_driven and self.lazy_sensors) or flags & SENSORS_OFF:
            return self._move(action)
        opt.disableflags = flags | SENSORS_OFF
        try:
            return self._move(action)
        finally:
            opt.disableflags = flags

    def _move(self, action: int) -> MoveOutcome:
        out = MoveOutcome()
        self.turn_to(wrap(self._heading() + float(self.turns[action])), out)
        if not out.timed_out:
            self.drive(self.step_length, out)
        out.sim_time = out.steps * self.model.opt.timestep
        return out

    def turn_to(self, target: float, out: MoveOutcome) -> None:
        """Turn in place to heading ``target`` (rad), closed-loop on the simulated heading."""
        if self.event_driven:
            self._turn_to_events(target, out)
            return
        mc = self.cfg.motion
        alpha = mc.drive_accel / self.half_track  # rad/s^2 at the wheels' planned acceleration
        while True:
            err = wrap(target - self._heading())
            if abs(err) < TURN_TOLERANCE and abs(self._v[5]) < STILL_RATE:
                break
            if out.steps >= self._max_steps:
                out.timed_out = True
                break
            # a braking profile: the rate that can still stop within the remaining angle
            rate = min(mc.turn_rate, math.sqrt(2 * alpha * abs(err)), 25.0 * abs(err))
            self._command(0.0, math.copysign(rate, err))
            self._step(out)
        self._command(0.0, 0.0)

    def drive(self, distance: float, out: MoveOutcome) -> None:
        """Drive ``distance`` m straight ahead, stopping for walls and the platform."""
        if self.event_driven:
            self._drive_events(distance, out)  # the drive and the brake
        else:
            self._drive_per_step(distance, out)
            self._brake(out)
        if out.avoided and not out.on_platform:
            self._avoid(out)

    def _drive_per_step(self, distance: float, out: MoveOutcome) -> None:
        """The drive's loop, one control period at a time."""
        mc = self.cfg.motion
        q = self._q
        x0, y0, h0 = float(q[0]), float(q[1]), self._heading()
        ux, uy = math.cos(h0), math.sin(h0)
        stop_at = mc.avoid_distance - 0.02  # the speed plan stops just inside the avoidance distance
        while True:
            dx, dy = q[0] - x0, q[1] - y0
            remaining = distance - (dx * ux + dy * uy)
            if self.on_platform():
                out.on_platform = True
                break
            wall = self._wall_ahead()
            if wall < mc.avoid_distance:
                out.avoided = True
                break
            if remaining < DRIVE_TOLERANCE:
                break
            if out.steps >= self._max_steps:
                out.timed_out = True
                break
            # trapezoidal speed: stop at the goal, and (planned) just inside the avoidance distance
            room = max(min(remaining, wall - stop_at), 0.0)
            v = min(mc.drive_speed, math.sqrt(2 * mc.drive_accel * room), 20.0 * remaining + 0.02)
            across = -dx * uy + dy * ux
            omega = 8.0 * wrap(h0 - self._heading()) - 20.0 * across
            self._command(v, omega)
            self._step(out)

    # ------------------------------------------------------------------ event-driven loops (compiled)
    def _trace(self) -> np.ndarray:
        """The kernels' trace buffer: rows for every block a primitive can take, or none when not watched."""
        if self.blocks is None:
            return self._no_trace
        return np.zeros((self._max_steps // self.cfg.motion.control_every + 2, 5))

    def _turn_to_events(self, target: float, out: MoveOutcome) -> None:
        """:meth:`turn_to` in blocks: the per-step loop's law, held while the target is out of reach
        (event_loops.turn)."""
        trace = self._trace()
        steps, timed_out, rows = event_loops.turn(self._ptrs, self._q, self._v, self.data.ctrl, self._P,
                                                  self._I, float(target), out.steps, trace)
        self._traced(out, trace, rows)
        out.steps = int(steps)
        out.timed_out |= bool(timed_out)

    def _drive_events(self, distance: float, out: MoveOutcome) -> None:
        """:meth:`drive` in blocks, and the brake: the per-step loops' laws, held while no
        event can occur (the module docstring; event_loops.drive)."""
        trace = self._trace()
        steps, on, avoided, timed_out, rows = event_loops.drive(
            self._ptrs, bool(self.model.opt.disableflags & SENSORS_OFF), self._q, self._v, self.data.ctrl,
            self._ranges_fwd, self._rays, self.data.site_xpos, self.data.site_xmat, self._P, self._I,
            float(distance), out.steps, trace)
        self._traced(out, trace, rows)
        out.steps = int(steps)
        out.on_platform |= bool(on)
        out.avoided |= bool(avoided)
        out.timed_out |= bool(timed_out)

    def _traced(self, out: MoveOutcome, trace: np.ndarray, rows: int) -> None:
        if self.blocks is not None:
            self.blocks.extend((int(row[0]), *row[1:]) for row in trace[:rows].tolist())

    def _brake(self, out: MoveOutcome) -> None:
        """Stop the wheels and wait until the chassis is still."""
        self._command(0.0, 0.0)
        while self._speed() > 0.005 and out.steps < self._max_steps:
            self._step(out)
            if self.on_platform():
                out.on_platform = True

    def _avoid(self, out: MoveOutcome) -> None:
        """Turn away from the wall the range finder sees, from the readings alone."""
        opt = self.model.opt
        flags = opt.disableflags
        opt.disableflags = flags & ~SENSORS_OFF  # the readings, under lazy sensors too
        mujoco.mj_forward(self.model, self.data)  # fresh readings at the stopped pose
        opt.disableflags = flags
        turn = self._avoidance_turn()
        if turn is not None:
            self.turn_to(wrap(self._heading() + turn), out)

    def _avoidance_turn(self) -> float | None:
        walls = estimate_walls(self.ranges, self.ray_angles)
        return avoidance_heading(walls, math.radians(self.cfg.motion.avoid_beyond))


def rest_height(cfg: Config, model: mujoco.MjModel) -> float:
    """The chassis height (m) at which the robot rests on the floor: placed at the room's centre
    and left to settle for one simulated second."""
    robot = WheelRobot(cfg, model, mujoco.MjData(model))
    robot.place(cfg.room.width / 2, cfg.room.depth / 2, 0.0)
    return robot.settle(1.0)


class PhysicsLocomotion:
    """``n`` robots under MuJoCo physics, each with its own ``MjData`` (``datas[i]``), which always
    holds robot ``i``'s true state. Poses are read from the free joint."""

    batched = False
    """Each robot is stepped on its own (its own MjData): processes, not lock step, spread the work."""

    def __init__(self, cfg: Config, model: mujoco.MjModel, n: int, event_driven: bool = True):
        self.cfg, self.model = cfg, model
        height = rest_height(cfg, model)
        self.datas = [mujoco.MjData(model) for _ in range(n)]
        self.controllers = [WheelRobot(cfg, model, d, event_driven) for d in self.datas]
        for robot in self.controllers:
            robot.rest_height = height
            robot.place(cfg.room.width / 2, cfg.room.depth / 2, 0.0)

    def place(self, robots: np.ndarray, poses: np.ndarray) -> None:
        """Put robots ``robots`` (m,) at rest at ``poses`` (m, 3)."""
        for i, (x, y, h) in zip(robots.tolist(), poses.tolist()):
            self.controllers[i].place(x, y, h)

    def poses(self, robots: np.ndarray) -> np.ndarray:
        """(m, 3) poses (x m, y m, heading rad) of ``robots``."""
        return np.array([self.controllers[i].pose for i in robots.tolist()], np.float64).reshape(-1, 3)

    def move(self, robots: np.ndarray, actions: np.ndarray) -> Moves:
        """One move of each robot of ``robots`` (m,), one after the other."""
        m = len(robots)
        on, avoided, timed_out, sim_time = (np.zeros(m, bool), np.zeros(m, bool), np.zeros(m, bool),
                                            np.zeros(m))
        for j, (i, a) in enumerate(zip(robots.tolist(), actions.tolist())):
            robot, data = self.controllers[i], self.datas[i]
            out = robot.move(a)
            mujoco.mj_forward(self.model, data)
            self._check_stable(i)
            on[j] = out.on_platform or self._platform_sensor(data)
            avoided[j], timed_out[j], sim_time[j] = out.avoided, out.timed_out, out.sim_time
        return Moves(self.poses(robots), on, avoided, sim_time, timed_out)

    @property
    def event_driven(self) -> bool:
        """True (the default): the controllers hold their command over blocks of control periods in which
        no event can occur; False: the per-step controllers, one control period per loop (the reference the
        tests compare with)."""
        return all(c.event_driven for c in self.controllers)

    @event_driven.setter
    def event_driven(self, on: bool) -> None:
        for c in self.controllers:
            c.event_driven = bool(on)

    def data(self, robot: int) -> mujoco.MjData:
        """Robot ``robot``'s ``MjData`` (always up to date under physics)."""
        return self.datas[robot]

    def ranges(self, robot: int) -> np.ndarray:
        """The range finder's readings (n_rays,) of one robot, metres; -1 for no hit."""
        return self.controllers[robot].ranges

    def _platform_sensor(self, data: mujoco.MjData) -> bool:
        xy = data.sensor("platform_pos").data[:2]
        return bool(math.hypot(xy[0], xy[1]) <= self.cfg.platform.reach)

    def _check_stable(self, robot: int) -> None:
        """MuJoCo counts instabilities in ``data.warning``; a move that caused one is an error."""
        counts = self.datas[robot].warning.number
        if counts.any():
            bad = [mujoco.mjtWarning(i).name for i in range(len(counts)) if counts[i]]
            raise SimulationError(f"the simulation became unstable ({', '.join(bad)}) at pose "
                                  f"{self.controllers[robot].pose}; try a smaller motion.timestep "
                                  f"(now {self.cfg.motion.timestep} s)")

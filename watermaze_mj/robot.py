"""Motion primitives through the wheel actuators under MuJoCo physics.

A move is the paper's primitive: turn in place by the action's angle, then
drive 0.5 m, both closed-loop on the simulated state (the free joint's pose).
While driving, the robot watches its range finder: when a wall is within
``avoid_distance`` it brakes, estimates the wall's direction from the range
readings alone (:func:`estimate_walls`), and turns in place until its forward
axis points ``avoid_beyond`` degrees beyond parallel with the wall, away from
it. The platform is checked at every control step: the move ends the moment
the robot's centre is on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from .config import Config
from .world import quat_of_yaw, yaw_of_quat

TURN_TOLERANCE = math.radians(0.05)  # rad: a turn ends this close to its target ...
STILL_RATE = 0.02  # rad/s: ... turning slower than this
DRIVE_TOLERANCE = 0.001  # m: a drive ends this close to its goal
WALL_SEGMENT_RESIDUAL = 0.02  # m: points within this of a fitted line belong to its wall
NEAR_WALL = 1.0  # m: walls this close are considered when choosing the avoidance turn


def wrap(angle: float) -> float:
    """``angle`` wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class Wall:
    """A wall seen by the range finder, in the robot frame."""

    distance: float  # perpendicular distance from the robot's centre, m
    normal: float  # direction from the wall towards the robot, radians in the robot frame


def estimate_walls(ranges: np.ndarray, angles: np.ndarray, max_range: float = 3.0) -> list[Wall]:
    """Straight walls in one scan, nearest first.

    ``ranges`` (n,) metres along rays at ``angles`` (n,) radians (robot frame);
    readings < 0 (no hit) or beyond ``max_range`` are ignored. The scan is split
    into runs of consecutive points lying on one line: a point further than
    ``WALL_SEGMENT_RESIDUAL`` from the line through its run's first and last
    points starts a new run (with the run's last point, the corner). Each run of
    at least 3 points is a wall, fitted by total least squares.
    """
    ok = ((ranges > 0) & (ranges < max_range)).tolist()
    pts, runs = _runs((ranges * np.cos(angles)).tolist(), (ranges * np.sin(angles)).tolist(), ok)
    walls = [_wall_of(pts[r]) for r in runs]
    return sorted(walls, key=lambda w: w.distance)


def estimate_walls_many(scans: np.ndarray, angles: np.ndarray, max_range: float = 3.0) -> list[list[Wall]]:
    """:func:`estimate_walls` of each scan (m, n), the same walls bit for bit: the line fits of all
    runs of one length go through one batched SVD (numpy's gufunc fits each matrix as a single
    call does; ``tests/test_avoidance.py`` compares the two)."""
    scans = np.asarray(scans, float)
    oks = ((scans > 0) & (scans < max_range)).tolist()
    xs, ys = (scans * np.cos(angles)).tolist(), (scans * np.sin(angles)).tolist()  # elementwise: the same bits
    found = [_runs(x, y, ok) for x, y, ok in zip(xs, ys, oks)]
    groups: dict[int, list[tuple[int, int, np.ndarray]]] = {}
    for i, (pts, runs) in enumerate(found):
        for j, r in enumerate(runs):
            groups.setdefault(len(r), []).append((i, j, pts[r]))
    walls: list[list] = [[None] * len(runs) for _, runs in found]
    for items in groups.values():
        stack = np.stack([p for _, _, p in items])  # (g, k, 2)
        centre = stack.mean(axis=1)
        _, _, vt = np.linalg.svd(stack - centre[:, None, :], full_matrices=False)
        for (i, j, _), c, v in zip(items, centre, vt):
            walls[i][j] = _wall_from(c, v[1])
    return [sorted(w, key=lambda w: w.distance) for w in walls]


def _runs(xs: list, ys: list, ok: list) -> tuple[np.ndarray, list[list[int]]]:
    """A scan's points (n, 2) and its runs of at least 3 collinear points (estimate_walls)."""
    runs, run = [], []
    for i in range(len(xs)):
        if not ok[i]:
            runs.append(run)
            run = []
        elif len(run) >= 2 and _off_line(xs, ys, run[0], run[-1], i) > WALL_SEGMENT_RESIDUAL:
            runs.append(run)
            run = [run[-1], i]
        else:
            run.append(i)
    runs.append(run)
    return np.column_stack([xs, ys]), [r for r in runs if len(r) >= 3]


def _off_line(xs: list, ys: list, a: int, b: int, i: int) -> float:
    """Distance (m) of point i from the line through points a and b."""
    dx, dy = xs[b] - xs[a], ys[b] - ys[a]
    return abs(dx * (ys[i] - ys[a]) - dy * (xs[i] - xs[a])) / math.hypot(dx, dy)


def _wall_of(pts: np.ndarray) -> Wall:
    centre = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)
    return _wall_from(centre, vt[1])


def _wall_from(centre: np.ndarray, n: np.ndarray) -> Wall:
    """The wall through ``centre`` with unit normal ``n`` (the second right singular vector)."""
    dist = float(centre @ n)
    if dist < 0:  # orient the normal from the robot to the wall
        n, dist = -n, -dist
    return Wall(distance=dist, normal=math.atan2(-n[1], -n[0]))


def avoidance_heading(walls: list[Wall], beyond: float) -> float | None:
    """The turn (radians, robot frame) that points ``beyond`` past parallel with the nearest wall.

    Of the two headings at ``beyond`` from the nearest wall's line, turned away
    from it, choose the smaller turn unless it leads towards another near wall.
    ``None`` when no wall is seen.
    """
    if not walls:
        return None
    primary = walls[0]
    # directions along the wall, tilted away from it by `beyond`
    candidates = [wrap(primary.normal + s * (math.pi / 2 - beyond)) for s in (1.0, -1.0)]
    others = [w for w in walls[1:] if w.distance < NEAR_WALL]

    def into_others(heading: float) -> float:
        # how strongly the heading points at the other walls (positive = towards one)
        return max([-math.cos(heading - w.normal) for w in others] + [0.0])

    return min(candidates, key=lambda h: (into_others(h) > 0.05, abs(h)))


@dataclass
class MoveOutcome:
    """What one primitive did (filled in by :class:`Robot`)."""

    on_platform: bool = False
    avoided: bool = False
    timed_out: bool = False
    sim_time: float = 0.0  # s
    steps: int = 0


class Robot:
    """Drives the robot of ``model``/``data`` with the wheel velocity servos.

    The control loops run once per ``motion.control_every`` physics steps and
    read the state through numpy views of ``data`` (no copies in the loop).
    """

    def __init__(self, cfg: Config, model: mujoco.MjModel, data: mujoco.MjData):
        self.cfg, self.model, self.data = cfg, model, data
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
        self.platform_r2 = cfg.platform.radius**2
        self._max_steps = int(math.ceil(mc.max_move_time / mc.timestep))
        self.rest_height = 0.0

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

    def sync(self) -> None:
        """Bring ``data`` up to date with the robot's pose (physics: always is)."""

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

    def _step(self, out: MoveOutcome) -> None:
        k = self.cfg.motion.control_every
        mujoco.mj_step(self.model, self.data, nstep=k)
        out.steps += k

    def _speed(self) -> float:
        v = self._v
        return math.hypot(v[0], v[1])

    # ------------------------------------------------------------------ primitives
    def move(self, action: int) -> MoveOutcome:
        """Turn by the action's angle, then drive ``step`` metres (see the module docstring)."""
        out = MoveOutcome()
        self.turn_to(wrap(self._heading() + float(self.turns[action])), out)
        if not out.timed_out:
            self.drive(self.step_length, out)
        out.sim_time = out.steps * self.model.opt.timestep
        return out

    def turn_to(self, target: float, out: MoveOutcome) -> None:
        """Turn in place to heading ``target`` (rad), closed-loop on the simulated heading."""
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
        self._brake(out)
        if out.avoided and not out.on_platform:
            self._avoid(out)

    def _brake(self, out: MoveOutcome) -> None:
        """Stop the wheels and wait until the chassis is still."""
        self._command(0.0, 0.0)
        while self._speed() > 0.005 and out.steps < self._max_steps:
            self._step(out)
            if self.on_platform():
                out.on_platform = True

    def _avoid(self, out: MoveOutcome) -> None:
        """Turn away from the wall the range finder sees, from the readings alone."""
        mujoco.mj_forward(self.model, self.data)  # fresh readings at the stopped pose
        turn = self._avoidance_turn()
        if turn is not None:
            self.turn_to(wrap(self._heading() + turn), out)

    def _avoidance_turn(self) -> float | None:
        walls = estimate_walls(self.ranges, self.ray_angles)
        return avoidance_heading(walls, math.radians(self.cfg.motion.avoid_beyond))

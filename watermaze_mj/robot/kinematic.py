"""The kinematic fast path, vectorised over many robots: moves without physics.

:class:`KinematicMoves` applies the paper's primitive to ``n`` poses at once:
the turn is exact; the drive samples the range finder every
``KINEMATIC_STEP`` metres along the straight path, computed analytically (rays
against the room's walls and the front faces of the panels, exactly what
MuJoCo's ``rangefinder`` sensors hit: ``tests/test_fastsim.py`` checks the
two agree), finds where the nearest forward reading crosses the avoidance
distance by linear interpolation, and where the path enters the platform
exactly (a line meets a circle). Whichever comes first ends the drive; an
avoidance stop then turns by :func:`watermaze_mj.robot.walls.avoidance_heading`
on the readings at the stop, as the physics robot does (for all stopped robots in
one call: :func:`~watermaze_mj.robot.walls.avoidance_turns`).

It is the ``sim="kinematic"`` backend of :class:`~watermaze_mj.maze.BatchedMaze`
(:class:`KinematicLocomotion`): one vectorised call moves every robot, so
one robot and a thousand in lock step give the same numbers.
``tests/test_kinematic.py`` states how closely the kinematic path agrees with
MuJoCo physics. The drive (the samples, the fast range finder, the crossing and
the platform) and both range finders are numba kernels over robots
(``@njit(cache=True)``; docs/ARCHITECTURE.md, "The fast path's kernels"):
scalar code that does numpy's arithmetic operation for operation, so a robot's
move does not depend on its batch and equals the numpy implementation it
replaced (``tests/kinematic_reference.py``) bit for bit
(``tests/test_fastsim.py``); one robot costs a call
(``benchmarks/bench_fastpath.py``). The MuJoCo state (for the cameras and the
range finder sensors) is written only when a reader asks for it
(:meth:`KinematicLocomotion.data`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

import mujoco

from ..config import Config
from ..errors import InputError
from ..world import panel_layout
from .common import Moves
from .physics import WheelRobot, rest_height
from .walls import avoidance_turns

KINEMATIC_STEP = 0.05  # m: the range finder is read this often along a drive


class KinematicMoves:
    """Vectorised kinematic moves and an analytic range finder for the room of ``cfg``."""

    def __init__(self, cfg: Config):
        self.cfg = cfg
        mc = cfg.motion
        self.turns = np.radians(np.array(mc.turns))
        self.step = mc.step
        self.limit = mc.avoid_distance
        self.beyond = math.radians(mc.avoid_beyond)
        self.ray_angles = np.array(cfg.rangefinder.angles())
        self.forward = np.abs(self.ray_angles) <= math.pi / 2 + 1e-9
        self.platform = (cfg.platform.x, cfg.platform.y, cfg.platform.reach)
        W, D = cfg.room.width, cfg.room.depth
        # planes: (axis 0 = x / 1 = y, position, spans along the other axis or None for the whole wall)
        t = cfg.panels.thickness
        z = cfg.rangefinder.height
        planes = [(0, 0.0, None), (0, W, None), (1, 0.0, None), (1, D, None)]
        at = {"west": (0, 0.0, t), "east": (0, W, -t), "south": (1, 0.0, t), "north": (1, D, -t)}
        for p in panel_layout(cfg):
            if not p.bottom <= z <= p.top:
                continue  # the rays pass above or below this panel
            axis, wall, depth = at[p.wall]
            along = p.centre[1 - axis]
            lo, hi = along - p.width / 2, along + p.width / 2
            planes.append((axis, wall + depth, (lo, hi)))  # the front face
            span = (min(wall, wall + depth), max(wall, wall + depth))
            planes += [(1 - axis, lo, span), (1 - axis, hi, span)]  # the two 2 mm end faces
        self._axis = np.array([a for a, _, _ in planes])
        self._pos = np.array([q for _, q, _ in planes])
        self._lo = np.array([-np.inf if s is None else s[0] for _, _, s in planes])
        self._hi = np.array([np.inf if s is None else s[1] for _, _, s in planes])
        # the cheap version used along drives: four walls, then the panel front face of the hit wall
        self._front_of_wall = []
        for wall_axis, wall_pos, depth in ((0, 0.0, t), (0, W, -t), (1, 0.0, t), (1, D, -t)):
            spans = [sp for a, q, sp in planes if sp is not None and a == wall_axis and abs(q - (wall_pos + depth)) < 1e-12]
            self._front_of_wall.append((np.array([a for a, _ in spans]), np.array([b for _, b in spans]), depth))
        n = max(1, int(math.ceil(self.step / KINEMATIC_STEP)))
        self._samples = np.linspace(0.0, self.step, n + 1)
        # the kernel's constants: the room and each wall's front-face offset, the front faces' spans
        # wall by wall, and the drive's step, limit, wall margin and platform
        self._room = np.array([W, D] + [depth for _, _, depth in self._front_of_wall])
        self._spans = np.array([[a, b] for los, his, _ in self._front_of_wall for a, b in zip(los, his)]).reshape(-1, 2)
        self._span_start = np.cumsum([0] + [len(los) for los, _, _ in self._front_of_wall]).astype(np.int64)
        margin = self.limit + cfg.panels.thickness + 1e-6
        self._drive = np.array([self.step, self.limit, margin, *self.platform])
        self._forward_angles = self.ray_angles[self.forward]

    # ------------------------------------------------------------------ range finder
    def ranges_fast(self, x: np.ndarray, y: np.ndarray, h: np.ndarray) -> np.ndarray:
        """:meth:`ranges` without the panels' 2 mm end faces (they only matter at grazing rays):
        the wall each ray meets, moved forward to a panel's front face where the hit is on one."""
        x, y, ang, shape = self._rays(x, y, h)
        out = np.empty(ang.shape)
        _ranges_fast_kernel(x, y, np.cos(ang), np.sin(ang), self._room, self._spans, self._span_start, out)
        return out.reshape(shape)

    def ranges(self, x: np.ndarray, y: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Range readings (..., n_rays), metres, for robots at (x, y) heading h (arrays of one shape):
        rays against the walls and every face of the panels that the rays' height meets."""
        x, y, ang, shape = self._rays(x, y, h)
        out = np.empty(ang.shape)
        _ranges_kernel(x, y, np.cos(ang), np.sin(ang), self._axis, self._pos, self._lo, self._hi, out)
        return out.reshape(shape)

    def _rays(self, x, y, h) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple]:
        """Robots (m,) at ``x, y``, their rays' angles (m, n_rays), broadcast as numpy would, and the
        readings' shape (..., n_rays)."""
        x, y, h = np.asarray(x, float), np.asarray(y, float), np.asarray(h, float)
        if not x.shape == y.shape == h.shape:
            shape = np.broadcast_shapes(x.shape, y.shape, h.shape)
            x, y, h = (np.array(np.broadcast_to(a, shape)) for a in (x, y, h))
        return x.reshape(-1), y.reshape(-1), h.reshape(-1, 1) + self.ray_angles, (*h.shape, len(self.ray_angles))

    # ------------------------------------------------------------------ moves
    def move(self, poses: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One move of each robot: poses (n, 3), actions (n,) in 0..4.

        Returns the new poses (n, 3), ``avoided`` (n,) bool, ``on_platform`` (n,) bool
        and the distance driven (n,) metres.
        """
        poses = np.asarray(poses, float)
        if poses.ndim != 2 or poses.shape[1] != 3:
            raise InputError(f"poses must be of shape (n, 3), got {poses.shape}")
        turn = self.turns[np.asarray(actions)]
        if turn.shape != (len(poses),):
            turn = np.broadcast_to(turn, (len(poses),))
        # per robot: its heading after the turn, then the angles of its forward rays (the only ones
        # avoidance reads); their cosines and sines from numpy, as they were
        ang = _turned(poses, turn, self._forward_angles)
        out, avoided, on_platform, travelled, n_avoided = _drive_kernel(
            poses, ang, np.cos(ang), np.sin(ang), self._samples, self._room, self._spans, self._span_start,
            self._drive)
        if n_avoided:  # the turn away from the wall, from the readings at the stop
            stopped = np.flatnonzero(avoided)
            readings = self.ranges(out[stopped, 0], out[stopped, 1], out[stopped, 2])
            turns = avoidance_turns(readings, self.ray_angles, self.beyond)
            seen = ~np.isnan(turns)
            out[stopped[seen], 2] = _wrap(out[stopped[seen], 2] + turns[seen])
        return out, avoided, on_platform, travelled


# ---------------------------------------------------------------------- the kernel
# Scalar code, one robot and ray at a time: each expression is the numpy implementation's
# (tests/kinematic_reference.py), operation for operation and in the same order, so every
# value is the same IEEE double (no fastmath; numpy's error model: x / 0 is inf or nan).
_kernel = numba.njit(cache=True, error_model="numpy")


@_kernel
def _ray_fast(px, py, dx, dy, room, spans, span_start):
    """The fast range reading of one ray from (px, py) along (dx, dy): the wall it meets, moved
    forward to the front face of a panel where the hit is on one (``spans``: the panels' front
    faces along each wall, rows from ``span_start[k]`` to ``span_start[k + 1]`` for wall k =
    west, east, south, north; ``room``: width, depth and each wall's front-face offset)."""
    W, D = room[0], room[1]
    tx = -px / dx if dx < 0 else ((W - px) / dx if dx > 0 else math.inf)
    ty = -py / dy if dy < 0 else ((D - py) / dy if dy > 0 else math.inf)
    out = min(tx, ty)
    for k in range(4):
        if span_start[k] == span_start[k + 1]:
            continue
        if k < 2:
            facing, t_wall, d_axis, o_other, d_other = (dx < 0 if k == 0 else dx > 0), tx, dx, py, dy
        else:
            facing, t_wall, d_axis, o_other, d_other = (dy < 0 if k == 2 else dy > 0), ty, dy, px, dx
        if not (facing and t_wall <= out):
            continue
        t_front = t_wall - abs(room[2 + k] / d_axis)
        along = o_other + t_front * d_other
        for j in range(span_start[k], span_start[k + 1]):
            if along >= spans[j, 0] and along <= spans[j, 1]:
                out = t_front
                break
    return out


@_kernel
def _ranges_fast_kernel(x, y, cos, sin, room, spans, span_start, out):
    for i in range(x.shape[0]):
        for q in range(cos.shape[1]):
            out[i, q] = _ray_fast(x[i], y[i], cos[i, q], sin[i, q], room, spans, span_start)


@_kernel
def _ranges_kernel(x, y, cos, sin, axis, pos, lo, hi, out):
    """The reading of each ray from (x, y) along (cos, sin): the nearest plane hit at t > 1e-9
    within its span (``axis`` 0: a plane x = ``pos``, spanning ``lo..hi`` in y; 1: y = ``pos``)."""
    for i in range(x.shape[0]):
        px, py = x[i], y[i]
        for q in range(cos.shape[1]):
            dx, dy = cos[i, q], sin[i, q]
            best = math.inf
            for j in range(pos.shape[0]):
                if axis[j] == 0:
                    t = (pos[j] - px) / dx
                    hit = py + t * dy
                else:
                    t = (pos[j] - py) / dy
                    hit = px + t * dx
                if t > 1e-9 and hit >= lo[j] and hit <= hi[j]:
                    best = min(best, t)
            out[i, q] = best


@_kernel
def _turned(poses, turn, forward):
    """(n, 1 + forward rays): each robot's heading after turning by ``turn``, wrapped to [-pi, pi)
    (Python's float modulo is numpy's), then its forward rays' angles."""
    out = np.empty((poses.shape[0], 1 + forward.shape[0]))
    for i in range(poses.shape[0]):
        h = (poses[i, 2] + turn[i] + math.pi) % (2 * math.pi) - math.pi
        out[i, 0] = h
        for q in range(forward.shape[0]):
            out[i, 1 + q] = h + forward[q]
    return out


@_kernel
def _drive_kernel(poses, ang, cos, sin, samples, room, spans, span_start, drive):
    """The drive of each robot after its turn (``ang``, ``cos``, ``sin``: :func:`_turned`'s angles,
    the heading first): where the nearest forward reading, sampled at ``samples`` along the path,
    first falls below the avoidance limit (linear interpolation between samples; 0 when already
    below at the start) and where the path enters the platform (a line meets a circle); whichever
    comes first ends it. ``drive``: step, limit, margin, platform x, y, radius. Returns the new
    poses, avoided, on the platform, the distance driven and how many avoided."""
    W, D = room[0], room[1]
    step, limit, margin, cx, cy, r = drive[0], drive[1], drive[2], drive[3], drive[4], drive[5]
    n, n_s, n_rays = poses.shape[0], samples.shape[0], ang.shape[1]
    out, travelled = np.empty((n, 3)), np.empty(n)
    avoided, on_platform = np.empty(n, np.bool_), np.empty(n, np.bool_)
    n_avoided = 0
    for i in range(n):
        x0, y0, ux, uy = poses[i, 0], poses[i, 1], cos[i, 0], sin[i, 0]
        x1, y1 = x0 + step * ux, y0 + step * uy
        stop = math.inf
        # a reading is never shorter than the distance to the nearest wall, which along a straight
        # path is smallest at one end: robots that stay further than the limit from every wall
        # cannot trigger avoidance, and only the others are sampled
        clearance = min(min(min(x0, x1), min(y0, y1)), min(W - max(x0, x1), D - max(y0, y1)))
        if clearance < margin:
            k, w_prev, w_k = -1, 0.0, 0.0
            for j in range(n_s):
                xs, ys = x0 + samples[j] * ux, y0 + samples[j] * uy
                wall = math.inf
                for q in range(1, n_rays):
                    wall = min(wall, _ray_fast(xs, ys, cos[i, q], sin[i, q], room, spans, span_start))
                if wall < limit:
                    k, w_k = j, wall
                    break
                w_prev = wall
            if k == 0:
                stop = 0.0
            elif k > 0:
                frac = min(max((w_prev - limit) / max(w_prev - w_k, 1e-12), 0.0), 1.0)
                stop = samples[k - 1] + (samples[k] - samples[k - 1]) * frac
        # the first s in [0, step] with the centre on the platform, else inf
        dx, dy = x0 - cx, y0 - cy
        b = dx * ux + dy * uy
        c = dx * dx + dy * dy - r * r
        disc = b * b - c
        if c <= 0:
            entry = 0.0
        elif disc >= 0:
            s = -b - math.sqrt(disc)
            entry = s if s >= 0 and s <= step else math.inf
        else:
            entry = math.inf
        on = entry <= min(stop, step)
        avoid = not on and stop <= step
        t = entry if on else (stop if avoid else step)
        out[i, 0], out[i, 1], out[i, 2] = x0 + t * ux, y0 + t * uy, ang[i, 0]
        avoided[i], on_platform[i], travelled[i] = avoid, on, t
        n_avoided += avoid
    return out, avoided, on_platform, travelled, n_avoided


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def nominal_time(cfg: Config, turns: np.ndarray, travelled: np.ndarray) -> np.ndarray:
    """Simulated seconds of kinematic moves: the time the physics primitive's speed limits would
    take to turn by ``turns`` (rad) and drive ``travelled`` (m), elementwise."""
    return np.abs(turns) / cfg.motion.turn_rate + travelled / cfg.motion.drive_speed


class KinematicLocomotion:
    """``n`` robots moved by :class:`KinematicMoves`; their exact poses live in an array.

    The MuJoCo state is one scratch ``MjData``, written by :meth:`data` for the robot a
    reader asks about (cameras, the range finder sensors); nothing else reads it.
    """

    batched = True
    """One call moves many robots for little more than one (lock step pays; watermaze_mj/maze.py)."""

    def __init__(self, cfg: Config, model: mujoco.MjModel, n: int):
        self.cfg, self.model = cfg, model
        self.kinematics = KinematicMoves(cfg)
        self._poses = np.tile([cfg.room.width / 2, cfg.room.depth / 2, 0.0], (n, 1))
        self._scratch = WheelRobot(cfg, model, mujoco.MjData(model))
        self._scratch.rest_height = rest_height(cfg, model)
        self._written: tuple | None = None  # the pose the scratch state holds

    def place(self, robots: np.ndarray, poses: np.ndarray) -> None:
        self._poses[robots] = poses

    def poses(self, robots: np.ndarray) -> np.ndarray:
        return self._poses.take(robots, axis=0)  # (fancy indexing, three times slower for one robot)

    def move(self, robots: np.ndarray, actions: np.ndarray) -> Moves:
        new, avoided, on, travelled = self.kinematics.move(self._poses.take(robots, axis=0), actions)
        self._poses[robots] = new
        sim_time = nominal_time(self.cfg, self.kinematics.turns[actions], travelled)
        return Moves(new, on, avoided, sim_time, np.zeros(len(robots), bool))

    def data(self, robot: int) -> mujoco.MjData:
        """The scratch ``MjData`` with robot ``robot`` at rest at its pose, sensors computed
        (valid until the next call for another robot or pose)."""
        pose = tuple(self._poses[robot].tolist())
        if self._written != pose:
            self._scratch.place(*pose)
            self._written = pose
        return self._scratch.data

    def ranges(self, robot: int) -> np.ndarray:
        """MuJoCo's range finder readings (n_rays,) at robot ``robot``'s pose, metres; -1 for no hit."""
        self.data(robot)
        return self._scratch.ranges

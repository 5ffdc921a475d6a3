"""The event-driven controller's loops, compiled: numba kernels that step MuJoCo through its C API.

:class:`~watermaze_mj.robot.physics.WheelRobot` under the event-driven
controller (the default) turns, drives and brakes in blocks of held command
(``physics.py``'s module docstring says how a block is sized). A plain move is
about 37 blocks; in Python their laws, bounds and calls cost about 0.3 ms a
move beside its 1.4 ms of physics (benchmarks/bench_sim.py, docs/speed.md).
Here the same loops run as one compiled call per turn and one per drive,
calling MuJoCo's own ``mj_step`` and ray casts from ``libmujoco`` (the
library the ``mujoco`` package loads, so the very functions its bindings call)
on the ``mjModel``/``mjData`` the bindings hold (their ``_address``).

Each expression is the Python loop's (kept in the history of ``physics.py``),
operation for operation and in the same order, with Python's ``min``/``max``
(the first argument unless the second is smaller/larger), Python's float ``%``
(numba's, the same) and no fastmath, so every command, and so every move, is
the same IEEE double: ``tests/test_motion.py`` compares the moves with the
per-step controller; the committed physics results were made again byte for
byte (docs/speed.md). One bound differs in form: the brake's distance to the
platform's edge is ``sqrt(dx * dx + dy * dy)`` where the Python loop called
``math.hypot`` (the two may differ in the last bit; the bound is the integer
part of that distance over a block's reach, which a last bit changes only when
the quotient lies within an ulp of an integer).

What the kernels read and write: numpy views of ``data`` (the free joint's
pose ``q`` (7,) and velocity ``v`` (6,), ``ctrl``, the forward half of the
range finder's readings, the sites' positions and frames); ``rays``, the
forward lasers' (site, body, all at one point) ids; ``lazy``, whether the
model's sensors are off, in which case the drive casts the forward rays
itself (along each site's z axis, any geom group, static geoms included, the
sites' body excluded: the range finder's reading as MuJoCo's sensor stage
computes it, bit for bit, ``tests/test_motion.py``), all in one
``mj_multiRay`` call where the lasers share one point (the model's fan), else
one ``mj_ray`` a laser, and writes them where the sensor stage would;
``ptrs`` = (``mj_step``, ``mj_ray``, model, data, ``mj_multiRay``) as
addresses; ``P`` and ``I``, the controller's float and integer settings
(:data:`P_FIELDS`, :data:`I_FIELDS`). A kernel returns the steps taken and
its outcome; with ``trace`` of shape (k, 5) and k > 0 it also writes a row
after each block, at most k: the steps so far, the pose's x and y at the
block's end and the two wheel commands held in it (what the tests watch, and
what :func:`replay` steps again).

MuJoCo errors: the bindings turn an ``mju_error`` into a Python exception
around each call they make; a call made here has no such guard, and MuJoCo's
default handler ends the process. ``mj_step`` errors only on a model it
cannot step at all (its arena full, say), which ``WaterMaze`` builds and
steps before any move is made.
"""

from __future__ import annotations

import ctypes
import glob
import math
import os
import re

import mujoco
import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

P_FIELDS = ("max_rate", "alpha2", "period", "share", "r", "b", "turn_tolerance", "still_rate", "speed_margin",
            "px", "py", "r2", "radius", "avoid", "stop_at", "speed", "accel2", "shrink", "wall_margin",
            "drive_tolerance", "decel")
"""The float settings in ``P``'s order (:meth:`WheelRobot.__init__ <watermaze_mj.robot.physics.WheelRobot>`
fills them)."""
I_FIELDS = ("left", "right", "max_block", "max_steps", "every")
"""The integer settings in ``I``'s order: the wheel actuators' ids, the longest block and the move's step
limit, the physics steps of a control period."""

(_MAX_RATE, _ALPHA2, _PERIOD, _SHARE, _R, _B, _TURN_TOL, _STILL, _MARGIN, _PX, _PY, _R2, _RADIUS, _AVOID,
 _STOP_AT, _SPEED, _ACCEL2, _SHRINK, _WALL_MARGIN, _DRIVE_TOL, _DECEL) = range(len(P_FIELDS))
_LEFT, _RIGHT, _MAX_BLOCK, _MAX_STEPS, _EVERY = range(len(I_FIELDS))


# ---------------------------------------------------------------------- MuJoCo's C API
def _library() -> ctypes.CDLL:
    """``libmujoco`` as the ``mujoco`` package loaded it (the same file: the same loaded library)."""
    found = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*")) +
                   glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco*.dylib")) +
                   glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "mujoco*.dll")))
    if not found:
        raise ImportError(f"no MuJoCo library beside {mujoco.__file__}")
    return ctypes.CDLL(found[0])


_LIB = _library()
C_ARGS = {"mj_ray": ("m", "d", "pnt", "vec", "geomgroup", "flg_static", "bodyexclude", "geomid", "normal"),
          "mj_multiRay": ("m", "d", "pnt", "vec", "geomgroup", "flg_static", "bodyexclude", "geomid", "dist", "normal",
                          "nray", "cutoff")}
"""The C arguments the kernels pass to the ray casts, in order (the bindings' own names): MuJoCo releases
have added arguments to these functions, and a call by address cannot see a changed signature."""


def _check_signatures() -> None:
    """Refuse a MuJoCo whose ray casts take other arguments than :data:`C_ARGS` (read off the bindings'
    docstrings, which list the C arguments in order)."""
    for name, want in C_ARGS.items():
        doc = (getattr(mujoco, name).__doc__ or "").split("\n", 1)[0]
        got = tuple(re.findall(r"[(,] ?(\w+):", doc))
        if got != want:
            raise ImportError(f"MuJoCo {mujoco.__version__}'s {name} takes ({', '.join(got)}), the compiled physics "
                              f"loops (watermaze_mj/robot/event_loops.py) call it with ({', '.join(want)})")


_check_signatures()
STEP = ctypes.cast(_LIB.mj_step, ctypes.c_void_p).value
RAY = ctypes.cast(_LIB.mj_ray, ctypes.c_void_p).value
MULTI_RAY = ctypes.cast(_LIB.mj_multiRay, ctypes.c_void_p).value
MAXVAL = float(mujoco.mjMAXVAL)  # mj_multiRay's cutoff: none


def pointers(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """``ptrs`` of the kernels: (``mj_step``, ``mj_ray``, model, data, ``mj_multiRay``) as int64 addresses."""
    return np.array([STEP, RAY, model._address, data._address, MULTI_RAY], np.int64)


@intrinsic
def _call(typingctx, fn, m, d):
    """``fn(m, d)``: a C function ``void (const mjModel*, mjData*)`` called at address ``fn`` (an intrinsic,
    so that the kernels hold no ctypes object and are cached on disk)."""
    sig = types.void(types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        i8p = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i8p])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(f, [builder.inttoptr(args[1], i8p), builder.inttoptr(args[2], i8p)])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _cast_ray(typingctx, fn, m, d, pnt, vec, body):
    """``mj_ray(m, d, pnt, vec, NULL, 1, body, NULL, NULL)`` at address ``fn``: the distance along ``vec``
    from ``pnt`` (addresses of three doubles) to the nearest geom of any group, static ones included, not
    of body ``body``; -1 for none (a range finder's reading, as MuJoCo's sensor stage casts it)."""
    sig = types.float64(types.int64, types.int64, types.int64, types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        i8p, f8p, i32 = ir.IntType(8).as_pointer(), ir.DoubleType().as_pointer(), ir.IntType(32)
        i32p = i32.as_pointer()
        fnty = ir.FunctionType(ir.DoubleType(), [i8p, i8p, f8p, f8p, i8p, i32, i32, i32p, f8p])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(f, [builder.inttoptr(args[1], i8p), builder.inttoptr(args[2], i8p),
                                builder.inttoptr(args[3], f8p), builder.inttoptr(args[4], f8p),
                                ir.Constant(i8p, None), ir.Constant(i32, 1), builder.trunc(args[5], i32),
                                ir.Constant(i32p, None), ir.Constant(f8p, None)])

    return sig, codegen


@intrinsic
def _cast_rays(typingctx, fn, m, d, pnt, vec, body, dist, nray):
    """``mj_multiRay(m, d, pnt, vec, NULL, 1, body, NULL, dist, NULL, nray, mjMAXVAL)`` at address ``fn``:
    ``nray`` rays from one point at once (``vec`` and ``dist`` addresses of 3 x nray and nray doubles), each
    distance as :func:`_cast_ray` gives it (the same bit for bit, ``tests/test_motion.py``)."""
    sig = types.void(types.int64, types.int64, types.int64, types.int64, types.int64, types.int64, types.int64,
                     types.int64)

    def codegen(context, builder, signature, args):
        i8p, f8, i32 = ir.IntType(8).as_pointer(), ir.DoubleType(), ir.IntType(32)
        f8p, i32p = f8.as_pointer(), i32.as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i8p, f8p, f8p, i8p, i32, i32, i32p, f8p, f8p, i32, f8])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(f, [builder.inttoptr(args[1], i8p), builder.inttoptr(args[2], i8p),
                         builder.inttoptr(args[3], f8p), builder.inttoptr(args[4], f8p), ir.Constant(i8p, None),
                         ir.Constant(i32, 1), builder.trunc(args[5], i32), ir.Constant(i32p, None),
                         builder.inttoptr(args[6], f8p), ir.Constant(f8p, None), builder.trunc(args[7], i32),
                         ir.Constant(f8, MAXVAL)])
        return context.get_dummy_value()

    return sig, codegen


_kernel = numba.njit(cache=True, nogil=True)
_inline = numba.njit(cache=True, nogil=True, inline="always")  # typed at each call site, no module of its own


@_inline
def _min(a, b):
    """Python's ``min(a, b)``: ``a`` unless ``b`` is smaller."""
    return b if b < a else a


@_inline
def _max(a, b):
    """Python's ``max(a, b)``: ``a`` unless ``b`` is larger."""
    return b if b > a else a


@_inline
def _step(ptrs, I, n, steps, q, ctrl, trace, nt):
    """``n`` control periods (at least one) of held command; returns (steps, trace rows)."""
    k = I[_EVERY] * _max(n, 1)
    for _ in range(k):
        _call(ptrs[0], ptrs[2], ptrs[3])
    steps += k
    if nt < trace.shape[0]:
        trace[nt, 0], trace[nt, 1], trace[nt, 2] = steps, q[0], q[1]
        trace[nt, 3], trace[nt, 4] = ctrl[I[_LEFT]], ctrl[I[_RIGHT]]
        nt += 1
    return steps, nt


@_kernel
def replay(ptrs, ctrl, I, trace):
    """The physics of a traced primitive alone: each block's command held for its steps (``trace`` as the
    kernels write it), from the state it started in; no law, no readings (benchmarks/bench_sim.py's
    limit)."""
    done = 0
    for j in range(trace.shape[0]):
        ctrl[I[_LEFT]], ctrl[I[_RIGHT]] = trace[j, 3], trace[j, 4]
        for _ in range(int(trace[j, 0]) - done):
            _call(ptrs[0], ptrs[2], ptrs[3])
        done = int(trace[j, 0])


@_kernel
def turn(ptrs, q, vel, ctrl, P, I, target, steps, trace):
    """:meth:`WheelRobot.turn_to <watermaze_mj.robot.physics.WheelRobot.turn_to>`: turn in place to heading
    ``target`` (rad) from ``steps`` steps into the move; returns (steps, timed out, trace rows)."""
    max_rate, alpha2, period, share = P[_MAX_RATE], P[_ALPHA2], P[_PERIOD], P[_SHARE]
    r, b, margin = P[_R], P[_B], P[_MARGIN]
    max_block, max_steps, every, il, ir_ = I[_MAX_BLOCK], I[_MAX_STEPS], I[_EVERY], I[_LEFT], I[_RIGHT]
    pi, tau = math.pi, 2 * math.pi
    timed_out, nt = False, 0
    while True:
        w, x, y, z = q[3], q[4], q[5], q[6]
        err = (target - math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)) + pi) % tau - pi
        a, rate_now = abs(err), vel[5]
        if a < P[_TURN_TOL] and abs(rate_now) < P[_STILL]:
            break
        if steps >= max_steps:
            timed_out = True
            break
        rate = _min(_min(max_rate, math.sqrt(alpha2 * a)), 25.0 * a)
        n = _min(_min(max_block, int(share * a / ((_max(abs(rate_now), rate) + margin) * period))),
                 (max_steps - steps) // every)
        if n > 1:  # the law at the block's middle
            toward = rate_now if err > 0 else -rate_now
            mid = _max(a - 0.5 * (toward + rate) * 0.5 * (n - 1) * period, 0.0)
            rate = _min(_min(max_rate, math.sqrt(alpha2 * mid)), 25.0 * mid)
        wr = (rate if err > 0 else -rate) * b / r
        ctrl[il], ctrl[ir_] = -wr, wr
        steps, nt = _step(ptrs, I, n, steps, q, ctrl, trace, nt)
    ctrl[il], ctrl[ir_] = 0.0, 0.0  # _command(0, 0): (0 -+ 0 * b) / r
    return steps, timed_out, nt


@_kernel
def drive(ptrs, lazy, q, vel, ctrl, fwd, rays, xpos, xmat, P, I, distance, steps, trace):
    """:meth:`WheelRobot.drive <watermaze_mj.robot.physics.WheelRobot.drive>` up to the avoidance turn: drive
    ``distance`` straight ahead from ``steps`` steps into the move, stopping for walls and the platform, then
    brake until still; returns (steps, on the platform, avoided, timed out, trace rows)."""
    px, py, r2, radius = P[_PX], P[_PY], P[_R2], P[_RADIUS]
    avoid, stop_at, speed, accel2 = P[_AVOID], P[_STOP_AT], P[_SPEED], P[_ACCEL2]
    period, share, shrink, margin, wall_margin = P[_PERIOD], P[_SHARE], P[_SHRINK], P[_MARGIN], P[_WALL_MARGIN]
    r, b = P[_R], P[_B]
    max_block, max_steps, every, il, ir_ = I[_MAX_BLOCK], I[_MAX_STEPS], I[_EVERY], I[_LEFT], I[_RIGHT]
    k = fwd.shape[0]
    vec = np.empty(3 * k)  # the rays' directions, one after the other
    one_point = rays.shape[0] > 0 and rays[0, 2] != 0  # every forward laser at one point of one body
    pi, tau, inf = math.pi, 2 * math.pi, math.inf
    on = avoided = timed_out = False
    nt = 0
    w, qx, qy, qz = q[3], q[4], q[5], q[6]
    x0, y0, h0 = q[0], q[1], math.atan2(2 * (w * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    ux, uy = math.cos(h0), math.sin(h0)
    closing, last_along, last_wall = 1.0, math.nan, inf
    while True:
        x, y, w, qx, qy, qz = q[0], q[1], q[3], q[4], q[5], q[6]
        dx, dy = x - x0, y - y0
        remaining = distance - (dx * ux + dy * uy)
        ex, ey = x - px, y - py
        d2 = ex * ex + ey * ey
        if d2 <= r2:
            on = True
            break
        if lazy:  # lazy sensors: the forward readings from the last step's kinematics
            for i in range(k):
                site = rays[i, 0]
                vec[3 * i], vec[3 * i + 1], vec[3 * i + 2] = xmat[site, 2], xmat[site, 5], xmat[site, 8]  # z axis
            if one_point:  # all at once, into the readings
                _cast_rays(ptrs[4], ptrs[2], ptrs[3], xpos.ctypes.data + 24 * rays[0, 0], vec.ctypes.data,
                           rays[0, 1], fwd.ctypes.data, k)
            else:
                for i in range(k):
                    fwd[i] = _cast_ray(ptrs[1], ptrs[2], ptrs[3], xpos.ctypes.data + 24 * rays[i, 0],
                                       vec.ctypes.data + 24 * i, rays[i, 1])
        wall = inf  # the nearest hit (a ray that hit nothing reads -1), inf for none
        for i in range(k):
            if fwd[i] >= 0:
                wall = _min(wall, fwd[i])
        if wall < avoid:
            avoided = True
            break
        if remaining < P[_DRIVE_TOL]:
            break
        if steps >= max_steps:
            timed_out = True
            break
        room = _max(_min(remaining, wall - stop_at), 0.0)
        v = _min(_min(speed, math.sqrt(accel2 * room)), 20.0 * remaining + 0.02)
        along = distance - remaining
        if along > last_along + 0.005 and wall != inf and last_wall != inf:
            closing = _min(_max((last_wall - wall) / (along - last_along), 0.0), shrink)
        last_along, last_wall = along, wall
        vx, vy = vel[0], vel[1]
        now = math.sqrt(vx * vx + vy * vy)
        reach = (_max(now, v) + margin) * period
        n = _min(_min(_min(max_block, int(share * room / reach)),
                      int(_min(math.sqrt(d2) - radius, (wall - avoid - wall_margin) / shrink) / reach)),
                 (max_steps - steps) // every)
        half = 0.0
        if n > 1:  # the law at the block's middle
            half = 0.5 * (n - 1) * period
            ahead = 0.5 * (now + v) * half
            rem_mid = remaining - ahead
            wall_mid = wall - closing * ahead
            room = _max(_min(rem_mid, wall_mid - stop_at), 0.0)
            v = _min(_min(speed, math.sqrt(accel2 * room)), 20.0 * rem_mid + 0.02)
        heading = math.atan2(2 * (w * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
        across = -dx * uy + dy * ux
        if n > 1:  # the heading hold's law at the block's middle too
            heading += vel[5] * half
            across += (-vx * uy + vy * ux) * half
        omega = 8.0 * ((h0 - heading + pi) % tau - pi) - 20.0 * across
        ctrl[il], ctrl[ir_] = (v - omega * b) / r, (v + omega * b) / r
        steps, nt = _step(ptrs, I, n, steps, q, ctrl, trace, nt)
    # the brake: a share of the time to stop at twice the planned deceleration, ending before the platform's
    # edge could be reached
    ctrl[il], ctrl[ir_] = 0.0, 0.0  # _command(0, 0): (0 -+ 0 * b) / r
    decel = P[_DECEL]
    while steps < max_steps:
        vx, vy = vel[0], vel[1]
        now = math.sqrt(vx * vx + vy * vy)
        if now <= 0.005:
            break
        reach = (now + margin) * period
        ex, ey = q[0] - px, q[1] - py
        n = _min(_min(_min(max_block, int(share * now / decel / period)),
                      int((math.sqrt(ex * ex + ey * ey) - radius) / reach)), (max_steps - steps) // every)
        steps, nt = _step(ptrs, I, n, steps, q, ctrl, trace, nt)
        ex, ey = q[0] - px, q[1] - py
        if ex * ex + ey * ey <= r2:
            on = True
    return steps, on, avoided, timed_out, nt


def settings(P: dict, I: dict) -> tuple[np.ndarray, np.ndarray]:
    """``P`` and ``I`` as the kernels take them, from dicts keyed by :data:`P_FIELDS` and :data:`I_FIELDS`."""
    return (np.array([float(P[k]) for k in P_FIELDS], np.float64),
            np.array([int(I[k]) for k in I_FIELDS], np.int64))

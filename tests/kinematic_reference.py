"""KinematicMoves as it was before its numba kernel (watermaze_mj/robot/kinematic.py): numpy, vectorised over
robots. Kept only as the reference that the kernel must equal bit for bit (tests/test_fastsim.py) and as
the baseline of benchmarks/bench_fastpath.py; nothing in the package imports it. Its wall fits are
watermaze_mj/robot/walls.py's estimate_walls_many as it was then (reference_walls_many), so that the
avoidance's turns are compared with the old code too."""

from __future__ import annotations

import math

import numpy as np

from watermaze_mj.robot.kinematic import KinematicMoves
from watermaze_mj.robot.walls import WALL_SEGMENT_RESIDUAL, Wall, avoidance_heading


class NumpyKinematicMoves(KinematicMoves):
    """Vectorised kinematic moves and an analytic range finder for the room of ``cfg``: the room's
    geometry (the range finder's planes, the drive's samples) is KinematicMoves' own, the moves and
    range finders the numpy code they replaced."""

    # ------------------------------------------------------------------ range finder
    def ranges_fast(self, x: np.ndarray, y: np.ndarray, h: np.ndarray) -> np.ndarray:
        """:meth:`ranges` without the panels' 2 mm end faces (they only matter at grazing rays):
        the wall each ray meets, moved forward to a panel's front face where the hit is on one."""
        ang = np.asarray(h)[..., None] + self.ray_angles
        dx, dy = np.cos(ang), np.sin(ang)
        px, py = np.asarray(x)[..., None], np.asarray(y)[..., None]
        W, D = self.cfg.room.width, self.cfg.room.depth
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = np.where(dx < 0, -px / dx, np.where(dx > 0, (W - px) / dx, np.inf))
            ty = np.where(dy < 0, -py / dy, np.where(dy > 0, (D - py) / dy, np.inf))
        out = np.minimum(tx, ty)
        for k, (los, his, depth) in enumerate(self._front_of_wall):
            if len(los) == 0:
                continue
            axis = 0 if k < 2 else 1
            facing = (dx < 0 if k == 0 else dx > 0) if axis == 0 else (dy < 0 if k == 2 else dy > 0)
            t_wall = tx if axis == 0 else ty
            d_axis = dx if axis == 0 else dy
            mine = facing & (t_wall <= out)
            with np.errstate(divide="ignore", invalid="ignore"):
                t_front = t_wall - np.abs(depth / d_axis)
            along = (py if axis == 0 else px) + t_front * (dy if axis == 0 else dx)
            on = ((along[..., None] >= los) & (along[..., None] <= his)).any(axis=-1)
            out = np.where(mine & on, t_front, out)
        return out

    def ranges(self, x: np.ndarray, y: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Range readings (..., n_rays), metres, for robots at (x, y) heading h (arrays of one shape):
        rays against the walls and every face of the panels that the rays' height meets."""
        ang = np.asarray(h)[..., None] + self.ray_angles  # (..., rays)
        dx, dy = np.cos(ang)[..., None], np.sin(ang)[..., None]  # (..., rays, 1)
        px, py = np.asarray(x)[..., None, None], np.asarray(y)[..., None, None]
        is_x = self._axis == 0
        origin = np.where(is_x, px, py)
        direction = np.where(is_x, dx, dy)
        other_o = np.where(is_x, py, px)
        other_d = np.where(is_x, dy, dx)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (self._pos - origin) / direction
        hit = other_o + t * other_d
        ok = (t > 1e-9) & (hit >= self._lo) & (hit <= self._hi)
        return np.where(ok, t, np.inf).min(axis=-1)

    # ------------------------------------------------------------------ moves
    def move(self, poses: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One move of each robot: poses (n, 3), actions (n,) in 0..4.

        Returns the new poses (n, 3), ``avoided`` (n,) bool, ``on_platform`` (n,) bool
        and the distance driven (n,) metres.
        """
        poses = np.asarray(poses, float)
        x0, y0 = poses[:, 0], poses[:, 1]
        h = _wrap(poses[:, 2] + self.turns[np.asarray(actions)])
        ux, uy = np.cos(h), np.sin(h)
        stop = np.full(len(poses), np.inf)
        # a reading is never shorter than the distance to the nearest wall, which along a straight
        # path is smallest at one end: robots that stay further than the limit from every wall
        # cannot trigger avoidance, and only the others are sampled
        near = self._near_walls(x0, y0, x0 + self.step * ux, y0 + self.step * uy)
        if near.any():
            s = self._samples  # (k,)
            xs = x0[near, None] + s * ux[near, None]
            ys = y0[near, None] + s * uy[near, None]
            heads = np.broadcast_to(h[near, None], xs.shape)
            wall = np.where(self.forward, self.ranges_fast(xs, ys, heads), np.inf).min(axis=-1)
            stop[near] = self._crossing(wall)
        entry = self._platform_entry(x0, y0, ux, uy)
        on_platform = entry <= np.minimum(stop, self.step)
        avoided = ~on_platform & (stop <= self.step)
        travelled = np.where(on_platform, entry, np.where(avoided, stop, self.step))
        out = np.column_stack([x0 + travelled * ux, y0 + travelled * uy, h])
        stopped = np.flatnonzero(avoided)  # the turn away from the wall, from the readings at the stop
        if len(stopped):
            readings = self.ranges(out[stopped, 0], out[stopped, 1], out[stopped, 2])
            for i, walls in zip(stopped, reference_walls_many(readings, self.ray_angles)):
                turn = avoidance_heading(walls, self.beyond)
                if turn is not None:
                    out[i, 2] = _wrap(out[i, 2] + turn)
        return out, avoided, on_platform, travelled

    def _near_walls(self, x0, y0, x1, y1) -> np.ndarray:
        """Robots whose path comes within the avoidance limit (plus a panel's thickness) of a wall."""
        W, D = self.cfg.room.width, self.cfg.room.depth
        margin = self.limit + self.cfg.panels.thickness + 1e-6
        clearance = np.minimum.reduce([np.minimum(x0, x1), np.minimum(y0, y1), W - np.maximum(x0, x1), D - np.maximum(y0, y1)])
        return clearance < margin

    def _crossing(self, wall: np.ndarray) -> np.ndarray:
        """Per robot, the first s where the nearest forward reading falls below the limit
        (linear interpolation between samples; 0 when already below at the start; inf if never)."""
        below = wall < self.limit
        k = np.argmax(below, axis=1)
        any_below = below.any(axis=1)
        rows = np.arange(len(wall))
        prev = np.maximum(k - 1, 0)
        w0, w1 = wall[rows, prev], wall[rows, k]
        with np.errstate(divide="ignore", invalid="ignore"):
            frac = np.clip((w0 - self.limit) / np.maximum(w0 - w1, 1e-12), 0.0, 1.0)
        s = self._samples
        stop = np.where(k == 0, 0.0, s[prev] + (s[k] - s[prev]) * frac)
        return np.where(any_below, stop, np.inf)

    def _platform_entry(self, x0, y0, ux, uy) -> np.ndarray:
        """The first s in [0, step] with the centre on the platform, else inf."""
        cx, cy, r = self.platform
        dx, dy = x0 - cx, y0 - cy
        b = dx * ux + dy * uy
        c = dx * dx + dy * dy - r * r
        disc = b * b - c
        with np.errstate(invalid="ignore"):
            s = -b - np.sqrt(disc)
        s = np.where(c <= 0, 0.0, s)
        ok = (c <= 0) | ((disc >= 0) & (s >= 0) & (s <= self.step))
        return np.where(ok, s, np.inf)


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def reference_walls_many(scans: np.ndarray, angles: np.ndarray, max_range: float = 3.0) -> list[list[Wall]]:
    """watermaze_mj/robot/walls.py's estimate_walls_many as it was: the walls of each scan (m, n)."""
    scans = np.asarray(scans, float)
    oks = ((scans > 0) & (scans < max_range)).tolist()
    xs, ys = (scans * np.cos(angles)).tolist(), (scans * np.sin(angles)).tolist()  # elementwise: the same bits
    found = [_reference_runs(x, y, ok) for x, y, ok in zip(xs, ys, oks)]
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
            walls[i][j] = _reference_wall_from(c, v[1])
    return [sorted(w, key=lambda w: w.distance) for w in walls]


def _reference_runs(xs: list, ys: list, ok: list) -> tuple[np.ndarray, list[list[int]]]:
    """A scan's points (n, 2) and its runs of at least 3 collinear points (estimate_walls)."""
    runs, run = [], []
    for i in range(len(xs)):
        if not ok[i]:
            runs.append(run)
            run = []
        elif len(run) >= 2 and _reference_off_line(xs, ys, run[0], run[-1], i) > WALL_SEGMENT_RESIDUAL:
            runs.append(run)
            run = [run[-1], i]
        else:
            run.append(i)
    runs.append(run)
    return np.column_stack([xs, ys]), [r for r in runs if len(r) >= 3]


def _reference_off_line(xs: list, ys: list, a: int, b: int, i: int) -> float:
    """Distance (m) of point i from the line through points a and b."""
    dx, dy = xs[b] - xs[a], ys[b] - ys[a]
    return abs(dx * (ys[i] - ys[a]) - dy * (xs[i] - xs[a])) / math.hypot(dx, dy)


def _reference_wall_from(centre: np.ndarray, n: np.ndarray) -> Wall:
    """The wall through ``centre`` with unit normal ``n`` (the second right singular vector)."""
    dist = float(centre @ n)
    if dist < 0:  # orient the normal from the robot to the wall
        n, dist = -n, -dist
    return Wall(distance=dist, normal=math.atan2(-n[1], -n[0]))

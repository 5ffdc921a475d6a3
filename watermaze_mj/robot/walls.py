"""Walls from the range finder alone, and the avoidance turn (both locomotion backends use these).

:func:`estimate_walls` splits one scan into runs of collinear points and fits
a straight wall to each; :func:`avoidance_heading` picks the turn that points
the robot ``beyond`` past parallel with the nearest wall, away from it (in a
corner, the side that does not face the other wall).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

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
    ranges = np.asarray(ranges, float)
    ok = (ranges > 0) & (ranges < max_range)
    xs, ys = ranges * np.cos(angles), ranges * np.sin(angles)
    pts = np.column_stack([xs, ys])
    walls = [_wall_of(pts[r]) for r in _run_indices(xs[None], ys[None], ok[None])[0]]
    return sorted(walls, key=lambda w: w.distance)


def estimate_walls_many(scans: np.ndarray, angles: np.ndarray, max_range: float = 3.0) -> list[list[Wall]]:
    """:func:`estimate_walls` of each scan (m, n), the same walls bit for bit: the line fits of all
    runs of one length go through one batched SVD (numpy's gufunc fits each matrix as a single
    call does; ``tests/test_avoidance.py`` compares the two)."""
    scans = np.asarray(scans, float)
    oks = (scans > 0) & (scans < max_range)
    px, py = scans * np.cos(angles), scans * np.sin(angles)  # elementwise: the same bits
    points = np.stack([px, py], axis=-1)  # (m, n, 2): the values estimate_walls's column_stack makes
    found = _run_indices(px, py, oks)
    groups: dict[int, tuple[list[int], list[int], list[list[int]]]] = {}
    for i, runs in enumerate(found):
        for j, r in enumerate(runs):
            scan_of, run_of, rows = groups.setdefault(len(r), ([], [], []))
            scan_of.append(i)
            run_of.append(j)
            rows.append(r)
    walls: list[list] = [[None] * len(runs) for runs in found]
    for scan_of, run_of, rows in groups.values():
        stack = points[np.array(scan_of)[:, None], np.array(rows)]  # (g, k, 2), C order as np.stack gives
        centre = stack.mean(axis=1)
        _, _, vt = np.linalg.svd(stack - centre[:, None, :], full_matrices=False)
        for i, j, c, v in zip(scan_of, run_of, centre, vt):
            walls[i][j] = _wall_from(c, v[1])
    return [sorted(w, key=lambda w: w.distance) for w in walls]


def avoidance_turns(scans: np.ndarray, angles: np.ndarray, beyond: float, max_range: float = 3.0) -> np.ndarray:
    """``avoidance_heading(walls, beyond)`` of each scan's walls (:func:`estimate_walls_many`), (m,) radians,
    nan where a scan sees no wall: the same turns bit for bit (``tests/test_avoidance.py``). The runs and
    their line fits are :func:`estimate_walls_many`'s (one batched SVD per run length); the choice of the
    turn is one numba kernel (:func:`_turns_kernel`) instead of a ``Wall`` per run and a Python call per
    scan (the fast path's avoidance: 6 -> 1.5 us per robot-move of a test episode, docs/speed.md)."""
    scans = np.asarray(scans, float)
    oks = (scans > 0) & (scans < max_range)
    px, py = scans * np.cos(angles), scans * np.sin(angles)  # elementwise: the same bits
    m, n = px.shape
    bounds = np.empty((m, n, 2), np.int64)
    counts = np.zeros(m, np.int64)
    _runs_kernel(np.ascontiguousarray(px), np.ascontiguousarray(py), oks, WALL_SEGMENT_RESIDUAL, bounds, counts)
    runs = bounds[np.arange(n) < counts[:, None]]  # (R, 2), scan by scan, each scan's runs in order
    scan_of = np.repeat(np.arange(m), counts)
    lengths = runs[:, 1] - runs[:, 0]
    centres, normals = np.empty((len(runs), 2)), np.empty((len(runs), 2))
    points = np.stack([px, py], axis=-1)  # (m, n, 2), as estimate_walls_many's
    for k in np.unique(lengths).tolist():
        sel = np.flatnonzero(lengths == k)
        stack = points[scan_of[sel][:, None], runs[sel, :1] + np.arange(k)]  # (g, k, 2)
        centre = stack.mean(axis=1)
        _, _, vt = np.linalg.svd(stack - centre[:, None, :], full_matrices=False)
        centres[sel], normals[sel] = centre, vt[:, 1]
    out = np.empty(m)
    _turns_kernel(centres, normals, counts, beyond, NEAR_WALL, out)
    return out


@numba.njit(cache=True, error_model="numpy")
def _turns_kernel(centres, normals, counts, beyond, near, out):
    """Per scan, from its runs' centres and unit normals (rows ``counts[:i].sum()`` onwards): the walls
    of :func:`_wall_from` and the turn of :func:`avoidance_heading`, the same operations in the same
    order (Python's float modulo is numba's; ``math`` is the C library's in both). The primary wall is
    the first of least distance, as a stable sort puts first."""
    half = math.pi / 2 - beyond
    j0 = 0
    dist = np.empty(centres.shape[0])
    normal = np.empty(centres.shape[0])
    for j in range(centres.shape[0]):
        n0, n1 = normals[j, 0], normals[j, 1]
        d = centres[j, 0] * n0 + centres[j, 1] * n1
        if d < 0:
            n0, n1, d = -n0, -n1, -d
        dist[j], normal[j] = d, math.atan2(-n1, -n0)
    for i in range(counts.shape[0]):
        c = counts[i]
        if c == 0:
            out[i] = math.nan
            continue
        first = j0
        for j in range(j0 + 1, j0 + c):
            if dist[j] < dist[first]:
                first = j
        best, best_key, best_abs = 0.0, False, 0.0
        for q in range(2):
            s = 1.0 if q == 0 else -1.0
            h = (normal[first] + s * half + math.pi) % (2 * math.pi) - math.pi
            key = False  # max([-cos(h - other) ...] + [0.0]) > 0.05: one other near wall is enough
            for j in range(j0, j0 + c):
                if j != first and dist[j] < near and -math.cos(h - normal[j]) > 0.05:
                    key = True
                    break
            if q == 0 or (key < best_key or (key == best_key and abs(h) < best_abs)):
                best, best_key, best_abs = h, key, abs(h)
        out[i] = best
        j0 += c


def _run_indices(xs: np.ndarray, ys: np.ndarray, ok: np.ndarray) -> list[list[list[int]]]:
    """The runs of at least 3 collinear points of each scan (m, n) (estimate_walls), as lists of point
    indices: a point further than ``WALL_SEGMENT_RESIDUAL`` from the line through its run's first and
    last points starts a new run with the run's last point. A run is a range of consecutive points;
    :func:`_runs_kernel` finds their bounds (tests/kinematic_reference.py holds the Python loop it
    replaced, and tests/test_avoidance.py compares the two)."""
    m, n = xs.shape
    bounds = np.empty((m, n, 2), np.int64)
    counts = np.zeros(m, np.int64)
    _runs_kernel(np.ascontiguousarray(xs, np.float64), np.ascontiguousarray(ys, np.float64),
                 np.ascontiguousarray(ok, np.bool_), WALL_SEGMENT_RESIDUAL, bounds, counts)
    return [[list(range(a, b)) for a, b in bounds[i, :c].tolist()] for i, c in enumerate(counts.tolist())]


@numba.njit(cache=True, error_model="numpy")
def _runs_kernel(xs, ys, ok, residual, bounds, counts):
    """The bounds ``[start, stop)`` of each scan's runs into ``bounds[i, :counts[i]]`` (the Python
    loop's arithmetic, operation for operation: ``abs(dx * (y - ya) - dy * (x - xa)) / hypot(dx, dy)``)."""
    for s in range(xs.shape[0]):
        count, start, length = 0, 0, 0
        for i in range(xs.shape[1]):
            if not ok[s, i]:
                if length >= 3:
                    bounds[s, count, 0], bounds[s, count, 1] = start, start + length
                    count += 1
                length = 0
            elif length >= 2:
                a, b = start, start + length - 1
                dx, dy = xs[s, b] - xs[s, a], ys[s, b] - ys[s, a]
                if abs(dx * (ys[s, i] - ys[s, a]) - dy * (xs[s, i] - xs[s, a])) / math.hypot(dx, dy) > residual:
                    if length >= 3:
                        bounds[s, count, 0], bounds[s, count, 1] = start, start + length
                        count += 1
                    start, length = b, 2
                else:
                    length += 1
            else:
                if length == 0:
                    start = i
                length += 1
        if length >= 3:
            bounds[s, count, 0], bounds[s, count, 1] = start, start + length
            count += 1
        counts[s] = count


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

"""Walls from the range finder alone, and the avoidance turn (both locomotion backends use these).

:func:`estimate_walls` splits one scan into runs of collinear points and fits
a straight wall to each; :func:`avoidance_heading` picks the turn that points
the robot ``beyond`` past parallel with the nearest wall, away from it (in a
corner, the side that does not face the other wall).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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

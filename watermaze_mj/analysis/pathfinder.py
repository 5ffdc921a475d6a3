"""The ``pathfinder`` rule set: jsl-pathfinder 1.5.0's measures and search-strategy rules, on exported tracks.

Pathfinder (Cooke et al. 2020, F1000Research 8:1521; the Python package
``jsl-pathfinder``) judges a trial in the units of its tracker, against a
circular pool: its length thresholds (path length, IPE) are absolute numbers
tuned for its default pool of diameter 300 units, its zones fractions of the
pool's radius. The room is therefore exported onto that pool
(:func:`to_pool`): its centre at the origin, scaled so that the circle with
the room's area (radius ``sqrt(width * depth / pi)``, 5.05 m for 10 x 8 m)
becomes the pool (radius 150), and resampled at a fixed frame rate
(:func:`fixed_rate`, 10 Hz) along the track of
:func:`~watermaze_mj.analysis.metrics.track_of`. docs/export.md has the
file layout and the settings to enter in Pathfinder.

:func:`pathfinder_measures` computes what 1.5.0's ``calculateValues``
computes, with its quirks kept (so that the labels agree with the tool's):
the path length includes the step from the origin to the first point, a
point whose x equals the previous point's repeats the previous heading error,
angles to the start-goal line are ``atan`` (modulo 180 degrees), coverage
counts the distinct points of an 11 x 11 lattice (``round`` half to even),
and the ideal path of the IPE moves at the trial's mean speed.
:func:`pathfinder_classify` applies 1.5.0's rules in its order (direct path,
focal, directed, indirect, semi-focal (off by default), chaining, scanning,
thigmotaxis, random), thresholds the fields of :class:`PathfinderRules`,
whose defaults are the tool's ``defaultParams``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import PathfinderRules
from ..errors import InputError

PATHFINDER_VERSION = "1.5.0"
POOL_DIAMETER = 300.0
"""Pathfinder's default "Maze Diameter" (its thresholds are tuned for it): the room's circle of equal area
becomes a pool this wide, centred at (0, 0), Pathfinder's default "Maze Centre"."""
FRAME_RATE = 10.0
"""Frames per second of the exported tracks."""

PATHFINDER_STRATEGIES = ("direct path", "focal search", "directed search", "indirect search", "semi-focal search",
                         "chaining", "scanning", "thigmotaxis", "random", "not recognised")
"""The labels of :func:`pathfinder_classify` (ours are lower case; see :data:`TOOL_LABELS`)."""
TOOL_LABELS = {"Direct Path": "direct path", "Focal Search": "focal search", "Directed Search": "directed search",
               "Indirect Search": "indirect search", "Semi-focal Search": "semi-focal search",
               "Chaining": "chaining", "Scanning": "scanning", "Thigmotaxis": "thigmotaxis",
               "Random Search": "random", "Not Recognized": "not recognised"}
"""jsl-pathfinder's "Strategy" column -> the label here."""


def room_scale(width: float, depth: float, pool_diameter: float = POOL_DIAMETER) -> float:
    """Tool units per metre: the circle with the room's area becomes the pool."""
    return (pool_diameter / 2) / math.sqrt(width * depth / math.pi)


def to_pool(x, y, width: float, depth: float, pool_diameter: float = POOL_DIAMETER) -> tuple[np.ndarray, np.ndarray]:
    """Room coordinates (m, origin at the south-west corner) -> pool coordinates (origin at the room's centre,
    :func:`room_scale` units per metre; x east, y north as in the room)."""
    s = room_scale(width, depth, pool_diameter)
    return (np.asarray(x, float) - width / 2) * s, (np.asarray(y, float) - depth / 2) * s


def fixed_rate(t, x, y, rate: float = FRAME_RATE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions at frames ``k / rate`` s, k = 0, 1, ..., ceil(duration * rate): linear between the track's
    points (along the path as driven, turns in place included); the last frame, at or just after the
    track's end, holds the end position. A repeated time (a jump) keeps its last position."""
    t, x, y = (np.asarray(a, float) for a in (t, x, y))
    if rate <= 0 or not math.isfinite(rate):
        raise InputError(f"the frame rate must be a finite number > 0, got {rate!r}")
    duration = float(t[-1] - t[0])
    n = int(math.ceil(duration * rate - 1e-9)) + 1 if duration > 0 else 1
    frames = np.arange(n) / rate
    keep = np.r_[np.diff(t) > 0, True]
    at = np.minimum(t[0] + frames, t[-1])
    return frames, np.interp(at, t[keep], x[keep]), np.interp(at, t[keep], y[keep])


@dataclass(frozen=True)
class PathfinderGeometry:
    """What Pathfinder is told about the pool and goal (its main window), in tool units."""

    goal: tuple[float, float]  # "Platform Position (x,y)"
    goal_diameter: float  # "Platform Diameter"
    pool_diameter: float = POOL_DIAMETER  # "Maze Diameter"
    centre: tuple[float, float] = (0.0, 0.0)  # "Maze Centre (x,y)"
    corridor_width: float = 40.0  # "Angular Corridor Width", degrees (the corridor is +- half of it)
    chaining_radius: float = 25.0  # "Chaining Annulus Width"
    thigmotaxis_zone: float = 15.0  # "Thigmotaxis Zone Size"

    @property
    def radius(self) -> float:
        return self.pool_diameter / 2.0


def _angle_between(v1: np.ndarray, v2: np.ndarray) -> float:
    """Pathfinder's ``angle_between``: degrees; a zero vector counts as (0, 0) (90 degrees to anything)."""
    n1, n2 = np.linalg.norm(v1), np.linalg.norm(v2)
    u1 = v1 / n1 if n1 else np.zeros(2)
    u2 = v2 / n2 if n2 else np.zeros(2)
    return float(np.degrees(np.arccos(np.clip(np.dot(u1, u2), -1.0, 1.0))))


def pathfinder_measures(t, x, y, geometry: PathfinderGeometry) -> dict:
    """The measures of one trial as jsl-pathfinder 1.5.0 computes them (module docstring; no truncation at
    the goal, no entropy), tool units: ``ipe``, ``velocity``, ``path_length`` ("Distance covered"),
    ``goal_distance`` (mean distance to the goal), ``heading_error`` (mean), ``coverage`` ("Percent of maze
    traversed"), ``latency``, ``centroid_distance``, ``centre_distance``, ``corridor_share``,
    ``annulus_share``, ``small_thigmo_share``, ``full_thigmo_share`` (shares of the points, 0..1),
    ``quadrants`` and ``points``."""
    t, x, y = (np.asarray(a, float) for a in (t, x, y))
    g = geometry
    gx, gy = map(float, g.goal)
    cx, cy = map(float, g.centre)
    R = g.radius
    n = len(t)
    xs, ys = x.tolist(), y.tolist()
    sx, sy = xs[0], ys[0]
    # sums run point by point, distances as sqrt(dx ** 2 + dy ** 2), as in Pathfinder (ties at a threshold)
    d_goal = [math.sqrt((gx - a) ** 2 + (gy - b) ** 2) for a, b in zip(xs, ys)]
    d_centre = [math.sqrt((cx - a) ** 2 + (cy - b) ** 2) for a, b in zip(xs, ys)]
    # the first step is measured from (0, 0): Pathfinder's previous point starts there
    steps = [math.sqrt(abs(a0 - a) ** 2 + abs(b0 - b) ** 2) for a0, b0, a, b in zip([0.0] + xs, [0.0] + ys, xs, ys)]
    path_length = _sum(steps)
    small_zone = R - math.ceil(g.thigmotaxis_zone / 2)
    full_zone = R - g.thigmotaxis_zone
    ring = math.sqrt((cx - gx) ** 2 + (cy - gy) ** 2)
    inner, outer = ring - g.chaining_radius / 2, ring + g.chaining_radius / 2
    quadrants = len({(a >= cx, b >= cy) for a, b in zip(xs, ys)})
    latency = float(t[-1] - t[0])
    spread_x = abs((cx + R) - (cx - R))
    spread_y = abs((cy + R) - (cy - R))
    cells = {(round((((a - abs(cx - R)) / spread_x) * 10), 0) * 10,
              round((((b - abs(cy - R)) / spread_y) * 10), 0) * 10) for a, b in zip(xs, ys)}
    coverage = min(len(cells), 100)
    mx, my = _sum(xs) / n, _sum(ys) / n
    arc = math.degrees(math.atan((gy - sy) / (gx - sx))) if gx - sx != 0 else 0.0
    half = int(g.corridor_width) / 2
    upper, lower = arc + half, arc - half
    heading, total_heading, corridor = 0.0, 0.0, 0
    old_x, old_y = 0.0, 0.0
    for a, b in zip(xs, ys):
        if old_x != 0 and a - old_x != 0 and a - sx != 0:
            heading = abs(_angle_between(np.array([gx - a, gy - b]), np.array([a - old_x, b - old_y])))
            within = math.degrees(math.atan((b - sy) / (a - sx)))
            if lower <= within <= upper:
                corridor += 1
        old_x, old_y = a, b
        total_heading += heading
    velocity = path_length / latency if latency != 0 else 0.0
    sample = latency / (n - 1) if n > 1 else 1.0
    ideal, ideal_sum = math.sqrt((gx - sx) ** 2 + (gy - sy) ** 2), 0.0
    while ideal > math.ceil(float(g.goal_diameter) / 2):
        ideal_sum += ideal
        ideal = ideal - velocity * sample
        if ideal_sum > 1000000:
            break
    goal_sum = _sum(d_goal)
    ipe = max(float(goal_sum - ideal_sum) * sample, 0.0)
    return {"ipe": ipe, "velocity": velocity, "path_length": path_length, "goal_distance": goal_sum / n,
            "heading_error": total_heading / n, "coverage": coverage, "latency": latency,
            "centroid_distance": _sum([math.sqrt((mx - a) ** 2 + (my - b) ** 2) for a, b in zip(xs, ys)]) / n,
            "centre_distance": _sum(d_centre) / n, "corridor_share": corridor / n,
            "annulus_share": sum(inner <= d <= outer for d in d_centre) / n,
            "small_thigmo_share": sum(d > small_zone for d in d_centre) / n,
            "full_thigmo_share": sum(d > full_zone for d in d_centre) / n,
            "quadrants": quadrants, "points": n}


def _sum(values) -> float:
    """Left to right, as Pathfinder's running totals (not numpy's pairwise sum)."""
    total = 0.0
    for v in values:
        total += v
    return total


def pathfinder_classify(m: dict, geometry: PathfinderGeometry, rules: PathfinderRules = PathfinderRules()) -> str:
    """jsl-pathfinder 1.5.0's strategy of the measures ``m`` (:func:`pathfinder_measures`), in its order:
    one of :data:`PATHFINDER_STRATEGIES`."""
    q, R = rules, geometry.radius
    ipe, heading, length, coverage = m["ipe"], m["heading_error"], m["path_length"], m["coverage"]
    if q.use_direct and ipe <= q.ipe_max and heading <= q.heading_max:
        return "direct path"
    if (q.use_focal and m["centroid_distance"] < R * q.centroid_max_pct / 100
            and m["goal_distance"] < q.goal_distance_max_pct / 100 * R
            and q.focal_min_distance < length < q.focal_max_distance):
        return "focal search"
    if (q.use_directed and m["corridor_share"] >= q.corridor_min_pct / 100 and ipe <= q.corridor_ipe_max
            and length < q.directed_max_distance):
        return "directed search"
    if q.use_indirect and ipe < q.ipe_indirect_max and heading < q.heading_indirect_max:
        return "indirect search"
    if (q.use_semi_focal and m["centroid_distance"] < R * q.semi_centroid_max_pct / 100
            and m["goal_distance"] < q.semi_goal_distance_max_pct / 100 * R
            and q.semi_focal_min_distance < length < q.semi_focal_max_distance):
        return "semi-focal search"
    if (q.use_chaining and m["annulus_share"] > q.annulus_min_pct / 100 and m["quadrants"] >= q.chaining_quadrants
            and coverage < q.chaining_max_coverage):
        return "chaining"
    if (q.use_scanning and q.scanning_coverage[0] <= coverage < q.scanning_coverage[1]
            and m["centre_distance"] <= q.scanning_centre_max_pct / 100 * R):
        return "scanning"
    if (q.use_thigmotaxis and m["full_thigmo_share"] >= q.thigmo_full_min_pct / 100
            and m["small_thigmo_share"] >= q.thigmo_small_min_pct / 100 and length > q.thigmo_min_distance):
        return "thigmotaxis"
    if q.use_random and coverage >= q.random_min_coverage:
        return "random"
    return "not recognised"


def pool_geometry(width: float, depth: float, goal: tuple[float, float, float],
                  pool_diameter: float = POOL_DIAMETER) -> PathfinderGeometry:
    """The geometry of a room and goal (x m, y m, radius m) on Pathfinder's pool (:func:`to_pool`). The goal's
    centre and diameter are rounded to 0.01 units (0.3 mm in the default room): the values typed into
    Pathfinder's window, so that both judge against the same goal."""
    gx, gy = to_pool(goal[0], goal[1], width, depth, pool_diameter)
    diameter = 2 * goal[2] * room_scale(width, depth, pool_diameter)
    return PathfinderGeometry((round(float(gx), 2), round(float(gy), 2)), round(diameter, 2), pool_diameter)

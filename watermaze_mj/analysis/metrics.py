"""The water-maze measures labs use, per trajectory, and a search-strategy classifier.

A trajectory here is a :class:`Track`: time-stamped positions (t s, x m, y m),
what tracking software exports (:mod:`~watermaze_mj.analysis.export` writes
them in Pathfinder's and Rtrack's layouts). An
:class:`~watermaze_mj.analysis.episodes.Episode` becomes one with
:func:`track_of`: within each move the robot first turns in place (it stays
at the move's start for ``|turn| / turn_rate`` seconds, at most the move's
time), then drives in a straight line to the move's end for the rest of the
move's simulated time. Tracks are resampled every ``dt`` seconds (0.05 s by
default) before time shares are taken, so every measure is a time average
whatever the source's sampling.

Measures (:func:`track_metrics`; distances in metres, times in seconds):

============================  ===============================================
``latency_s``                 duration of the track (escape latency)
``path_length``               length of the polyline
``proximity``                 mean distance to the goal centre over time
                              (Gallagher et al. 1993)
``cumulative_search_error``   integral of the distance to the goal over time,
                              minus that of the ideal path (straight at the
                              drive speed from the start to the goal's edge),
                              m s (Gallagher's corrected cumulative proximity)
``excess_proximity``          ``proximity`` minus the ideal path's mean
                              distance: 0 for the ideal path
``heading_error``             degrees between the start-to-goal direction and
                              the start to the first point ``heading_distance``
                              from the start (Wintrack's initial error)
``corridor_share``            share of the path length inside the corridor of
                              width ``corridor_width`` along the straight line
                              from the start to the goal (Whishaw 1985)
``quadrant_shares``           time shares in the four quadrants about the room
                              centre, (NE, NW, SW, SE); ``target_share`` is
                              that of the goal's quadrant
``crossings``                 entries into the goal's circle
``wall_share``                time share within ``wall_zone`` of a wall
                              (``near_wall_share``: within ``near_wall_zone``)
``annulus_share``             time share at the goal's distance from the room
                              centre, +- ``annulus_half_width``
``coverage``                  share of the room's ``cell`` x ``cell`` squares
                              the path passes through
``centroid_distance``         mean distance to the track's own centroid
``centre_distance``           mean distance to the room centre
``quadrants_visited``         quadrants with any time in them
``goal_heading_share``        share of the path length moving within
                              ``heading_corridor`` degrees of the goal
``straightness``              share of successive ``chord`` pieces of path
                              turning by at most 10 degrees
============================  ===============================================

Strategies (:func:`classify`) follow the ordered rules of Pathfinder (Cooke et
al. 2020, F1000Research 8:1521): the first rule that holds names the track.
Pathfinder's zones are fractions of the pool's radius (its IPE and path-length
limits are absolute, in its units: docs/export.md); here every threshold
scales with ``R``, the radius of a circle with the room's area (about 5.05 m
for 10 x 8 m), and every threshold is a field of :class:`StrategyRules`:

1. **direct path**: ``cumulative_search_error <= direct_cse * R^2 / v`` (``v``
   the drive speed) and ``heading_error <= direct_heading``;
2. **focal search**: ``centroid_distance <= focal_centroid * R``,
   ``proximity <= focal_proximity * R`` and ``path_length`` within
   ``focal_length * R``;
3. **directed search**: ``goal_heading_share >= directed_share`` and
   ``path_length <= directed_length * R``;
4. **chaining**: ``annulus_share >= chaining_share``, at least
   ``chaining_quadrants`` quadrants visited and ``coverage < chaining_coverage``;
5. **thigmotaxis**: ``wall_share >= thigmotaxis_share`` and
   ``near_wall_share >= thigmotaxis_near_share``;
6. **scanning**: ``coverage`` within ``scanning_coverage``,
   ``centre_distance <= scanning_centre * R`` and ``straightness >=
   scanning_straightness`` (the share of successive 0.5 m pieces of path,
   one move, whose headings differ by at most 10 degrees: a scan runs in
   straight legs);
7. **random**: ``coverage >= random_coverage``;

else **not recognised**. Two changes to Pathfinder's rules, both because
the robot's tracks are short (at most 50 moves of 0.5 m) and its walls are
straight: thigmotaxis is tested before scanning (a wall-hugging track has
scanning's coverage), and scanning needs straight legs (otherwise a 50-move
random walk, which covers well under Pathfinder's 35 %, would be scanning).

These robot-scaled rules are the default. ``episode_metrics(..., rules="pathfinder")`` applies
jsl-pathfinder 1.5.0's own rules instead, unchanged, with its "indirect search", to the episode as
``watermaze export --format pathfinder`` writes it (:mod:`~watermaze_mj.analysis.pathfinder`,
docs/export.md): they agree with the tool itself on every one of 300 exported episodes
(``tests/test_pathfinder.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import Config, MetricSettings, PathfinderRules, StrategyRules, check_choice
from ..errors import InputError
from .pathfinder import (FRAME_RATE, fixed_rate, pathfinder_classify, pathfinder_measures,
                         pool_geometry, to_pool)

STRATEGIES = ("direct path", "focal search", "directed search", "chaining", "thigmotaxis", "scanning", "random",
              "not recognised")
QUADRANTS = ("NE", "NW", "SW", "SE")


@dataclass(frozen=True)
class Arena:
    """The room and the goal a track is judged against."""

    width: float  # m
    depth: float  # m
    goal: tuple[float, float, float]  # (x m, y m, radius m): the platform, or its former place in a probe
    drive_speed: float = 1.0  # m/s, for the ideal path
    turn_rate: float = 4.0  # rad/s, for turning in place (track_of)

    @classmethod
    def of(cls, cfg: Config, goal: tuple[float, float, float] | None = None) -> "Arena":
        pl = cfg.platform
        return cls(cfg.room.width, cfg.room.depth, goal or (pl.x, pl.y, pl.radius), cfg.motion.drive_speed,
                   cfg.motion.turn_rate)

    @property
    def centre(self) -> tuple[float, float]:
        return self.width / 2, self.depth / 2

    @property
    def radius(self) -> float:
        """R: the radius of a circle with the room's area (Pathfinder's thresholds scale with it)."""
        return math.sqrt(self.width * self.depth / math.pi)

    def quadrant(self, x, y) -> np.ndarray:
        """Quadrant index 0..3 (:data:`QUADRANTS`) of points about the room centre."""
        cx, cy = self.centre
        east, north = np.asarray(x) >= cx, np.asarray(y) >= cy
        return np.where(north, np.where(east, 0, 1), np.where(east, 3, 2))


@dataclass(frozen=True)
class Track:
    """Time-stamped positions: t (n,) s non-decreasing, x and y (n,) m."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray

    def __post_init__(self):
        t, x, y = (np.asarray(a, np.float64) for a in (self.t, self.x, self.y))
        if not (t.ndim == x.ndim == y.ndim == 1 and len(t) == len(x) == len(y) >= 1):
            raise InputError(f"a track needs t, x, y of one length >= 1, got shapes {t.shape}, {x.shape}, {y.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise InputError("a track's t, x and y must be finite")
        if np.any(np.diff(t) < 0):
            raise InputError("a track's times must not decrease")
        object.__setattr__(self, "t", t), object.__setattr__(self, "x", x), object.__setattr__(self, "y", y)

    def resampled(self, dt: float) -> "Track":
        """Positions every ``dt`` seconds from the start (and at the end), linearly interpolated."""
        if len(self.t) < 2 or self.t[-1] == self.t[0]:
            return self
        ts = np.arange(self.t[0], self.t[-1], dt)
        ts = np.append(ts, self.t[-1]) if ts[-1] < self.t[-1] else ts
        # np.interp needs increasing xp: a repeated time (a jump) keeps its last position
        keep = np.r_[np.diff(self.t) > 0, True]
        return Track._checked(ts, np.interp(ts, self.t[keep], self.x[keep]), np.interp(ts, self.t[keep], self.y[keep]))

    @classmethod
    def _checked(cls, t: np.ndarray, x: np.ndarray, y: np.ndarray) -> "Track":
        """A track of float64 arrays that hold the rules already (made from a track that was checked)."""
        out = object.__new__(cls)
        object.__setattr__(out, "t", t), object.__setattr__(out, "x", x), object.__setattr__(out, "y", y)
        return out


def track_of(episode, arena: Arena, turns_deg) -> Track:
    """The track of an episode (module docstring): turn in place, then a straight drive, per move."""
    poses = np.asarray(episode.poses)
    n = len(episode.actions)
    if n == 0:
        return Track([0.0], poses[:1, 0], poses[:1, 1])
    turn = np.abs(np.radians(np.asarray(turns_deg, float))[np.asarray(episode.actions)])
    move_t = np.asarray(episode.sim_time, float)
    turn_t = np.minimum(turn / arena.turn_rate, move_t)
    ends = np.concatenate([[0.0], np.cumsum(move_t)])
    # per move: (start of move, at start), (end of turn, at start), (end of move, at end)
    t = np.column_stack([ends[:-1], ends[:-1] + turn_t]).ravel()
    x = np.repeat(poses[:-1, 0], 2)
    y = np.repeat(poses[:-1, 1], 2)
    return Track(np.append(t, ends[-1]), np.append(x, poses[-1, 0]), np.append(y, poses[-1, 1]))


def _dense(track: Track, step: float = 0.02, pieces: tuple | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points every ``step`` metres along the polyline (the midpoints of equal pieces of each
    segment), and each point's share of the length. ``pieces``: the track's ``(dx, dy, hypot(dx, dy))``,
    where the caller has them."""
    dx, dy, seg = pieces if pieces is not None else _pieces(track)
    moving = np.flatnonzero(seg > 0)
    if not len(moving):
        return track.x[:1], track.y[:1], np.ones(1)
    k = np.maximum(1, np.ceil(seg[moving] / step).astype(int))
    i = np.repeat(moving, k)  # the segment of each point
    j = np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k)  # its index within the segment
    f = (j + 0.5) / np.repeat(k, k)
    w = np.repeat(seg[moving] / k, k)
    return track.x[i] + f * dx[i], track.y[i] + f * dy[i], w / w.sum()


def _pieces(track: Track) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The track's segments: ``dx``, ``dy`` and their lengths."""
    dx, dy = np.diff(track.x), np.diff(track.y)
    return dx, dy, np.hypot(dx, dy)


def track_metrics(track: Track, arena: Arena, settings: MetricSettings = MetricSettings()) -> dict:
    """The measures of the module docstring, as a flat dict (quadrant shares as four keys)."""
    s = settings
    gx, gy, gr = arena.goal
    cx, cy = arena.centre
    x0, y0 = float(track.x[0]), float(track.y[0])
    r = track.resampled(s.dt)
    dist = np.hypot(r.x - gx, r.y - gy)
    T = float(r.t[-1] - r.t[0])
    w_t = _time_weights(r.t)
    proximity = float(np.sum(w_t * dist)) if T > 0 else float(dist[0])
    # the ideal path: straight from the start to the goal's edge at the drive speed
    d0 = math.hypot(x0 - gx, y0 - gy)
    ideal_T = max(d0 - gr, 0.0) / arena.drive_speed
    ideal_integral = (d0 + min(gr, d0)) / 2 * ideal_T
    integral = proximity * T
    ideal_mean = (d0 + min(gr, d0)) / 2 if ideal_T > 0 else d0
    pieces = dxs, dys, seg = _pieces(track)
    length = float(np.sum(seg))
    px, py, w_l = _dense(track, pieces=pieces)
    # initial heading error
    away = np.hypot(track.x - x0, track.y - y0)
    far = np.flatnonzero(away >= s.heading_distance)
    if far.size and d0 > 0:
        k = far[0]
        a = math.atan2(track.y[k] - y0, track.x[k] - x0) - math.atan2(gy - y0, gx - x0)
        heading_error = abs(math.degrees((a + math.pi) % (2 * math.pi) - math.pi))
    else:
        heading_error = float("nan")
    # Whishaw's corridor: inside the strip from the start to the goal centre
    ux, uy = (gx - x0) / d0 if d0 else 0.0, (gy - y0) / d0 if d0 else 0.0
    along = (px - x0) * ux + (py - y0) * uy
    across = np.abs(-(px - x0) * uy + (py - y0) * ux)
    in_corridor = (across <= s.corridor_width / 2) & (along >= -s.corridor_width / 2) & (along <= d0 + gr)
    # moving towards the goal
    to_goal = np.arctan2(gy - track.y[:-1], gx - track.x[:-1])
    off = np.abs((np.arctan2(dys, dxs) - to_goal + math.pi) % (2 * math.pi) - math.pi)
    goal_heading_share = float(seg[off <= math.radians(s.heading_corridor)].sum() / seg.sum()) if seg.sum() else 0.0
    straightness = _straightness(px, py, w_l * length, s.chord)
    # zones
    wall = np.minimum.reduce([r.x, r.y, arena.width - r.x, arena.depth - r.y])
    ring = np.abs(np.hypot(r.x - cx, r.y - cy) - math.hypot(gx - cx, gy - cy))
    quad = arena.quadrant(r.x, r.y)
    shares = np.array([np.sum(w_t[quad == q]) for q in range(4)]) if T > 0 else np.eye(4)[quad[0]]
    ex, ey = np.r_[x0, px, track.x[-1]], np.r_[y0, py, track.y[-1]]  # the ends too: a path may stop on the edge
    inside = np.hypot(ex - gx, ey - gy) <= gr * (1 + 1e-9)
    crossings = int(np.sum(inside[1:] & ~inside[:-1]))
    cells_x, cells_y = max(1, int(round(arena.width / s.cell))), max(1, int(round(arena.depth / s.cell)))
    ix = np.clip((px / arena.width * cells_x).astype(int), 0, cells_x - 1)
    iy = np.clip((py / arena.depth * cells_y).astype(int), 0, cells_y - 1)
    coverage = len(np.unique(ix * cells_y + iy)) / (cells_x * cells_y)  # the cells visited
    mean_t = (lambda v: float(np.sum(w_t * v)) if T > 0 else float(v[0]))  # noqa: E731
    out = {
        "latency_s": T, "path_length": length, "proximity": proximity,
        "cumulative_search_error": integral - ideal_integral, "excess_proximity": proximity - ideal_mean,
        "heading_error": heading_error, "corridor_share": float(np.sum(w_l[in_corridor])),
        "target_share": float(shares[int(arena.quadrant(gx, gy))]), "crossings": crossings,
        "wall_share": mean_t(wall <= s.wall_zone), "near_wall_share": mean_t(wall <= s.near_wall_zone),
        "annulus_share": mean_t(ring <= s.annulus_half_width), "coverage": coverage,
        "centroid_distance": mean_t(np.hypot(r.x - mean_t(r.x), r.y - mean_t(r.y))),
        "centre_distance": mean_t(np.hypot(r.x - cx, r.y - cy)), "quadrants_visited": int(np.sum(shares > 0)),
        "goal_heading_share": goal_heading_share, "straightness": straightness,
    }
    out.update({f"quadrant_{q}": float(v) for q, v in zip(QUADRANTS, shares)})
    return out


def _straightness(px: np.ndarray, py: np.ndarray, seg_len: np.ndarray, chord: float) -> float:
    """Share of successive ``chord``-long pieces of the path whose headings differ by at most 10 degrees."""
    s = np.cumsum(seg_len) - seg_len / 2  # arc length of each dense point
    if len(s) < 2 or s[-1] < 2 * chord:
        return 1.0
    marks = np.arange(0.0, s[-1], chord)
    x, y = np.interp(marks, s, px), np.interp(marks, s, py)
    h = np.arctan2(np.diff(y), np.diff(x))
    turn = np.abs((np.diff(h) + math.pi) % (2 * math.pi) - math.pi)
    return float(np.mean(turn <= math.radians(10.0))) if len(turn) else 1.0


def _time_weights(t: np.ndarray) -> np.ndarray:
    """Trapezoid weights of samples at times t, summing to 1 (for time averages)."""
    if len(t) < 2 or t[-1] == t[0]:
        return np.full(len(t), 1.0 / len(t))
    d = np.diff(t)
    w = np.zeros(len(t))
    w[:-1] += d / 2
    w[1:] += d / 2
    return w / w.sum()


def classify(m: dict, arena: Arena, rules: StrategyRules = StrategyRules()) -> str:
    """The search strategy of a track's measures ``m`` (:func:`track_metrics`): one of :data:`STRATEGIES`."""
    R, q = arena.radius, rules
    if m["cumulative_search_error"] <= q.direct_cse * R * R / arena.drive_speed and m["heading_error"] <= q.direct_heading:
        return "direct path"
    if (m["centroid_distance"] <= q.focal_centroid * R and m["proximity"] <= q.focal_proximity * R
            and q.focal_length[0] * R <= m["path_length"] <= q.focal_length[1] * R):
        return "focal search"
    if m["goal_heading_share"] >= q.directed_share and m["path_length"] <= q.directed_length * R:
        return "directed search"
    if (m["annulus_share"] >= q.chaining_share and m["quadrants_visited"] >= q.chaining_quadrants
            and m["coverage"] < q.chaining_coverage):
        return "chaining"
    if m["wall_share"] >= q.thigmotaxis_share and m["near_wall_share"] >= q.thigmotaxis_near_share:
        return "thigmotaxis"
    if (q.scanning_coverage[0] <= m["coverage"] < q.scanning_coverage[1] and m["centre_distance"] <= q.scanning_centre * R
            and m["straightness"] >= q.scanning_straightness):
        return "scanning"
    if m["coverage"] >= q.random_coverage:
        return "random"
    return "not recognised"


RULE_SETS = ("robot", "pathfinder")
"""The rule sets of :func:`episode_metrics`: ``robot`` (:class:`StrategyRules`, the default) and
``pathfinder`` (:class:`~watermaze_mj.analysis.pathfinder.PathfinderRules`, docs/export.md)."""


def episode_metrics(episode, cfg: Config, goal: tuple[float, float, float] | None = None,
                    settings: MetricSettings | None = None,
                    rules: StrategyRules | PathfinderRules | str = "robot") -> dict:
    """Escape latency in moves and the measures of :func:`track_metrics` of one episode, with its strategy.

    ``settings``: the measures' settings (default the config's ``[metrics]``). ``rules``: ``"robot"`` (the
    config's ``[strategy]``: the robot-scaled rules of the module docstring, the default) or a
    :class:`StrategyRules`, or ``"pathfinder"`` (the config's ``[pathfinder]``) / a
    :class:`~watermaze_mj.analysis.pathfinder.PathfinderRules`: jsl-pathfinder 1.5.0's rules on the
    episode as exported for it (10 Hz, the room on a 300-unit pool), whose measures are added with the
    prefix ``pf_`` and whose label (one of ``PATHFINDER_STRATEGIES``, "indirect search" among them) is
    ``strategy``."""
    settings = cfg.metrics if settings is None else settings
    if isinstance(rules, str):
        check_choice("strategy rule set", rules, RULE_SETS)
        rules = cfg.strategy if rules == "robot" else cfg.pathfinder
    arena = Arena.of(cfg, goal)
    track = track_of(episode, arena, cfg.motion.turns)
    m = track_metrics(track, arena, settings)
    out = {"moves": int(episode.moves), "success": bool(episode.success), **m}
    if isinstance(rules, PathfinderRules):
        t, x, y = fixed_rate(track.t, track.x, track.y, FRAME_RATE)
        geo = pool_geometry(arena.width, arena.depth, arena.goal)
        pm = pathfinder_measures(t, *to_pool(x, y, arena.width, arena.depth), geo)
        return {**out, **{f"pf_{k}": v for k, v in pm.items()}, "strategy": pathfinder_classify(pm, geo, rules)}
    return {**out, "strategy": classify(m, arena, rules)}

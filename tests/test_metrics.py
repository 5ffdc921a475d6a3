"""Water-maze measures on hand-computable tracks, and the strategy classifier on synthetic tracks of known kind."""

import math

import numpy as np
import pytest

from watermaze_mj import Config
from watermaze_mj.analysis.episodes import Episode
from watermaze_mj.analysis.metrics import (
    Arena,
    StrategyRules,
    Track,
    classify,
    episode_metrics,
    track_metrics,
    track_of,
)

CFG = Config.default()
ARENA = Arena.of(CFG)  # 10 x 8 m, platform (7.5, 6.0) r 0.8, 1 m/s
GX, GY, GR = ARENA.goal


def polyline(points, speed=1.0):
    """A track along the points at constant speed."""
    p = np.asarray(points, float)
    t = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T) / speed)])
    return Track(t, p[:, 0], p[:, 1])


def straight_to_goal(start=(2.0, 2.0)):
    d = math.hypot(GX - start[0], GY - start[1])
    f = (d - GR) / d
    return polyline([start, (start[0] + f * (GX - start[0]), start[1] + f * (GY - start[1]))])


def wall_following():
    m = 0.5  # the robot keeps 0.38-0.40 m off the walls, and follows them a little further in
    return polyline([(m, 4.0), (m, 8 - m), (10 - m, 8 - m), (10 - m, m), (m, m), (m, 3.5)])


def spiral_round_goal(turns=3.0, r_max=1.6):
    a = np.linspace(0, 2 * math.pi * turns, 400)
    r = 0.2 + (r_max - 0.2) * a / a[-1]
    return polyline(np.column_stack([GX - 0.3 + r * np.cos(a), GY - 0.3 + r * np.sin(a)])[::-1])


def zigzag_scan():
    pts, y = [], 2.2
    for k in range(6):
        xs = (2.5, 7.0) if k % 2 == 0 else (7.0, 2.5)
        pts += [(xs[0], y), (xs[1], y)]
        y += 0.7
    return polyline(pts)


def random_walk(seed=0, moves=50):
    """The robot's random policy without walls: a 0.5 m move after a turn of -30..30 degrees, bouncing off
    0.4 m from the walls."""
    rng = np.random.default_rng(seed)
    x, y, h = 5.0, 4.0, rng.uniform(-math.pi, math.pi)
    pts = [(x, y)]
    for _ in range(moves):
        h += math.radians(rng.choice([30, 15, 0, -15, -30]))
        nx, ny = x + 0.5 * math.cos(h), y + 0.5 * math.sin(h)
        if not (0.4 <= nx <= 9.6 and 0.4 <= ny <= 7.6):
            h += math.pi / 2 + rng.uniform(0, math.pi)
            continue
        x, y = nx, ny
        pts.append((x, y))
    return polyline(pts)


def circle_at_goal_distance():
    cx, cy = ARENA.centre
    rho = math.hypot(GX - cx, GY - cy)
    a = np.linspace(0.2, 0.2 + 2 * math.pi * 0.9, 300)
    return polyline(np.column_stack([cx + rho * np.cos(a), cy + rho * np.sin(a) * 0.999]))


def directed_approach():
    """Sets off at right angles to the goal, then heads for it in a gently wavy line."""
    x0, y0 = 1.0, 1.0
    d = math.hypot(GX - x0, GY - y0)
    ux, uy = (GX - x0) / d, (GY - y0) / d
    bx, by = x0 + 1.0 * uy, y0 - 1.0 * ux  # 1 m at right angles first
    s = np.linspace(0, 1, 200)
    d1 = math.hypot(GX - bx, GY - by) - GR
    vx, vy = (GX - bx) / (d1 + GR), (GY - by) / (d1 + GR)
    wobble = 0.25 * np.sin(s * 2 * math.pi * 2)
    wavy = np.column_stack([bx + s * d1 * vx - wobble * vy, by + s * d1 * vy + wobble * vx])
    return polyline(np.vstack([[(x0, y0)], wavy]))


@pytest.mark.parametrize("make,kind", [
    (straight_to_goal, "direct path"),
    (lambda: straight_to_goal((1.0, 7.0)), "direct path"),
    (wall_following, "thigmotaxis"),
    (spiral_round_goal, "focal search"),
    (zigzag_scan, "scanning"),
    (circle_at_goal_distance, "chaining"),
    (directed_approach, "directed search"),
])
def test_synthetic_tracks_of_known_kind_are_named_correctly(make, kind):
    m = track_metrics(make(), ARENA)
    assert classify(m, ARENA) == kind, {k: round(v, 3) if isinstance(v, float) else v for k, v in m.items()}


@pytest.mark.parametrize("seed", range(10))
def test_random_walks_are_random(seed):
    m = track_metrics(random_walk(seed), ARENA)
    assert classify(m, ARENA) == "random", m


def test_straight_line_measures_by_hand():
    tr = straight_to_goal((2.0, 2.0))
    m = track_metrics(tr, ARENA)
    d0 = math.hypot(GX - 2, GY - 2)
    assert m["path_length"] == pytest.approx(d0 - GR)
    assert m["latency_s"] == pytest.approx(d0 - GR)
    assert m["proximity"] == pytest.approx((d0 + GR) / 2, rel=1e-3)
    assert m["excess_proximity"] == pytest.approx(0.0, abs=2e-3)
    assert m["cumulative_search_error"] == pytest.approx(0.0, abs=0.01)
    assert m["heading_error"] == pytest.approx(0.0, abs=1e-9)
    assert m["corridor_share"] == pytest.approx(1.0)
    assert m["crossings"] == 1  # it ends on the platform's edge
    # from (2, 2) towards (7.5, 6) (slope 8/11) the line meets y = 4 at x = 4.75 (SW -> NW), x = 5 at
    # y = 4 + 0.25 * 8/11 (NW -> NE)
    length = d0 - GR
    # (time shares come from samples every 0.05 s: resolution 0.05 s / 6.0 s per boundary)
    assert m["quadrant_SW"] == pytest.approx(math.hypot(2.75, 2) / length, abs=0.01)
    assert m["quadrant_NW"] == pytest.approx(math.hypot(0.25, 0.25 * 8 / 11) / length, abs=0.01)
    assert m["quadrant_SE"] == 0.0
    assert sum(m[f"quadrant_{q}"] for q in ("NE", "NW", "SW", "SE")) == pytest.approx(1.0)


def test_quadrants_crossings_and_heading_error_by_hand():
    # a square loop about the room centre, once round: a quarter of the time in each quadrant
    loop = polyline([(3, 2), (7, 2), (7, 6), (3, 6), (3, 2)])
    m = track_metrics(loop, ARENA)
    for q in ("NE", "NW", "SW", "SE"):
        assert m[f"quadrant_{q}"] == pytest.approx(0.25, abs=0.01)
    assert m["quadrants_visited"] == 4
    assert m["heading_error"] == pytest.approx(abs(math.degrees(0.0 - math.atan2(GY - 2, GX - 3))), abs=1e-6)
    # through the platform and back out twice: two crossings
    through = polyline([(5.5, 6.0), (9.5, 6.0), (5.5, 6.0)])
    assert track_metrics(through, ARENA)["crossings"] == 2
    assert track_metrics(polyline([(1, 1), (2, 1)]), ARENA)["crossings"] == 0


def test_episode_tracks_turn_in_place_then_drive():
    turns = CFG.motion.turns  # action 0 turns 30 degrees
    poses = np.array([[1.0, 1.0, 0.0], [1.0 + 0.5 * math.cos(math.radians(30)), 1.0 + 0.25, math.radians(30)]])
    turn_t = math.radians(30) / CFG.motion.turn_rate
    ep = Episode(poses, np.array([3, 4]), np.array([0]), np.array([False]), np.array([False]),
                 np.array([turn_t + 0.5]), 50)
    tr = track_of(ep, ARENA, turns)
    np.testing.assert_allclose(tr.t, [0.0, turn_t, turn_t + 0.5])
    np.testing.assert_allclose(tr.x, [1.0, 1.0, poses[1, 0]])
    m = episode_metrics(ep, CFG)
    assert m["moves"] == 50 and m["success"] is False and m["path_length"] == pytest.approx(0.5)
    assert m["latency_s"] == pytest.approx(turn_t + 0.5)


def test_rules_are_configurable_and_checked():
    m = track_metrics(zigzag_scan(), ARENA)
    assert classify(m, ARENA, StrategyRules(scanning_straightness=1.01)) == "random"
    with pytest.raises(ValueError, match="unknown strategy rule 'direct'; choose from"):
        StrategyRules.from_dict({"direct": 1})
    assert StrategyRules.from_dict({"focal_length": [1, 2]}).focal_length == (1, 2)


def test_bad_tracks_say_why():
    with pytest.raises(ValueError, match="times must not decrease"):
        Track([0, 2, 1], [0, 0, 0], [0, 0, 0])
    with pytest.raises(ValueError, match="one length"):
        Track([0, 1], [0], [0, 0])

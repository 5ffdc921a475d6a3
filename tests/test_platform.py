"""The platform is checked continuously: a move that crosses it ends on it."""

import math

import numpy as np
import pytest

PX, PY, R = 7.5, 6.0, 0.8


@pytest.mark.parametrize("chord", [0.0, 0.4, 0.7, 0.78])
def test_a_move_that_crosses_the_platform_ends_on_it(maze, chord):
    # start 0.3 m before the platform's edge along a line `chord` m from its centre, heading east
    x0 = PX - math.sqrt(R**2 - chord**2) - 0.3
    maze.reset(pose=(x0, PY + chord, 0.0), observe=False)
    res = maze.move(2)
    assert res.on_platform
    assert not res.avoided
    x, y, _ = res.pose
    assert math.hypot(x - PX, y - PY) <= R
    assert x - x0 < 0.5 - 0.1  # it stopped early, on entering


def test_a_move_that_misses_does_not_end_on_it(maze):
    maze.reset(pose=(PX - 1.2, PY + 0.85, 0.0), observe=False)
    res = maze.move(2)
    assert not res.on_platform


def test_random_starts_are_off_the_platform_and_away_from_walls(maze):
    for _ in range(2000):
        x, y, h = maze.random_pose()
        assert 0.5 <= x <= 9.5 and 0.5 <= y <= 7.5
        assert math.hypot(x - PX, y - PY) > R
        assert -math.pi <= h < math.pi


def _detections(maze, starts, actions, event_driven):
    """Where each move's controller first found the robot on the platform ((x, y) or None)."""
    robot = maze.batch.locomotion.controllers[0]
    robot.event_driven = event_driven
    found = []
    reach2 = maze.config.platform.reach ** 2
    try:
        for start, action in zip(starts, actions):
            maze.reset(pose=start, observe=False)
            robot.blocks = []  # where the robot was at the end of each block
            res = maze.move(action)
            on = [(x, y) for _, x, y, _, _ in robot.blocks if (x - PX) ** 2 + (y - PY) ** 2 <= reach2]
            found.append(on[0] if on else None)
            assert res.on_platform == (found[-1] is not None)
    finally:
        robot.blocks = None
        robot.event_driven = True
    return found


@pytest.mark.slow
def test_the_platform_is_detected_within_a_centimetre_of_where_per_step_checking_detects_it(maze):
    """Event-driven blocks end before the platform's edge could be reached: 300 moves from starts around the
    platform (0.05-0.9 m outside its edge, any heading, any action) find it, or miss it, as the per-step
    controller does, and where they find it lies within 1 cm of the per-step controller's point."""
    rng = np.random.default_rng(8)
    starts = []
    for _ in range(300):
        bearing, gap = rng.uniform(-math.pi, math.pi), rng.uniform(0.05, 0.9)
        x, y = PX + (R + gap) * math.cos(bearing), PY + (R + gap) * math.sin(bearing)
        towards = math.atan2(PY - y, PX - x)
        starts.append((x, y, towards + rng.uniform(-0.9, 0.9)))
    actions = rng.integers(5, size=300).tolist()
    new = _detections(maze, starts, actions, True)
    ref = _detections(maze, starts, actions, False)
    assert [p is None for p in new] == [p is None for p in ref]
    pairs = [(a, b) for a, b in zip(new, ref) if a is not None]
    assert len(pairs) >= 100
    apart = max(math.hypot(a[0] - b[0], a[1] - b[1]) for a, b in pairs)
    print(f"{len(pairs)} of 300 moves found the platform; the event-driven point within {apart * 1000:.1f} mm "
          f"of the per-step one")
    assert apart <= 0.01


@pytest.mark.parametrize("sim", ["physics", "kinematic"])
def test_body_detection_counts_the_footprint_centre_detection_the_centre(sim):
    """Hand-placed poses a centimetre inside and outside each reading's edge (radius 0.8 for the centre,
    0.8 + the robot's 0.17 for the body), read by the infrared sensor and by the batch's check."""
    from watermaze_mj import Config, WaterMaze
    from watermaze_mj.config import ROBOT_RADIUS

    for detection, reach in (("centre", R), ("body", R + ROBOT_RADIUS)):
        cfg = Config.default().replace(platform={"detection": detection})
        assert cfg.platform.reach == pytest.approx(reach)
        with WaterMaze(cfg, seed=0, sim=sim) as maze:
            for distance, inside in ((reach - 0.01, True), (reach + 0.01, False)):
                for bearing in (0.0, 2.0, -2.5):
                    pose = (PX + distance * math.cos(bearing), PY + distance * math.sin(bearing), 0.3)
                    maze.reset(pose=pose, observe=False)
                    assert maze.on_platform == inside, (detection, distance, bearing)
                    assert bool(maze.batch.on_platform()[0]) == inside
            # a move towards the platform from 0.3 m outside its reach ends on it where the reading detects
            # it (the kinematic move at its reach; under physics the wheels brake on within 0.1 m)
            maze.reset(pose=(PX - reach - 0.3, PY, 0.0), observe=False)
            res = maze.move(2)
            assert res.on_platform and reach - 0.1 <= math.hypot(res.pose[0] - PX, res.pose[1] - PY) <= reach


def test_the_robot_s_footprint_is_the_model_s_chassis(maze):
    from watermaze_mj.config import ROBOT_RADIUS

    assert float(maze.model.geom("chassis").size[0]) == ROBOT_RADIUS == maze.batch.radius

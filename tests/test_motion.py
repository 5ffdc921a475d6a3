"""The motion primitive under physics: turn, then 0.5 m, measured from the simulation state."""

import math

import numpy as np
import pytest

from watermaze_mj.robot import wrap

TURNS = (30, 15, 0, -15, -30)


def open_floor_poses(n, seed):
    """Poses at least 1 m from every wall and 1.5 m from the platform's centre: no avoidance, no platform."""
    rng = np.random.default_rng(seed)
    poses = []
    while len(poses) < n:
        x, y = rng.uniform(1.0, 9.0), rng.uniform(1.0, 7.0)
        if math.hypot(x - 7.5, y - 6.0) > 2.4:
            poses.append((x, y, rng.uniform(-math.pi, math.pi)))
    return poses


def test_each_action_turns_then_drives_half_a_metre(maze):
    worst = dict(heading=0.0, distance=0.0, drift=0.0)
    for pose in open_floor_poses(50, seed=1):
        for action, turn in enumerate(TURNS):
            maze.reset(pose=pose, observe=False)
            res = maze.move(action)
            assert not res.avoided and not res.on_platform and not res.timed_out
            want = pose[2] + math.radians(turn)
            dx, dy = res.pose[0] - pose[0], res.pose[1] - pose[1]
            along = dx * math.cos(want) + dy * math.sin(want)
            across = -dx * math.sin(want) + dy * math.cos(want)
            worst["heading"] = max(worst["heading"], abs(math.degrees(wrap(res.pose[2] - want))))
            worst["distance"] = max(worst["distance"], abs(along - 0.5))
            worst["drift"] = max(worst["drift"], abs(across))
    print(f"worst over 250 moves: heading {worst['heading']:.3f} deg, distance {worst['distance'] * 1000:.1f} mm, "
          f"drift {worst['drift'] * 1000:.1f} mm")
    assert worst["heading"] < 1.0
    assert worst["distance"] < 0.02
    assert worst["drift"] < 0.02


def test_pose_is_read_from_the_simulation(maze):
    maze.reset(pose=(3.0, 2.0, 1.0), observe=False)
    q = maze.data.qpos
    assert (q[0], q[1]) == pytest.approx((3.0, 2.0))
    assert maze.pose[2] == pytest.approx(1.0)


def test_platform_sensor_reads_the_offset_in_the_platforms_frame(maze):
    maze.reset(pose=(7.0, 6.2, 0.0), observe=False)
    np.testing.assert_allclose(maze.data.sensor("platform_pos").data[:2], [-0.5, 0.2], atol=1e-9)
    assert maze.on_platform

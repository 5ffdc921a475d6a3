"""The vectorised kinematic path: its analytic range finder is MuJoCo's, and a batch equals one by one."""

import math

import numpy as np

from watermaze_mj import Config, WaterMaze
from watermaze_mj.robot import KinematicMoves


def test_analytic_ranges_equal_mujocos_rangefinder_sensors():
    maze = WaterMaze(seed=0, sim="physics")
    fast = KinematicMoves(maze.config)
    rng = np.random.default_rng(5)
    worst = 0.0
    for _ in range(300):
        pose = (rng.uniform(0.2, 9.8), rng.uniform(0.2, 7.8), rng.uniform(-math.pi, math.pi))
        obs = maze.reset(pose=pose, observe=False)
        mujoco_ranges = maze.ranges
        ours = fast.ranges(np.array(pose[0]), np.array(pose[1]), np.array(pose[2]))
        worst = max(worst, float(np.abs(ours - mujoco_ranges).max()))
    print(f"\nanalytic vs MuJoCo range finder over 300 poses x 19 rays: max difference {worst:.2e} m")
    assert worst < 1e-6


def test_a_batch_of_moves_equals_the_moves_one_by_one():
    fast = KinematicMoves(Config.default())
    rng = np.random.default_rng(8)
    poses = np.column_stack([rng.uniform(0.45, 9.55, 500), rng.uniform(0.45, 7.55, 500), rng.uniform(-3.1, 3.1, 500)])
    actions = rng.integers(0, 5, 500)
    batch = fast.move(poses, actions)
    for i in range(0, 500, 7):
        one = fast.move(poses[i : i + 1], actions[i : i + 1])
        for b, o in zip(batch, one):
            np.testing.assert_array_equal(b[i : i + 1], o)
    assert batch[1].sum() > 10 and batch[2].sum() > 5  # avoidance and platform both happened


def test_kinematic_maze_moves_are_the_batch_moves():
    maze = WaterMaze(seed=0, sim="kinematic")
    fast = KinematicMoves(maze.config)
    maze.reset(pose=(9.2, 3.0, 0.2), observe=False)
    res = maze.move(2)  # into the east wall: avoidance
    new, avoided, on, _ = fast.move(np.array([[9.2, 3.0, 0.2]]), np.array([2]))
    assert res.avoided and avoided[0] and not on[0]
    np.testing.assert_allclose(res.pose, new[0], atol=1e-9)

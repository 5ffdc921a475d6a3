"""The vectorised kinematic path: its analytic range finder is MuJoCo's, a batch equals one by one, and the numba
kernel equals the numpy implementation it replaced (tests/kinematic_reference.py) bit for bit."""

import math

import numpy as np

from watermaze_mj import Config, WaterMaze
from watermaze_mj.robot import KinematicMoves

from kinematic_reference import NumpyKinematicMoves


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


def test_the_kernel_equals_the_numpy_implementation_bit_for_bit():
    cfg = Config.default()
    fast, reference = KinematicMoves(cfg), NumpyKinematicMoves(cfg)
    rng = np.random.default_rng(21)
    n = 3000
    x, y = rng.uniform(0.45, 9.55, n), rng.uniform(0.45, 7.55, n)
    wall = np.arange(n) % 2 == 0  # half of them within 1 m of a wall: avoidance and its samples
    x = np.where(wall & (np.arange(n) % 4 == 0), np.where(rng.random(n) < 0.5, rng.uniform(0.45, 1.0, n),
                                                          rng.uniform(9.0, 9.55, n)), x)
    y = np.where(wall & (np.arange(n) % 4 == 2), np.where(rng.random(n) < 0.5, rng.uniform(0.45, 1.0, n),
                                                          rng.uniform(7.0, 7.55, n)), y)
    h = np.where(np.arange(n) % 7 == 3, rng.integers(-4, 4, n) * (math.pi / 4), rng.uniform(-math.pi, math.pi, n))
    poses, actions = np.column_stack([x, y, h]), rng.integers(0, 5, n)
    ours, theirs = fast.move(poses, actions), reference.move(poses, actions)
    for a, b in zip(ours, theirs):
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(a, b)
    assert ours[1].sum() > 300 and ours[2].sum() > 20  # avoidance and the platform both happened
    rx, ry, rh = rng.uniform(0.2, 9.8, (40, 9)), rng.uniform(0.2, 7.8, (40, 9)), rng.uniform(-4, 4, (40, 9))
    np.testing.assert_array_equal(fast.ranges_fast(rx, ry, rh), reference.ranges_fast(rx, ry, rh))
    np.testing.assert_array_equal(fast.ranges_fast(rx[0], 3.0, 0.5), reference.ranges_fast(rx[0], 3.0, 0.5))
    axes = np.arange(-8, 8) * (math.pi / 4)  # rays along the walls: divisions by zero
    for args in ((rx, ry, rh), (rx[0], 3.0, 0.5), (np.full(16, 3.0), np.full(16, 2.0), axes)):
        np.testing.assert_array_equal(fast.ranges(*args), reference.ranges(*args))

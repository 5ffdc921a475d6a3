"""WaterMaze's public surface: bad input, determinism, from_config."""

import math

import numpy as np
import pytest

from watermaze_mj import MoveResult, WaterMaze


@pytest.mark.parametrize("action", [-1, 5, 2.0, "2", None, True])
def test_an_action_outside_0_to_4_is_refused(maze, action):
    maze.reset(pose=(5, 4, 0), observe=False)
    with pytest.raises(ValueError, match=r"action must be an integer in 0\.\.4 \(hard left, left, forward, right, hard right\), got"):
        maze.move(action)
    assert maze.pose[:2] == pytest.approx((5, 4))  # nothing moved


@pytest.mark.parametrize("pose,match", [
    ((11.0, 4.0, 0.0), r"pose \(11.0, 4.0, 0.0\) is outside the room: allowed 0.17 <= x <= 9.83"),
    ((5.0, -0.1, 0.0), r"is outside the room"),
    ((0.1, 4.0, 0.0), r"the robot's radius is 0.17 m"),
    ((5.0, 4.0, math.nan), r"pose must be finite"),
    ((5.0, 4.0), r"pose must be \(x m, y m, heading rad\)"),
])
def test_a_pose_outside_the_room_is_refused(maze, pose, match):
    with pytest.raises(ValueError, match=match):
        maze.reset(pose=pose, observe=False)


def test_numpy_integer_actions_are_accepted(maze):
    maze.reset(pose=(5, 4, 0), observe=False)
    assert isinstance(maze.move(np.int64(2)), MoveResult)


def _random_walk(seed, moves=200):
    maze = WaterMaze(seed=seed)
    rng = np.random.default_rng(seed)
    maze.reset(observe=False)
    poses = []
    for _ in range(moves):
        res = maze.move(int(rng.integers(5)))
        poses.append(res.pose)
        if res.on_platform:
            maze.reset(observe=False)
    return np.array(poses)


@pytest.mark.slow
def test_one_seed_gives_bitwise_identical_poses():
    a, b = _random_walk(3), _random_walk(3)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, _random_walk(4))


def test_from_config(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[platform]\nx = 2.0\ny = 2.0\n")
    maze = WaterMaze.from_config(path, seed=1)
    assert maze.platform == (2.0, 2.0, 0.8)
    assert tuple(maze.model.body("platform").pos[:2]) == (2.0, 2.0)


def test_pose_heading_is_wrapped(maze):
    maze.reset(pose=(5, 4, 3 * math.pi), observe=False)
    assert -math.pi <= maze.pose[2] < math.pi


def test_a_closed_maze_refuses_to_work():
    maze = WaterMaze(seed=0, sim="kinematic")
    maze.reset(observe=False)
    maze.close()
    for use in (lambda: maze.move(2), lambda: maze.reset(observe=False), maze.observe, maze.vector):
        with pytest.raises(ValueError, match="this maze is closed"):
            use()

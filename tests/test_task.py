"""The task: starts, what a move earns, when an episode ends; one Task for the runner and Gymnasium."""

import math

import numpy as np
import pytest

from watermaze_mj import Config
from watermaze_mj.task import Task, random_poses, random_start


def test_a_move_earns_the_goal_plus_the_avoidance_and_timeout_punishments():
    task = Task(Config.default().replace(reward={"goal": 2.0, "timeout": -3.0, "avoid": -0.5}))
    assert task.reward(True) == 2.0
    assert task.reward(False, avoided=True) == -0.5
    assert task.reward(False, avoided=True, timed_out=True) == -3.5
    assert task.reward(False) == 0.0


@pytest.mark.parametrize("on,moves,cap,want", [
    (True, 50, 50, (1.0, True, False)),    # the platform on the last move: terminated, not punished
    (False, 50, 50, (-1.0, False, True)),  # the 50th move off the platform: truncated and punished
    (False, 49, 50, (0.0, False, False)),
    (False, 500, None, (0.0, False, False)),  # uncapped (a random walk): never truncated
])
def test_the_cap_truncates_and_punishes_only_off_the_platform(on, moves, cap, want):
    assert Task(Config.default()).outcome(on, False, moves, cap) == want


def test_the_batched_outcomes_equal_the_single_ones():
    task = Task(Config.default())
    rng = np.random.default_rng(0)
    on, avoided, moves = rng.random(200) < 0.2, rng.random(200) < 0.3, rng.integers(45, 52, 200)
    reward, term, trunc = task.outcomes(on, avoided, moves)
    for k in range(200):
        assert (reward[k], term[k], trunc[k]) == task.outcome(bool(on[k]), bool(avoided[k]), int(moves[k]), 50)


def test_starts_keep_off_the_walls_and_the_platform():
    cfg = Config.default()
    rng = np.random.default_rng(1)
    poses = np.array([random_start(cfg, rng) for _ in range(2000)] + list(random_poses(cfg, rng, 2000)))
    assert np.all((poses[:, :2] >= 0.5) & (poses[:, :2] <= [9.5, 7.5]))
    assert np.all(np.hypot(poses[:, 0] - 7.5, poses[:, 1] - 6.0) > 0.8)
    assert np.all((poses[:, 2] >= -math.pi) & (poses[:, 2] < math.pi))


def test_the_privileged_pose_is_the_true_pose():
    assert Task(Config.default()).privileged(np.array([1.0, 2.0, 0.5])) == (1.0, 2.0, 0.5)

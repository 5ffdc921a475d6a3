"""WaterMaze-v0: Gymnasium's own checker, seeding, and the paper's reward."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import watermaze_mj  # noqa: F401  (registers WaterMaze-v0)


@pytest.fixture(scope="module")
def env():
    e = gym.make("WaterMaze-v0", render_mode="rgb_array", sim="kinematic")
    yield e
    e.close()


def test_gymnasium_check_env_passes(env):
    check_env(env.unwrapped, skip_render_check=False)


def test_same_seed_same_actions_same_observations(env):
    actions = [2, 0, 4, 1, 3, 2, 2, 0]

    def run():
        obs, _ = env.reset(seed=123)
        out = [obs]
        for a in actions:
            obs, *_ = env.step(a)
            out.append(obs)
        return np.array(out)

    np.testing.assert_array_equal(run(), run())
    assert env.observation_space.contains(run()[0])


def test_reaching_the_platform_terminates_with_the_goal_reward(env):
    env.reset(seed=0, options={"pose": (6.4, 6.0, 0.0)})  # 0.3 m before the platform's edge, facing it
    _, reward, terminated, truncated, info = env.step(2)
    assert terminated and not truncated and reward == pytest.approx(1.0)


def test_truncation_after_50_moves_with_the_timeout_punishment():
    e = gym.make("WaterMaze-v0", sim="kinematic", camera="analytic")
    e.reset(seed=1, options={"pose": (1.0, 1.0, 3.9)})
    for k in range(50):
        _, reward, terminated, truncated, _ = e.step(0)  # hard left forever: circles in the corner
        assert not terminated
        if k < 49:
            assert not truncated
    assert truncated and reward <= -1.0
    e.close()


def test_frames_and_image_observations(env):
    env.reset(seed=2)
    frame = env.render()
    assert frame.shape == (544, 480, 3) and frame.dtype == np.uint8
    e = gym.make("WaterMaze-v0", observation="images", sim="kinematic")
    obs, _ = e.reset(seed=2)
    assert obs.shape == (3, 120, 160, 3) and obs.dtype == np.uint8
    e.close()


def test_bad_options_name_the_argument():
    with pytest.raises(ValueError, match="unknown observation 'pixels'; choose from 'vector', 'images', 'both'"):
        gym.make("WaterMaze-v0", observation="pixels")

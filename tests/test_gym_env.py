"""WaterMaze-v0: Gymnasium's own checker, seeding, the task's reward, bad actions, and the native vector
environment against Gymnasium's SyncVectorEnv."""

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from conftest import RL_WORKER
from gymnasium.utils.env_checker import check_env

import watermaze_mj  # noqa: F401  (registers WaterMaze-v0)
from navigation import ACTION_NAMES
from watermaze_mj import Config
from watermaze_mj.experiments.maps import train_sofm
from watermaze_mj.maze import FAST as FAST_PATH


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
    assert frame.shape == (544, 496, 3) and frame.dtype == np.uint8
    e = gym.make("WaterMaze-v0", observation="images", sim="kinematic")
    obs, _ = e.reset(seed=2)
    assert obs.shape == (120, 480, 3) and obs.dtype == np.uint8  # left, forward, right side by side
    cams = e.unwrapped.maze.images()[0]
    np.testing.assert_array_equal(obs, np.concatenate(list(cams), axis=1))
    e.close()


def test_normalised_and_node_observations_with_a_sofm():
    som = train_sofm(Config.default().replace(sofm={"rows": 4, "cols": 4, "train_samples": 300}), 0, "analytic")
    raw = gym.make("WaterMazeFast-v0")
    norm = gym.make("watermaze_mj:WaterMazeFast-v0", observation="normalised")
    node = gym.make("WaterMazeFast-v0", observation="node", som=som)
    assert node.unwrapped.maze.backends == FAST_PATH and node.observation_space == gym.spaces.Discrete(16)
    (v, _), (n, _), (k, info) = raw.reset(seed=5), norm.reset(seed=5), node.reset(seed=5)
    for step in range(6):
        np.testing.assert_array_equal(n, (v / 120.0).astype(np.float32))
        assert norm.observation_space.contains(n) and n.max() <= 1.0
        assert k == som.winner(v[None])[0] == info["node"]
        assert node.observation_space.contains(k)
        caption = node.unwrapped.caption()
        assert f"node {k}" in caption and f"move {step}  " in caption
        (v, *_), (n, *_), (k, _, _, _, info) = raw.step(step % 5), norm.step(step % 5), node.step(step % 5)
    assert ACTION_NAMES[5 % 5] in node.unwrapped.caption()  # the last action taken
    assert "node -" in raw.unwrapped.caption()  # no SOFM: no node
    with pytest.raises(ValueError, match="observation 'node' needs a SOFM"):
        gym.make("WaterMazeFast-v0", observation="node")
    with pytest.raises(ValueError, match="camera 'analytic' gives vectors only"):
        gym.make("WaterMazeFast-v0", observation="images")
    for e in (raw, norm, node):
        e.close()


@pytest.mark.slow
def test_the_ids_work_in_a_process_that_has_not_imported_the_package():
    code = ("import gymnasium as gym; e = gym.make('watermaze_mj:WaterMazeFast-v0', observation='normalised'); "
            "o, _ = e.reset(seed=0); print(o.shape, e.unwrapped.maze.backends.sim)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["(54,)", "kinematic"]


@RL_WORKER
@pytest.mark.parametrize("kind", ["vector", "normalised", "images", "both", "node"])
def test_stable_baselines3_check_env_passes_every_observation_without_warnings(kind):
    checker = pytest.importorskip("stable_baselines3.common.env_checker", reason="the [rl] extra (make test installs it)")
    som = train_sofm(Config.default().replace(sofm={"rows": 4, "cols": 4, "train_samples": 300}), 0, "analytic")
    sim, camera = ("kinematic", "rendered") if kind in ("images", "both") else ("kinematic", "analytic")
    env = gym.make("WaterMaze-v0", observation=kind, sim=sim, camera=camera, som=som).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any warning fails the test
        checker.check_env(env, warn=True)
    env.close()


def test_bad_options_name_the_argument():
    with pytest.raises(ValueError, match="unknown observation 'pixels'; choose from 'vector', 'normalised', "
                                         "'images', 'both', 'node'"):
        gym.make("WaterMaze-v0", observation="pixels")
    with pytest.raises(ValueError, match="unknown camera 'fast'; choose from 'rendered', 'analytic'"):
        gym.make("WaterMaze-v0", camera="fast")


@pytest.mark.parametrize("action", [2.5, "2", True, -1, 5, np.float64(2.0)])
def test_actions_are_integers_0_to_4_as_the_maze_takes_them(action):
    e = gym.make("WaterMaze-v0", sim="kinematic", camera="analytic").unwrapped
    e.reset(seed=0)
    with pytest.raises(ValueError, match="action must be an integer in 0..4"):
        e.step(action)
    e.step(np.int64(2))
    e.close()


def test_a_finished_episode_cannot_be_stepped_and_a_numpy_pose_starts_one():
    e = gym.make("WaterMaze-v0", sim="kinematic", camera="analytic").unwrapped
    e.reset(seed=0, options={"pose": np.array([6.4, 6.0, 0.0])})
    _, reward, terminated, _, _ = e.step(2)
    assert terminated and reward == pytest.approx(1.0)
    with pytest.raises(RuntimeError, match="call reset"):
        e.step(2)  # no reward to farm after the end
    e.close()
    with pytest.raises(ValueError, match="closed"):
        e.reset(seed=0)


# --------------------------------------------------------------------------- the native vector env

FAST = {"sim": "kinematic", "camera": "analytic"}


def _roll(envs, actions):
    out = [envs.reset(seed=7)[0]]
    for a in actions:
        obs, reward, terminated, truncated, _ = envs.step(a)
        out.append((obs, reward, terminated, truncated))
    return out


def test_the_vector_env_equals_gymnasiums_sync_vector_env_of_the_single_env():
    """Same seed, same actions: the batched maze gives what N single environments give, autoresets included."""
    n = 6
    native = gym.make_vec("WaterMaze-v0", num_envs=n, vectorization_mode="vector_entry_point", **FAST)
    sync = gym.make_vec("WaterMaze-v0", num_envs=n, vectorization_mode="sync", **FAST)
    assert native.metadata["autoreset_mode"] == sync.metadata["autoreset_mode"]
    rng = np.random.default_rng(0)
    actions = [rng.integers(0, 5, n) for _ in range(130)]  # long enough for episodes to end and restart
    a, b = _roll(native, actions), _roll(sync, actions)
    np.testing.assert_array_equal(a[0], b[0])
    ended = 0
    for x, y in zip(a[1:], b[1:]):
        for u, v in zip(x, y):
            np.testing.assert_array_equal(u, v)
        ended += int((x[2] | x[3]).sum())
    assert ended >= n  # truncations at 50 moves at least, then the next step resets
    for obs, *_ in a[1:]:
        assert native.observation_space.contains(obs)
    assert native.single_action_space == gym.spaces.Discrete(5) and native.action_space.shape == (n,)
    native.close()
    sync.close()


def test_the_step_after_the_end_resets_that_robot_only():
    envs = gym.make_vec("WaterMaze-v0", num_envs=2, vectorization_mode="vector_entry_point", **FAST).unwrapped
    envs.reset(seed=0)
    envs.maze.reset([[6.4, 6.0, 0.0]], np.array([0]))  # robot 0 faces the platform's edge
    _, reward, terminated, _, info = envs.step(np.array([2, 2]))
    assert terminated.tolist() == [True, False] and reward[0] == pytest.approx(1.0)
    _, reward, terminated, truncated, info = envs.step(np.array([2, 2]))
    assert reward[0] == 0.0 and not terminated[0] and not truncated[0]  # the reset step
    assert info["moves"].tolist() == [0, 2]
    with pytest.raises(ValueError, match="actions must be 2 integers in 0..4"):
        envs.step(np.array([2.0, 1.0]))
    envs.close()


# --------------------------------------------------------------------------- one step for every loop

class _Replay:
    """Plays a fixed list of actions (the runner's navigator protocol)."""

    def __init__(self, actions):
        self.actions, self.k = actions, 0

    def reset(self):
        self.k = 0

    def act(self, node, rng):
        self.k += 1
        return self.actions[self.k - 1]


def test_the_envs_and_the_episode_runner_give_the_same_moves_rewards_and_ends():
    """Same starts, same actions: the single env, the native vector env and the runner (experiments/
    runner.py) give the same poses, rewards and ends at the same moves: onto the platform, truncated
    and punished at the 50th move, and episodes that run on."""
    from watermaze_mj.experiments.runner import EpisodeSpec, Job, run
    from watermaze_mj.maze import BatchedMaze
    from watermaze_mj.task import Task

    cfg = Config.default()
    rng = np.random.default_rng(11)
    starts = [(6.4, 6.0, 0.0), (1.0, 1.0, 3.9), (5.0, 4.0, 1.0), (2.0, 6.5, -2.0), (8.5, 2.0, 2.5)]
    plans = [[2] * 60, [0] * 60] + [rng.integers(0, 5, 60).tolist() for _ in starts[2:]]

    single = []  # per start: [(pose, reward, terminated, truncated)] until the end
    env = gym.make("WaterMaze-v0", **FAST).unwrapped
    for start, plan in zip(starts, plans):
        env.reset(seed=0, options={"pose": start})
        rows = []
        for a in plan:
            _, reward, terminated, truncated, info = env.step(a)
            rows.append((tuple(info["pose"].tolist()), reward, terminated, truncated))
            if terminated or truncated:
                break
        single.append(rows)
    env.close()
    assert [r[-1][2:] for r in single][:2] == [(True, False), (False, True)] and single[1][-1][1] <= -1.0

    moved: list[list] = [[] for _ in starts]
    jobs = [Job(_Replay(plan), [EpisodeSpec(start, np.random.default_rng(0), cfg.episode.max_moves)],
                on_move=lambda job, robot, move, i=i: moved[i].append(move)) for i, (start, plan) in
            enumerate(zip(starts, plans))]
    with BatchedMaze(cfg, len(starts), FAST_PATH) as maze:
        run(maze, Task(cfg), jobs)
    for rows, job, seen in zip(single, jobs, moved):
        (episode,) = job.results
        assert [m.reward for m in seen] == [r[1] for r in rows]
        assert [tuple(p) for p in episode.poses[1:].tolist()] == [r[0] for r in rows]
        assert episode.success == rows[-1][2] and len(episode.actions) == len(rows)

    envs = gym.make_vec("WaterMaze-v0", num_envs=len(starts), vectorization_mode="vector_entry_point", **FAST)
    envs.reset(seed=0)
    envs.unwrapped.maze.reset(np.array(starts), np.arange(len(starts)))
    for k in range(max(len(r) for r in single)):
        _, reward, terminated, truncated, info = envs.step(np.array([p[k] for p in plans]))
        for i, rows in enumerate(single):
            if k < len(rows):  # after its end the robot's next step is the reset step
                assert (tuple(info["pose"][i].tolist()), reward[i], terminated[i], truncated[i]) == rows[k]
    envs.close()

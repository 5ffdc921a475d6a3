"""The native vector env keeps Gymnasium's contract (issue 24, item 4): infos with ``_key`` masks,
seeding, reset options, the three autoreset modes, each step for step against Gymnasium's own
SyncVectorEnv of single environments; the reset pose option checked in the single env too; and
Stable-Baselines3 training on the vector env through the adapter (``experiments/rl.SB3VecEnv``)."""

import gymnasium as gym
import numpy as np
import pytest
from conftest import RL_WORKER
from gymnasium.vector import AutoresetMode

import watermaze_mj  # noqa: F401  (registers WaterMaze-v0)
from watermaze_mj.errors import InputError

FAST = {"sim": "kinematic", "camera": "analytic"}
ALLOWED = r"must be 3 numbers x, y, heading \(m, m, rad\) inside the room \(0.17 <= x <= 9.83, 0.17 <= y <= 7.83\)"


def native(n, mode=AutoresetMode.NEXT_STEP, **kw):
    return gym.make_vec("WaterMaze-v0", num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=mode,
                        **FAST, **kw)


def sync(n, mode=AutoresetMode.NEXT_STEP, **kw):
    return gym.make_vec("WaterMaze-v0", num_envs=n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode},
                        **FAST, **kw)


def assert_same(a, b, where=""):
    """Equal values, dtypes and keys: arrays, dicts of them (infos, final_info), object arrays (final_obs)."""
    if isinstance(b, dict):
        assert isinstance(a, dict) and list(sorted(a)) == list(sorted(b)), (where, sorted(a), sorted(b))
        for k in b:
            assert_same(a[k], b[k], f"{where}.{k}")
    elif isinstance(b, tuple):
        assert isinstance(a, tuple) and len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{k}]")
    elif isinstance(b, np.ndarray) and b.dtype == object:
        assert a.dtype == object and a.shape == b.shape, where
        for i, (x, y) in enumerate(zip(a, b)):
            assert (x is None) == (y is None), (where, i)
            if y is not None:
                assert_same(np.asarray(x), np.asarray(y), f"{where}[{i}]")
    else:
        a, b = np.asarray(a), np.asarray(b)
        assert a.dtype == b.dtype, (where, a.dtype, b.dtype)
        np.testing.assert_array_equal(a, b, err_msg=where)


def one_line(exc) -> str:
    text = str(exc.value)
    assert "\n" not in text and len(text) < 400, text
    return text


# --------------------------------------------------------------------------- the pose option (the row)

@pytest.mark.parametrize("pose, shown", [
    ((1.0, 2.0), r"\(1.0, 2.0\)"),                    # the row: 2 numbers (a raw ValueError from a reshape)
    ([1.0, 2.0, 0.0, 4.0], r"\[1.0, 2.0, 0.0, 4.0\]"),
    ("1 2 0", r"'1 2 0'"),
    (("1", "2", "0"), r"\('1', '2', '0'\)"),
    ((np.nan, 2.0, 0.0), r"\(nan, 2.0, 0.0\)"),
    ((1e300, 2.0, 0.0), r"\(1e\+300, 2.0, 0.0\)"),
    ((50.0, 3.0, 0.0), r"\(50.0, 3.0, 0.0\)"),        # 50 m outside the room
    ((0.1, 3.0, 0.0), r"\(0.1, 3.0, 0.0\)"),          # the robot would cross the wall
    ([[1.0, 2.0, 0.0]], r"\[\[1.0, 2.0, 0.0\]\]"),
    (tuple(range(10_000)), r"\(0, 1, 2, .*\.\.\.$"),  # quoted to about 80 characters
])
def test_a_bad_reset_pose_is_one_line_naming_the_option_the_value_and_what_is_allowed(pose, shown):
    env = gym.make("WaterMaze-v0", **FAST).unwrapped
    env.reset(seed=0, options={"pose": (5.0, 3.0, 0.0)})
    env.step(2)
    before = env.maze.poses
    with pytest.raises(InputError, match=rf"^options\['pose'\] {ALLOWED}, got {shown}") as exc:
        env.reset(seed=1, options={"pose": pose})
    assert len(one_line(exc)) < 250
    np.testing.assert_array_equal(env.maze.poses, before)  # nothing changed: the episode goes on
    assert env.step(2)[4]["moves"] == 2
    env.close()


def test_a_good_reset_pose_any_sequence_of_three_numbers_starts_there():
    env = gym.make("WaterMaze-v0", **FAST).unwrapped
    for pose in [(5, 3, 1), np.array([5.0, 3.0, 1.0], np.float32), [5.0, 3.0, 7.0]]:
        _, info = env.reset(options={"pose": pose})
        np.testing.assert_allclose(info["pose"][:2], [5.0, 3.0])
    env.close()


def test_an_unknown_reset_option_is_refused_not_ignored():
    env = gym.make("WaterMaze-v0", **FAST).unwrapped
    with pytest.raises(InputError, match=r"^unknown reset option 'pos'; choose from 'pose'$"):
        env.reset(options={"pos": (5.0, 3.0, 0.0)})
    env.close()
    envs = native(2)
    with pytest.raises(InputError, match=r"^unknown reset option 'pos'; choose from 'pose', 'reset_mask'$"):
        envs.reset(options={"pos": (5.0, 3.0, 0.0)})
    with pytest.raises(InputError, match=r"^reset\(options=...\) must be a dict, got \[1, 2\]$"):
        envs.reset(options=[1, 2])
    envs.close()


# --------------------------------------------------------------------------- the pose option of the vector env

def test_the_vector_env_takes_one_pose_for_all_as_sync_vector_env_does_or_one_per_robot():
    starts = np.array([[5.0, 3.0, 0.5], [2.0, 2.0, -1.0], [8.0, 5.0, 3.0]])
    envs, ref = native(3), sync(3)
    obs, info = envs.reset(seed=0, options={"pose": starts[0]})  # the same options to every robot
    obs2, info2 = ref.reset(seed=0, options={"pose": starts[0]})
    assert_same(obs, obs2)
    assert_same(info, info2)
    _, info = envs.reset(options={"pose": starts})  # (n, 3): one per robot
    np.testing.assert_allclose(info["pose"], starts)
    _, info = envs.reset(seed=4, options={"pose": [None, tuple(starts[1]), None]})  # None: the random start
    single = gym.make("WaterMaze-v0", **FAST)
    for i in (0, 2):
        assert_same(info["pose"][i], single.reset(seed=4 + i)[1]["pose"])
    np.testing.assert_allclose(info["pose"][1], starts[1])
    single.close()
    ref.close()
    before = envs.unwrapped.maze.poses
    for pose, name, shown in [((1.0, 2.0), r"options\['pose'\]", r"\(1.0, 2.0\)"),
                              ([(5.0, 3.0, 0.0), (5.0, 3.0)], r"options\['pose'\]", r"\[\(5.0, 3.0, 0.0\), "),
                              ([(5.0, 3.0, 0.0), (5.0, 30.0, 0.0), None], r"options\['pose'\]\[1\]",
                               r"\(5.0, 30.0, 0.0\)$"),
                              ([None, None, (np.inf, 3.0, 0.0)], r"options\['pose'\]\[2\]", r"\(inf, 3.0, 0.0\)$")]:
        with pytest.raises(InputError, match=rf"^{name} {ALLOWED}.*, got {shown}") as exc:
            envs.reset(options={"pose": pose})
        one_line(exc)
    np.testing.assert_array_equal(envs.unwrapped.maze.poses, before)
    with pytest.raises(InputError, match=r"or 3 such poses \(None: a random start\), one per robot, got \(1.0, 2.0\)"):
        envs.reset(options={"pose": (1.0, 2.0)})
    envs.close()


# --------------------------------------------------------------------------- against SyncVectorEnv, step for step

def _compare(mode, n=4, steps=130, seed=7):
    """Native and SyncVectorEnv from the same seed, robot 0 then put at the platform's edge by a
    masked reset with a pose, the same actions: every output equal, the infos with their masks
    included. The number of episode ends seen."""
    a, b = native(n, mode), sync(n, mode)
    assert a.metadata["autoreset_mode"] == b.metadata["autoreset_mode"] == mode
    assert_same(a.reset(seed=seed), b.reset(seed=seed), "reset")
    edge = {"reset_mask": np.arange(n) == 0, "pose": (6.4, 6.0, 0.0)}  # SyncVectorEnv pops the mask
    assert_same(a.reset(options=dict(edge)), b.reset(options=dict(edge)), "masked reset")
    rng = np.random.default_rng(0)
    ends = 0
    for t in range(steps):
        actions = rng.integers(0, 5, n)
        out, ref = a.step(actions), b.step(actions)
        for name, x, y in zip(("obs", "reward", "terminated", "truncated", "infos"), out, ref):
            assert_same(x, y, f"step {t} {name}")
        assert a.observation_space.contains(out[0])
        ends += int((out[2] | out[3]).sum())
        if mode is AutoresetMode.DISABLED and (out[2] | out[3]).any():
            mask = out[2] | out[3]
            for x, y in zip(a.reset(options={"reset_mask": mask}), b.reset(options={"reset_mask": mask})):
                assert_same(x, y, f"reset_mask at {t}")
    a.close()
    b.close()
    return ends


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED])
def test_each_autoreset_mode_gives_what_sync_vector_env_gives_infos_and_masks_included(mode):
    """From the platform's edge (robot 0 terminates at once) and random starts, 130 steps: the 50-move
    truncations and the platform; next-step resets at the following step (its action ignored),
    same-step at once with final_obs / final_info, disabled by reset(options={'reset_mask': ...})."""
    assert _compare(mode) >= 4


def test_the_infos_hold_a_mask_for_every_key_and_same_step_the_final_observation():
    envs = native(2, "same_step")
    assert envs.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    _, info = envs.reset(seed=0, options={"pose": [(6.4, 6.0, 0.0), None]})
    assert sorted(info) == ["_avoided", "_moves", "_pose", "avoided", "moves", "pose"]
    assert all(info[f"_{k}"].tolist() == [True, True] for k in ("pose", "avoided", "moves"))
    obs, reward, terminated, _, info = envs.step(np.array([2, 2]))
    assert terminated.tolist() == [True, False] and reward[0] == pytest.approx(1.0)
    assert info["_final_obs"].tolist() == [True, False] and info["final_obs"][1] is None
    assert info["final_info"]["_pose"].tolist() == [True, False] and info["final_info"]["moves"].tolist() == [1, 0]
    assert info["moves"].tolist() == [0, 1]  # robot 0 has begun its next episode
    assert not np.array_equal(info["final_obs"][0], obs[0])
    envs.close()


def test_disabled_autoreset_refuses_to_step_an_ended_robot_and_reset_mask_restarts_it_alone():
    envs = native(2, AutoresetMode.DISABLED)
    envs.reset(seed=0, options={"pose": [(6.4, 6.0, 0.0), None]})
    _, _, terminated, _, _ = envs.step(np.array([2, 2]))
    assert terminated.tolist() == [True, False]
    with pytest.raises(RuntimeError, match=r"robots \[0\] have ended their episodes"):
        envs.step(np.array([2, 2]))
    _, info = envs.reset(options={"reset_mask": np.array([True, False])})
    assert info["_moves"].tolist() == [True, False] and info["moves"].tolist() == [0, 0]
    assert envs.step(np.array([2, 2]))[4]["moves"].tolist() == [1, 2]
    for mask in (np.array([1, 0]), np.array([False, False]), [True, False], np.array([True])):
        with pytest.raises(InputError, match=r"^options\['reset_mask'\] must be a numpy bool array of shape \(2,\)"):
            envs.reset(options={"reset_mask": mask})
    envs.close()
    fresh = native(2)
    with pytest.raises(InputError, match="the first reset"):
        fresh.reset(options={"reset_mask": np.array([True, False])})
    fresh.close()


def test_the_autoreset_mode_is_chosen_by_name_or_enum_and_a_bad_one_is_refused():
    for mode, want in [("next_step", AutoresetMode.NEXT_STEP), ("SameStep", AutoresetMode.SAME_STEP),
                       (AutoresetMode.DISABLED, AutoresetMode.DISABLED)]:
        envs = native(1, mode)
        assert envs.metadata["autoreset_mode"] is want and envs.unwrapped.autoreset_mode is want
        envs.close()
    default = gym.make_vec("WaterMaze-v0", num_envs=1, vectorization_mode="vector_entry_point", **FAST)
    assert default.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP  # Gymnasium's default
    default.close()
    with pytest.raises(InputError, match=r"^unknown autoreset_mode 'sb3'; choose from 'next_step', 'same_step', "
                                         r"'disabled' \(or a gymnasium.vector.AutoresetMode\)$"):
        native(1, "sb3")


# --------------------------------------------------------------------------- seeding

def test_two_identically_seeded_envs_stay_equal_across_unseeded_resets_as_sync_vector_env():
    """reset(seed=s) seeds robot i with s + i; a reset without a seed (and the autoresets) go on with
    those streams: no reseeding from OS entropy."""
    a, b, ref = native(3), native(3), sync(3)
    outs = [e.reset(seed=5) for e in (a, b, ref)]
    for k in range(4):
        outs = [e.reset() for e in (a, b, ref)]
        assert_same(outs[0], outs[1], f"unseeded reset {k}")
        assert_same(outs[0], outs[2], f"unseeded reset {k} vs sync")
    assert not np.array_equal(outs[0][1]["pose"], a.reset(seed=5)[1]["pose"])  # the streams moved on
    ref.reset(seed=5)
    # a list of seeds: None keeps that robot's stream
    x, y = a.reset(seed=[1, None, 3]), ref.reset(seed=[1, None, 3])
    assert_same(x, y)
    assert_same(a.reset(), ref.reset())
    for bad in ([1, 2], "5", [1, 2, 2.5], True):
        with pytest.raises(InputError, match=r"^reset\(seed=...\) must be an integer, None, or 3 integers or None"):
            a.reset(seed=bad)
    for e in (a, b, ref):
        e.close()


# --------------------------------------------------------------------------- Stable-Baselines3

@pytest.mark.slow
@RL_WORKER
def test_the_sb3_adapter_gives_what_sb3s_dummyvecenv_of_the_single_env_gives():
    pytest.importorskip("stable_baselines3", reason="the [rl] extra (make test installs it)")
    from stable_baselines3.common.vec_env import DummyVecEnv

    from watermaze_mj.experiments.rl import SB3VecEnv
    from watermaze_mj.gym_env import WaterMazeEnv

    n, rng = 3, np.random.default_rng(0)
    ours = SB3VecEnv(native(n, "same_step", observation="normalised"))
    ref = DummyVecEnv([lambda: WaterMazeEnv(observation="normalised", **FAST) for _ in range(n)])
    assert ours.num_envs == n and ours.observation_space == ref.observation_space
    ours.seed(7)
    ref.seed(7)
    np.testing.assert_array_equal(ours.reset(), ref.reset())
    ends = 0
    for _ in range(120):
        a = rng.integers(0, 5, n)
        o1, r1, d1, i1 = ours.step(a)
        o2, r2, d2, i2 = ref.step(a)
        assert_same(o1, o2)
        assert_same(r1, r2)
        assert_same(d1, d2)
        for x, y in zip(i1, i2):
            assert sorted(x) == sorted(y)
            for k in y:
                assert_same(np.asarray(x[k]), np.asarray(y[k]), k)
            ends += "terminal_observation" in y
        for x, y in zip(ours.reset_infos, ref.reset_infos):
            assert sorted(x) == sorted(y)
    assert ends >= n
    ours.close()
    ref.close()
    with pytest.raises(InputError, match=r"^Stable-Baselines3 restarts an ended episode in the step that ended it: "):
        SB3VecEnv(native(1))  # next-step


@pytest.mark.slow
@RL_WORKER
def test_ppo_trains_on_the_native_vector_env_through_the_adapter():
    sb3 = pytest.importorskip("stable_baselines3", reason="the [rl] extra (make test installs it)")
    from stable_baselines3.common.vec_env import VecMonitor

    from watermaze_mj.experiments.rl import SB3VecEnv

    envs = VecMonitor(SB3VecEnv(native(4, "same_step", observation="normalised")))
    model = sb3.PPO("MlpPolicy", envs, n_steps=16, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=3 * 4 * 16)
    assert model.num_timesteps == 3 * 4 * 16
    actions, _ = model.predict(envs.reset(), deterministic=True)
    assert actions.shape == (4,) and set(actions.tolist()) <= set(range(5))
    envs.close()

"""Deep-RL baselines: the lock-step VecEnv equals SB3's DummyVecEnv of the Gymnasium env, the numpy
policies equal SB3's, checkpoint N is the policy that took step N, seeded runs repeat, files refuse
another world or SOFM."""

import importlib.util

import numpy as np
import pytest
from conftest import RL_WORKER

if importlib.util.find_spec("stable_baselines3") is None:  # found, not imported: torch is imported by the
    # worker that runs these tests (their xdist group), not by every worker that collects them (~1.6 s each):
    # rl.MazeVecEnv, an SB3 VecEnv, is made on first use
    pytest.skip("the [rl] extra (make test installs it)", allow_module_level=True)

from navigation import PolicyNavigator, load_navigator
from watermaze_mj import Config
from watermaze_mj.errors import InputError
from watermaze_mj.analysis.episodes import summarise
from watermaze_mj.experiments.maps import train_sofm
from watermaze_mj.experiments import rl
from watermaze_mj.experiments.rl import (RL_ALGOS, check_algo, make_model, policy_navigator,
                                         train_rl)
from watermaze_mj.experiments.training import evaluate
from watermaze_mj.gym_env import WaterMazeEnv
from watermaze_mj.maze import FAST

pytestmark = RL_WORKER  # one worker trains the module's agents, once

SMALL = {"ppo": {"envs": 2, "n_steps": 32, "batch_size": 16, "epochs": 2},
         "dqn": {"envs": 2, "learning_starts": 40, "buffer_size": 5000, "target_update_interval": 200}}
CFG = Config.default().replace(sofm={"rows": 5, "cols": 5, "train_samples": 500}, rl=SMALL)


@pytest.fixture(scope="module")
def som():
    return train_sofm(CFG, 0, "analytic")


@pytest.fixture(scope="module")
def runs(som):
    return {algo: train_rl(CFG, som, algo, 400, seed=3, backends=FAST, checkpoints=(0, 10, 64, 100))
            for algo in RL_ALGOS}


@pytest.mark.slow
@pytest.mark.parametrize("observation", ["normalised", "node"])
def test_the_lock_step_vecenv_equals_dummyvecenv_of_the_gym_env(som, observation):
    n, rng = 3, np.random.default_rng(0)
    ours = rl.MazeVecEnv(CFG, n, FAST, observation, som)
    from stable_baselines3.common.vec_env import DummyVecEnv

    ref = DummyVecEnv([lambda: WaterMazeEnv(CFG, observation, "kinematic", "analytic", som=som) for _ in range(n)])
    ours.seed(7)
    ref.seed(7)
    np.testing.assert_array_equal(ours.reset(), ref.reset())
    ends = 0
    for _ in range(160):
        a = rng.integers(0, 5, n)
        o1, r1, d1, i1 = ours.step(a)
        o2, r2, d2, i2 = ref.step(a)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        for x, y in zip(i1, i2):
            if "terminal_observation" in y:
                np.testing.assert_array_equal(x["terminal_observation"], y["terminal_observation"])
                assert x["TimeLimit.truncated"] == y["TimeLimit.truncated"]
                ends += 1
    assert ends >= n  # episodes ended (on the platform or at the cap) and restarted
    ours.close()
    ref.close()


@pytest.mark.slow
@pytest.mark.parametrize("algo", RL_ALGOS)
def test_the_numpy_policy_acts_as_sb3s_deterministic_predict(som, algo):
    env = rl.MazeVecEnv(CFG, 2, FAST, "node" if algo == "ppo-node" else "normalised", som)
    model = make_model(CFG, algo, env, seed=1)
    model.learn(300)
    nav = policy_navigator(model, algo, CFG, som)
    rng = np.random.default_rng(2)
    if algo == "ppo-node":
        obs = np.arange(som.n_nodes)
        mine = [nav.act(int(k), rng) for k in obs]
    else:
        vectors = rng.uniform(0, 120, (200, 54)).astype(np.float32)
        obs = vectors / 120.0
        mine = [nav.act(-1, rng, vector=v) for v in vectors]
    theirs, _ = model.predict(obs, deterministic=True)
    assert mine == theirs.tolist()
    env.close()


@pytest.mark.slow
def test_checkpoint_n_is_the_policy_that_took_step_n(runs):
    """PPO here: 2 robots x 32 steps = rollouts of 64 steps; the first update comes after step 64."""
    ppo = runs["ppo"]
    assert sorted(ppo) == [0, 10, 64, 100, 400]
    same = [np.array_equal(a, b) for a, b in zip(ppo[0].weights, ppo[64].weights)]
    assert all(same) and all(np.array_equal(a, b) for a, b in zip(ppo[0].weights, ppo[10].weights))
    assert not all(np.array_equal(a, b) for a, b in zip(ppo[64].weights, ppo[100].weights))
    assert ppo[400].training["steps"] == 400 and ppo[400].training["vectorised_steps"] == 200
    dqn = runs["dqn"]  # learning starts after 40 steps: the policy at 10 is the initial one
    assert all(np.array_equal(a, b) for a, b in zip(dqn[0].weights, dqn[10].weights))
    assert not all(np.array_equal(a, b) for a, b in zip(dqn[0].weights, dqn[100].weights))


@pytest.mark.slow
def test_seeded_training_repeats_exactly(som, runs):
    again = train_rl(CFG, som, "dqn", 400, seed=3, backends=FAST, checkpoints=(0, 10, 64, 100))
    for n, nav in again.items():
        for a, b in zip(nav.weights, runs["dqn"][n].weights):
            np.testing.assert_array_equal(a, b)
    other = train_rl(CFG, som, "dqn", 400, seed=4, backends=FAST, checkpoints=())
    assert not all(np.array_equal(a, b) for a, b in zip(other[400].weights, runs["dqn"][400].weights))


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "dqn"])
def test_the_speed_settings_leave_the_trained_weights_as_they_were(som, runs, monkeypatch, algo):
    """Adam's foreach kernels and unchecked distributions change the time, not the result."""
    import torch

    import watermaze_mj.experiments.rl as rl

    monkeypatch.setattr(rl, "_speed_settings", lambda model: None)
    plain = train_rl(CFG, som, algo, 400, seed=3, backends=FAST, checkpoints=(0, 10, 64, 100))
    for n, nav in plain.items():
        for a, b in zip(nav.weights, runs[algo][n].weights):
            np.testing.assert_array_equal(a, b)
    assert torch.distributions.Distribution._validate_args  # restored after training


@pytest.mark.slow
def test_policies_are_tested_on_the_test_starts_and_saved_without_pickle(tmp_path, som, runs):
    for algo in RL_ALGOS:
        nav = runs[algo][400]
        eps = evaluate(CFG, som, nav, 12, seed=5, backends=FAST)
        again = evaluate(CFG, som, nav, 12, seed=5, backends=FAST, chunk=1)  # one robot at a time
        assert [e.moves for e in eps] == [e.moves for e in again]
        nav.save(tmp_path / f"{algo}.npz", provenance={"algo": algo})
        with np.load(tmp_path / f"{algo}.npz", allow_pickle=False) as f:
            assert {"meta", "W0", "b0"} <= set(f.files)
        back = load_navigator(tmp_path / f"{algo}.npz")
        assert isinstance(back, PolicyNavigator) and back.kind == algo and back.provenance == {"algo": algo}
        assert summarise(evaluate(CFG, som, back, 12, seed=5, backends=FAST)) == summarise(eps)


def test_bad_input_is_one_line():
    with pytest.raises(InputError, match="unknown algo 'a2c'; choose from 'ppo', 'dqn', 'ppo-node'"):
        check_algo("a2c")
    with pytest.raises(InputError, match="checkpoints must be in 0..100"):
        train_rl(CFG, None, "ppo", 100, 0, FAST, checkpoints=(200,))
    with pytest.raises(InputError, match="ppo-node observes the SOFM node: give a SOFM"):
        train_rl(CFG, None, "ppo-node", 100, 0, FAST)


@pytest.mark.slow
def test_reproduce_runs_the_deep_rl_methods_beside_the_others(tmp_path):
    from watermaze_mj.pipelines.reproduce import Scale, reproduce
    from watermaze_mj.reports.fig6 import read_fig6_csv

    scale = Scale(sizes=(0, 160), episodes=6, table1_vectors=200, table1_sizes=((3, 3),))
    summary = reproduce(CFG, scale, tmp_path, seeds=1, backends=FAST, workers=1, video=False, table1=False,
                        progress=False, methods=("graph", "ppo", "dqn", "ppo-node"))
    rows = read_fig6_csv(tmp_path / "fig6.csv")
    assert {(r["method"], r["training_size"]) for r in rows} == {
        (m, n) for m in ("graph", "ppo", "dqn", "ppo-node") for n in (0, 160)} | {("random", 0), ("oracle", 0)}
    assert not (tmp_path / "seed-0" / "td").exists()  # no TD asked for: none trained
    report = (tmp_path / "report.md").read_text()
    assert "## What each method observes" in report
    assert "| ppo-node | the SOFM node, one-hot" in report and "| dqn | the 54 panel heights" in report
    assert summary["claims"][0]["held"] == "not measured"  # the claims need TD
    for algo in ("ppo", "dqn", "ppo-node"):
        nav = load_navigator(tmp_path / "seed-0" / algo / f"{algo}-160.npz")
        assert nav.provenance["rl"]["steps"] == 160 and nav.provenance["rl"]["algo"] == algo


def _chain_trials(nav, rng, trials, good=2):
    """Trials on a hand-built two-node chain: from node 0, action ``good`` reaches the platform (reward 1),
    any other leads to node 1, from which every action returns to node 0; at most 6 moves a trial."""
    moves = []
    for _ in range(trials):
        nav.reset()
        node, made = 0, 0
        while True:
            a = nav.act(node, rng, vector=np.full(54, 60.0 if node else 0.0))
            made += 1
            nxt = -1 if (node == 0 and a == good) else (1 - node if node == 0 else 0)
            nav.observe(node, a, nxt, 1.0 if nxt == -1 else (-1.0 if made == 6 else 0.0))
            if nxt == -1 or made == 6:
                nav.end_episode(nxt == -1)
                break
            node = nxt
        moves.append(made)
    return moves


@pytest.mark.slow
@pytest.mark.parametrize("algo", rl.ONLINE)
def test_online_ppo_learns_from_its_own_trials_on_a_chain_and_repeats_with_the_seed(som, algo):
    cfg = CFG.replace(rl={"ppo": {"n_steps": 32, "batch_size": 16, "epochs": 4, "learning_rate": 0.003}})
    runs = []
    for _ in range(2):
        nav = rl.OnlinePPO(cfg, algo, som, seed=3)
        moves = _chain_trials(nav, np.random.default_rng(0), 150)
        runs.append((moves, nav.updates))
    moves, updates = runs[0]
    assert runs[0] == runs[1]  # seeded: the same trials, the same updates
    assert updates == sum(moves) // 32  # one PPO update per full rollout of n_steps moves
    assert np.mean(moves[-30:]) < np.mean(moves[:30]) - 0.5  # it has learned the chain's good action
    probs, _ = nav._policy(nav._obs(0, np.zeros(54)))
    assert probs.argmax() == 2 and probs[2] > 0.5
    nav.learning = False
    assert nav.act(0, np.random.default_rng(1), vector=np.zeros(54)) == 2  # greedy with learning off
    with pytest.raises(Exception, match="not saved"):
        nav.save("x.npz")


def test_of_the_deep_rl_methods_only_ppo_learns_in_a_protocol_of_naive_robots(som):
    from watermaze_mj.experiments.protocols import check_naive_methods

    check_naive_methods(("ppo", "ppo-node", "dyna"))
    with pytest.raises(InputError, match="method 'dqn' learns 'sb3'.*ppo, ppo-node"):
        check_naive_methods(("ppo", "dqn"))
    with pytest.raises(InputError, match="cannot learn from its own trials"):
        rl.OnlinePPO(CFG, "dqn", som, seed=0)


def test_training_writes_nothing_into_the_temporary_folder(som, tmp_path, monkeypatch):
    """SB3's ``learn`` makes an (empty) ``SB3-<date>`` folder in the temporary folder for a logger of
    its own, one per training: the models log nowhere instead. (torch keeps one cache folder there,
    ``torchinductor_<user>``, its own and made once.)"""
    import tempfile

    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    for algo in RL_ALGOS:
        train_rl(CFG, som, algo, 64, seed=0, backends=FAST)
    assert [p.name for p in tmp.iterdir() if not p.name.startswith("torchinductor_")] == []

"""Lock-step test episodes equal the episode-by-episode runner on the fast path, bit for bit."""

import numpy as np
import pytest

from navigation import RandomNavigator
from watermaze_mj import Config
from watermaze_mj.experiments.lockstep import evaluate_lockstep
from watermaze_mj.experiments.perceiver import train_sofm
from watermaze_mj.experiments.training import collect_transitions, evaluate, oracle_navigator, train_td

FIELDS = ("poses", "nodes", "actions", "avoided", "on_platform", "sim_time")


@pytest.fixture(scope="module")
def setup():
    cfg = Config.default().replace(sofm={"rows": 8, "cols": 8, "train_samples": 2000})
    som = train_sofm(cfg, seed=0, camera="analytic")
    graph = collect_transitions(cfg, som, 1500, seed=0, sim="kinematic", camera="analytic").graph()
    td = train_td(cfg, som, 1500, seed=0, sim="kinematic", camera="analytic")[1500]
    return cfg, som, {"graph": graph, "td": td, "random": RandomNavigator(som.n_nodes), "oracle": oracle_navigator(cfg)}


@pytest.mark.parametrize("kind", ["graph", "td", "random", "oracle"])
def test_lockstep_equals_episode_by_episode(setup, kind):
    cfg, som, navs = setup
    a = evaluate(cfg, som, navs[kind], 40, seed=3, sim="kinematic", camera="analytic")
    b = evaluate_lockstep(cfg, som, navs[kind], 40, seed=3)
    assert len(a) == len(b) == 40
    for x, y in zip(a, b):
        for f in FIELDS:
            np.testing.assert_array_equal(getattr(x, f), getattr(y, f), err_msg=f)
        assert x.moves == y.moves


def test_a_window_of_episodes_equals_the_same_episodes_of_a_longer_run(setup):
    cfg, som, navs = setup
    whole = evaluate_lockstep(cfg, som, navs["graph"], 30, seed=4)
    part = evaluate_lockstep(cfg, som, navs["graph"], 10, seed=4, lo=20)
    for x, y in zip(whole[20:], part):
        np.testing.assert_array_equal(x.poses, y.poses)


def test_lockstep_collection_equals_walk_by_walk(setup):
    """collect_transitions on the fast path moves every walk in lock step: the same arrays as
    the walk-by-walk runner (three whole walks and a cut one)."""
    from watermaze_mj.experiments.training import random_walk, run_tasks

    cfg, som, _ = setup
    cfg = cfg.replace(graph={"walk_block": 200})
    fast = collect_transitions(cfg, som, 750, seed=5, sim="kinematic", camera="analytic")
    parts = run_tasks(cfg, som, "kinematic", "analytic", random_walk, [(5, w, n) for w, n in enumerate((200, 200, 200, 150))])
    for k in fast.ARRAYS:
        np.testing.assert_array_equal(getattr(fast, k), np.concatenate([p[k] for p in parts]), err_msg=k)
    assert fast.on_platform.sum() > 0 and fast.avoided.sum() > 0


def test_lockstep_td_training_equals_one_run_per_seed(setup):
    """Three seeds' TD runs moved in lock step: every checkpoint equals that seed's own train_td."""
    from watermaze_mj.experiments.lockstep import train_td_lockstep

    cfg, som, _ = setup
    soms = [som, train_sofm(cfg, seed=1, camera="analytic"), som]
    seeds, marks = [0, 1, 7], (0, 10, 333, 900)
    together = train_td_lockstep(cfg, soms, 900, seeds, marks)
    for s, m, got in zip(seeds, soms, together):
        alone = train_td(cfg, m, 900, s, "kinematic", "analytic", checkpoints=marks)
        assert sorted(got) == sorted(alone) == list(marks)
        for n in marks:
            np.testing.assert_array_equal(got[n].q, alone[n].q, err_msg=f"seed {s} checkpoint {n}")
    assert not np.array_equal(together[0][900].q, together[2][900].q)  # the seeds differ

"""The experiment layer: episodes, random-walk transitions, TD training, test runs and their commands.

Small sizes on the fast path (kinematic moves, analytic camera), plus one small
physics + rendered case. Properties: same seed, same results; results do not depend
on the number of workers or on the chunking; checkpoints equal shorter runs.
"""

import math

import numpy as np
import pytest

import navigation
import navigation.td
from navigation import GOAL, GraphNavigator, RandomNavigator, TDNavigator
from perception.sofm import SOFM
from watermaze_mj import Config, WaterMaze
from watermaze_mj import config as config_module
from watermaze_mj.cli import main
from watermaze_mj.experiments import training
from watermaze_mj.analysis.episodes import write_episodes_csv
from watermaze_mj.experiments.maps import train_sofm
from watermaze_mj.experiments.runner import one_episode, run
from watermaze_mj.experiments.training import (
    TransitionsFileError,
    collect_transitions,
    evaluate,
    load_transitions,
    save_transitions,
    train_td,
)
from watermaze_mj.maze import FAST as FAST_PATH
from watermaze_mj.maze import Backends, BatchedMaze
from watermaze_mj.seeds import stream
from watermaze_mj.task import Task

pytestmark = pytest.mark.xdist_group("test_experiments")  # one worker builds the module's fixtures, once

FAST = dict(backends=FAST_PATH)
TINY = {"sofm": {"rows": 4, "cols": 4, "train_samples": 300}, "graph": {"walk_block": 40},
        "evaluation": {"chunk": 3}}


@pytest.fixture(scope="module")
def cfg():
    return Config.default().replace(**TINY)


@pytest.fixture(scope="module")
def som(cfg):
    return train_sofm(cfg, seed=0, camera="analytic")


@pytest.fixture(scope="module")
def transitions(cfg, som):
    return collect_transitions(cfg, som, 130, seed=1, **FAST)


@pytest.fixture(scope="module")
def kmaze(cfg):
    with WaterMaze(cfg, seed=0, sim="kinematic", camera="analytic") as m:
        yield m


def episode(cfg, policy, start, rng, som=None, **hooks):
    """One episode through the runner, on the fast path."""
    with BatchedMaze(cfg, 1, FAST_PATH) as maze:
        return run(maze, Task(cfg), [one_episode(policy, start, rng, som, cfg.episode.max_moves, **hooks)])[0].results[0]


def node_of(maze, som):
    return int(som.winner(maze.vector()[None])[0])


class Always:
    """A policy that always takes one action."""

    def __init__(self, action):
        self.action = action

    def act(self, node, rng):
        return self.action


# --------------------------------------------------------------------------- seeds and config


def test_streams_are_spawned_children_of_the_seed():
    root = np.random.SeedSequence(7)
    children = root.spawn(3)
    assert np.array_equal(stream(7, 2).generate_state(4), children[2].generate_state(4))
    assert np.array_equal(stream(7, 2, 5).generate_state(4), children[2].spawn(6)[5].generate_state(4))


def test_config_choices_are_the_navigators():
    assert set(config_module.NORMALISATIONS) == set(navigation.NORMALISATIONS)
    assert set(config_module.TD_UPDATES) == set(navigation.td.UPDATES)
    assert set(config_module.TD_EXPLORATIONS) == set(navigation.td.EXPLORATIONS)
    assert set(config_module.TD_TRACES) == set(navigation.td.TRACES)
    td = Config.default().td  # the config's defaults are the navigator's
    assert training.td_navigator(Config.default(), 4, 0)._meta() == TDNavigator(4, seed=0)._meta()
    assert (td.lam, td.lr, td.epsilon) == (0.0, 0.3, 0.1)


@pytest.mark.parametrize("overrides,message", [
    ({"td": {"lam": 1.5}}, "config key 'td.lam' must be in [0, 1], got 1.5"),
    ({"td": {"update": "batch"}}, "config key 'td.update' is 'batch'; choose from 'episode', 'online'"),
    ({"graph": {"normalisation": "nodes"}}, "config key 'graph.normalisation' is 'nodes'; choose from"),
    ({"sofm": {"rows": 0}}, "config key 'sofm.rows' must be in 1..100, got 0"),
    ({"sofm": {"cols": 300}}, "config key 'sofm.cols' must be in 1..100, got 300"),
    ({"evaluation": {"chunk": 0}}, "config key 'evaluation.chunk' must be >= 1, got 0"),
])
def test_bad_experiment_settings_name_the_key(overrides, message):
    with pytest.raises(ValueError) as err:
        Config.default().replace(**overrides)
    assert message in str(err.value) and "\n" not in str(err.value)


# --------------------------------------------------------------------------- the episode runner


def test_a_failed_episode_counts_max_moves(cfg):
    ep = episode(cfg, Always(0), (2.0, 2.0, 0.0), np.random.default_rng(0))  # circles in place
    assert not ep.success and not ep.truncated
    assert ep.moves == 50 and len(ep.actions) == 50
    assert ep.poses.shape == (51, 3) and ep.nodes.shape == (51,)
    assert len(ep.avoided) == len(ep.on_platform) == len(ep.sim_time) == 50


def test_an_episode_ends_on_the_platform(kmaze, som, cfg):
    ep = episode(cfg, Always(2), (6.1, 6.0, 0.0), np.random.default_rng(0), som)
    assert ep.success and ep.moves == len(ep.actions) == 2  # 1.4 m from the centre: 0.5 m, then onto the edge
    assert ep.on_platform.tolist() == [False, True]
    assert math.hypot(ep.poses[-1][0] - 7.5, ep.poses[-1][1] - 6.0) == pytest.approx(0.8, abs=1e-6)
    kmaze.reset(pose=(6.1, 6.0, 0.0), observe=False)
    assert ep.nodes[0] == node_of(kmaze, som) and ep.nodes[-1] == GOAL


def test_the_runner_rewards_td_and_the_oracle_sees_the_pose(som, cfg):
    td = training.td_navigator(cfg, som.n_nodes, seed=0)
    seen = []
    ep = episode(cfg, td, (2.0, 2.0, 0.0), np.random.default_rng(1), som,
                 on_move=lambda job, robot, move: seen.append(move))
    assert len(seen) == len(ep.actions) and seen[-1].moves == len(ep.actions)
    task = Task(cfg)  # the task's reward: the goal, or the timeout on the 50th move, plus avoidance
    assert [m.reward for m in seen] == [task.reward(m.on_platform, m.avoided, m.moves == 50 and not m.on_platform)
                                        for m in seen]
    assert not np.array_equal(td.q, training.td_navigator(cfg, som.n_nodes, seed=0).q)  # it learned
    oracle = episode(cfg, training.oracle_navigator(cfg), (4.0, 3.0, 0.0), np.random.default_rng(0), som)
    assert oracle.success and oracle.moves <= 12


def test_analytic_nodes_in_a_batch_equal_nodes_one_pose_at_a_time(kmaze, som, transitions):
    for t in range(0, 130, 13):
        kmaze.reset(pose=tuple(transitions.poses[t]), observe=False)
        assert node_of(kmaze, som) == transitions.nodes[t]


# --------------------------------------------------------------------------- transitions


def test_a_walk_continues_from_each_move_and_restarts_at_the_platform(som):
    cfg = Config.default().replace(platform={"radius": 2.0}, **TINY)  # many platform hits
    tr = collect_transitions(cfg, som, 200, seed=3, **FAST)
    hits = np.flatnonzero(tr.on_platform)
    assert len(hits) >= 3
    assert np.all(np.hypot(tr.next_poses[hits, 0] - 7.5, tr.next_poses[hits, 1] - 6.0) <= 2.0 + 1e-9)
    same_walk = tr.walk[1:] == tr.walk[:-1]
    goes_on = same_walk & ~tr.on_platform[:-1]
    np.testing.assert_array_equal(tr.poses[1:][goes_on], tr.next_poses[:-1][goes_on])
    np.testing.assert_array_equal(tr.nodes[1:][goes_on], tr.next_nodes[:-1][goes_on])
    restarts = np.flatnonzero(same_walk & tr.on_platform[:-1]) + 1  # a new random start (docs/task.md)
    start = tr.poses[restarts]
    assert np.all(np.hypot(start[:, 0] - 7.5, start[:, 1] - 6.0) > 2.0)
    assert np.all((start[:, :2] >= 0.5) & (start[:, :2] <= [9.5, 7.5]))
    assert not np.any(np.all(np.isclose(start, tr.next_poses[restarts - 1]), axis=1))


def test_collection_does_not_depend_on_the_workers_and_grows_by_appending(cfg, som, transitions):
    two = collect_transitions(cfg, som, 130, seed=1, workers=2, **FAST)  # 4 walks of <= 40
    shorter = collect_transitions(cfg, som, 55, seed=1, **FAST)
    for key in training.Transitions.ARRAYS:
        np.testing.assert_array_equal(getattr(two, key), getattr(transitions, key), err_msg=key)
        np.testing.assert_array_equal(getattr(shorter, key), getattr(transitions, key)[:55], err_msg=key)
    assert transitions.walk.tolist() == [0] * 40 + [1] * 40 + [2] * 40 + [3] * 10


def test_transitions_file_round_trip_and_another_sofm_in_one_line(tmp_path, cfg, som, transitions):
    path = tmp_path / "t.npz"
    save_transitions(path, transitions)
    back = load_transitions(path, som)
    for key in training.Transitions.ARRAYS:
        np.testing.assert_array_equal(getattr(back, key), getattr(transitions, key))
    other = SOFM(3, 3, seed=0).fit(np.asarray(som.weights).reshape(-1, 54))
    with pytest.raises(TransitionsFileError) as err:
        load_transitions(path, other)
    assert "was collected with a 4x4 SOFM (16 nodes), but the SOFM given is 3x3 (9 nodes)" in str(err.value)
    shifted = SOFM.from_weights(np.asarray(som.weights) + 1.0)
    with pytest.raises(TransitionsFileError, match="another 4x4 SOFM"):
        load_transitions(path, shifted)
    with pytest.raises(TransitionsFileError, match="does not exist"):
        load_transitions(tmp_path / "nope.npz")


def test_a_transitions_file_is_read_once_per_process_until_it_changes(tmp_path, cfg, som, transitions):
    path = tmp_path / "t.npz"
    save_transitions(path, transitions)
    first, again = load_transitions(path, som), load_transitions(path, som)
    assert again.nodes is first.nodes and not first.nodes.flags.writeable  # shared, so nobody may write it
    again.meta["n"] = -1
    assert load_transitions(path).meta["n"] == len(transitions)  # the header is each caller's own
    save_transitions(path, transitions.head(7))  # made again: read again
    assert len(load_transitions(path, som)) == 7


# --------------------------------------------------------------------------- TD training


@pytest.mark.parametrize("update", ["episode", "online"])
def test_a_td_checkpoint_equals_a_shorter_run(som, update):
    cfg = Config.default().replace(td={"update": update}, **TINY)
    long = train_td(cfg, som, 120, seed=2, checkpoints=[0, 37], **FAST)
    short = train_td(cfg, som, 37, seed=2, **FAST)
    assert sorted(long) == [0, 37, 120]
    np.testing.assert_array_equal(long[37].q, short[37].q)
    np.testing.assert_array_equal(long[0].q, training.td_navigator(cfg, 16, seed=2).q)
    assert not np.array_equal(long[120].q, long[37].q)


def test_td_training_counts_moves_and_cuts_the_last_episode(cfg, som):
    episodes = []
    train_td(cfg, som, 75, seed=0, on_episode=episodes.append, **FAST)
    assert sum(len(e.actions) for e in episodes) == 75
    assert all(e.success or len(e.actions) == 50 for e in episodes[:-1])
    assert episodes[-1].success or episodes[-1].truncated or len(episodes[-1].actions) == 50


# --------------------------------------------------------------------------- test runs


def test_same_seed_gives_identical_episode_csvs(tmp_path, cfg, som, transitions):
    graph = transitions.graph()
    paths = [tmp_path / "a.csv", tmp_path / "b.csv"]
    for path in paths:
        write_episodes_csv(path, evaluate(cfg, som, graph, 4, seed=5, **FAST))
    assert paths[0].read_bytes() == paths[1].read_bytes()
    assert len(paths[0].read_text().splitlines()) > 5


@pytest.mark.slow
def test_evaluation_does_not_depend_on_the_chunking(cfg, som, transitions):
    graph = transitions.graph()
    a = evaluate(cfg, som, graph, 7, seed=4, chunk=7, **FAST)
    b = evaluate(cfg, som, graph, 7, seed=4, chunk=2, workers=2, **FAST)
    assert len(a) == len(b) == 7
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.poses, y.poses)
        np.testing.assert_array_equal(x.actions, y.actions)
        np.testing.assert_array_equal(x.nodes, y.nodes)


def test_every_navigator_meets_the_same_starts_and_is_left_unchanged(cfg, som, transitions):
    graph = transitions.graph()
    counts = graph.counts.copy()
    runs = [evaluate(cfg, som, nav, 3, seed=8, **FAST)
            for nav in (graph, RandomNavigator(16), training.oracle_navigator(cfg))]
    for run in runs[1:]:
        np.testing.assert_array_equal([e.poses[0] for e in run], [e.poses[0] for e in runs[0]])
    np.testing.assert_array_equal(graph.counts, counts)
    assert graph.learning


def test_a_navigator_loaded_from_disk_decides_as_before(tmp_path, cfg, som, transitions):
    td = train_td(cfg, som, 200, seed=0, **FAST)[200]
    graph = transitions.graph()
    for nav, cls in ((td, TDNavigator), (graph, GraphNavigator)):
        nav.save(tmp_path / f"{nav.kind}.npz")
        back = cls.load(tmp_path / f"{nav.kind}.npz", expect_nodes=16)
        before = evaluate(cfg, som, nav, 3, seed=1, **FAST)
        after = evaluate(cfg, som, back, 3, seed=1, **FAST)
        for x, y in zip(before, after):
            np.testing.assert_array_equal(x.actions, y.actions)
        rng_a, rng_b = np.random.default_rng(0), np.random.default_rng(0)
        nav.learning = back.learning = False
        assert [nav.act(k, rng_a) for k in range(16)] == [back.act(k, rng_b) for k in range(16)]
    with pytest.raises(ValueError) as err:
        TDNavigator.load(tmp_path / "td.npz", expect_nodes=400)
    assert "was made for 16 SOFM nodes, but 400 are expected" in str(err.value)
    assert "\n" not in str(err.value)


@pytest.mark.slow
def test_physics_and_rendered_path_is_seeded_and_worker_independent(som):
    cfg = Config.default().replace(**{**TINY, "graph": {"walk_block": 12}})
    one = collect_transitions(cfg, som, 24, seed=0, backends=Backends("physics", "rendered"))
    two = collect_transitions(cfg, som, 24, seed=0, backends=Backends("physics", "rendered"), workers=2)
    for key in training.Transitions.ARRAYS:
        np.testing.assert_array_equal(getattr(one, key), getattr(two, key), err_msg=key)
    eps = [evaluate(cfg, som, one.graph(), 1, seed=0, backends=Backends()) for _ in range(2)]
    np.testing.assert_array_equal(eps[0][0].poses, eps[1][0].poses)
    np.testing.assert_array_equal(eps[0][0].nodes, eps[1][0].nodes)


# --------------------------------------------------------------------------- commands


@pytest.fixture(scope="module")
def tiny_toml(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "tiny.toml"
    path.write_text("[sofm]\nrows = 4\ncols = 4\ntrain_samples = 300\n[graph]\nwalk_block = 50\n")
    return path


def cli(*args, toml=None):
    extra = ["--sim", "kinematic", "--camera", "analytic", "--workers", "1"]
    return main([*map(str, args), *extra, *(["--config", str(toml)] if toml else [])])


def test_commands_end_to_end(tmp_path, tiny_toml):
    c, t, e = tmp_path / "c", tmp_path / "t", tmp_path / "e"
    assert cli("collect", "--transitions", 120, "--out", c, toml=tiny_toml) == 0
    assert {p.name for p in c.iterdir()} >= {"som.npz", "transitions.npz", "graph.npz", "walks.csv", "collect.json"}
    som = c / "som.npz"
    assert cli("train-td", "--moves", 90, "--checkpoints", "0,30", "--som", som, "--out", t, toml=tiny_toml) == 0
    assert {p.name for p in t.glob("td-*.npz")} == {"td-0.npz", "td-30.npz", "td-90.npz"}
    assert (t / "training.csv").read_text().startswith("episode,step,t,x,y,heading,action,node,on_platform")
    runs = [("graph", "--transitions", c / "transitions.npz", "--size", 100), ("graph", "--load", c / "graph.npz"),
            ("td", "--load", t / "td-90.npz"), ("random",), ("oracle",)]
    for kind, *more in runs:
        assert cli("evaluate", "--navigator", kind, *more, "--episodes", 3, "--som", som, "--out", e,
                   toml=tiny_toml) == 0
        rows = (e / f"episodes-{kind}.csv").read_text().splitlines()
        assert len(rows) >= 1 + 3 * 2 and rows[1].startswith("0,0,")
        assert '"mean_moves"' in (e / f"evaluate-{kind}.json").read_text()


@pytest.fixture(scope="module")
def made(tmp_path_factory, tiny_toml):
    """A 4x4 SOFM with transitions and a TD navigator, and a 3x3 SOFM."""
    d = tmp_path_factory.mktemp("made")
    assert cli("collect", "--transitions", 60, "--out", d, toml=tiny_toml) == 0
    assert cli("train-td", "--moves", 30, "--som", d / "som.npz", "--out", d, toml=tiny_toml) == 0
    cfg = Config.default().replace(sofm={"rows": 3, "cols": 3, "train_samples": 200})
    train_sofm(cfg, 0, "analytic").save(d / "som3.npz")
    return d


@pytest.mark.parametrize("args,message", [
    (["collect", "--transitions", "0", "--out", "OUT"], "argument --transitions: expected a positive integer, got 0"),
    (["train-td", "--moves", "-4", "--out", "OUT"], "argument --moves: expected a positive integer, got -4"),
    (["train-td", "--moves", "10", "--checkpoints", "5,20", "--out", "OUT"], "--checkpoints must be <= --moves (10)"),
    (["evaluate", "--navigator", "astar", "--out", "OUT"], "argument --navigator: unknown method 'astar'; choose from 'graph'"),
    (["evaluate", "--navigator", "graph", "--som", "MADE/nope.npz", "--transitions", "MADE/transitions.npz",
      "--out", "OUT"], "--som 'MADE/nope.npz' does not exist"),
    (["evaluate", "--navigator", "td", "--load", "MADE/missing.npz", "--out", "OUT"],
     "--load 'MADE/missing.npz' does not exist"),
    (["evaluate", "--navigator", "td", "--som", "MADE/som.npz", "--out", "OUT"], "--navigator td needs --load"),
    (["evaluate", "--navigator", "graph", "--som", "MADE/som3.npz", "--transitions", "MADE/transitions.npz",
      "--out", "OUT"], "was collected with a 4x4 SOFM (16 nodes), but the SOFM given is 3x3 (9 nodes)"),
    (["evaluate", "--navigator", "td", "--som", "MADE/som3.npz", "--load", "MADE/td-30.npz", "--out", "OUT"],
     "was made for 16 SOFM nodes, but 9 are expected"),
    (["evaluate", "--navigator", "graph", "--som", "MADE/som.npz", "--transitions", "MADE/transitions.npz",
      "--size", "61", "--out", "OUT"], "training size must be in 0..60"),
    (["evaluate", "--navigator", "graph", "--som", "MADE/transitions.npz", "--transitions", "MADE/transitions.npz",
      "--out", "OUT"], "not a SOFM file"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, made, capsys, args, message):
    args = [a.replace("OUT", str(tmp_path / "o")).replace("MADE", str(made)) for a in args]
    message = message.replace("MADE", str(made))
    capsys.readouterr()
    assert main(args) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], lines


def test_trajectory_csv_reloads_to_the_same_arrays(tmp_path, cfg, som, transitions):
    from watermaze_mj.analysis.episodes import EPISODE_COLUMNS, episodes_from_csv, read_episodes_csv

    eps = evaluate(cfg, som, transitions.graph(), 5, seed=6, **FAST)
    path = tmp_path / "t.csv"
    write_episodes_csv(path, eps)
    assert path.read_text().splitlines()[0] == ",".join(EPISODE_COLUMNS)
    back = episodes_from_csv(path, max_moves=cfg.episode.max_moves)
    assert len(back) == len(eps)
    for x, y in zip(eps, back):
        for f in ("poses", "nodes", "actions", "avoided", "on_platform", "sim_time"):
            np.testing.assert_array_equal(getattr(x, f), getattr(y, f), err_msg=f)
            assert getattr(x, f).dtype == getattr(y, f).dtype, f
        assert x.moves == y.moves and x.success == y.success
    cols = read_episodes_csv(path)
    first = cols["episode"] == 0
    np.testing.assert_array_equal(cols["t"][first], np.concatenate([[0.0], np.cumsum(eps[0].sim_time)]))
    assert cols["action"][first][0] == -1 and cols["step"][first][-1] == len(eps[0].actions)
    (tmp_path / "bad.csv").write_text("episode,step,x\n0,0,1.0\n")
    with pytest.raises(ValueError, match="is not a trajectory CSV: it has no 't' column"):
        read_episodes_csv(tmp_path / "bad.csv")

"""The one episode loop: many robots in lock step give exactly what one robot at a time gives."""

import numpy as np
import pytest

from navigation import RandomNavigator
from watermaze_mj import Config
from watermaze_mj.experiments import training
from watermaze_mj.experiments.maps import train_sofm
from watermaze_mj.experiments.runner import EpisodeSpec, Job, run
from watermaze_mj.experiments.training import (MazeContext, collect_transitions, evaluate, mdp_of,
                                               oracle_navigator, train_td, train_td_seeds)
from watermaze_mj.maze import FAST, BatchedMaze
from watermaze_mj.steps import Steps
from watermaze_mj.task import NO_LIMIT, Task

pytestmark = pytest.mark.xdist_group("test_runner")  # one worker builds the module's fixtures, once

FIELDS = ("poses", "nodes", "actions", "avoided", "on_platform", "sim_time")


@pytest.fixture(scope="module")
def setup():
    cfg = Config.default().replace(sofm={"rows": 8, "cols": 8, "train_samples": 2000})
    som = train_sofm(cfg, seed=0, camera="analytic")
    tr = collect_transitions(cfg, som, 1000, seed=0, backends=FAST)
    td = train_td(cfg, som, 1000, seed=0, backends=FAST)[1000]
    return cfg, som, {"graph": tr.graph(), "td": td, "random": RandomNavigator(som.n_nodes),
                      "oracle": oracle_navigator(cfg), "mdp": mdp_of(cfg, tr)}


def assert_same_episodes(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        for f in FIELDS:
            np.testing.assert_array_equal(getattr(x, f), getattr(y, f), err_msg=f)
        assert x.moves == y.moves


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["graph", "td", "random", "oracle", "mdp"])
def test_episodes_in_lock_step_equal_one_robot_at_a_time(setup, kind):
    """(The mdp navigator decides by the moves left in each episode: the runner gives them, as 40
    episodes at once share one navigator.)"""
    cfg, som, navs = setup
    together = evaluate(cfg, som, navs[kind], 40, seed=3, backends=FAST)  # 40 robots, one step for all
    alone = evaluate(cfg, som, navs[kind], 40, seed=3, backends=FAST, chunk=1)  # one robot per episode
    assert_same_episodes(together, alone)


def test_a_window_of_episodes_equals_the_same_episodes_of_a_longer_run(setup):
    cfg, som, navs = setup
    whole = evaluate(cfg, som, navs["graph"], 30, seed=4, backends=FAST)
    part = evaluate(cfg, som, navs["graph"], 10, seed=4, backends=FAST, lo=20)
    assert_same_episodes(whole[20:], part)


def test_fewer_robots_than_jobs_run_every_job_to_the_same_end(setup):
    """A maze of 3 robots runs 11 jobs as they free up; the results do not depend on the robot count."""
    cfg, som, navs = setup
    td = training.snapshot(navs["td"])
    td.learning = False  # one navigator in every job: it must not learn
    jobs = lambda: training.test_jobs(cfg, som, td, 5, 0, 11)  # noqa: E731
    with BatchedMaze(cfg, 3, FAST) as three, BatchedMaze(cfg, 11, FAST) as eleven:
        a = [j.results[0] for j in run(three, Task(cfg), jobs())]
        b = [j.results[0] for j in run(eleven, Task(cfg), jobs())]
    assert_same_episodes(a, b)
    td.learning = True
    with pytest.raises(ValueError, match="a learning td navigator is in two jobs at once"):
        run(BatchedMaze(cfg, 2, FAST), Task(cfg), jobs())


def test_walks_in_lock_step_equal_walk_by_walk(setup):
    """collect_transitions on the fast path moves every walk in lock step, the walks sharing one policy that
    answers for all their robots at once: the same arrays as one walk at a time on a one-robot maze (three
    whole walks and a cut one)."""
    cfg, som, _ = setup
    cfg = cfg.replace(graph={"walk_block": 200})
    fast = collect_transitions(cfg, som, 750, seed=5, backends=FAST)
    ctx = MazeContext(cfg, FAST, 1, som=som)
    parts = [training._walks_task(ctx, 5, [(w, n)])[0] for w, n in enumerate((200, 200, 200, 150))]
    ctx.close()
    for k in fast.ARRAYS:
        np.testing.assert_array_equal(getattr(fast, k), np.concatenate([p[k] for p in parts]), err_msg=k)
    assert fast.on_platform.sum() > 0 and fast.avoided.sum() > 0


@pytest.mark.slow
def test_td_training_of_seeds_in_lock_step_equals_one_run_per_seed(setup):
    """Three seeds' TD runs moved in lock step: every checkpoint equals that seed's own train_td."""
    cfg, som, _ = setup
    soms = [som, train_sofm(cfg, seed=1, camera="analytic"), som]
    seeds, marks = [0, 1, 7], (0, 10, 133, 400)
    together = train_td_seeds(cfg, soms, 400, seeds, FAST, marks)
    for s, m, got in zip(seeds, soms, together):
        alone = train_td(cfg, m, 400, s, FAST, checkpoints=marks)
        assert sorted(got) == sorted(alone) == list(marks)
        for n in marks:
            np.testing.assert_array_equal(got[n].q, alone[n].q, err_msg=f"seed {s} checkpoint {n}")
    assert not np.array_equal(together[0][400].q, together[2][400].q)  # the seeds differ


def test_a_budget_cuts_the_episode_in_progress_and_the_cap_ends_the_others(setup):
    cfg, som, navs = setup

    class Left:
        def act(self, node, rng):
            return 0  # circles in place: never the platform

    specs = [EpisodeSpec((2.0, 2.0, 0.0), np.random.default_rng(0), cap=7) for _ in range(3)]
    with BatchedMaze(cfg, 1, FAST) as maze:
        (job,) = run(maze, Task(cfg), [Job(Left(), specs, budget=17)])
    assert [len(e.actions) for e in job.results] == [7, 7, 3] and job.moves == 17
    assert [e.truncated for e in job.results] == [False, False, True]
    assert [e.moves for e in job.results] == [7, 7, 3]  # a cut episode counts the moves it made


def test_an_episode_longer_than_the_record_rows_is_recorded_whole_with_or_without_a_hook(setup):
    """The runner records moves in rows of 64 per robot (analysis/episodes.py): a walk of four rows is the
    moves its on_move hook saw, and the same walk of a job without a hook, on the other robot of the
    lock step, is recorded the same (a walk of seed 2 from (1, 1): 221 moves to the platform)."""
    cfg, _, _ = setup

    class Wander:
        def act(self, node, rng):
            return int(rng.integers(5))

    seen = []
    hook = lambda job, robot, move: seen.append(move)  # noqa: E731
    specs = lambda: [EpisodeSpec((1.0, 1.0, 0.5), np.random.default_rng(2), cap=None)]  # noqa: E731
    with BatchedMaze(cfg, 2, FAST) as maze:
        hooked, plain = run(maze, Task(cfg), [Job(Wander(), specs(), on_move=hook), Job(Wander(), specs())])
    (a,), (b,) = hooked.results, plain.results
    assert len(a.actions) == len(seen) > 3 * 64 and a.success and hooked.moves == plain.moves == len(seen)
    assert [m.action for m in seen] == a.actions.tolist() and a.poses.shape == (len(seen) + 1, 3)
    assert [m.on_platform for m in seen] == a.on_platform.tolist()
    assert_same_episodes([a], [b])


# --------------------------------------------------------------------------- the one step (steps.py)

def test_one_step_ends_each_robots_episode_at_its_cap_or_its_budget_and_punishes_only_the_cap():
    """Robot 0 capped at 3 moves, robot 1 uncapped, robot 2 capped at 5 with a budget of 2: circling in
    place (never the platform), 0 is truncated and punished at its 3rd move, 2 is cut at its 2nd (not
    punished), 1 goes on."""
    cfg = Config.default()
    task = Task(cfg)
    with BatchedMaze(cfg, 3, FAST) as maze:
        steps = Steps(maze, task)
        with pytest.raises(RuntimeError, match="no episode under way"):
            steps.step(np.zeros(3, np.int64))  # none began
        steps.begin(np.arange(3), [(2.0, 2.0, 0.0)] * 3, caps=[3, NO_LIMIT, 5], budgets=[NO_LIMIT, NO_LIMIT, 2])
        assert [steps.moves_left(r) for r in range(3)] == [3, None, 5]
        seen = [steps.step(np.zeros(3, np.int64)) for _ in range(2)]
        assert seen[1].cut.tolist() == [False, False, True] and seen[1].ended.tolist() == [False, False, True]
        assert not seen[1].truncated.any() and seen[1].reward[2] == task.reward(False, bool(seen[1].moves.avoided[2]))
        with pytest.raises(RuntimeError, match=r"robots \[2\] have no episode under way"):
            steps.step(np.zeros(3, np.int64))
        going = np.array([0, 1], np.int64)
        third = steps.step(np.zeros(2, np.int64), going)
        assert third.made.tolist() == [3, 3] and third.truncated.tolist() == [True, False]
        assert third.ended.tolist() == [True, False] and not third.cut.any()
        assert third.reward[0] == task.reward(False, bool(third.moves.avoided[0]), timed_out=True) <= -1.0
        for _ in range(60):
            s = steps.step(np.zeros(1, np.int64), going[1:])
        assert not s.ended[0] and steps.moves.tolist() == [3, 63, 2] and steps.moves_left(1) is None
        steps.begin(np.array([0], np.int64), [(6.4, 6.0, 0.0)], caps=1)  # the platform on the capped move
        s = steps.step(np.array([2]), np.array([0], np.int64))
        assert s.terminated[0] and not s.truncated[0] and s.reward[0] == task.reward(True)


def test_the_task_outcome_of_one_move_is_the_batched_rule():
    task = Task(Config.default())
    assert task.outcome(False, True, 7, 7) == (task.reward(False, avoided=True, timed_out=True), False, True)
    assert task.outcome(False, False, 10**9, None) == (0.0, False, False)
    reward, terminated, truncated = task.outcomes(np.array([False, True, False]), np.zeros(3, bool),
                                                  np.array([4, 4, 4]), np.array([4, 4, NO_LIMIT]))
    assert reward.tolist() == [-1.0, 1.0, 0.0] and truncated.tolist() == [True, False, False]

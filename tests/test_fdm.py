"""The Foster-Morris-Dayan actor-critic on view cells: its TD error and updates on a 3-view example by
hand, recruitment, the random start, seeded repeatability, save and load."""

import math

import numpy as np
import pytest

from navigation import GOAL
from navigation.errors import NavigatorError
from navigation.fdm import FDMNavigator

# three views far apart (in scaled units |x - x'| = 3.7 >> width 0.3): each view is its own cell
VIEWS = [np.zeros(54), np.full(54, 60.0), np.full(54, 120.0)]
A = 3


def test_the_td_error_and_the_updates_on_three_views_by_hand():
    nav = FDMNavigator(3, gamma=0.9, critic_lr=0.5, actor_lr=0.25)
    rng = np.random.default_rng(0)
    # episode 1: view 0 --A--> view 1 --A--> platform (reward 1)
    nav.act(0, rng, vector=VIEWS[0])
    nav.observe(0, A, 1, 0.0)
    nav.act(1, rng, vector=VIEWS[1])  # the first move's update: delta = 0 + 0.9 * V(x1) - V(x0) = 0
    assert nav.n_cells == 2 and np.allclose(nav.w, 0.0)
    nav.observe(1, A, GOAL, 1.0)  # on the platform: delta = 1 - V(x1) = 1
    assert nav.w == pytest.approx([0.0, 0.5]) and nav.z[1, A] == pytest.approx(0.25) and nav.z.sum() == pytest.approx(0.25)
    nav.end_episode(True)
    # episode 2: view 0 --A--> view 1: delta = 0 + 0.9 * 0.5 - 0 = 0.45
    nav.act(0, rng, vector=VIEWS[0])
    nav.observe(0, A, 1, 0.0)
    nav.act(1, rng, vector=VIEWS[1])
    assert nav.w[0] == pytest.approx(0.5 * 0.45) and nav.z[0, A] == pytest.approx(0.25 * 0.45)
    # a timeout's punishment, the episode ended without a next view: delta = -1 - V(x1) = -1.5
    nav.observe(1, 0, 2, -1.0)
    nav.end_episode(False)
    assert nav.w[1] == pytest.approx(0.5 - 0.5 * 1.5) and nav.z[1, 0] == pytest.approx(-0.25 * 1.5)
    # the actor: P(j) ~ exp(beta z_j . f)
    p = nav.probabilities(np.array([0.0, 1.0]))
    e = np.exp(2.0 * nav.z[1])
    assert p == pytest.approx(e / e.sum())


def test_an_untrained_robot_acts_at_random_and_a_new_view_becomes_a_cell_only_while_learning():
    nav = FDMNavigator(3)
    rng = np.random.default_rng(1)
    counts = np.bincount([nav.act(0, rng, vector=VIEWS[0]) for _ in range(5000)], minlength=5) / 5000
    assert np.allclose(counts, 0.2, atol=0.02) and nav.n_cells == 1  # one view, one cell
    nav.act(0, rng, vector=VIEWS[0] + 1.0)  # 54 / 120^2 away: within the width, no new cell
    assert nav.n_cells == 1
    nav.learning = False
    nav.act(0, rng, vector=VIEWS[2])
    assert nav.n_cells == 1  # tests recruit nothing
    with pytest.raises(NavigatorError, match="observes the panel heights"):
        nav.act(0, rng)


def test_it_is_seeded_and_saves_and_loads(tmp_path):
    from navigation import load_navigator

    def run(seed):
        nav, rng, out = FDMNavigator(3), np.random.default_rng(seed), []
        for episode in range(3):
            for k in range(3):
                out.append(nav.act(k, rng, vector=VIEWS[k]))
                nav.observe(k, out[-1], GOAL if k == 2 else k + 1, 1.0 if k == 2 else 0.0)
            nav.end_episode(True)
        return nav, out

    a, acts = run(5)
    assert acts == run(5)[1]
    a.save(str(tmp_path / "f.npz"))
    b = load_navigator(tmp_path / "f.npz", expect_nodes=3)
    assert isinstance(b, FDMNavigator) and b.n_cells == a.n_cells == 3
    assert np.array_equal(b.centres, a.centres) and np.array_equal(b.w, a.w) and np.array_equal(b.z, a.z)
    b.learning = a.learning = False
    r1, r2 = np.random.default_rng(9), np.random.default_rng(9)
    assert [a.act(k % 3, r1, vector=VIEWS[k % 3]) for k in range(9)] == [b.act(k % 3, r2, vector=VIEWS[k % 3])
                                                                      for k in range(9)]


@pytest.mark.parametrize("kw, message", [({"width": 0}, "width"), ({"gamma": 1.5}, "gamma"),
                                         ({"max_cells": 0}, "max_cells"), ({"beta": math.inf}, "beta")])
def test_bad_settings_are_one_line(kw, message):
    with pytest.raises(NavigatorError, match=message):
        FDMNavigator(3, **kw)


# fdm-coord: the coordinates learned from self-motion, the goal and the coordinate action

from navigation.base import ACTION_TURNS, STEP_M  # noqa: E402
from navigation.fdm import FDMCoordNavigator  # noqa: E402

EAST = [(1.0 + STEP_M * k, 2.0, 0.0) for k in range(3)]  # the three views half a metre apart eastwards


def _walk(nav, rng, poses, views=VIEWS, goal_at_end=False):
    """One episode through ``views`` at ``poses``: the actions taken."""
    acts = []
    for k, (view, pose) in enumerate(zip(views, poses)):
        acts.append(nav.act(k, rng, vector=view, pose=pose))
        last = k == len(views) - 1
        nav.observe(k, acts[-1], GOAL if last and goal_at_end else min(k + 1, 2), 1.0 if last and goal_at_end else 0.0)
    nav.end_episode(goal_at_end)
    return acts


def test_the_coordinates_learn_the_moves_by_temporal_differences_on_a_chain_by_hand():
    nav = FDMCoordNavigator(3, coord_lr=0.5, coord_lambda=0.0)
    rng = np.random.default_rng(0)
    nav.act(0, rng, vector=VIEWS[0], pose=EAST[0])
    nav.observe(0, 2, 1, 0.0)
    nav.act(1, rng, vector=VIEWS[1], pose=EAST[1])
    # delta_X = X(x1) - dx - X(x0) = 0 - 0.5 - 0: the first cell's X weight moves by 0.5 * -0.5; Y is untouched
    assert nav.uv[0] == pytest.approx([-0.25, 0.0]) and nav.uv[1] == pytest.approx([0.0, 0.0])
    nav.end_episode(False)
    for _ in range(60):
        _walk(nav, rng, EAST)
    x = [nav.coordinates(nav.features(v))[0] for v in VIEWS]
    assert np.diff(x) == pytest.approx([STEP_M, STEP_M], abs=1e-3)  # the estimates' differences are the moves
    # with a trace (lambda 1) a move's error also reaches the cells before it: the first view learns on move 2
    nav = FDMCoordNavigator(3, coord_lr=0.5, coord_lambda=1.0)
    _walk(nav, rng, EAST)
    assert nav.uv[0, 0] == pytest.approx(-0.25 + 0.5 * (0 - 0.5 - 0.0))  # traces 1 then 1 (lambda 1, f one-hot)
    assert nav.uv[1, 0] == pytest.approx(0.5 * (0 - 0.5 - 0.0))


def test_the_goal_is_stored_where_the_platform_is_found_and_the_coordinate_action_turns_toward_it():
    nav = FDMCoordNavigator(3)
    rng = np.random.default_rng(2)
    assert not nav.has_goal and nav.probabilities(np.zeros(0))[nav.COORD] == 0.0  # offered only once a goal is stored
    for _ in range(3):
        acts = _walk(nav, rng, EAST, goal_at_end=True)
    f = nav.features(VIEWS[2])
    heading = EAST[2][2] + ACTION_TURNS[acts[-1]]  # the last move as commanded, from the last view's estimate
    assert nav.goal == pytest.approx(nav.coordinates(f) + STEP_M * np.array([np.cos(heading), np.sin(heading)]))
    assert nav.probabilities(f)[nav.COORD] > 0
    nav.goal = nav.coordinates(f) + np.array([0.0, -5.0])  # due south of the estimate, the robot facing east
    assert nav.toward_goal(f, 0.0) == 4  # hard right: the nearest turn to -90 degrees
    nav.goal = nav.coordinates(f) + np.array([5.0, 0.5])  # 6 degrees left: straight on
    assert nav.toward_goal(f, 0.0) == 2
    nav.goal = nav.coordinates(f) + np.array([1.0, 0.5])  # 27 degrees left: hard left
    assert nav.toward_goal(f, 0.0) == 0 and nav.toward_goal(f, np.pi) == 4  # facing west, it is to the right


def test_the_actor_credits_the_coordinate_action_not_the_move_it_made():
    nav = FDMCoordNavigator(3, beta=50.0)
    rng = np.random.default_rng(3)
    nav.goal = np.array([10.0, 0.0])
    nav.act(0, rng, vector=VIEWS[0], pose=EAST[0])
    nav.z[0, nav.COORD] = 1.0  # make the coordinate action all but certain
    action = nav.act(0, rng, vector=VIEWS[0], pose=EAST[0])
    assert nav._choice == nav.COORD and action == 2  # the goal lies straight ahead
    before = nav.z.copy()
    nav.observe(0, action, GOAL, 1.0)  # delta = 1 - V = 1 (the first act's move was never observed)
    assert nav.z[0, nav.COORD] - before[0, nav.COORD] == pytest.approx(0.1) and np.array_equal(nav.z[:, :5], before[:, :5])


def test_it_reads_only_self_motion_and_heading_moving_the_room_changes_nothing(tmp_path):
    def run(offset, seed=4):
        nav, rng, acts = FDMCoordNavigator(3), np.random.default_rng(seed), []
        poses = [(x + offset[0], y + offset[1], h) for x, y, h in EAST]
        for _ in range(8):
            acts += _walk(nav, rng, poses, goal_at_end=True)
        return nav, acts

    a, acts = run((0.0, 0.0))
    b, moved = run((3.0, -2.0))
    assert acts == moved and np.array_equal(a.uv, b.uv) and np.array_equal(a.goal, b.goal)
    assert acts == run((0.0, 0.0))[1]  # seeded
    a.save(str(tmp_path / "c.npz"))
    from navigation import load_navigator

    c = load_navigator(tmp_path / "c.npz", expect_nodes=3)
    assert isinstance(c, FDMCoordNavigator) and np.array_equal(c.uv, a.uv) and np.array_equal(c.goal, a.goal)
    assert c.z.shape == (3, 6)
    with pytest.raises(NavigatorError, match="reads self-motion"):
        c.act(0, np.random.default_rng(0), vector=VIEWS[0])
    with pytest.raises(NavigatorError, match="coord_lambda"):
        FDMCoordNavigator(3, coord_lambda=1.5)

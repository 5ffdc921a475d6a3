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

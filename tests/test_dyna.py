"""The dyna navigator: its own moves counted as a model, untried actions planned optimistically (R-max),
on a hand-built chain 0 -> 1 -> 2 -> GOAL."""

import numpy as np
import pytest

from navigation import GOAL
from navigation.dyna import DynaNavigator, optimistic_value_iteration
from navigation.errors import NavigatorError

FORWARD = 2


def chain(optimism: float = 1.0, known: int = 1) -> DynaNavigator:
    nav = DynaNavigator(4, horizon=10, known=known, optimism=optimism)
    nav.learning = True
    for a, b in ((0, 1), (1, 2), (2, GOAL)):
        nav.observe(a, FORWARD, b, 0.0)
    return nav


def test_its_own_moves_are_counted_and_the_goal_is_learned_on_finding_it():
    nav = chain()
    assert nav.counts[0, FORWARD, 1] == nav.counts[1, FORWARD, 2] == nav.counts[2, FORWARD, 4] == 1  # GOAL last
    assert nav.counts.sum() == 3
    untried = nav.untried
    assert not untried[0, FORWARD] and not untried[2, FORWARD] and untried[3].all() and untried.sum() == 17
    nav.learning = False
    nav.observe(0, FORWARD, 1, 0.0)  # tests learn nothing
    assert nav.counts.sum() == 3


def test_an_untried_action_is_taken_to_reach_the_platform_within_optimism_moves():
    """By hand, k moves left: Q(2, fwd) = 1; Q(1, fwd) = 1 + J(2); Q(0, fwd) = 1 + J(1); an untried pair
    min(optimism, k)."""
    q = chain(optimism=3).table
    k = 10
    assert q[k, 2, FORWARD] == pytest.approx(1.0)
    assert q[k, 1, FORWARD] == pytest.approx(2.0) and q[k, 0, FORWARD] == pytest.approx(3.0)
    assert q[k, 0, 0] == q[k, 3, 4] == pytest.approx(3.0)  # untried: the optimistic 3
    assert q[2, 0, 0] == pytest.approx(2.0)  # with 2 moves left no guess is worth more than the 2 that remain
    nav = chain(optimism=5)
    rng = np.random.default_rng(0)
    assert [nav.act(n, rng, moves_left=10) for n in (0, 1, 2)] == [FORWARD] * 3  # the known path is shorter
    r_max = chain(optimism=1)  # R-max: an untried action is as good as a move onto the platform
    assert r_max.act(0, rng, moves_left=10) != FORWARD and r_max.act(2, rng, moves_left=10) in range(5)


def test_an_action_stays_optimistic_until_tried_known_times():
    nav = chain(optimism=5, known=2)
    assert nav.untried[0, FORWARD]  # tried once: still a guess
    nav.observe(0, FORWARD, 1, 0.0)
    assert not nav.untried[0, FORWARD]


def test_the_value_iteration_agrees_with_the_mdp_s_where_everything_is_tried():
    from navigation.mdp import model, value_iteration

    rng = np.random.default_rng(3)
    counts = rng.integers(1, 4, size=(6, 5, 7))
    p = model(counts, 0.0)
    assert np.allclose(optimistic_value_iteration(p, np.zeros((6, 5), bool), 20, 1.0), value_iteration(p, 20))


def test_it_saves_and_loads_with_its_settings_and_acts_the_same(tmp_path):
    from navigation import load_navigator

    nav = chain(optimism=4, known=1)
    nav.save(str(tmp_path / "d.npz"))
    back = load_navigator(tmp_path / "d.npz", expect_nodes=4)
    assert isinstance(back, DynaNavigator) and (back.known, back.optimism) == (1, 4.0)
    assert np.array_equal(back.counts, nav.counts) and np.allclose(back.table, nav.table)
    a = [nav.act(0, np.random.default_rng(7), moves_left=k) for k in range(1, 11)]
    assert a == [back.act(0, np.random.default_rng(7), moves_left=k) for k in range(1, 11)]


@pytest.mark.parametrize("kw, message", [({"known": 0}, "known"), ({"optimism": 0.5}, "optimism"),
                                         ({"optimism": float("inf")}, "optimism")])
def test_bad_settings_are_one_line(kw, message):
    with pytest.raises(NavigatorError, match=message):
        DynaNavigator(4, **kw)

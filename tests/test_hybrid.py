"""The hybrid navigator: the graph where its plan rests on enough data, TD where it learned, random elsewhere."""

import numpy as np
import pytest

from navigation import GOAL, GraphNavigator, HybridNavigator, TDNavigator


def parts():
    g = GraphNavigator(4)
    # node 0 --action 2--> GOAL seen 6 times; node 1 --action 4--> GOAL seen once
    g.add_transitions([0] * 6 + [1], [2] * 6 + [4], [GOAL] * 6 + [GOAL])
    td = TDNavigator(4, seed=0)
    q0 = td.q.copy()
    td.q[1] = [0, 0, 0, 5, 0]  # TD learned at nodes 1 and 2, prefers action 3
    td.q[2] = [0, 9, 0, 0, 0]
    return g, td, q0


def test_each_part_acts_where_its_data_vouch_for_it():
    g, td, q0 = parts()
    hy = HybridNavigator.from_parts(g, td, q0, min_count=5)
    rng = np.random.default_rng(0)
    assert hy.act(0, rng) == 2  # the graph: its first move seen 6 >= 5 times
    assert hy.act(1, rng) == 3  # the graph's plan rests on one observation: TD's greedy action
    assert hy.act(2, rng) == 1  # no plan: TD
    random_actions = {hy.act(3, rng) for _ in range(200)}  # neither knows node 3
    assert random_actions == {0, 1, 2, 3, 4}
    assert hy.shares() == {"graph": 0.25, "td": 0.5, "random": 0.25}
    # with min_count 1 the graph's single observation is trusted
    assert HybridNavigator.from_parts(g, td, q0, min_count=1).act(1, rng) == 4


def test_the_hybrid_only_tests_and_checks_its_parts():
    g, td, q0 = parts()
    hy = HybridNavigator.from_parts(g, td, q0)
    assert hy.learning is False and td.learning is False and g.learning is False
    with pytest.raises(ValueError, match="the graph has 4 nodes but TD has 5"):
        HybridNavigator(g, TDNavigator(5, seed=0), np.zeros(5, bool))
    with pytest.raises(ValueError, match=r"learned must be \(4,\) bools"):
        HybridNavigator(g, td, np.zeros(3, bool))
    with pytest.raises(ValueError, match="min_count must be an integer >= 1, got 0"):
        HybridNavigator(g, td, np.zeros(4, bool), min_count=0)

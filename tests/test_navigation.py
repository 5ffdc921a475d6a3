"""Navigators: hand-built graphs with hand-computed answers, TD on a chain, the oracle,
saving and loading, argument checks, determinism and the import boundary."""

from __future__ import annotations

import ast
import json
import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from navigation import (
    GOAL,
    N_ACTIONS,
    GraphNavigator,
    OracleNavigator,
    RandomNavigator,
    TDNavigator,
    load_navigator,
)
from navigation.graph import tight_moves
from navigation.oracle import move_relative

HARD_LEFT, LEFT, FORWARD, RIGHT, HARD_RIGHT = range(5)
NAV_DIR = pathlib.Path(__file__).resolve().parents[1] / "navigation"


def graph(n: int, edges, normalisation: str = "state-action") -> GraphNavigator:
    """A navigator that observed each (A, C, B) ``count`` times."""
    nav = GraphNavigator(n, normalisation)
    for a, c, b, count in edges:
        for _ in range(count):
            nav.observe(a, c, b, 0.0)
    return nav


def assert_plan(nav: GraphNavigator, node: int, action, path, prob) -> None:
    """Table, per-move networkx replanning and act all give the hand-computed answer."""
    for plan in (nav.plan(node), nav.plan_networkx(node)):
        assert plan.action == action
        assert plan.path == path
        assert plan.probability == pytest.approx(prob, rel=1e-12)
    literal = nav.plan_literal(node)
    assert literal.probability == pytest.approx(prob, rel=1e-12)
    assert nav.path_probability(node) == pytest.approx(prob, rel=1e-12)
    if action is not None:
        assert nav.act(node, np.random.default_rng(0)) == action


# --- hand-built graphs ------------------------------------------------------------------

LONG_PATH = [(0, LEFT, 1, 9), (0, LEFT, 3, 1), (1, LEFT, 2, 9), (1, LEFT, 3, 1),
             (2, LEFT, GOAL, 9), (2, LEFT, 3, 1)]  # 0.9 ** 3 = 0.729


@pytest.mark.parametrize(
    "goal_hits, action, path, prob",
    [(5, LEFT, [0, 1, 2, GOAL], 0.729),  # short 0.5 < long 0.729
     (8, FORWARD, [0, GOAL], 0.8)],      # short 0.8 > long 0.729
)
def test_long_likely_path_against_short_improbable_one(goal_hits, action, path, prob):
    nav = graph(4, LONG_PATH + [(0, FORWARD, GOAL, goal_hits), (0, FORWARD, 0, 10 - goal_hits)])
    assert_plan(nav, 0, action, path, prob)
    assert_plan(nav, 3, None, [], 0.0)


def test_tie_with_equal_hops_takes_the_smallest_action():
    nav = graph(3, [(0, LEFT, 1, 1), (0, RIGHT, 2, 1),
                    (1, FORWARD, GOAL, 1), (1, FORWARD, 1, 1),
                    (2, FORWARD, GOAL, 1), (2, FORWARD, 2, 1)])
    assert_plan(nav, 0, LEFT, [0, 1, GOAL], 0.5)


def test_tie_prefers_the_path_with_fewer_moves_over_the_smaller_action():
    # direct 1/4 against (1/2)(1/2): equal in float64 too
    nav = graph(4, [(0, HARD_RIGHT, GOAL, 1), (0, HARD_RIGHT, 3, 3),
                    (0, HARD_LEFT, 1, 1), (0, HARD_LEFT, 3, 1),
                    (1, FORWARD, GOAL, 1), (1, FORWARD, 1, 1)])
    assert_plan(nav, 0, HARD_RIGHT, [0, GOAL], 0.25)


def test_self_loops_and_probability_one_cycles_are_never_followed():
    nav = graph(4, [(0, HARD_LEFT, 0, 5),  # a certain self-loop costs 0: never useful
                    (0, FORWARD, 0, 99), (0, FORWARD, GOAL, 1),
                    (1, HARD_LEFT, 2, 1), (2, HARD_LEFT, 1, 1),  # a cycle of p = 1 edges
                    (2, HARD_RIGHT, 3, 1), (3, FORWARD, GOAL, 1), (3, FORWARD, 3, 1)])
    assert_plan(nav, 0, FORWARD, [0, GOAL], 0.01)
    assert_plan(nav, 1, HARD_LEFT, [1, 2, 3, GOAL], 0.5)
    assert_plan(nav, 2, HARD_RIGHT, [2, 3, GOAL], 0.5)  # not HARD_LEFT back to 1


def test_unreachable_goal_acts_at_random():
    nav = graph(3, [(0, FORWARD, 1, 3), (1, FORWARD, 0, 2), (2, FORWARD, GOAL, 1)])
    for node in (0, 1):
        assert_plan(nav, node, None, [], 0.0)
        assert not nav.has_path(node)
    assert nav.has_path(2)
    assert nav.reachable_fraction() == pytest.approx(1 / 3)
    got = [nav.act(0, rng) for rng in [np.random.default_rng(7)] for _ in range(20)]
    expected = list(np.random.default_rng(7).integers(N_ACTIONS, size=20))
    assert got == expected


def test_empty_graph_has_no_path_anywhere():
    nav = GraphNavigator(5)
    assert nav.reachable_fraction() == 0.0
    assert nav.plan_networkx(4) == (None, [], 0.0)


@pytest.mark.parametrize("right_hits, action, prob", [(3, RIGHT, 0.75), (1, LEFT, 0.5)])
def test_two_actions_to_the_same_node(right_hits, action, prob):
    nav = graph(2, [(0, LEFT, 1, 1), (0, LEFT, 0, 1),
                    (0, RIGHT, 1, right_hits), (0, RIGHT, 0, 1),
                    (1, FORWARD, GOAL, 1)])
    assert_plan(nav, 0, action, [0, 1, GOAL], prob)
    assert nav.plan_literal(0).action == action


EDGES_NORM = [(0, HARD_LEFT, GOAL, 1), (0, FORWARD, 1, 10),
              (1, FORWARD, GOAL, 1), (1, FORWARD, 1, 1)]


def test_the_two_normalisations_give_different_answers():
    # n(A,C,B)/n(A,C): the single try of HARD_LEFT reached GOAL, p = 1
    assert_plan(graph(2, EDGES_NORM, "state-action"), 0, HARD_LEFT, [0, GOAL], 1.0)
    # n(A,C,B)/n(A): 1/11 directly, or (10/11)(1/2) through node 1
    assert_plan(graph(2, EDGES_NORM, "state"), 0, FORWARD, [0, 1, GOAL], 5 / 11)


def test_probabilities_of_figure_5():
    nav = graph(3, [(0, HARD_RIGHT, 1, 4), (0, HARD_RIGHT, 2, 1), (0, LEFT, 0, 5)])
    p = nav.probabilities()
    assert p[0, HARD_RIGHT, 1] == pytest.approx(0.8)
    assert p[0, HARD_RIGHT, 2] == pytest.approx(0.2)
    assert p[0, LEFT, 0] == 1.0
    state = GraphNavigator(3, "state")
    state.add_transitions([0, 0, 0], [HARD_RIGHT, HARD_RIGHT, LEFT], [1, 2, 0])
    assert state.probabilities()[0].sum() == pytest.approx(1.0)
    assert state.probabilities()[0, HARD_RIGHT, 1] == pytest.approx(1 / 3)


def test_new_data_invalidates_the_table():
    nav = graph(2, [(0, FORWARD, 1, 1)])
    assert not nav.has_path(0)
    nav.observe(1, RIGHT, GOAL, 0.0)
    assert_plan(nav, 0, FORWARD, [0, 1, GOAL], 1.0)


def test_learning_off_freezes_the_counts():
    nav = graph(2, [(0, FORWARD, 1, 1)])
    nav.learning = False
    nav.observe(1, RIGHT, GOAL, 0.0)
    assert nav.n_transitions == 1


def test_bulk_transitions_equal_single_observations():
    rng = np.random.default_rng(3)
    a, c = rng.integers(10, size=500), rng.integers(5, size=500)
    b = np.where(rng.random(500) < 0.1, GOAL, rng.integers(10, size=500))
    one, bulk = GraphNavigator(10), GraphNavigator(10)
    for t in zip(a, c, b):
        one.observe(*t, 0.0)
    bulk.add_transitions(a, c, b)
    assert_array_equal(one.counts, bulk.counts)


# --- backward table == per-move networkx replanning ------------------------------------


def random_graph(rng: np.random.Generator, normalisation: str) -> GraphNavigator:
    """30-60 nodes, few small counts (many equal probabilities), self-loops, GOAL edges."""
    n = int(rng.integers(30, 61))
    goal_nodes = set(rng.choice(n, size=max(2, n // 10), replace=False).tolist())
    triples = []
    for a in range(n):
        for c in range(N_ACTIONS):
            for _ in range(int(rng.integers(0, 4))):
                r = rng.random()
                b = a if r < 0.4 else GOAL if (r < 0.55 and a in goal_nodes) else \
                    int((a + rng.integers(-4, 5)) % n)
                triples += [(a, c, b)] * int(rng.integers(1, 3))
    nav = GraphNavigator(n, normalisation)
    nav.add_transitions(*np.array(triples).T)
    return nav


@pytest.mark.slow
def test_backward_table_equals_networkx_replanning_on_random_graphs():
    rng = np.random.default_rng(2007)
    ties = 0
    for i in range(100):
        nav = random_graph(rng, ("state-action", "state")[i % 2])
        assert_array_equal(nav.table.action, nav.networkx_table())
        edges = nav.edges()
        tight = tight_moves(edges, nav.table.dist)
        ties += int((np.bincount(edges.a[tight], minlength=nav.n_nodes) > 1).sum())
        for node in rng.choice(nav.n_nodes, size=3, replace=False):
            assert nav.plan_networkx(node) == nav.plan(node)
            check_table_path(nav, int(node))
    assert ties > 100  # the tie rule is exercised


def check_table_path(nav: GraphNavigator, node: int) -> None:
    """The table's path is made of observed moves; its probability is the literal one's."""
    plan, literal = nav.plan(node), nav.plan_literal(node)
    assert (plan.action is None) == (literal.action is None)
    if plan.action is None:
        return
    p = nav.probabilities()
    steps = zip(plan.path[:-1], plan.path[1:])
    prob = math.prod(p[a, nav.table.action[a], b] for a, b in steps)
    assert prob == pytest.approx(plan.probability, rel=1e-9)
    assert literal.probability == pytest.approx(plan.probability, rel=1e-9)


# --- TD ---------------------------------------------------------------------------------


def chain_step(state: int, action: int) -> int:
    """A chain of 6 states, GOAL to the right of state 5: right actions step right,
    left actions step left (0 is a wall), forward stays."""
    if action in (RIGHT, HARD_RIGHT):
        return GOAL if state == 5 else state + 1
    if action in (HARD_LEFT, LEFT):
        return max(state - 1, 0)
    return state


def run_chain(nav: TDNavigator, rng: np.random.Generator, episodes: int) -> list[int]:
    """Episodes from random states (50 moves at most); the moves each took."""
    lengths = []
    for _ in range(episodes):
        state, moves = int(rng.integers(6)), 0
        nav.reset()
        while True:
            action = nav.act(state, rng)
            nxt, moves = chain_step(state, action), moves + 1
            reward = 1.0 if nxt == GOAL else -1.0 if moves == 50 else 0.0  # the task's goal and timeout
            nav.observe(state, action, nxt, reward)
            if nxt == GOAL or moves == 50:
                break
            state = nxt
        nav.end_episode(nxt == GOAL)
        lengths.append(moves)
    return lengths


@pytest.mark.parametrize("update", ["episode", "online"])
def test_td_learns_the_chain(update):
    nav = TDNavigator(6, seed=1, update=update)
    run_chain(nav, np.random.default_rng(1), episodes=200)
    assert set(nav.greedy_policy()) <= {RIGHT, HARD_RIGHT}
    nav.learning = False
    q_before = nav.q.copy()
    lengths = run_chain(nav, np.random.default_rng(2), episodes=20)
    assert_array_equal(nav.q, q_before)
    assert max(lengths) <= 6


def test_td_update_by_hand():
    for update in ("episode", "online"):
        nav = TDNavigator(2, init_scale=0.0, lr=0.5, gamma=0.9, lam=1.0, update=update)
        nav.observe(0, RIGHT, 1, 0.0)
        nav.observe(1, RIGHT, GOAL, 1.0)
        assert nav.q[1, RIGHT] == pytest.approx(0.5)   # 0.5 * (1 - 0)
        assert nav.q[0, RIGHT] == pytest.approx(0.45)  # through the trace gamma * lam


def test_td_timeout_end_is_terminal_and_applied_at_end_episode():
    nav = TDNavigator(3, init_scale=0.0, lr=0.5, lam=0.0)
    nav.observe(0, RIGHT, 1, 0.0)
    nav.observe(1, RIGHT, 2, -1.0)  # the timeout punishment
    assert not nav.q.any()  # "episode" mode: nothing before the episode ends
    nav.end_episode(False)
    assert nav.q[1, RIGHT] == pytest.approx(0.5 * -1.0)
    assert nav.q[0, RIGHT] == 0.0


def test_td_episode_and_online_apply_the_same_updates():
    rng = np.random.default_rng(5)
    navs = [TDNavigator(8, seed=3, update=u, lam=0.7, traces=t)
            for u in ("episode", "online") for t in ("replacing", "accumulating")]
    for _ in range(30):
        states = rng.integers(8, size=12)
        actions = rng.integers(5, size=12)
        rewards = rng.normal(size=12)
        for nav in navs:
            for t in range(11):
                nav.observe(states[t], actions[t], states[t + 1], rewards[t])
            nav.end_episode(False)
    assert_array_equal(navs[0].q, navs[2].q)
    assert_array_equal(navs[1].q, navs[3].q)
    assert not np.array_equal(navs[0].q, navs[1].q)


def test_td_episode_must_continue_where_the_last_move_ended():
    nav = TDNavigator(5)
    nav.observe(0, RIGHT, 1, 0.0)
    with pytest.raises(ValueError, match="node 3 does not continue the episode"):
        nav.observe(3, RIGHT, 4, 0.0)
    nav.reset()
    nav.observe(3, RIGHT, 4, 0.0)


def test_td_test_mode_is_greedy_with_random_ties():
    nav = TDNavigator(2, init_scale=0.0)
    nav.q[0] = [0.0, 1.0, 0.2, 1.0, -1.0]
    nav.learning = False
    rng = np.random.default_rng(0)
    assert {nav.act(0, rng) for _ in range(50)} == {LEFT, RIGHT}


def test_td_softmax_exploration_prefers_the_best_action():
    nav = TDNavigator(1, init_scale=0.0, exploration="softmax", temperature=0.1)
    nav.q[0] = [0.0, 0.0, 1.0, 0.0, 0.0]
    rng = np.random.default_rng(0)
    counts = np.bincount([nav.act(0, rng) for _ in range(500)], minlength=5)
    assert counts[FORWARD] > 400 and counts.sum() == 500


# --- determinism ------------------------------------------------------------------------


def test_same_seed_same_decisions():
    def trained(seed):
        nav = TDNavigator(6, seed=seed)
        run_chain(nav, np.random.default_rng(9), episodes=30)
        return nav

    a, b = trained(4), trained(4)
    assert_array_equal(a.q, b.q)
    assert not np.array_equal(a.q, trained(5).q)
    ga, gb = (random_graph(np.random.default_rng(11), "state-action") for _ in range(2))
    rng_a, rng_b = np.random.default_rng(1), np.random.default_rng(1)
    assert [ga.act(n, rng_a) for n in range(30)] == [gb.act(n, rng_b) for n in range(30)]


# --- oracle and random ------------------------------------------------------------------

PLATFORM = (7.5, 6.0, 0.8)


def oracle_episode(nav: OracleNavigator, pose, max_moves: int = 60) -> int:
    """Moves to reach the platform in an open plane (no walls)."""
    x, y, h = pose
    px, py, r = PLATFORM
    for moves in range(1, max_moves + 1):
        h += nav.turns[nav.act(0, np.random.default_rng(0), pose=(x, y, h))]
        for s in np.linspace(0.0, nav.step, 51)[1:]:
            if math.hypot(x + s * math.cos(h) - px, y + s * math.sin(h) - py) <= r:
                return moves
        x, y = x + nav.step * math.cos(h), y + nav.step * math.sin(h)
    return max_moves + 1


def test_oracle_steers_at_the_platform():
    nav = OracleNavigator(PLATFORM)
    assert nav.act(0, np.random.default_rng(0), pose=(2.5, 6.0, 0.0)) == FORWARD
    assert nav.act(0, np.random.default_rng(0), pose=(7.5, 1.0, 0.0)) == HARD_LEFT
    assert nav.act(0, np.random.default_rng(0), pose=(7.5, 1.0, math.pi)) == HARD_RIGHT


def test_oracle_is_near_optimal_and_does_not_circle():
    nav = OracleNavigator(PLATFORM)
    rng = np.random.default_rng(0)
    extra = []
    for _ in range(40):
        pose = (rng.uniform(0.5, 9.5), rng.uniform(0.5, 7.5), rng.uniform(-math.pi, math.pi))
        d = math.hypot(pose[0] - PLATFORM[0], pose[1] - PLATFORM[1])
        if d > PLATFORM[2]:
            extra.append(oracle_episode(nav, pose) - math.ceil((d - PLATFORM[2]) / nav.step))
    assert max(extra) <= 8  # turning round takes 6 moves and a detour
    assert np.mean(extra) <= 2.0
    # platform 0.95 m to the left, inside the turning circle: steering at it would circle
    assert oracle_episode(nav, (7.5, 6.0 - 0.95, math.pi)) <= 12


def fewest_moves(d: float, phi: float, step: float, max_depth: int = 9) -> int | None:
    """Exhaustive search: the fewest moves to the platform at distance d, bearing phi."""
    turns = np.array(OracleNavigator(PLATFORM).turns)
    d_, phi_, alive = np.array([d]), np.array([phi]), np.array([True])
    for depth in range(1, max_depth + 1):
        d_, phi_ = np.repeat(d_[alive], 5), np.repeat(phi_[alive], 5)
        hit, d_, phi_ = move_relative(d_, phi_, np.tile(turns, d_.size // 5), step, PLATFORM[2])
        if hit.any():
            return depth
        alive = d_ - PLATFORM[2] <= (max_depth - depth) * step + 1e-9
    return None


def test_oracle_matches_exhaustive_search_near_the_platform():
    nav, rng, checked = OracleNavigator(PLATFORM), np.random.default_rng(1), 0
    while checked < 20:
        d, phi, h = rng.uniform(0.85, 3.0), rng.uniform(-math.pi, math.pi), rng.uniform(-3, 3)
        best = fewest_moves(d, phi, nav.step)
        if best is None:
            continue
        pose = (PLATFORM[0] - d * math.cos(h + phi), PLATFORM[1] - d * math.sin(h + phi), h)
        assert oracle_episode(nav, pose) == best
        checked += 1


def test_oracle_needs_a_fresh_pose():
    nav = OracleNavigator(PLATFORM)
    nav.set_pose((1.0, 1.0, 0.0))
    nav.act(0, np.random.default_rng(0))
    with pytest.raises(ValueError, match="needs the pose"):
        nav.act(0, np.random.default_rng(0))


def test_random_navigator_is_uniform_and_seeded():
    nav = RandomNavigator(4)
    got = [nav.act(1, np.random.default_rng(3)) for _ in range(3)]
    assert len(set(got)) == 1
    counts = np.bincount([nav.act(1, r) for r in [np.random.default_rng(0)] for _ in range(5000)])
    assert counts.min() > 900


# --- saving and loading -----------------------------------------------------------------


def test_graph_save_load_gives_identical_decisions(tmp_path):
    nav = random_graph(np.random.default_rng(8), "state")
    nav.save(tmp_path / "graph.npz")
    back = load_navigator(tmp_path / "graph.npz", expect_nodes=nav.n_nodes)
    assert isinstance(back, GraphNavigator) and back.normalisation == "state"
    assert_array_equal(back.counts, nav.counts)
    assert_array_equal(back.table.action, nav.table.action)


def test_td_save_load_gives_identical_decisions(tmp_path):
    nav = TDNavigator(6, seed=2, update="online", exploration="softmax", lam=0.5)
    run_chain(nav, np.random.default_rng(0), episodes=20)
    nav.save(tmp_path / "td.npz")
    back = TDNavigator.load(tmp_path / "td.npz")
    assert_array_equal(back.q, nav.q)
    assert (back.update, back.exploration, back.lam) == ("online", "softmax", 0.5)
    rng_a, rng_b = np.random.default_rng(1), np.random.default_rng(1)
    assert [nav.act(s % 6, rng_a) for s in range(60)] == [back.act(s % 6, rng_b) for s in range(60)]


def test_baselines_save_and_load(tmp_path):
    OracleNavigator(PLATFORM, lookahead=1).save(tmp_path / "o.npz")
    RandomNavigator(9).save(tmp_path / "r")  # the path is used as given
    oracle = load_navigator(tmp_path / "o.npz")
    assert isinstance(oracle, OracleNavigator) and oracle.lookahead == 1
    assert oracle.platform == PLATFORM
    assert load_navigator(tmp_path / "r").n_nodes == 9


def one_line_error(call, *args, **kwargs) -> str:
    with pytest.raises(ValueError) as info:
        call(*args, **kwargs)
    message = str(info.value)
    assert "\n" not in message
    return message


def test_loading_for_another_size_fails_in_one_line(tmp_path):
    GraphNavigator(16).save(tmp_path / "g.npz")
    message = one_line_error(load_navigator, tmp_path / "g.npz", expect_nodes=400)
    assert "made for 16 SOFM nodes, but 400 are expected" in message


def test_loading_bad_files_fails_in_one_line(tmp_path):
    assert "does not exist" in one_line_error(load_navigator, tmp_path / "none.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    assert "not a navigator file" in one_line_error(load_navigator, tmp_path / "junk.npz")
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    assert "is not a navigator file: it has no 'meta' header" in one_line_error(load_navigator, tmp_path / "other.npz")
    TDNavigator(4).save(tmp_path / "td.npz")
    assert "holds a 'td' navigator" in one_line_error(GraphNavigator.load, tmp_path / "td.npz")
    nav = TDNavigator(4)
    nav.q[1, 2] = np.nan
    write_old_layout(tmp_path / "nan.npz", "td", nav._meta(), {"q": nav.q})
    assert "array 'q' holds NaN or inf" in one_line_error(load_navigator, tmp_path / "nan.npz")
    graph = GraphNavigator(4)
    write_old_layout(tmp_path / "neg.npz", "graph", graph._meta(), {"counts": graph.counts - 1})
    assert "array 'counts' holds negative values" in one_line_error(load_navigator, tmp_path / "neg.npz")
    write_old_layout(tmp_path / "short.npz", "graph", graph._meta(), {"counts": graph.counts[:2]})
    assert "array 'counts' has shape (2," in one_line_error(load_navigator, tmp_path / "short.npz")
    write_old_layout(tmp_path / "v2.npz", "graph", {**graph._meta(), "version": 2}, {"counts": graph.counts})
    assert "version 2; expected 'watermaze-mj navigator' version 1" in one_line_error(load_navigator,
                                                                                       tmp_path / "v2.npz")


def write_old_layout(path, kind, meta, arrays):
    """A navigator file as written before the one artifact layout: the header under ``header``,
    first (navigation/storage.py of then)."""
    header = {"format": "watermaze-mj navigator", "version": 1, "kind": kind, **meta}
    with open(path, "wb") as handle:
        np.savez_compressed(handle, header=np.array(json.dumps(header, sort_keys=True)), **arrays)


def test_files_of_the_old_layout_load_as_they_were_saved(tmp_path):
    """Old files (header under ``header``) still load, to the same navigator; new ones hold ``meta``."""
    graph = random_graph(np.random.default_rng(8), "state")
    td = TDNavigator(6, seed=2, update="online", exploration="softmax", lam=0.5)
    run_chain(td, np.random.default_rng(0), episodes=20)
    for nav in (graph, td, OracleNavigator(PLATFORM, lookahead=1), RandomNavigator(9)):
        old, new = tmp_path / f"old-{nav.kind}.npz", tmp_path / f"new-{nav.kind}.npz"
        write_old_layout(old, nav.kind, {**nav._meta(), "provenance": {"made": "before"}}, nav._arrays())
        nav.save(new, provenance={"made": "before"})
        with np.load(new, allow_pickle=False) as z:
            assert "meta" in z.files and "header" not in z.files
        a, b = load_navigator(old, expect_nodes=nav.n_nodes), load_navigator(new, expect_nodes=nav.n_nodes)
        assert type(a) is type(b) is type(nav) and a.provenance == b.provenance == {"made": "before"}
        assert a._meta() == b._meta() == nav._meta()
        for key, array in nav._arrays().items():
            assert_array_equal(a._arrays()[key], array)
            assert_array_equal(b._arrays()[key], array)
        assert "made for" in one_line_error(load_navigator, old, expect_nodes=(nav.n_nodes or 0) + 1)


# --- argument checks --------------------------------------------------------------------

NAVIGATORS = [lambda: GraphNavigator(400), lambda: TDNavigator(400), lambda: RandomNavigator(400)]


@pytest.mark.parametrize("make", NAVIGATORS)
def test_out_of_range_arguments_are_named(make):
    nav, rng = make(), np.random.default_rng(0)
    assert one_line_error(nav.act, 400, rng) == "node 400 is out of range; allowed 0..399"
    assert one_line_error(nav.observe, -1, 0, 1, 0.0).startswith("node -1 is out of range")
    assert one_line_error(nav.observe, 0, 5, 1, 0.0).startswith(
        "action 5 is out of range; allowed 0..4")
    assert one_line_error(nav.observe, 0, 0, -2, 0.0) == (
        f"next_node -2 is out of range; allowed 0..399 or GOAL ({GOAL})")
    assert "node must be an integer, got float 1.5" in one_line_error(nav.act, 1.5, rng)
    assert "rng must be a numpy.random.Generator" in one_line_error(nav.act, 0, 42)
    assert "reward must be finite" in one_line_error(nav.observe, 0, 0, 1, float("nan"))


def test_unknown_options_list_the_choices():
    assert one_line_error(GraphNavigator, 4, "nodes") == (
        "unknown normalisation 'nodes'; choose from 'state', 'state-action', 'pseudo-count'")
    assert one_line_error(TDNavigator, 4, update="batch") == (
        "unknown update 'batch'; choose from 'episode', 'online'")
    message = one_line_error(TDNavigator, 4, exploration="greedy")
    assert "choose from 'epsilon', 'softmax'" in message
    assert "gamma must be in [0, 1], got 1.5" in one_line_error(TDNavigator, 4, gamma=1.5)
    assert "n_nodes must be a positive integer, got 0" in one_line_error(GraphNavigator, 0)
    assert "platform must be" in one_line_error(OracleNavigator, (1.0, 2.0))
    assert "index" not in one_line_error(GraphNavigator(3).add_transitions, [0], [9], [1])


# --- the import boundary ----------------------------------------------------------------


def test_navigation_imports_only_numpy_networkx_numba_and_the_standard_library():
    """(numba: TD's compiled episode replay, as perception's kernels are compiled; no simulator, no camera)"""
    allowed = {"numpy", "networkx", "numba", "navigation", "watermaze_common", "__future__"} | set(sys.stdlib_module_names)
    for path in NAV_DIR.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 else []
            for name in names:
                assert name.split(".")[0] in allowed, f"{path.name} imports {name}"
    code = ("import sys, navigation; bad = [m for m in sys.modules if m.split('.')[0] in "
            "('mujoco', 'watermaze_mj', 'perception', 'cv2')]; print(bad); assert not bad")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=NAV_DIR.parent)


# --- the readings of the paper's edge probability (docs/navigation.md) -------------------


def hand_counts() -> np.ndarray:
    """Node 0: action 0 led to node 1 twice and to node 2 once; action 1 led to node 1 once."""
    counts = np.zeros((3, 5, 4), dtype=np.int64)
    counts[0, 0, 1], counts[0, 0, 2], counts[0, 1, 1] = 2, 1, 1
    return counts


@pytest.mark.parametrize("normalisation,alpha,want", [
    ("state", 1.0, {(0, 0, 1): 2 / 4, (0, 0, 2): 1 / 4, (0, 1, 1): 1 / 4}),  # n(A,C,B) / n(A), n(A) = 4
    ("state-action", 1.0, {(0, 0, 1): 2 / 3, (0, 0, 2): 1 / 3, (0, 1, 1): 1.0}),  # / n(A,C)
    ("pseudo-count", 1.0, {(0, 0, 1): 2 / 4, (0, 0, 2): 1 / 4, (0, 1, 1): 1 / 2}),  # / (n(A,C) + 1)
    ("pseudo-count", 3.0, {(0, 0, 1): 2 / 6, (0, 0, 2): 1 / 6, (0, 1, 1): 1 / 4}),
    ("pseudo-count", 0.0, {(0, 0, 1): 2 / 3, (0, 0, 2): 1 / 3, (0, 1, 1): 1.0}),  # alpha 0: Fig. 5's
])
def test_each_normalisation_gives_the_hand_computed_probabilities(normalisation, alpha, want):
    nav = GraphNavigator(3, normalisation, alpha=alpha)
    a, c, b = np.nonzero(hand_counts())
    nav.add_transitions(np.repeat(a, hand_counts()[a, c, b]), np.repeat(c, hand_counts()[a, c, b]),
                        np.repeat(b, hand_counts()[a, c, b]))
    p = nav.probabilities()
    got = {tuple(int(v) for v in k): float(p[k]) for k in zip(*np.nonzero(p))}
    assert got == pytest.approx(want)


def test_the_texts_formula_does_not_make_a_once_seen_action_certain():
    """With sparse data Fig. 5's reading gives a once-seen (A, C) probability 1 (cost 0); the text's
    formula and the pseudo-count do not, so a plan through a well-seen edge can win."""
    for normalisation, once in (("state-action", 1.0), ("state", 0.25), ("pseudo-count", 0.5)):
        nav = GraphNavigator(3, normalisation)
        counts = hand_counts()
        a, c, b = np.nonzero(counts)
        nav.add_transitions(np.repeat(a, counts[a, c, b]), np.repeat(c, counts[a, c, b]), np.repeat(b, counts[a, c, b]))
        assert nav.probabilities()[0, 1, 1] == pytest.approx(once)


def test_a_bad_prior_count_is_refused():
    with pytest.raises(ValueError, match="alpha .* must be a finite number >= 0, got -1"):
        GraphNavigator(3, "pseudo-count", alpha=-1)


# --- the mdp navigator: value iteration -------------------------------------------------

from navigation import MDPNavigator  # noqa: E402
from navigation.mdp import model, value_iteration  # noqa: E402


def test_value_iteration_on_a_chain_gives_the_expected_moves():
    """Nodes 0..3 in a line, GOAL after 3; action 3 moves on with probability 1/2 (else stays): four
    steps of two expected moves each from node 0, so 8, 6, 4, 2; action 1 always stays."""
    n = 4
    p = np.zeros((n, 5, n + 1))
    p[:, :, :n] = np.eye(n)[:, None, :]  # every action stays ...
    for a in range(n):
        p[a, 3] = 0.0
        p[a, 3, a] = p[a, 3, a + 1] = 0.5  # ... but action 3 moves on half of the time (node 3 -> GOAL)
    q = value_iteration(p, horizon=50)
    np.testing.assert_allclose(q[50].min(axis=1), [8.0, 6.0, 4.0, 2.0], atol=1e-6)
    assert (q[50].argmin(axis=1) == 3).all()
    np.testing.assert_array_equal(q[1].min(axis=1), [1.0, 1.0, 1.0, 1.0])  # one move left: it counts 1 either way


def test_value_iteration_on_a_grid_finds_the_shortest_paths():
    """A 3 x 3 grid, GOAL beyond the corner (2, 2); actions 0..3 move one cell (left, up, right, down),
    deterministically, into a wall stays; from (r, c) the fewest moves are (2 - r) + (2 - c) + 1."""
    cells = [(r, c) for r in range(3) for c in range(3)]
    counts = np.zeros((9, 5, 10), dtype=np.int64)
    for k, (r, c) in enumerate(cells):
        for a, (dr, dc) in enumerate(((0, -1), (-1, 0), (0, 1), (1, 0))):
            rr, cc = min(max(r + dr, 0), 2), min(max(c + dc, 0), 2)
            target = 9 if (r, c) == (2, 2) and a in (2, 3) else cells.index((rr, cc))
            counts[k, a, target] = 3
        counts[k, 4, k] = 3  # action 4: stay
    nav = MDPNavigator(9, horizon=20, alpha=0.0)
    a, c, b = np.nonzero(counts)
    nxt = np.where(b == 9, GOAL, b)
    nav.add_transitions(np.repeat(a, counts[a, c, b]), np.repeat(c, counts[a, c, b]), np.repeat(nxt, counts[a, c, b]))
    want = [(2 - r) + (2 - c) + 1 for r, c in cells]
    assert [nav.expected_moves(k) for k in range(9)] == pytest.approx(want)
    rng = np.random.default_rng(0)
    for k, (r, c) in enumerate(cells):  # every chosen action is on a shortest path
        nav.reset()
        action = nav.act(k, rng)
        if (r, c) == (2, 2):
            assert action in (2, 3)
        else:
            assert action in ((2,) if c < 2 else ()) + ((3,) if r < 2 else ())


def test_the_mdp_prior_spreads_an_untried_action_over_what_the_node_does():
    counts = hand_counts()
    p = model(counts, alpha=1.0)
    assert p[0, 1].sum() == pytest.approx(1.0) and p[0, 4].sum() == pytest.approx(1.0)
    np.testing.assert_allclose(p[0, 4, :3], [0.0, 3 / 4, 1 / 4])  # never tried: node 0's own outcomes
    np.testing.assert_allclose(p[0, 1, :3], [0.0, (1 + 3 / 4) / 2, (1 / 4) / 2])
    np.testing.assert_allclose(p[1, 2, :3], [0.0, 1.0, 0.0])  # a node never seen stays where it is


def test_the_mdp_navigator_saves_and_loads_and_acts_at_random_where_it_knows_nothing(tmp_path):
    nav = MDPNavigator(3, horizon=10, alpha=1.0)
    counts = hand_counts()
    a, c, b = np.nonzero(counts)
    nav.add_transitions(np.repeat(a, counts[a, c, b]), np.repeat(c, counts[a, c, b]), np.repeat(b, counts[a, c, b]))
    nav.save(tmp_path / "m.npz")
    back = MDPNavigator.load(tmp_path / "m.npz", expect_nodes=3)
    np.testing.assert_array_equal(back.table, nav.table)
    rng = np.random.default_rng(1)
    assert len({nav.act(2, rng) for _ in range(60)}) == 5  # node 2: nothing known, every action equal


# --- TD's test-time policy -----------------------------------------------------------------


@pytest.mark.parametrize("policy", ["softmax", "greedy", "greedy-ties", "epsilon"])
def test_td_test_policies_are_seeded_and_repeatable(policy):
    nav = TDNavigator(4, seed=2, test_policy=policy)
    nav.learning = False
    a = [nav.act(k % 4, np.random.default_rng(7)) for k in range(40)]
    b = [nav.act(k % 4, np.random.default_rng(7)) for k in range(40)]
    assert a == b


def test_untrained_td_tests_like_the_random_policy_only_with_softmax():
    """Random initial preferences (+-0.01): greedy always takes the same action in a node (loops);
    softmax at the default temperature (0.02) tries every action: no two preferences differ by more
    than 0.02, so no action is more than e times as likely as another (each >= 1 / (1 + 4e))."""
    greedy = TDNavigator(1, seed=0, test_policy="greedy")
    soft = TDNavigator(1, seed=0)
    assert soft.test_temperature == 0.02 and soft.init_scale == 0.01
    greedy.learning = soft.learning = False
    rng = np.random.default_rng(0)
    assert len({greedy.act(0, rng) for _ in range(200)}) == 1
    shares = np.bincount([soft.act(0, rng) for _ in range(5000)], minlength=5) / 5000
    want = np.exp(soft.q[0] / 0.02) / np.exp(soft.q[0] / 0.02).sum()
    np.testing.assert_allclose(shares, want, atol=0.02)  # the softmax of the preferences, sampled
    assert shares.min() > 1 / (1 + 4 * np.e) and shares.max() / shares.min() < np.e * 1.3


def test_trained_preferences_still_decide_under_softmax():
    nav = TDNavigator(1, seed=0)
    nav.q[0] = [0.0, 0.0, 0.5, 0.0, 0.0]  # one action clearly best, as after training
    nav.learning = False
    rng = np.random.default_rng(0)
    assert np.bincount([nav.act(0, rng) for _ in range(500)], minlength=5)[2] > 490


def test_td_files_without_a_test_policy_load_as_they_acted(tmp_path):
    nav = TDNavigator(3, seed=1, test_policy="greedy-ties")
    nav.save(tmp_path / "t.npz")
    back = TDNavigator.load(tmp_path / "t.npz")
    assert back.test_policy == "greedy-ties"


def test_td_action_choices_draw_what_numpys_calls_draw_bit_for_bit():
    """navigation/td.py's greedy and softmax choices, on Python floats, against the numpy calls they
    replaced (``flatnonzero(v == v.max())[rng.integers(k)]`` and ``rng.choice(5, p=...)``): the same
    action and the same generator state after it, over random, tied and near-tied values."""
    from navigation.td import greedy_action, softmax_action

    def greedy_ref(values, rng):
        best = np.flatnonzero(values == values.max())
        return int(best[rng.integers(best.size)])

    def softmax_ref(values, temperature, rng):
        z = np.exp((values - values.max()) / temperature)
        return int(rng.choice(values.size, p=z / z.sum()))

    g = np.random.default_rng(0)
    for t in range(3000):  # (300,000 checked once by hand)
        v = g.normal(0, [0.001, 0.01, 0.1, 1.0][t % 4], 5)
        if t % 5 == 0:
            v[:] = v[0]
        elif t % 5 == 1:
            v[g.integers(5)] = v.max()
        temperature = [0.02, 0.05, 1.0, 1e-4][t % 3]
        seed = int(g.integers(1 << 31))
        for ours, ref in ((lambda r: greedy_action(v, r), lambda r: greedy_ref(v, r)),
                          (lambda r: softmax_action(v, temperature, r), lambda r: softmax_ref(v, temperature, r))):
            a, b = np.random.default_rng(seed), np.random.default_rng(seed)
            assert ours(a) == ref(b)
            assert a.random() == b.random()  # the same draws consumed
    # the batch of act_many: every row's softmax choice, each robot drawing from its own generator
    from navigation.td import softmax_actions

    values = g.normal(0, 0.01, (500, 5))
    values[::7] = values[::7, :1]  # rows of five equal values
    for temperature in (0.02, 1e-4):
        seeds = g.integers(1 << 31, size=500).tolist()
        batch = softmax_actions(values, temperature, [np.random.default_rng(s) for s in seeds])
        assert batch.tolist() == [softmax_ref(v, temperature, np.random.default_rng(s)) for v, s in zip(values, seeds)]


def test_act_many_gives_each_robot_what_act_gives_it_and_draws_the_same():
    """Every built-in navigator's batch answer (act_many, what the runner asks in a lock step) against
    act robot by robot: the same actions, and each robot's generator left in the same state (nodes with
    and without a path, tied values, every test policy of TD, the mdp at every moves-left, the oracle
    anywhere in the room and on the platform)."""
    from navigation import GraphNavigator, HybridNavigator, MDPNavigator, OracleNavigator, RandomNavigator, TDNavigator

    n, g = 12, np.random.default_rng(5)
    graph = GraphNavigator(n)
    nodes, actions = g.integers(0, n, 300), g.integers(0, 5, 300)
    nxt = np.where(g.random(300) < 0.1, -1, g.integers(0, n, 300))
    graph.add_transitions(nodes[:150], actions[:150], nxt[:150])  # some nodes keep no path to the goal
    mdp = MDPNavigator(n, horizon=6)
    mdp.add_transitions(nodes, actions, nxt)
    navs = [graph, mdp, RandomNavigator(n)]
    for policy in ("softmax", "greedy", "greedy-ties", "epsilon"):
        td = TDNavigator(n, seed=3, test_policy=policy)
        td.q[::3] = 0.0  # ties
        td.learning = False
        navs.append(td)
    navs.append(HybridNavigator(graph, navs[-1], g.random(n) < 0.5, min_count=1))
    navs.append(OracleNavigator((7.0, 5.5, 0.6), n, lookahead=2))
    poses = np.column_stack([g.uniform(0.3, 9.7, 200), g.uniform(0.3, 7.7, 200), g.uniform(-np.pi, np.pi, 200)])
    poses[:20, :2] = (7.0, 5.5) + g.uniform(-0.4, 0.4, (20, 2))  # on the platform: every action ties
    for nav in navs:
        robots = g.integers(0, n, 200)
        seeds = g.integers(1 << 31, size=200).tolist()
        extra = ({"moves_left": g.integers(0, 9, 200)} if nav.uses_moves_left else
                 {"pose": poses} if nav.uses_pose else {})
        a = [np.random.default_rng(s) for s in seeds]
        b = [np.random.default_rng(s) for s in seeds]
        many = nav.act_many(robots, a, **extra)
        one = [nav.act(int(r), rng, **{k: (tuple(v[i]) if k == "pose" else int(v[i])) for k, v in extra.items()})
               for i, (r, rng) in enumerate(zip(robots, b))]
        assert many.dtype == np.int64 and many.tolist() == one, nav.kind
        assert [r.random() for r in a] == [r.random() for r in b], nav.kind
    with pytest.raises(Exception, match="out of range"):
        graph.act_many(np.array([0, n]), [np.random.default_rng(0)] * 2)


def test_the_compiled_episode_replay_equals_its_td_steps_bit_for_bit():
    """TD's episode replay (one numba kernel) against the loop of ``_td_step`` calls it replaced, on
    random episodes with revisited pairs, for replacing and accumulating traces and lambda 0, 0.9, 1."""
    from navigation.td import TDNavigator

    g = np.random.default_rng(11)
    for traces in ("replacing", "accumulating"):
        for lam in (0.0, 0.9, 1.0):
            a = TDNavigator(6, seed=2, lam=lam, lr=0.3, traces=traces)
            b = TDNavigator(6, seed=2, lam=lam, lr=0.3, traces=traces)
            for _ in range(30):
                k = int(g.integers(1, 40))
                moves = list(zip(g.integers(0, 6, k).tolist(), g.integers(0, 5, k).tolist(),
                                 g.choice([-1.0, 0.0, 0.5, 10.0], k).tolist()))
                a._replay(moves)
                a._clear_episode()
                for t, (node, action, reward) in enumerate(moves):  # the loop, as it was
                    q_next = 0.0 if t + 1 == len(moves) else float(b.q[moves[t + 1][0], moves[t + 1][1]])
                    b._td_step(node, action, reward, q_next)
                b._clear_episode()
                assert a.q.tobytes() == b.q.tobytes(), (traces, lam)

"""Half-move recording (graph.record = "half-move"): a move recorded as the turn, then each half of the
drive, on a hand-driven walk and in a collection."""

import math

import numpy as np
import pytest

from navigation import GOAL
from watermaze_mj import Config, WaterMaze
from watermaze_mj.experiments.maps import train_sofm
from watermaze_mj.experiments.recording import half_move_nodes, half_move_poses, half_moves
from watermaze_mj.experiments.training import collect_transitions
from watermaze_mj.maze import FAST

TINY = {"sofm": {"rows": 4, "cols": 4, "train_samples": 300}, "graph": {"walk_block": 40}}


@pytest.fixture(scope="module")
def cfg():
    return Config.default().replace(**TINY)


@pytest.fixture(scope="module")
def som(cfg):
    return train_sofm(cfg, seed=0, camera="analytic")


def test_a_hand_driven_walk_is_recorded_as_turn_and_two_half_drives(cfg, som):
    """Three moves from (2, 2) heading east: left 15, straight, hard right 30 degrees. Each becomes three
    transitions under its action, the turn's end at the start's place with the new heading, the middle
    halfway along the drive, and each inner node the map's winner of what the camera sees there."""
    with WaterMaze(cfg, seed=0, sim="kinematic", camera="analytic") as maze:
        maze.reset(pose=(2.0, 2.0, 0.0), observe=False)
        poses, nodes, actions = [maze.pose], [int(som.winner(maze.vector()[None])[0])], [1, 2, 4]
        for a in actions:
            assert not maze.move(a).avoided
            poses.append(maze.pose)
            nodes.append(int(som.winner(maze.vector()[None])[0]))
        poses = np.array(poses)
        sub = half_move_poses(poses[:-1], poses[1:])
        turns = np.radians(cfg.motion.turns)
        for k, a in enumerate(actions):
            x0, y0, h0 = poses[k]
            x1, y1, h1 = poses[k + 1]
            assert math.isclose(h1, math.remainder(h0 + turns[a], 2 * math.pi), abs_tol=1e-9)  # no avoidance here
            assert np.allclose(sub[k, 1], (x0, y0, h1)) and np.allclose(sub[k, 2], ((x0 + x1) / 2, (y0 + y1) / 2, h1))
            assert math.isclose(math.hypot(x1 - x0, y1 - y0), cfg.motion.step, rel_tol=1e-9)
        inner = half_move_nodes(cfg, som, "analytic", poses[:-1], poses[1:])
        for k in range(len(actions)):
            for j in (1, 2):
                maze.reset(pose=tuple(sub[k, j]), observe=False)
                assert inner[k, j - 1] == int(som.winner(maze.vector()[None])[0])
    arrays = {"nodes": np.array(nodes[:-1]), "actions": np.array(actions), "next_nodes": np.array(nodes[1:]),
              "poses": poses[:-1], "next_poses": poses[1:], "avoided": np.array([False, True, False]),
              "sim_time": np.array([3.0, 3.0, 6.0]), "walk": np.zeros(3, np.int64)}
    rec = half_moves(arrays, inner)
    assert rec["actions"].tolist() == [1, 1, 1, 2, 2, 2, 4, 4, 4]
    assert rec["nodes"].tolist() == [nodes[0], inner[0, 0], inner[0, 1], nodes[1], inner[1, 0], inner[1, 1],
                                     nodes[2], inner[2, 0], inner[2, 1]]
    assert rec["next_nodes"].tolist() == rec["nodes"][1:].tolist() + [nodes[3]]  # one chain
    assert np.array_equal(rec["poses"][1:], rec["next_poses"][:-1])
    assert rec["avoided"].tolist() == [False, False, False, False, True, True, False, False, False]
    assert rec["sim_time"].tolist() == [1.0] * 6 + [2.0] * 3


def test_a_half_move_collection_is_the_move_collection_in_three_parts(cfg, som):
    moves = collect_transitions(cfg, som, 40, seed=1, backends=FAST)
    half = collect_transitions(cfg.replace(graph={"record": "half-move"}), som, 119, seed=1, backends=FAST)
    assert len(half) == 119 and half.meta["config"]["graph"]["record"] == "half-move"
    assert "record" not in moves.meta["config"]["graph"]  # the default is not recorded: old files keep matching
    assert np.array_equal(half.nodes[::3], moves.nodes[:40]) and np.array_equal(half.actions[::3], moves.actions)
    assert np.array_equal(half.next_nodes[2::3], moves.next_nodes[:39])
    assert np.array_equal(half.poses[::3], moves.poses) and np.array_equal(half.next_poses[2::3], moves.next_poses[:39])
    # the goal ends only the last part of a move
    assert not (half.next_nodes[0::3] == GOAL).any() and not (half.next_nodes[1::3] == GOAL).any()
    stay = lambda t: float((t.nodes == t.next_nodes).mean())  # noqa: E731
    assert stay(half) > stay(moves)  # a turn in place or half a drive stays in its node more often


def test_table_i_counts_the_half_moves_of_its_walk_and_records_the_reading(cfg, som):
    from watermaze_mj.experiments.coverage import walk_vectors
    from watermaze_mj.pipelines.table1 import Table1Settings, inputs

    half = cfg.replace(graph={"record": "half-move"})
    before, after = walk_vectors(cfg, "analytic", 0, moves=200)
    hb, ha = walk_vectors(half, "analytic", 0, moves=200)
    assert len(hb) == len(ha) == 3 * len(before)
    assert np.array_equal(hb[::3], before) and np.array_equal(ha[2::3], after)  # a move's ends are its parts' ends
    stay = lambda b, a: float((som.winner(b) == som.winner(a)).mean())  # noqa: E731
    assert stay(hb, ha) > stay(before, after)
    st = Table1Settings(vectors=1000, sizes=((4, 4),), train=500, seed=0, camera="analytic")
    assert "record" not in inputs(cfg, st) and inputs(half, st)["record"] == "half-move"  # no reuse across readings

"""Test episodes in lock step: the fast path (kinematic moves, analytic camera) for many episodes at once.

:func:`evaluate_lockstep` gives exactly the episodes of
:func:`watermaze_mj.experiments.training.evaluate` with ``sim="kinematic",
camera="analytic"`` (``tests/test_lockstep.py`` checks them bit for bit): the
same starts (:func:`~watermaze_mj.experiments.training.test_start`), the same
per-episode decision streams, the same moves
(:class:`watermaze_mj.fastsim.KinematicMoves`) and the same perception
(:class:`watermaze_mj.analytic.AnalyticCamera` then ``som.winner``). Only
the order of work differs: each move of all running episodes is one
vectorised call, which makes 1000 test episodes some 10 to 20 times faster.
"""

from __future__ import annotations

import copy

import numpy as np

from navigation import GOAL, Navigator, OracleNavigator
from perception.sofm import SOFM

from ..analytic import AnalyticCamera
from ..config import Config
from ..fastsim import KinematicMoves
from ..maze import MoveResult
from .episodes import Episode, EpisodeRecorder
from .training import DECISIONS, TEST, check_count, check_nodes, generator, test_start


def evaluate_lockstep(cfg: Config, som: SOFM, navigator: Navigator, episodes: int, seed: int,
                      lo: int = 0) -> list[Episode]:
    """Test episodes ``lo .. lo + episodes - 1`` of ``navigator`` (learning off), in episode order."""
    episodes = check_count("episodes", episodes)
    check_nodes(navigator, som)
    nav = copy.deepcopy(navigator)
    nav.learning = False
    nav.reset()
    moves, camera = KinematicMoves(cfg), AnalyticCamera(cfg)
    max_moves = cfg.episode.max_moves
    mc = cfg.motion
    index = range(lo, lo + episodes)
    rngs = [generator(seed, TEST, i, DECISIONS) for i in index]
    poses = np.array([test_start(cfg, seed, i) for i in index], np.float64)
    nodes = som.winner(camera.vectors(poses)).astype(np.int64)
    rec = [EpisodeRecorder(tuple(float(v) for v in poses[k]), int(nodes[k])) for k in range(episodes)]
    running = np.arange(episodes)
    oracle = isinstance(nav, OracleNavigator)
    for _ in range(max_moves):
        if len(running) == 0:
            break
        if oracle:
            actions = np.empty(len(running), np.int64)
            for j, k in enumerate(running):
                nav.set_pose(tuple(float(v) for v in poses[k]))
                actions[j] = int(nav.act(int(nodes[k]), rngs[k]))
        else:
            actions = np.array([int(nav.act(n, rngs[k])) for k, n in zip(running.tolist(), nodes[running].tolist())],
                               np.int64)
        new, avoided, on, travelled = moves.move(poses[running], actions)
        next_nodes = np.full(len(running), GOAL, np.int64)
        off = ~on
        if off.any():
            next_nodes[off] = som.winner(camera.vectors(new[off]))
        # the same float64 arithmetic as the one-robot path, elementwise: the same bits
        sim_time = np.abs(moves.turns[actions]) / mc.turn_rate + travelled / mc.drive_speed
        for k, pose, o, a, t, act, nxt in zip(running.tolist(), new.tolist(), on.tolist(), avoided.tolist(),
                                               sim_time.tolist(), actions.tolist(), next_nodes.tolist()):
            r = rec[k]
            r.poses.append(tuple(pose)), r.nodes.append(nxt), r.actions.append(act)
            r.avoided.append(a), r.on.append(o), r.times.append(t)
        poses[running] = new
        nodes[running] = next_nodes
        running = running[off]
    return [r.episode(max_moves) for r in rec]


def collect_lockstep(cfg: Config, som: SOFM, n: int, seed: int) -> dict[str, np.ndarray]:
    """The arrays of ``collect_transitions(cfg, som, n, seed, "kinematic", "analytic")``, all random
    walks moved in lock step (one vectorised move per step for every walk); bit for bit the same.

    Walk ``w`` draws its starts and actions from its own two streams exactly as
    :func:`~watermaze_mj.experiments.training.random_walk` does, and its nodes are
    computed per walk, as there.
    """
    from navigation import N_ACTIONS

    from ..maze import random_start
    from .perceiver import Perceiver
    from .training import STARTS, WALKS, _walk_arrays

    n = check_count("n", n)
    block = cfg.graph.walk_block
    lengths = np.array([min(block, n - lo) for lo in range(0, n, block)])
    walks = len(lengths)
    moves, mc = KinematicMoves(cfg), cfg.motion
    starts = [generator(seed, WALKS, w, STARTS) for w in range(walks)]
    acts = [generator(seed, WALKS, w, DECISIONS) for w in range(walks)]
    poses = np.array([random_start(cfg, starts[w]) for w in range(walks)], np.float64)
    keys = ("nodes", "actions", "next_nodes", "poses", "next_poses", "avoided", "sim_time", "on")
    recs = [{k: [] for k in keys} for _ in range(walks)]
    for t in range(int(lengths.max())):
        running = np.flatnonzero(lengths > t)
        actions = np.array([int(acts[w].integers(N_ACTIONS)) for w in running], np.int64)
        new, avoided, on, travelled = moves.move(poses[running], actions)
        for j, w in enumerate(running):
            turn = abs(float(moves.turns[actions[j]]))
            sim_time = turn / mc.turn_rate + float(travelled[j]) / mc.drive_speed
            rec = recs[w]
            for k, v in zip(keys, (-1, int(actions[j]), -1, tuple(float(x) for x in poses[w]),
                                   tuple(float(x) for x in new[j]), bool(avoided[j]), sim_time, bool(on[j]))):
                rec[k].append(v)
            poses[w] = random_start(cfg, starts[w]) if on[j] else new[j]
    state = Perceiver(som, "analytic")
    parts = [_walk_arrays(cfg, state, recs[w], w, True) for w in range(walks)]
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}



def train_td_lockstep(cfg: Config, soms: list[SOFM], moves: int, seeds: list[int],
                      checkpoints=()) -> list[dict[int, "TDNavigator"]]:
    """``[train_td(cfg, som, moves, seed, "kinematic", "analytic", checkpoints) for som, seed in
    zip(soms, seeds)]``, bit for bit, with the seeds' robots moved in lock step.

    Each seed keeps its own navigator, map, start and exploration streams and episode
    (a TD run is sequential, but runs of different seeds are independent); every global
    step makes one training move of every seed, so all reach each checkpoint together.
    One vectorised move and one camera call serve all seeds: on the fast path a move of
    one robot costs the numpy calls' overhead, not their arithmetic.
    """
    from ..maze import random_start
    from .episodes import move_reward
    from .training import STARTS, TD_TRAINING, _checkpoints, check_nodes, snapshot, td_navigator

    moves = check_count("moves", moves)
    if len(soms) != len(seeds) or not seeds:
        raise ValueError(f"give one SOFM per seed, got {len(soms)} for {len(seeds)} seeds")
    marks = _checkpoints(checkpoints, moves)
    navs = [td_navigator(cfg, som.n_nodes, s) for som, s in zip(soms, seeds)]
    for nav, som in zip(navs, soms):
        check_nodes(nav, som)
        nav.learning = True
    starts = [generator(s, TD_TRAINING, STARTS) for s in seeds]
    explore = [generator(s, TD_TRAINING, DECISIONS) for s in seeds]
    snaps = [{0: snapshot(nav)} if 0 in marks else {} for nav in navs]
    k_all = np.arange(len(seeds))
    moves_of, camera, max_moves = KinematicMoves(cfg), AnalyticCamera(cfg), cfg.episode.max_moves
    poses = np.zeros((len(seeds), 3))
    nodes = np.zeros(len(seeds), np.int64)
    t_in = np.zeros(len(seeds), np.int64)  # moves made in each seed's current episode
    fresh = np.ones(len(seeds), bool)  # a new episode starts before the next move

    def node_of(k, vector):
        return int(soms[k].winner(vector[None])[0])

    for done in range(1, moves + 1):
        new_eps = k_all[fresh]
        if len(new_eps):
            for k in new_eps:
                navs[k].reset()
                poses[k] = random_start(cfg, starts[k])
            vecs = camera.vectors(poses[new_eps])
            for j, k in enumerate(new_eps):
                nodes[k], t_in[k] = node_of(k, vecs[j]), 0
        actions = np.array([int(navs[k].act(int(nodes[k]), explore[k])) for k in k_all], np.int64)
        new, avoided, on, _ = moves_of.move(poses, actions)
        off = np.flatnonzero(~on)
        vecs = camera.vectors(new[off]) if len(off) else None
        next_nodes = np.full(len(seeds), GOAL, np.int64)
        for j, k in enumerate(off):
            next_nodes[k] = node_of(k, vecs[j])
        for k in k_all:
            last = t_in[k] == max_moves - 1
            res = MoveResult(tuple(float(v) for v in new[k]), bool(on[k]), bool(avoided[k]), 0.0)
            navs[k].observe(int(nodes[k]), int(actions[k]), int(next_nodes[k]), move_reward(navs[k], res, bool(last)))
            if done in marks:
                snaps[k][done] = snapshot(navs[k])
            t_in[k] += 1
            ended = bool(on[k]) or t_in[k] == max_moves or done == moves
            if ended:
                navs[k].end_episode(bool(on[k]))
            fresh[k] = ended
        poses, nodes = new, next_nodes
    return [dict(sorted(s.items())) for s in snaps]

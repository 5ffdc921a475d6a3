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
        actions = np.empty(len(running), np.int64)
        for j, k in enumerate(running):
            if oracle:
                nav.set_pose(tuple(float(v) for v in poses[k]))
            actions[j] = int(nav.act(int(nodes[k]), rngs[k]))
        new, avoided, on, travelled = moves.move(poses[running], actions)
        next_nodes = np.full(len(running), GOAL, np.int64)
        off = ~on
        if off.any():
            next_nodes[off] = som.winner(camera.vectors(new[off]))
        for j, k in enumerate(running):
            turn = abs(float(moves.turns[actions[j]]))
            sim_time = turn / mc.turn_rate + float(travelled[j]) / mc.drive_speed
            pose = tuple(float(v) for v in new[j])
            rec[k].add(MoveResult(pose, bool(on[j]), bool(avoided[j]), sim_time), int(actions[j]), int(next_nodes[j]))
        poses[running] = new
        nodes[running] = next_nodes
        running = running[off]
    return [r.episode(max_moves) for r in rec]

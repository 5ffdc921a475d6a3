"""What one recorded transition of the random walks is: ``graph.record`` (config.RECORDINGS).

``"move"`` (the default): one transition per move, ``(A, C, B)`` from the node before the move to the
node after it; what the paper's text describes.

``"half-move"``: a reading of the paper's "about half of all transitions are self-transitions"
(docs/results.md, "The two gaps"): the robot records its state three times a move, after the turn and
after each half of the drive, so a move becomes three transitions, each under the move's action:

    (A, C, N1)   the turn: A's pose, then the same place with the new heading
    (N1, C, N2)  the first half of the drive: to the midpoint of the move's start and end
    (N2, C, B)   the second half: to the move's end (B is GOAL where it reached the platform)

``N1``, ``N2`` are the SOFM winners of the 54-vectors the camera backend gives at those poses. The
poses are made from the move's two ends (the turn's end: the start's position with the end's heading;
the drive's middle: the midpoint with the end's heading): exact for a move that turns in place and
drives straight, which every move does unless obstacle avoidance engaged (there the middle is the
chord's, not the driven path's). A training size counts recorded transitions, as the paper's
"samples": ``N`` of them are ``N / 3`` moves. The avoidance flag goes with both halves of the drive,
and each part is given a third of the move's simulated time (not measured per part).
"""

from __future__ import annotations

import math

import numpy as np

from ..config import Config
from .sampling import vectors_of

PARTS = 3
"""Transitions a move records under ``"half-move"``."""


def moves_for(cfg: Config, n: int) -> int:
    """The moves a collection of ``n`` recorded transitions needs."""
    return n if cfg.graph.record == "move" else math.ceil(n / PARTS)


def half_move_poses(poses: np.ndarray, next_poses: np.ndarray) -> np.ndarray:
    """(n, 4, 3): each move's start, the turn's end, the drive's middle and the end (module docstring)."""
    poses, next_poses = np.asarray(poses, np.float64), np.asarray(next_poses, np.float64)
    turned = np.column_stack([poses[:, 0], poses[:, 1], next_poses[:, 2]])
    middle = np.column_stack([(poses[:, 0] + next_poses[:, 0]) / 2, (poses[:, 1] + next_poses[:, 1]) / 2,
                              next_poses[:, 2]])
    return np.stack([poses, turned, middle, next_poses], axis=1)


def half_move_nodes(cfg: Config, som, camera: str, poses: np.ndarray, next_poses: np.ndarray) -> np.ndarray:
    """(n, 2): the SOFM winners at the turn's end and at the drive's middle of each move."""
    inner = half_move_poses(poses, next_poses)[:, 1:3].reshape(-1, 3)
    if not len(inner):
        return np.empty((0, 2), np.int64)
    vectors = vectors_of(cfg, inner, camera, workers=1, progress=False)
    return np.asarray(som.winner(vectors), np.int64).reshape(-1, 2)


def half_moves(arrays: dict[str, np.ndarray], inner_nodes: np.ndarray) -> dict[str, np.ndarray]:
    """The arrays of ``experiments.training.Transitions``, one move a row, as three rows a move;
    ``inner_nodes``: :func:`half_move_nodes` of the moves."""
    n = len(arrays["actions"])
    sub = half_move_poses(arrays["poses"], arrays["next_poses"])
    nodes = np.column_stack([arrays["nodes"], inner_nodes]).astype(np.int64)
    next_nodes = np.column_stack([inner_nodes, arrays["next_nodes"]]).astype(np.int64)
    avoided = np.column_stack([np.zeros(n, np.bool_), arrays["avoided"], arrays["avoided"]])
    return {"nodes": nodes.reshape(-1), "actions": np.repeat(arrays["actions"], PARTS),
            "next_nodes": next_nodes.reshape(-1), "poses": sub[:, :3].reshape(-1, 3),
            "next_poses": sub[:, 1:].reshape(-1, 3), "avoided": avoided.reshape(-1),
            "sim_time": np.repeat(np.asarray(arrays["sim_time"], np.float64) / PARTS, PARTS),
            "walk": np.repeat(arrays["walk"], PARTS)}

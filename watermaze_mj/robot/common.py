"""What both locomotion backends return, and the error physics raises."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SimulationError  # noqa: F401  (defined in the leaf, for the command line)


@dataclass(frozen=True)
class Moves:
    """The outcome of one move of each of ``m`` robots (arrays, robot by robot)."""

    poses: np.ndarray  # (m, 3) float64: x m, y m, heading rad after the move
    on_platform: np.ndarray  # (m,) bool: the move ended on the platform
    avoided: np.ndarray  # (m,) bool: obstacle avoidance engaged during the move
    sim_time: np.ndarray  # (m,) float64: simulated seconds the move took
    timed_out: np.ndarray  # (m,) bool: the move hit motion.max_move_time (should never happen)

"""The Gymnasium ids of the maze, registered by ``import watermaze_mj`` (docs in ``gym_env.py``).

Registration names the environments by entry-point strings, so that it imports Gymnasium
and nothing of the simulator: ``gym.make`` imports :mod:`watermaze_mj.gym_env` when it
makes one.
"""

from __future__ import annotations

import gymnasium as gym

ENV_ID = "WaterMaze-v0"
FAST_ENV_ID = "WaterMazeFast-v0"


def register() -> None:
    """Register ``WaterMaze-v0`` and ``WaterMazeFast-v0`` (the fast path) with Gymnasium."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="watermaze_mj.gym_env:WaterMazeEnv",
                     vector_entry_point="watermaze_mj.gym_env:WaterMazeVectorEnv", max_episode_steps=None)
    if FAST_ENV_ID not in gym.registry:
        gym.register(id=FAST_ENV_ID, entry_point="watermaze_mj.gym_env:WaterMazeEnv",
                     vector_entry_point="watermaze_mj.gym_env:WaterMazeVectorEnv", max_episode_steps=None,
                     kwargs={"sim": "kinematic", "camera": "analytic"})

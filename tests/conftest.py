"""Shared fixtures. MuJoCo mazes are costly to build: one per test module."""

import watermaze_mj  # noqa: F401  (selects the headless GL backend before mujoco is imported)
import pytest

from watermaze_mj import WaterMaze


@pytest.fixture(scope="module")
def maze():
    m = WaterMaze(seed=0)
    yield m
    m.close()

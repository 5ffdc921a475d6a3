"""Shared fixtures. MuJoCo mazes are costly to build: one per test module; a Ray cluster is costlier:
one per test session (``make test`` keeps the tests that share costly fixtures on one xdist worker:
``--dist loadgroup`` with ``xdist_group`` marks)."""

import os
from pathlib import Path

import watermaze_mj  # noqa: F401  (selects the headless GL backend before mujoco is imported)
import pytest

from watermaze_mj import WaterMaze
from watermaze_mj.experiments.pool import one_blas_thread_per_worker


@pytest.fixture(scope="module")
def maze():
    m = WaterMaze(seed=0)
    yield m
    m.close()


@pytest.fixture(scope="session")
def ray_cluster():
    """A local two-CPU Ray, started once; its workers import the test modules from PYTHONPATH."""
    ray = pytest.importorskip("ray")
    path = os.pathsep.join([str(Path(__file__).parent), os.environ.get("PYTHONPATH", "")])
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {**one_blas_thread_per_worker(), "PYTHONPATH": path}})
    yield ray
    ray.shutdown()

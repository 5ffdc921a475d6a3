"""Shared fixtures. MuJoCo mazes are costly to build: one per test module, as is a Ray cluster (``make
test`` keeps the tests that share costly fixtures on one xdist worker:
``--dist loadgroup`` with ``xdist_group`` marks), and the tests marked slow go to the workers first, so
that no long test is left to the end of the session while the other worker has nothing to do.

The numba kernels (docs/ARCHITECTURE.md, "The fast path's kernels") are compiled here once, in the
xdist controller before it starts its workers: otherwise each worker compiles them itself (about 11 s
each) when both first call them together. Tests that take more than about a second are marked
``@pytest.mark.slow``: ``make test-fast`` leaves them out, ``make test`` runs them all."""

import fcntl
import importlib
import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import watermaze_mj  # noqa: F401  (selects the headless GL backend before mujoco is imported)
import pytest

from watermaze_mj import WaterMaze
from watermaze_mj.infra.pool import one_blas_thread_per_worker


def compile_kernels(part: str) -> None:
    """Call numba kernels once with the argument types the code gives them, so that each is compiled
    into its on-disk cache (``cache=True``) or loaded from it: ``part`` "camera" the analytic camera's
    and perception's run-length labelling and few-vector SOFM winners, "drive" the kinematic drive's, range
    finders' and wall runs', the physics controller's loops and TD's episode replay."""
    import numpy as np

    from watermaze_mj import Config

    cfg = Config.default()
    poses = np.array([[5.0, 4.0, 0.3], [0.6, 0.6, -2.4]])
    if part == "camera":
        from perception.runs import label_pose
        from watermaze_mj.analytic import AnalyticCamera

        camera = AnalyticCamera(cfg)
        camera.vectors(poses)
        camera.boxes(poses)
        images = np.zeros((3, 16, 24, 3), np.uint8)
        images[:, 4:9, 5:12] = (255, 0, 0)
        for connectivity in (8, 4):
            label_pose(images, 3, 16, connectivity)
        from perception.sofm import SOFM, MapSet  # the few-vector winner's brute force, of one map and of several

        som = SOFM.from_weights(np.arange(24.0).reshape(2, 2, 6))
        som.winner(np.ones((1, 6)))
        MapSet([som, som]).winner(np.ones((2, 6)), np.array([0, 1]))
    elif part == "drive":
        from watermaze_mj.robot.kinematic import KinematicMoves

        moves = KinematicMoves(cfg)
        moves.move(poses, np.array([0, 4]))  # the second robot faces a corner: avoidance reads the ranges
        x, y, h = (np.ascontiguousarray(poses[:, i]) for i in range(3))
        moves.ranges(x, y, h)
        moves.ranges_fast(x, y, h)
        maze = WaterMaze(seed=0, camera="analytic")  # the physics controller's compiled loops (event_loops.py)
        maze.reset(pose=(9.0, 4.0, 0.0), observe=False)
        maze.move(2)  # towards the east wall: the turn, the drive, the brake and an avoidance
        maze.close()
        from navigation.td import TDNavigator  # TD's compiled episode replay

        TDNavigator(2)._replay([(0, 1, 0.0), (1, 2, 1.0)])
    elif part == "imports":
        import pkgutil

        for name in HEAVY_IMPORTS:
            importlib.import_module(name)
        for package in PROJECT:  # and every module of the project's own packages
            root = importlib.import_module(package)
            for info in pkgutil.walk_packages(root.__path__, f"{package}."):
                importlib.import_module(info.name)
    else:
        raise ValueError(f"unknown part {part!r}; choose from 'camera', 'drive', 'imports'")


HEAVY_IMPORTS = ("numpy", "scipy.stats", "scipy.spatial", "numba", "mujoco", "cv2", "networkx", "gymnasium",
                 "matplotlib.pyplot", "imageio", "hypothesis", "torch", "stable_baselines3", "ray")
"""The third-party packages the tests import that take longest to compile: ``make``'s installer compiles
no bytecode (uv's default, pip's ``--no-compile``: torch alone holds thousands of modules), so each
module is compiled on its first import; once, here, rather than by both workers and the test
subprocesses at the same time."""
PROJECT = ("watermaze_common", "perception", "navigation", "watermaze_mj")


def _uncompiled() -> bool:
    """Whether a package of :data:`HEAVY_IMPORTS` has no bytecode cached yet (the first run after an
    install; nothing to do where bytecode is not written)."""
    if sys.dont_write_bytecode:
        return False
    for name in HEAVY_IMPORTS:
        spec = importlib.util.find_spec(name.partition(".")[0])
        if spec is not None and spec.origin and spec.origin.endswith(".py"):
            if not Path(importlib.util.cache_from_source(spec.origin)).exists():
                return True
    return False


def pytest_configure(config):
    """In the xdist controller, before it starts the workers: one BLAS thread in each worker (as in the
    project's own pools, infra/pool.py: otherwise two workers of two BLAS threads each contend
    for two cores), and the kernels compiled (or their caches checked) in two processes at once, one a
    core, so that no worker compiles them."""
    if hasattr(config, "workerinput") or not config.getoption("numprocesses", None):
        return
    one_blas_thread_per_worker()  # the workers inherit the environment
    root = str(Path(watermaze_mj.__file__).resolve().parents[1])  # the code under test, wherever it lies
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])}
    code = "import sys; sys.path.insert(0, sys.argv[1]); import conftest; conftest.compile_kernels(sys.argv[2])"
    procs = [subprocess.Popen([sys.executable, "-c", code, str(Path(__file__).parent), part], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
             for part in ("camera", "drive", *(("imports",) if _uncompiled() else ()))]
    for proc in procs:
        _, err = proc.communicate(timeout=600)
        if proc.returncode != 0:
            raise pytest.UsageError(f"compiling the numba kernels failed:\n{err}")


RL_WORKER = pytest.mark.xdist_group("test_rl")
"""The tests that import torch and Stable-Baselines3 (~2 s a process), or train, read or load the deep-RL
methods' policies: all on one xdist worker, the one that trains tests/test_rl.py's agents."""


def pytest_collection_modifyitems(config, items):
    """The tests marked slow first (each worker collects the same order; xdist hands them out in it)."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)


def made_once(tmp_path_factory, request, name: str, make) -> Path:
    """The folder ``name`` made by ``make(folder)`` once for the whole test session, whichever xdist
    worker asks first: it makes it under a lock in the workers' common temporary folder, the others
    wait for the lock and then read what it made (the pytest-xdist docs' pattern for a session
    fixture shared by the workers). Tests that read it must not change it."""
    root = tmp_path_factory.getbasetemp()
    if hasattr(request.config, "workerinput"):
        root = root.parent  # pytest-of-USER/pytest-N, above each worker's popen-gwK
    out, done = root / name, root / f"{name}.done"
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            shutil.rmtree(out, ignore_errors=True)  # what a failed attempt left
            out.mkdir()
            make(out)
            done.touch()
    return out


@pytest.fixture(scope="module")
def maze():
    m = WaterMaze(seed=0)
    yield m
    m.close()


@pytest.fixture(scope="module")
def ray_cluster():
    """A local two-CPU Ray for the tests of one module, shut down after them (an idle Ray's daemons
    take ~3 % of a core); its workers import the test modules from PYTHONPATH."""
    ray = pytest.importorskip("ray")
    path = os.pathsep.join([str(Path(__file__).parent), os.environ.get("PYTHONPATH", "")])
    from watermaze_mj.infra.executor import _init_ray

    with pytest.MonkeyPatch.context() as env:  # PYTHONPATH for Ray's processes alone, not this one's children
        env.setenv("PYTHONPATH", path)
        assert _init_ray(ray, None, 2)  # started as `--executor ray` starts a local Ray
    yield ray
    ray.shutdown()

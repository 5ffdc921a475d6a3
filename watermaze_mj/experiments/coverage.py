"""The vectors behind Table I (Experiment 2, section V.B): the random poses' 54-vectors, cached in
one samples file per run, and the vectors at both ends of a random walk's moves.

The vectors of a run are cached in one samples file,
``vectors-<camera>-<n>-<seed>.npz``, written by
:func:`watermaze_mj.experiments.sampling.sample` (resumable when rendered).
The statistics of the table (node coverage, hull areas, the rows) are
``watermaze_mj/analysis/coverage.py``'s; ``watermaze_mj/pipelines/table1.py``
runs it and ``watermaze_mj/reports/table1.py`` writes it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..config import Config, check_choice, to_dict
from ..errors import InputError, warn
from ..maze import Backends, BatchedMaze
from ..task import Task
from .runner import run
from .recording import half_move_poses
from .sampling import VECTOR_SECTIONS, load_samples, sample, vectors_of
from .training import walk_job

WALK_MOVES = 10_000
"""Random-walk moves behind Table I's self-transition column."""


def walk_vectors(cfg: Config, camera: str, seed: int, moves: int = WALK_MOVES,
                 workers: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(before (m, 54), after (m, 54)): the vectors at both ends of the moves of a random walk (the
    graph's walk 0 of ``seed``, kinematic moves) that did not end on the platform; under
    ``graph.record = "half-move"``, of each of their three recorded parts (experiments/recording.py)."""
    job = walk_job(cfg, None, seed, 0, moves)
    with BatchedMaze(cfg, 1, Backends("kinematic", "analytic")) as maze:
        run(maze, Task(cfg), [job])
    if cfg.graph.record == "half-move":
        parts = [half_move_poses(e.poses[:-1], e.poses[1:])[~e.on_platform] for e in job.results]
        sub = np.concatenate(parts)  # (m, 4, 3)
        vectors = vectors_of(cfg, sub.reshape(-1, 3), camera, workers=workers, progress=False).reshape(len(sub), 4, -1)
        return vectors[:, :3].reshape(-1, vectors.shape[2]), vectors[:, 1:].reshape(-1, vectors.shape[2])
    poses = np.concatenate([e.poses for e in job.results])
    vectors = vectors_of(cfg, poses, camera, workers=workers, progress=False)
    before, after, at = [], [], 0
    for e in job.results:
        k = np.flatnonzero(~e.on_platform)
        before.append(at + k)
        after.append(at + k + 1)
        at += len(e.poses)
    before, after = np.concatenate(before), np.concatenate(after)
    return vectors[before], vectors[after]


# --------------------------------------------------------------------------- the cached vectors


def cache_path(cache_dir: Path, camera: str, n: int, seed: int) -> Path:
    """The samples file of a run: ``cache_dir / vectors-<camera>-<n>-<seed>.npz``."""
    return Path(cache_dir) / f"vectors-{camera}-{n}-{seed}.npz"


def cached_samples(cfg: Config, n: int, seed: int, camera: str, cache_dir: Path, workers: int | None = None,
                   progress: bool = True, stale: str = "refuse") -> tuple[np.ndarray, np.ndarray, Path]:
    """(poses (n, 3), vectors (n, 54), path): read from the cache, or sampled and cached.

    A cached file that cannot be read is made again, with a warning. One whose
    :data:`VECTOR_SECTIONS` of the config, camera, seed or size differ is, with
    ``stale="refuse"`` (a cache folder the user named), an error (it is not
    overwritten: rendered vectors are expensive; delete it or choose another cache
    folder); with ``stale="recompute"`` (a run's own cache) made again, with a warning.
    """
    check_choice("stale", stale, ("refuse", "recompute"))
    path = cache_path(cache_dir, camera, n, seed)
    if path.exists():
        try:
            poses, vectors, meta = load_samples(path)
        except InputError as exc:
            warn(f"{exc}: making it again")
            path.unlink()
        else:
            theirs, ours = meta.get("config", {}), to_dict(cfg)
            differ = [k for k in VECTOR_SECTIONS if theirs.get(k) != ours.get(k)]
            if not differ and meta.get("camera") == camera and meta.get("seed") == seed and len(poses) == n:
                return poses, vectors, path
            what = f"config sections {', '.join(differ)}" if differ else "camera, seed or size"
            if stale == "refuse":
                raise InputError(f"cached vectors {str(path)!r} were made with another {what}; "
                                 "delete the file or choose another --cache folder")
            warn(f"cached vectors {str(path)!r} were made with another {what}: making them again")
            path.unlink()
    sample(cfg, n, path, seed=seed, camera=camera, workers=workers, progress=progress)
    poses, vectors, _ = load_samples(path)
    return poses, vectors, path

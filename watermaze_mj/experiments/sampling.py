"""Perception datasets: random poses and their 54-vectors, rendered or analytic.

The rendered path renders the three cameras in worker processes (``spawn``:
a renderer does not survive a fork), one maze per worker, chunk by chunk;
finished chunks are kept beside the output file (``FILE.npz.parts-KEY/``, ``KEY``
the :func:`run_key` of what determines them) so an interrupted run resumes where it
stopped. The analytic path
(:class:`watermaze_mj.analytic.AnalyticCamera`) is vectorised numpy.

The artifact is one ``.npz`` (``allow_pickle=False``): ``poses`` (n, 3)
float64, ``vectors`` (n, 54) float32, and ``meta``, a JSON string with the
format version, the camera path, the seed and the full config.
"""

from __future__ import annotations

import glob
import shutil
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .. import io, seeds
from ..config import Config, from_dict, to_dict
from ..errors import warn
from ..fingerprint import digest
from ..maze import Backends, BatchedMaze, camera_backend
from ..task import random_poses
from ..infra.pool import default_workers, run_ordered

FORMAT = "watermaze-samples"
FORMAT_VERSION = 1
CHUNK = 250  # poses per rendered task
VECTOR_SECTIONS = ("room", "panels", "platform", "cameras", "start", "segment")
"""The config sections that decide the poses and their vectors (what a cached dataset must match); ``segment``
is recorded only where it differs from its defaults (``config.to_dict``), so files made before it keep matching."""

ARRAYS = {"poses": io.Array(("n", 3)), "vectors": io.Array(("n", 54))}
"""What a samples file holds (``n``: its header's count)."""

SamplesFileError = io.ArtifactError
"""A samples file that cannot be used (one line saying why)."""


def check_camera(camera: str) -> str:
    """``camera`` if it is a camera backend (:func:`~watermaze_mj.maze.camera_backends`), else a one-line
    error listing them."""
    return camera_backend(camera).name


def draw_poses(cfg: Config, n: int, seed: int) -> np.ndarray:
    """(n, 3) random poses (uniform starts, docs/task.md) from ``seed``'s ``POSES`` stream (seeds.py)."""
    return random_poses(cfg, seeds.tagged(seed, seeds.POSES), n)


def vectors_of(cfg: Config, poses: np.ndarray, camera: str = "rendered", workers: int | None = None,
               parts: Path | None = None, progress: bool = True) -> np.ndarray:
    """(n, 54) float32 vectors of ``poses`` by the chosen camera path."""
    backend = camera_backend(camera)
    if backend.batched:  # many poses a call: in this process
        return _batched(cfg, poses, backend, progress)
    return _rendered(cfg, poses, backend.name, workers or default_workers(), parts, progress)


def _batched(cfg: Config, poses: np.ndarray, backend, progress: bool) -> np.ndarray:
    cam = backend.make(cfg, None)
    out = np.empty((len(poses), 54), np.float32)
    step = 20_000
    for lo in tqdm(range(0, len(poses), step), desc=f"{backend.name} vectors", unit="chunk", disable=not progress):
        out[lo : lo + step] = cam.vectors(poses[lo : lo + step])
    return out


# --------------------------------------------------------------------------- rendered, in workers


def _rendering_maze(cfg_dict: dict, camera: str = "rendered") -> BatchedMaze:
    """A worker's context: one robot, placed at each pose, seen by the (unbatched) ``camera``: rendered
    by default (no physics runs)."""
    return BatchedMaze(from_dict(cfg_dict), 1, Backends("kinematic", camera))


def _render_chunk(maze: BatchedMaze, poses: np.ndarray) -> np.ndarray:
    out = np.empty((len(poses), 54), np.float32)
    for k, pose in enumerate(poses):
        maze.reset(pose[None])
        out[k] = maze.vectors()[0]
    return out


def render_vectors_here(cfg: Config, poses: np.ndarray) -> np.ndarray:
    """The rendered path in this process (no pool): for tests and small jobs."""
    with _rendering_maze(to_dict(cfg)) as maze:
        return _render_chunk(maze, np.asarray(poses, np.float64))


def _warn_stale(parts: Path) -> None:
    """Say so where the chunks of another run of the same file lie beside ``parts`` (made with other
    settings, or before ``run_key`` was the project's one digest): they are not used, and the
    chunks are rendered again."""
    stem = parts.name.rpartition("-")[0]
    for other in sorted(parts.parent.glob(glob.escape(stem) + "-*")):
        if other != parts and other.is_dir():
            warn(f"{str(other)!r} holds the chunks of another sampling run (other settings, or an older "
                 "version of watermaze-mj); they are not used: remove the folder")


def _rendered(cfg: Config, poses: np.ndarray, camera: str, workers: int, parts: Path | None,
              progress: bool) -> np.ndarray:
    chunks = [poses[i : i + CHUNK] for i in range(0, len(poses), CHUNK)]
    done: dict[int, np.ndarray] = {}
    if parts is not None:
        _warn_stale(parts)
        parts.mkdir(parents=True, exist_ok=True)
        for i in range(len(chunks)):
            f = parts / f"chunk_{i:06d}.npy"
            if f.exists():
                try:
                    done[i] = np.load(f, allow_pickle=False)
                except (ValueError, OSError):
                    f.unlink()  # a chunk cut short by an interrupt: redo it
    todo = [i for i in range(len(chunks)) if i not in done]
    with tqdm(total=len(poses), initial=sum(len(chunks[i]) for i in done), desc=f"{camera} vectors",
              unit="pose", disable=not progress) as bar:

        def keep(k: int, vectors: np.ndarray) -> None:  # finished chunks stay in `parts` if interrupted
            i = todo[k]
            done[i] = vectors
            if parts is not None:
                io.atomic_write(parts / f"chunk_{i:06d}.npy", lambda fh: np.save(fh, vectors, allow_pickle=False))
            bar.update(len(vectors))

        run_ordered(_render_chunk, [(chunks[i],) for i in todo], min(workers, max(1, len(todo))),
                    factory=_rendering_maze, args=(to_dict(cfg), camera), on_done=keep)
    return np.concatenate([done[i] for i in range(len(chunks))]) if chunks else np.empty((0, 54), np.float32)


# --------------------------------------------------------------------------- the artifact


def run_key(cfg: Config, n: int, seed: int, camera: str) -> str:
    """A digest (``fingerprint.digest``) of what determines a dataset (the resume folder must match it)."""
    sections = {k: v for k, v in to_dict(cfg).items() if k in VECTOR_SECTIONS}
    return digest({"config": sections, "n": n, "seed": seed, "camera": camera})


def sample(cfg: Config, n: int, out: Path, seed: int = 0, camera: str = "rendered", workers: int | None = None,
           progress: bool = True) -> Path:
    """Draw ``n`` poses, compute their vectors, write ``out`` (.npz). Resumable (rendered path)."""
    poses = draw_poses(cfg, n, seed)
    slow = not camera_backend(camera).batched  # resumable by chunks where they cost
    parts = out.with_name(out.name + f".parts-{run_key(cfg, n, seed, camera)}") if slow else None
    vectors = vectors_of(cfg, poses, camera, workers, parts, progress)
    save_samples(out, poses, vectors, cfg, {"camera": camera, "seed": seed})
    if parts is not None:
        shutil.rmtree(parts, ignore_errors=True)
    return out


def save_samples(path: Path, poses: np.ndarray, vectors: np.ndarray, cfg: Config, extra: dict) -> None:
    """Write the samples file atomically (a temporary file, then a rename)."""
    io.write_artifact(path, FORMAT, FORMAT_VERSION, {"n": int(len(poses)), "config": to_dict(cfg), **extra},
                      {"poses": np.asarray(poses, np.float64), "vectors": np.asarray(vectors, np.float32)},
                      compressed=False)


def load_samples(path: str | Path) -> tuple[np.ndarray, np.ndarray, dict]:
    """(poses (n, 3), vectors (n, 54), meta) of a samples file; SamplesFileError says why not."""
    meta, a = io.read_artifact(path, FORMAT, FORMAT_VERSION, ARRAYS, what="samples file")
    return a["poses"], a["vectors"], meta

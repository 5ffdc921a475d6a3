"""Perception datasets: random poses and their 54-vectors, rendered or analytic.

The rendered path renders the three cameras in worker processes (``spawn``:
a renderer does not survive a fork), one maze per worker, chunk by chunk;
finished chunks are kept beside the output file (``FILE.npz.parts/``) so an
interrupted run resumes where it stopped. The analytic path
(:class:`watermaze_mj.analytic.AnalyticCamera`) is vectorised numpy.

The artifact is one ``.npz`` (``allow_pickle=False``): ``poses`` (n, 3)
float64, ``vectors`` (n, 54) float32, and ``meta``, a JSON string with the
format version, the camera path, the seed and the full config.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import multiprocessing as mp
import os
import shutil
import signal
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..config import Config, from_dict, to_dict
from ..maze import random_poses

FORMAT = "watermaze-samples"
FORMAT_VERSION = 1
CAMERAS = ("rendered", "analytic")
"""The camera paths, the default first."""
CHUNK = 250  # poses per rendered task
VECTOR_SECTIONS = ("room", "panels", "platform", "cameras", "start")
"""The config sections that decide the poses and their vectors (what a cached dataset must match)."""


class SamplesFileError(ValueError):
    """A samples file that cannot be used: one line saying why."""


def check_camera(camera: str) -> str:
    """``camera`` if it is one of :data:`CAMERAS`, else a one-line ValueError listing them."""
    if camera not in CAMERAS:
        raise ValueError(f"unknown camera {camera!r}; choose from {', '.join(map(repr, CAMERAS))}")
    return camera


def draw_poses(cfg: Config, n: int, seed: int) -> np.ndarray:
    """(n, 3) random poses of SPEC section 2 from ``seed`` (the 'poses' stream of the seed)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5A4D]))
    return random_poses(cfg, rng, n)


def vectors_of(cfg: Config, poses: np.ndarray, camera: str = "rendered", workers: int | None = None,
               parts: Path | None = None, progress: bool = True) -> np.ndarray:
    """(n, 54) float32 vectors of ``poses`` by the chosen camera path."""
    if check_camera(camera) == "analytic":
        return _analytic(cfg, poses, progress)
    return _rendered(cfg, poses, workers or os.cpu_count() or 1, parts, progress)


def _analytic(cfg: Config, poses: np.ndarray, progress: bool) -> np.ndarray:
    from ..analytic import AnalyticCamera

    cam = AnalyticCamera(cfg)
    out = np.empty((len(poses), 54), np.float32)
    step = 20_000
    for lo in tqdm(range(0, len(poses), step), desc="analytic vectors", unit="chunk", disable=not progress):
        out[lo : lo + step] = cam.vectors(poses[lo : lo + step])
    return out


# --------------------------------------------------------------------------- rendered, in workers

_WORKER = {}


def _init_worker(cfg_dict: dict, in_pool: bool = True) -> None:
    from ..maze import WaterMaze

    if in_pool:  # Ctrl-C is the parent's to handle; it cancels the pool's pending chunks
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    maze = _WORKER["maze"] = WaterMaze(from_dict(cfg_dict), seed=None)
    atexit.register(maze.close)  # an OSMesa renderer left to the garbage collector complains at exit


def _render_chunk(poses: np.ndarray) -> np.ndarray:
    from perception import perceive

    maze = _WORKER["maze"]
    return np.stack([perceive(maze.reset(pose=tuple(p)).images) for p in poses])


def render_vectors_here(cfg: Config, poses: np.ndarray) -> np.ndarray:
    """The rendered path in this process (no pool): for tests and small jobs."""
    _init_worker(to_dict(cfg), in_pool=False)
    try:
        return _render_chunk(poses)
    finally:
        _WORKER.pop("maze").close()


def _rendered(cfg: Config, poses: np.ndarray, workers: int, parts: Path | None, progress: bool) -> np.ndarray:
    chunks = [poses[i : i + CHUNK] for i in range(0, len(poses), CHUNK)]
    done: dict[int, np.ndarray] = {}
    if parts is not None:
        parts.mkdir(parents=True, exist_ok=True)
        for i in range(len(chunks)):
            f = parts / f"chunk_{i:06d}.npy"
            if f.exists():
                try:
                    done[i] = np.load(f, allow_pickle=False)
                except (ValueError, OSError):
                    f.unlink()  # a chunk cut short by an interrupt: redo it
    todo = [i for i in range(len(chunks)) if i not in done]
    bar = tqdm(total=len(poses), initial=sum(len(chunks[i]) for i in done), desc="rendered vectors",
               unit="pose", disable=not progress)
    from .executor import one_blas_thread_per_worker

    one_blas_thread_per_worker()
    pool = ProcessPoolExecutor(max_workers=max(1, min(workers, len(todo) or 1)), mp_context=mp.get_context("spawn"),
                               initializer=_init_worker, initargs=(to_dict(cfg),))
    try:
        futures = {i: pool.submit(_render_chunk, chunks[i]) for i in todo}
        for i in todo:
            done[i] = futures[i].result()
            if parts is not None:
                _atomic_save_npy(parts / f"chunk_{i:06d}.npy", done[i])
            bar.update(len(chunks[i]))
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)  # finished chunks stay in `parts`
        raise
    pool.shutdown()
    bar.close()
    return np.concatenate([done[i] for i in range(len(chunks))]) if chunks else np.empty((0, 54), np.float32)


def _atomic_save_npy(path: Path, arr: np.ndarray) -> None:
    tmp = path.with_suffix(".tmp.npy")
    np.save(tmp, arr, allow_pickle=False)
    os.replace(tmp, path)


# --------------------------------------------------------------------------- the artifact


def run_key(cfg: Config, n: int, seed: int, camera: str) -> str:
    """A digest of what determines a dataset (the resume folder must match it)."""
    sections = {k: v for k, v in to_dict(cfg).items() if k in VECTOR_SECTIONS}
    blob = json.dumps({"config": sections, "n": n, "seed": seed, "camera": camera}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def sample(cfg: Config, n: int, out: Path, seed: int = 0, camera: str = "rendered", workers: int | None = None,
           progress: bool = True) -> Path:
    """Draw ``n`` poses, compute their vectors, write ``out`` (.npz). Resumable (rendered path)."""
    poses = draw_poses(cfg, n, seed)
    parts = out.with_name(out.name + f".parts-{run_key(cfg, n, seed, camera)}") if camera == "rendered" else None
    vectors = vectors_of(cfg, poses, camera, workers, parts, progress)
    save_samples(out, poses, vectors, cfg, {"camera": camera, "seed": seed})
    if parts is not None:
        shutil.rmtree(parts, ignore_errors=True)
    return out


def save_samples(path: Path, poses: np.ndarray, vectors: np.ndarray, cfg: Config, extra: dict) -> None:
    """Write the samples file atomically (a temporary file, then a rename)."""
    from .executor import atomic_save_npz

    meta = {"format": FORMAT, "version": FORMAT_VERSION, "n": int(len(poses)), "config": to_dict(cfg), **extra}
    atomic_save_npz(path, poses=np.asarray(poses, np.float64), vectors=np.asarray(vectors, np.float32),
                    meta=np.array(json.dumps(meta)))


def load_samples(path: str | Path) -> tuple[np.ndarray, np.ndarray, dict]:
    """(poses (n, 3), vectors (n, 54), meta) of a samples file; SamplesFileError says why not."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            poses, vectors, meta = z["poses"], z["vectors"], json.loads(str(z["meta"]))
    except FileNotFoundError:
        raise SamplesFileError(f"samples file {str(path)!r} does not exist") from None
    except KeyError as exc:
        raise SamplesFileError(f"samples file {str(path)!r} has no {exc.args[0]!r} array: not a watermaze samples file") from None
    except Exception as exc:  # truncated or not an npz at all
        raise SamplesFileError(f"samples file {str(path)!r} cannot be read ({type(exc).__name__}: {exc})") from None
    if meta.get("format") != FORMAT or meta.get("version") != FORMAT_VERSION:
        raise SamplesFileError(
            f"samples file {str(path)!r} is format {meta.get('format')!r} version {meta.get('version')!r}; "
            f"expected {FORMAT!r} version {FORMAT_VERSION}"
        )
    if poses.shape != (len(poses), 3) or vectors.shape != (len(poses), 54):
        raise SamplesFileError(
            f"samples file {str(path)!r} holds poses {poses.shape} and vectors {vectors.shape}; expected (n, 3) and (n, 54)"
        )
    return poses, vectors, meta

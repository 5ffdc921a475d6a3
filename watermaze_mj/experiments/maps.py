"""The SOFMs of an experiment: the one way they are made, saved and loaded.

The node of a pose is ``som.winner(vector)``: the prototype nearest in
Euclidean distance. Every map of the project is :func:`fit_sofm` of some
54-vectors:

- :func:`train_sofm` (the map of an experiment: ``watermaze reproduce``'s maps
  stage, the protocols, ``evaluate``, ``train-sofm``): ``cfg.sofm.rows x cols``
  (or ``size``) trained on :func:`sofm_vectors`, the vectors of
  ``cfg.sofm.train_samples`` (or ``samples``) random poses of
  :func:`~watermaze_mj.experiments.sampling.draw_poses` ``(cfg, n, seed)``,
  rendered (default) or by the analytic camera; read from a run's cache folder
  of samples files when ``cache`` is given (the same vectors);
- :func:`train_maps` (Table I): several sizes trained on one seeded subset of
  given vectors (:func:`training_subset`).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
from tqdm import tqdm

from perception.sofm import SOFM

from .. import seeds
from ..config import Config, to_dict
from ..errors import InputError
from ..fingerprint import first_difference
from ..maze import camera_backend
from .coverage import cached_samples
from .sampling import VECTOR_SECTIONS, draw_poses, run_key, vectors_of


def fit_sofm(vectors: np.ndarray, size: tuple[int, int], seed: int) -> SOFM:
    """A ``size`` (rows, cols) map trained with ``seed`` on ``vectors`` (n, 54)."""
    return SOFM(*size, seed=seed).fit(vectors)


def sofm_vectors(cfg: Config, seed: int, camera: str = "rendered", workers: int | None = None,
                 progress: bool = False, samples: int | None = None, cache: Path | None = None,
                 parts: Path | None = None) -> np.ndarray:
    """(n, 54) vectors of the ``n = samples or cfg.sofm.train_samples`` random poses an experiment's map
    of ``seed`` trains on, from ``camera`` (rendered in ``workers`` processes, or analytic). ``cache``: a
    run's own folder of samples files (``coverage.cached_samples``; a stale file is made again);
    ``parts``: without a cache, a folder beside the output for the rendered chunks (an interrupted
    rendering resumes; removed once done)."""
    n = samples or cfg.sofm.train_samples
    if cache is not None:
        return cached_samples(cfg, n, seed, camera, Path(cache), workers=workers, progress=progress,
                              stale="recompute")[1]
    vectors = vectors_of(cfg, draw_poses(cfg, n, seed), camera, workers, None if camera_backend(camera).batched else parts,
                         progress)
    if parts is not None:
        shutil.rmtree(parts, ignore_errors=True)
    return vectors


def parts_folder(out: Path, cfg: Config, seed: int, camera: str, samples: int | None = None) -> Path:
    """The rendered chunks' folder of :func:`sofm_vectors` for a map written to ``out``."""
    n = samples or cfg.sofm.train_samples
    return Path(out).with_name(Path(out).name + f".parts-{run_key(cfg, n, seed, camera)}")


def train_sofm(cfg: Config, seed: int, camera: str = "rendered", workers: int | None = None,
               progress: bool = False, size: tuple[int, int] | None = None, samples: int | None = None,
               cache: Path | None = None, parts: Path | None = None) -> SOFM:
    """An experiment's map: ``size`` (default ``cfg.sofm.rows x cols``) fitted with ``seed`` to
    :func:`sofm_vectors` ``(cfg, seed, camera, ...)``."""
    vectors = sofm_vectors(cfg, seed, camera, workers, progress, samples, cache, parts)
    return fit_sofm(vectors, size or (cfg.sofm.rows, cfg.sofm.cols), seed)


def training_subset(vectors: np.ndarray, n: int, seed: int) -> np.ndarray:
    """(n, 54) seeded random subset of ``vectors`` (in their order); all when n == len."""
    if not 1 <= n <= len(vectors):
        raise InputError(f"training size must lie in 1..{len(vectors)} (the vectors available), got {n}")
    if n == len(vectors):
        return vectors
    rng = seeds.tagged(seed, seeds.SUBSET)
    return vectors[np.sort(rng.choice(len(vectors), n, replace=False))]


def train_maps(vectors: np.ndarray, sizes, train_n: int, seed: int, progress: bool = False) -> dict:
    """{(rows, cols): SOFM} fitted with ``seed`` to one shared subset of ``train_n`` of ``vectors``."""
    train = training_subset(vectors, train_n, seed)
    return {size: fit_sofm(train, size, seed)
            for size in tqdm(list(sizes), desc="training maps", unit="map", disable=not progress)}


def load_sofm(path) -> SOFM:
    """A saved map of 54-d prototypes (any size); a one-line SOFMFileError says why not."""
    return SOFM.load(path, expect_dim=54)


def sofm_provenance(cfg: Config, camera: str, **more) -> dict:
    """What a saved map records of its making: the sections that decide its vectors, and the camera."""
    d = to_dict(cfg)
    return {"vectors": {k: d[k] for k in VECTOR_SECTIONS if k in d}, "camera": camera, **more}


def save_sofm(som: SOFM, path: Path, cfg: Config, camera: str, **more) -> Path:
    """Write ``som`` to ``path`` (atomically) with its :func:`sofm_provenance` (``more``: the seed, a
    run's fingerprint)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    som.save(path, provenance=sofm_provenance(cfg, camera, **more))
    return Path(path)


def check_sofm_file(name: str, som: SOFM, cfg: Config) -> None:
    """A map given by the user was trained on vectors of ``cfg``'s room (when its file says); else one
    line naming the first difference."""
    prov = som.provenance
    if isinstance(prov, dict) and isinstance(prov.get("vectors"), dict):
        d = to_dict(cfg)
        diff = first_difference(prov["vectors"], {k: d[k] for k in VECTOR_SECTIONS if k in d})
        if diff is not None:
            raise InputError(f"{name!r} was trained on the vectors of another room ({diff}); train a map for "
                             "this config, or use the config it was trained with")

"""``watermaze train-sofm``: a SOFM trained on random-pose vectors, or on those of a samples file, and
saved with its provenance (``commands/sofm.py`` checks the arguments first; docs/sofm.md)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..config import Config, to_dict
from ..errors import InputError
from ..experiments.maps import fit_sofm, parts_folder, save_sofm, sofm_vectors, training_subset
from ..experiments.sampling import VECTOR_SECTIONS, load_samples
from ..fingerprint import first_difference


def run_train_sofm(cfg: Config, out: Path, seed: int, size: tuple[int, int] | None = None,
                   samples: int | None = None, camera: str | None = None, data: Path | None = None,
                   workers: int | None = None) -> None:
    """A ``size`` map (default ``[sofm]`` rows x cols) fitted with ``seed`` to ``samples`` vectors
    (default ``[sofm] train_samples``; with ``data``, all of the file's) and written to ``out``, with a
    line naming its errors and times."""
    t0 = time.perf_counter()
    vectors, camera = training_vectors(cfg, out, seed, samples, camera, data, workers)
    t1 = time.perf_counter()
    som = fit_sofm(vectors, size or (cfg.sofm.rows, cfg.sofm.cols), seed)
    t2 = time.perf_counter()
    save_sofm(som, out, cfg, camera, seed=seed)
    qe, te = som.quantization_error(vectors), som.topographic_error(vectors)
    print(f"wrote {out}: {som.rows}x{som.cols} SOFM on {len(vectors)} {camera} vectors; "
          f"QE {qe:.3f} px, TE(4) {te:.4f}; vectors {t1 - t0:.1f} s, training {t2 - t1:.2f} s")


def training_vectors(cfg: Config, out: Path, seed: int, samples: int | None, camera: str | None,
                     data: Path | None, workers: int | None) -> tuple[np.ndarray, str]:
    """(vectors (n, 54), camera) of the samples file ``data`` (a seeded subset of ``samples`` of them), or
    ``maps.sofm_vectors`` of ``seed`` (what ``maps.train_sofm`` trains on; rendered unless ``camera``)."""
    if data is None:
        camera = camera or "rendered"
        parts = parts_folder(out, cfg, seed, camera, samples)
        return sofm_vectors(cfg, seed, camera, workers, True, samples, parts=parts), camera
    _, vectors, meta = load_samples(data)
    theirs, ours = meta.get("config", {}), to_dict(cfg)
    diff = first_difference({k: theirs.get(k) for k in VECTOR_SECTIONS}, {k: ours.get(k) for k in VECTOR_SECTIONS})
    if diff is not None:
        raise InputError(f"--data {str(data)!r} holds the vectors of another room ({diff}); sample again "
                         "with this config, or use the config it was sampled with")
    if camera is not None and camera != meta.get("camera"):
        raise InputError(f"--camera {camera} disagrees with --data {str(data)!r}, "
                         f"which holds {meta.get('camera')} vectors; drop --camera or pick another file")
    n = samples or len(vectors)
    if n > len(vectors):
        raise InputError(f"--samples {n} exceeds the {len(vectors)} vectors of --data {str(data)!r}")
    return training_subset(vectors, n, seed), meta.get("camera")

"""The SOFM of an experiment: trained on the 54-vectors of random poses, or loaded from a file.

The node of a pose is ``som.winner(vector)``: the prototype nearest in
Euclidean distance. :func:`train_sofm` makes the map of an experiment from
``cfg.sofm.train_samples`` random poses (the paper: 10,000), their vectors
from the rendered cameras (default) or the analytic camera.
"""

from __future__ import annotations

from perception.sofm import SOFM

from ..config import Config, to_dict
from ..errors import InputError
from ..fingerprint import first_difference
from .sampling import VECTOR_SECTIONS, draw_poses, vectors_of


def train_sofm(cfg: Config, seed: int, camera: str = "rendered", workers: int | None = None,
               progress: bool = False) -> SOFM:
    """A ``cfg.sofm.rows x cols`` map trained on the vectors of ``cfg.sofm.train_samples`` random poses.

    The poses are :func:`watermaze_mj.experiments.sampling.draw_poses` ``(cfg, n, seed)``;
    the vectors come from ``camera`` (rendered in ``workers`` processes, or analytic).
    """
    poses = draw_poses(cfg, cfg.sofm.train_samples, seed)
    vectors = vectors_of(cfg, poses, camera, workers=workers, progress=progress)
    return SOFM(cfg.sofm.rows, cfg.sofm.cols, seed=seed).fit(vectors)


def load_sofm(path) -> SOFM:
    """A saved map of 54-d prototypes (any size); a one-line SOFMFileError says why not."""
    return SOFM.load(path, expect_dim=54)


def sofm_provenance(cfg: Config, camera: str, **more) -> dict:
    """What a saved map records of its making: the sections that decide its vectors, and the camera."""
    d = to_dict(cfg)
    return {"vectors": {k: d[k] for k in VECTOR_SECTIONS if k in d}, "camera": camera, **more}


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

"""The SOFM of an experiment: trained on the 54-vectors of random poses, or loaded from a file.

The node of a pose is ``som.winner(vector)``: the prototype nearest in
Euclidean distance. :func:`train_sofm` makes the map of an experiment from
``cfg.sofm.train_samples`` random poses (the paper: 10,000), their vectors
from the rendered cameras (default) or the analytic camera.
"""

from __future__ import annotations

from perception.sofm import SOFM

from ..config import Config
from .sampling import draw_poses, vectors_of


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

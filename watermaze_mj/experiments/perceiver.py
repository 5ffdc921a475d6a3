"""The state function: a maze -> its 54-vector -> its SOFM node.

Two camera paths give the 54-vector (SPEC section 2):

- ``"rendered"`` (the default): the three MuJoCo cameras, then
  :func:`perception.perceive` on the images (about 3 ms + 0.6 ms per pose);
- ``"analytic"``: :class:`watermaze_mj.analytic.AnalyticCamera` projects the
  panels from the pose (``tests/test_analytic.py`` states its agreement with
  the rendered path). It is vectorised: about 2 ms for one pose, 0.03 ms per
  pose in a batch, so :meth:`Perceiver.nodes_at` batches where the walk does
  not need the nodes as it goes (random walks).

Then the node is ``som.winner(vector)``, the prototype nearest in Euclidean
distance. :func:`train_sofm` makes the map of an experiment from
``cfg.sofm.train_samples`` random poses (the paper: 10,000).
"""

from __future__ import annotations

import numpy as np

from perception.sofm import SOFM

from ..config import Config
from .sampling import CAMERAS, check_camera  # noqa: F401  (re-exported: the camera paths live in sampling)


class Perceiver:
    """``Perceiver(som, camera)(maze) -> node``: perception of the maze's current pose, then the SOFM.

    ``som``: a fitted :class:`perception.sofm.SOFM` on 54-d vectors;
    ``camera``: ``"rendered"`` or ``"analytic"`` (see the module docstring).
    The analytic camera is built at the first call, from the maze's config.
    """

    def __init__(self, som: SOFM, camera: str = "rendered"):
        if not som.is_fitted or som.dim != 54:
            raise ValueError(f"the SOFM must be fitted on 54-d vectors, got {som!r}")
        self.som = som
        self.camera = check_camera(camera)
        self._analytic: tuple[Config, object] | None = None

    @property
    def n_nodes(self) -> int:
        """Nodes of the map (node ids are ``0 .. n_nodes - 1``)."""
        return self.som.n_nodes

    def vector(self, maze) -> np.ndarray:
        """(54,) float32: the perceptual vector at ``maze.pose``."""
        if self.camera == "analytic":
            return self._camera(maze.config).vectors(np.array([maze.pose]))[0]
        from perception import perceive

        return perceive(maze.observe().images)

    def __call__(self, maze) -> int:
        """The SOFM node of the maze's current pose."""
        return int(self.som.winner(self.vector(maze)[None])[0])

    def nodes_at(self, cfg: Config, poses: np.ndarray) -> np.ndarray:
        """(n,) int64 nodes of ``poses`` (n, 3) in one vectorised call (analytic camera only).

        Equal, pose for pose, to calling the perceiver on a maze at each pose.
        """
        if self.camera != "analytic":
            raise ValueError("nodes_at needs the analytic camera; the rendered one must render each pose in a maze")
        if len(poses) == 0:
            return np.empty(0, np.int64)
        return self.som.winner(self._camera(cfg).vectors(np.asarray(poses, np.float64))).astype(np.int64)

    def _camera(self, cfg: Config):
        if self._analytic is None or self._analytic[0] is not cfg:
            from ..analytic import AnalyticCamera

            self._analytic = (cfg, AnalyticCamera(cfg))
        return self._analytic[1]


def train_sofm(cfg: Config, seed: int, camera: str = "rendered", workers: int | None = None,
               progress: bool = False) -> SOFM:
    """A ``cfg.sofm.rows x cols`` map trained on the vectors of ``cfg.sofm.train_samples`` random poses.

    The poses are :func:`watermaze_mj.experiments.sampling.draw_poses` ``(cfg, n, seed)``;
    the vectors come from ``camera`` (rendered in ``workers`` processes, or analytic).
    """
    from .sampling import draw_poses, vectors_of

    poses = draw_poses(cfg, cfg.sofm.train_samples, seed)
    vectors = vectors_of(cfg, poses, check_camera(camera), workers=workers, progress=progress)
    return SOFM(cfg.sofm.rows, cfg.sofm.cols, seed=seed).fit(vectors)


def load_sofm(path) -> SOFM:
    """A saved map of 54-d prototypes (any size); a one-line SOFMFileError says why not."""
    return SOFM.load(path, expect_dim=54)

"""``watermaze sample``: random poses and their 54-vectors, one samples file (``experiments/sampling.py``;
resumable when rendered)."""

from __future__ import annotations

import time
from pathlib import Path

from ..config import Config
from ..experiments.sampling import sample


def run_sample(cfg: Config, n: int, out: Path, seed: int, camera: str, workers: int | None = None) -> None:
    """``n`` random poses of ``seed`` and their ``camera`` vectors written to ``out``, and a line saying so."""
    t0 = time.perf_counter()
    sample(cfg, n, out, seed=seed, camera=camera, workers=workers)
    print(f"wrote {out}: {n} poses, {camera} vectors, {time.perf_counter() - t0:.1f} s")

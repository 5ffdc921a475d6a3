"""Benchmark the SOFM: training vs MiniSom, nearest-node lookup vs cKDTree.

    .venv/bin/python benchmarks/bench_sofm.py [--data FILE.npz] [--seed N]

(a) Train a 20x20 map on the same 10,000 54-d vectors with ours (defaults)
    and with MiniSom 2.3.6 (``train_random``, 100,000 iterations); print both
    quantisation errors, both topographic errors (computed by our function
    on both weight sets, 4- and 8-neighbourhood, and MiniSom's own, which is
    the 8-neighbourhood one), both training times and their ratio.
(b) Nearest node for 300,000 vectors on the trained 20x20 map: ours
    (``SOFM.winner``) vs ``scipy.spatial.cKDTree.query`` (all cores), ratio,
    and equality with a brute-force argmin on a subset.

``--data`` takes an .npz with a ``vectors`` array (n, 54), as written by
``watermaze sample``. Without it the maze makes them: 10,000 rendered
vectors (MuJoCo + OpenCV) to train on and 300,000 analytic ones to look up.

``--minisom-sigma 1 5`` also runs MiniSom with sigma 5 (default: only its
constructor default, sigma 1). Times are the best of a few repeats (MiniSom:
one run), all measured in this one run. MiniSom is a benchmark-only
dependency; without it part (a) shows ours alone.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time
import zipfile
from pathlib import Path
from typing import Callable

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from perception.sofm import SOFM  # noqa: E402

ROWS, COLS, DIM = 20, 20, 54
N_TRAIN, N_LOOKUP, N_CHECK = 10_000, 300_000, 20_000
MINISOM_ITERATIONS = 100_000

# ---- the maze's own perception --------------------------------------------


def maze_vectors(n_train: int, n_lookup: int, seed: int) -> np.ndarray:
    """``n_train`` rendered vectors (MuJoCo + OpenCV, all cores) then ``n_lookup`` analytic ones."""
    from watermaze_mj import Config
    from watermaze_mj.experiments.sampling import draw_poses, vectors_of

    cfg = Config.default()
    poses = draw_poses(cfg, n_train + n_lookup, seed)
    train = vectors_of(cfg, poses[:n_train], "rendered", progress=False)
    lookup = vectors_of(cfg, poses[n_train:], "analytic", progress=False)
    return np.concatenate([train, lookup])


def fail(message: str) -> None:
    """One line on stderr, exit code 2 (bad input)."""
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(2)


def load_vectors(path: str) -> np.ndarray:
    """The ``vectors`` (n, 54) array of an .npz; exits with one line if bad."""
    try:
        with open(path, "rb") as fh:
            f = np.load(fh, allow_pickle=False)
            if not isinstance(f, np.lib.npyio.NpzFile):
                fail(f"{path}: not an .npz archive (expected one with a 'vectors' array)")
            with f:
                vec = np.asarray(f["vectors"])
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        fail(f"{path}: cannot read a 'vectors' array ({' '.join(str(exc).split())})")
    if vec.ndim != 2 or vec.shape[1] != DIM or len(vec) < 2 or vec.dtype.kind not in "iuf":
        fail(f"{path}: 'vectors' must be real (n >= 2, {DIM}), got {vec.dtype} {vec.shape}")
    if not np.isfinite(vec).all():
        fail(f"{path}: 'vectors' holds NaN or inf")
    return vec.astype(np.float32, copy=False)


# ---- timing helpers -----------------------------------------------------------


def best_time(fn: Callable[[], object], repeats: int) -> tuple[float, object]:
    """Best wall time (s) of ``repeats`` calls, and the last result."""
    best, out = np.inf, None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def brute_force(X: np.ndarray, W: np.ndarray) -> np.ndarray:
    """argmin_k sum((x - w_k)^2) in float64, chunked: (n,) int64."""
    X = X.astype(np.float64)
    return np.concatenate(
        [((X[s : s + 256, None] - W[None]) ** 2).sum(-1).argmin(1) for s in range(0, len(X), 256)]
    )


# ---- (a) training ----------------------------------------------------------


def train_minisom(X: np.ndarray, seed: int, sigma: float):
    """MiniSom(20, 20, 54, sigma, learning_rate=0.5 (its default)) trained by
    train_random on X; returns (seconds, the MiniSom)."""
    from minisom import MiniSom

    som = MiniSom(ROWS, COLS, DIM, sigma=sigma, learning_rate=0.5, random_seed=seed)
    t = time.perf_counter()
    som.train_random(X, MINISOM_ITERATIONS)
    return time.perf_counter() - t, som


def errors(W: np.ndarray, X: np.ndarray) -> tuple[float, float, float]:
    """QE, TE (4-neighbourhood), TE (8-neighbourhood) of weights (20, 20, 54)."""
    som = SOFM.from_weights(W)
    return (
        som.quantization_error(X),
        som.topographic_error(X, connectivity=4),
        som.topographic_error(X, connectivity=8),
    )


def report_map(label: str, errs: tuple, seconds: float, own_te: float | None = None) -> None:
    """Print one line of errors and training time."""
    line = f"{label:<34} QE {errs[0]:8.3f}   TE4 {errs[1]:.4f}   TE8 {errs[2]:.4f}"
    if own_te is not None:
        line += f"   (MiniSom's own TE {own_te:.4f})"
    print(line + f"   train {seconds:6.2f} s")


def bench_training(X: np.ndarray, seed: int, sigmas: list[float]) -> SOFM:
    """Part (a); returns our trained map."""
    print(f"\n(a) training, 20x20 map, {len(X)} vectors of {X.shape[1]}")
    t_ours, ours = best_time(lambda: SOFM(ROWS, COLS, seed=seed).fit(X), 3)
    s = ours.settings
    print(
        f"    ours: batch, {s['epochs']} epochs, init {s['init']}, sigma {s['sigma0']:g}"
        f" -> {s['sigma_end']:g} ({s['decay']}); best of 3"
    )
    print(f"    MiniSom: train_random({MINISOM_ITERATIONS}), random_seed={seed}; one run each")
    ours_errs = errors(ours.weights, X)
    report_map("ours (defaults)", ours_errs, t_ours)
    if importlib.util.find_spec("minisom") is None:
        print("    MiniSom is not installed (pip install -e '.[bench]'): comparison skipped")
        return ours
    for sigma in sigmas:
        label = f"MiniSom sigma {sigma:g}, lr 0.5" + (" (defaults)" if sigma == 1.0 else "")
        t_ms, ms = train_minisom(X, seed, sigma=sigma)
        ms_errs = errors(ms.get_weights(), X)
        report_map(label, ms_errs, t_ms, own_te=ms.topographic_error(X))
        better = all(o <= m for o, m in zip(ours_errs, ms_errs)) and t_ours < t_ms
        print(
            f"{'':<34} training time ratio MiniSom / ours = {t_ms / t_ours:.1f}x;"
            f" ours as good on QE, TE4, TE8 and faster: {'yes' if better else 'NO'}"
        )
    return ours


# ---- (b) lookup --------------------------------------------------------------


def bench_lookup(som: SOFM, Y: np.ndarray) -> None:
    """Part (b): winner vs cKDTree on Y (n, 54)."""
    from scipy.spatial import cKDTree

    print(f"\n(b) nearest node, {len(Y)} vectors ({Y.dtype}), 20x20 map")
    W = som.weights.reshape(-1, DIM)
    t_ours, ours = best_time(lambda: som.winner(Y), 5)
    tree = cKDTree(W)
    t_tree, (_, kd) = best_time(lambda: tree.query(Y, workers=-1), 2)
    bf = brute_force(Y[:N_CHECK], W)
    print(f"    ours SOFM.winner          {t_ours:6.3f} s   (best of 5; target < 0.3 s)")
    print(f"    scipy cKDTree.query       {t_tree:6.3f} s   (best of 2, workers=-1)")
    print(f"    ratio cKDTree / ours      {t_tree / t_ours:6.1f}x")
    print(
        f"    equal to brute force on first {N_CHECK}: {np.array_equal(ours[:N_CHECK], bf)};"
        f" ours == cKDTree on all: {np.array_equal(ours, kd)}"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", help="an .npz with a 'vectors' (n, 54) array")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--minisom-sigma",
        type=float,
        nargs="+",
        default=[1.0],
        metavar="S",
        help="MiniSom sigma(s) to run (default: 1, its constructor default)",
    )
    args = parser.parse_args(argv)
    print(f"numpy {np.__version__}, {os.cpu_count()} CPUs")
    rng = np.random.default_rng(args.seed)
    if args.data:
        vectors = load_vectors(args.data)
        print(f"data: {args.data}, {len(vectors)} vectors")
    else:
        t = time.perf_counter()
        vectors = maze_vectors(N_TRAIN, N_LOOKUP, args.seed)
        print(f"data: {N_TRAIN} rendered vectors (training) and {N_LOOKUP} analytic ones (lookup) "
              f"from random maze poses, {time.perf_counter() - t:.0f} s")
    train = vectors[:N_TRAIN]
    lookup = vectors[N_TRAIN : N_TRAIN + N_LOOKUP]
    if len(lookup) < N_LOOKUP:
        print(f"(only {len(vectors)} vectors: lookup set drawn from them with replacement)")
        lookup = vectors[rng.integers(0, len(vectors), N_LOOKUP)]
    som = bench_training(train, args.seed, args.minisom_sigma)
    bench_lookup(som, np.ascontiguousarray(lookup))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

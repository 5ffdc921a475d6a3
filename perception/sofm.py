"""Kohonen self-organizing feature map (SOFM) on a rectangular grid.

The SOFM discretises the 54-d perceptual vectors: the robot's state is the
node whose prototype is nearest (Euclidean) to the current vector.

Grid and node ids
    ``rows x cols`` nodes; node ``k`` sits at grid position
    ``(k // cols, k % cols)`` (row-major). Grid distance is Euclidean in
    (row, col) units.

Neighbourhood
    Gaussian, ``h(k, j) = exp(-|p_k - p_j|^2 / (2 sigma^2))`` on grid
    positions, applied as two separable 1-D Gaussians (rows, cols).

Schedules
    ``sigma`` goes from ``sigma0`` to ``sigma_end`` and (online mode) the
    learning rate from ``lr0`` to ``lr_end``, over the epochs (batch) or the
    iterations (online); ``decay="exponential"`` interpolates
    geometrically, ``start * (end / start) ** f``, ``decay="linear"``
    arithmetically, ``start + (end - start) * f``, with ``f = t / (T - 1)``
    from 0 (first step) to 1 (last step).

Training
    ``mode="batch"`` (default): each epoch finds the winners of all data,
    then every prototype becomes the neighbourhood-weighted mean of the data,
    ``w_k = sum_i h(k, c_i) x_i / sum_i h(k, c_i)``. A node whose weight sum
    underflows to 0 keeps its prototype. No learning rate.
    ``mode="online"``: the classic per-sample rule
    ``w_k += lr(t) h(k, c(x_t)) (x_t - w_k)``, samples drawn as a fresh
    random permutation of the data per pass.

Initialisation
    ``init="pca"`` (default): prototypes on the plane of the first two
    principal components through the data mean, spanning +-1 standard
    deviation along each (the longer grid side along the first component).
    ``init="random"``: prototypes are random data vectors (distinct rows
    when there are at least rows*cols of them).

Randomness comes from ``rng`` (an ``np.random.Generator``, consumed by
``fit``) or, by default, from ``np.random.default_rng(seed)`` built afresh in
every ``fit`` call, so the same seed and data give bitwise-identical weights
(on one numpy/LAPACK build; the PCA uses ``eigh``). PCA init with batch
training uses no randomness at all.

Precision: prototypes are stored, trained and saved as float64. The
nearest-node search (``winner``, the errors, batch training) ranks nodes by
``|w|^2 / 2 - x.w``, i.e. ``|x - w|^2`` less a per-sample constant, from one
float32 matrix product per chunk (data and prototypes shifted by the
prototypes' mean first), then re-decides in float64 every sample whose best
two values lie within a worst-case rounding bound of each other, evaluating
``sum((x - w)^2)`` for the candidates. So the result is exactly the float64
brute-force argmin, ties going to the lowest node id; the re-check touches
about 0.05 % of samples on perceptual data. Float32 input (what
``perceive`` returns) is used as is; float64 input is shifted in float64
before the float32 product, and the re-check always uses the input values.

A few vectors at a time (at most :data:`SMALL_BATCH`, as a lock step of one robot per map asks for)
go through one compiled kernel instead (``_few_winners``): the same bound, the approximate distances
in float64, and the float64 ``sum((x - w)^2)`` of the candidates summed in the order numpy's ``sum``
over a row sums (its pairwise summation), so the same values and the same argmin, at a fraction of
the product's fixed cost for one vector (tests/test_sofm.py compares them bit for bit).

Only numpy, numba (the few-vector kernel above), the standard library and the leaf ``watermaze_common``
(the one artifact format and choice check) are imported.
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any

import numba
import numpy as np
from perception.errors import PerceptionError
from watermaze_common import artifacts, checks

__all__ = ["SOFM", "MapSet", "SOFMFileError", "FORMAT_NAME", "FORMAT_VERSION"]

FORMAT_NAME = "watermaze-mj/sofm"
FORMAT_VERSION = 1

INITS = ("pca", "random")
MODES = ("batch", "online")
DECAYS = ("exponential", "linear")
CONNECTIVITIES = (4, 8)

_CHUNK_ELEMENTS = 1 << 20  # entries of one (chunk, n_nodes) distance block
_RECHECK_ROWS = 128  # samples per block in the exact re-check
_FLOAT32_SAFE = 1e18  # |x - c| + |w - c| below this cannot overflow float32


class SOFMFileError(PerceptionError):
    """A saved SOFM file that cannot be read: one line, naming the file."""


@dataclasses.dataclass(frozen=True)
class _Settings:
    """Validated constructor arguments (what a saved map records)."""

    rows: int
    cols: int
    sigma0: float
    sigma_end: float
    lr0: float
    lr_end: float
    decay: str
    init: str
    mode: str
    epochs: int
    iterations: int | None
    seed: int | None


# --------------------------------------------------------------------------
# validation helpers


def _check_choice(name: str, value: Any, choices: tuple) -> Any:
    """``value`` if it is one of ``choices``, else a PerceptionError listing them
    (``watermaze_common.checks.check_choice``)."""
    return checks.check_choice(name, value, choices, PerceptionError)


def _check_int(name: str, value: Any, minimum: int) -> int:
    """Return ``value`` as int if it is an integer >= ``minimum``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, np.integer)
    ):
        raise PerceptionError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise PerceptionError(f"{name} must be an integer >= {minimum}, got {value}")
    return int(value)


def _check_positive(name: str, value: Any, upper: float | None = None) -> float:
    """Return ``value`` as float if finite, > 0 and (optionally) <= upper."""
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not (
        isinstance(value, (bool, np.bool_))
    )
    if ok:
        value = float(value)
        ok = np.isfinite(value) and value > 0 and (upper is None or value <= upper)
    if not ok:
        bound = f" and <= {upper:g}" if upper is not None else ""
        raise PerceptionError(f"{name} must be a finite number > 0{bound}, got {value!r}")
    return value


def _as_data(X: Any, dim: int | None = None) -> np.ndarray:
    """Validate data: (n, d) real and finite, d == ``dim`` when given.

    Returns a float32 or float64 array (float32 input is kept as is; other
    real dtypes become float64). Raises ValueError naming what is wrong.
    """
    arr = np.asarray(X)
    if arr.dtype.kind not in "iuf":
        raise PerceptionError(f"X must be a real numeric array, got dtype {arr.dtype}")
    if arr.ndim != 2:
        raise PerceptionError(f"X must be 2-D (n, d), got shape {arr.shape}")
    if dim is not None and arr.shape[1] != dim:
        raise PerceptionError(
            f"X has {arr.shape[1]} features per vector, the map expects {dim}"
            f" (expected shape (n, {dim}), got {arr.shape})"
        )
    if arr.dtype != np.float32:
        arr = arr.astype(np.float64, copy=False)
    # NaN and inf always make the sum non-finite; only then look row by row
    if not np.isfinite(arr.sum(dtype=np.float64)):
        bad = np.flatnonzero(~np.isfinite(arr).all(axis=1))
        if len(bad):
            raise PerceptionError(f"X must be finite; row {bad[0]} holds NaN or inf")
    return arr


# --------------------------------------------------------------------------
# numerical kernels (pure functions on arrays)


def _schedule(start: float, end: float, steps: int, decay: str) -> np.ndarray:
    """Values from ``start`` to ``end`` over ``steps`` steps: (steps,) float64."""
    if steps == 1:
        return np.array([end], dtype=np.float64)
    frac = np.arange(steps, dtype=np.float64) / (steps - 1)
    if decay == "exponential":
        return start * (end / start) ** frac
    return start + (end - start) * frac


def _gauss_1d(n: int, sigma: float) -> np.ndarray:
    """1-D Gaussian neighbourhood on ``n`` grid positions: (n, n) float64."""
    pos = np.arange(n, dtype=np.float64)
    return np.exp(-((pos[:, None] - pos[None, :]) ** 2) / (2.0 * sigma * sigma))


def _pca_init(X: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """Prototypes on the first two principal axes: (rows*cols, d) float64.

    Node (r, c) = mean + a_r s_1 v_1 + b_c s_2 v_2 with a, b evenly spaced in
    [-1, 1] (0 for a side of length 1), v_i the principal directions (sign
    fixed so their largest component is positive) and s_i the standard
    deviations along them; the longer grid side follows v_1.
    """
    X = X.astype(np.float64, copy=False)
    mean = X.mean(axis=0)
    centred = X - mean
    cov = centred.T @ centred / max(len(X) - 1, 1)
    evals, evecs = np.linalg.eigh(cov)
    order = np.argsort(evals)[::-1]
    axes = np.zeros((2, X.shape[1]))
    spread = np.zeros(2)
    for i, j in enumerate(order[:2]):
        v = evecs[:, j]
        axes[i] = v if v[np.argmax(np.abs(v))] >= 0 else -v
        spread[i] = np.sqrt(max(evals[j], 0.0))
    if cols > rows:
        axes, spread = axes[::-1], spread[::-1]
    a = np.linspace(-1.0, 1.0, rows) if rows > 1 else np.zeros(1)
    b = np.linspace(-1.0, 1.0, cols) if cols > 1 else np.zeros(1)
    grid = (
        mean
        + (a[:, None, None] * spread[0] * axes[0])
        + (b[None, :, None] * spread[1] * axes[1])
    )
    return grid.reshape(rows * cols, -1)


def _random_init(X: np.ndarray, n_nodes: int, rng: np.random.Generator) -> np.ndarray:
    """Random data vectors as prototypes (distinct when n >= n_nodes)."""
    idx = rng.choice(len(X), size=n_nodes, replace=len(X) < n_nodes)
    return X[idx].astype(np.float64)


def _brute_force_among(X: np.ndarray, W: np.ndarray, near: np.ndarray) -> np.ndarray:
    """Exact argmin of ``sum((x - w)^2)`` over candidate nodes.

    X (m, d) float64 data, W (K, d) float64 prototypes, near (m, K) bool
    candidates (at least one per row). Ties go to the lowest node id, as
    ``argmin`` over all nodes would. Returns (m,) int64.
    """
    out = np.empty(len(X), dtype=np.int64)
    for s in range(0, len(X), _RECHECK_ROWS):
        rr, kk = np.nonzero(near[s : s + _RECHECK_ROWS])
        diff = X[s + rr] - W[kk]
        val = (diff * diff).sum(axis=-1)
        order = np.lexsort((kk, val, rr))
        first = np.ones(len(order), dtype=bool)
        first[1:] = rr[order][1:] != rr[order][:-1]
        out[s + rr[order][first]] = kk[order][first]
    return out


def _argmin_rechecked(
    X: np.ndarray, W: np.ndarray, D: np.ndarray, tol: np.ndarray
) -> np.ndarray:
    """Row-wise argmin of approximate distances ``D``, made exact.

    X (m, d) float32/float64 raw data, W (K, d) float64 raw prototypes, D
    (m, K) approximate (half squared) distances, inf = excluded node, tol
    (m,) a bound on twice their error plus that of the brute-force sum.
    Rows whose two best entries lie within tol are re-decided by the exact
    sum over the candidates within tol of the minimum. Returns (m,) int64.
    """
    rows = np.arange(len(D))
    best = D.argmin(axis=1)
    m1 = D[rows, best]
    D[rows, best] = np.inf
    m2 = D[rows, D.argmin(axis=1)]  # argmin then gather beats min here
    D[rows, best] = m1
    with np.errstate(invalid="ignore"):  # inf - inf after an overflow: flagged
        flagged = np.flatnonzero(~(m2 - m1 > tol))
    if len(flagged):
        near = D[flagged] <= (m1[flagged] + tol[flagged])[:, None]
        near |= np.isinf(tol[flagged])[:, None]
        Xf = X[flagged].astype(np.float64)
        best[flagged] = _brute_force_among(Xf, W, near)
    return best.astype(np.int64, copy=False)


SMALL_BATCH = 8
"""At most this many vectors: ``winner`` by the compiled brute force (module docstring)."""
_PAIRWISE_BLOCK = 128  # numpy's PW_BLOCKSIZE: rows up to this long are summed without recursion


@numba.njit(cache=True, error_model="numpy")
def _pairwise(a, n):
    """numpy's pairwise sum of ``a[:n]``, ``n <= 128`` (``DOUBLE_pairwise_sum``: sequential below 8,
    else eight running sums combined as ``((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))``, then the
    rest one by one)."""
    if n < 8:
        res = -0.0
        for i in range(n):
            res += a[i]
        return res
    r0, r1, r2, r3, r4, r5, r6, r7 = a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]
    i = 8
    while i < n - (n % 8):
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[i]
        i += 1
    return res


@numba.njit(cache=True, error_model="numpy")
def _sq_dists(x, W, out):
    """``out[k] = ((x - W[k]) * (x - W[k])).sum()`` as numpy computes it, for every node k."""
    d = x.shape[0]
    sq = np.empty(d)
    for k in range(W.shape[0]):
        for j in range(d):
            t = x[j] - W[k, j]
            sq[j] = t * t
        out[k] = _pairwise(sq, d)


@numba.njit(cache=True, error_model="numpy")
def _few_winner(x, W, WcT, half, shift, wmax, tol32, tol64, D, xc, dist):
    """The first node of least :func:`_sq_dists` for one vector x (d,) float64, as :class:`_Lookup` finds
    it for many: approximate half distances ``D_k = |w_k - c|^2 / 2 - (x - c).(w_k - c)`` (here in
    float64: an error below the float32 product's, which the bound ``tol`` covers), then the exact sums
    of the nodes within ``tol`` of the least ``D`` (the winner is among them; ties go to the lowest node
    id). ``WcT`` (d, K) = (W - c)^T, ``half`` (K,) = |W - c|^2 / 2, ``wmax`` = max |w - c|; ``D`` (K,),
    ``xc`` (d,) and ``dist`` (1,) are scratch."""
    d, K = x.shape[0], W.shape[0]
    a2 = 0.0
    for j in range(d):
        xc[j] = x[j] - shift[j]
        a2 += xc[j] * xc[j]
    a = math.sqrt(a2) * 1.001
    tol = tol32 * wmax * (a + wmax) + tol64 * (a + wmax) ** 2 + 1e-300
    for k in range(K):
        D[k] = half[k]
    for j in range(d):
        c = xc[j]
        for k in range(K):
            D[k] -= c * WcT[j, k]
    low = np.inf
    for k in range(K):
        if D[k] < low:
            low = D[k]
    everyone = not math.isfinite(tol) or not math.isfinite(low)
    best, arg = np.inf, -1
    for k in range(K):
        if everyone or D[k] <= low + tol:
            _sq_dists(x, W[k:k + 1], dist)
            if arg < 0 or dist[0] < best:
                best, arg = dist[0], k
    return arg


@numba.njit(cache=True, error_model="numpy")
def _few_winners(X, W, WcT, half, shift, wmax, tol32, tol64):
    """(m,) int64: :func:`_few_winner` of each row of X (m, d) float64."""
    m, d = X.shape
    out = np.empty(m, np.int64)
    D, xc, dist = np.empty(W.shape[0]), np.empty(d), np.empty(1)
    for i in range(m):
        out[i] = _few_winner(X[i], W, WcT, half, shift, wmax, tol32, tol64, D, xc, dist)
    return out


@numba.njit(cache=True, error_model="numpy")
def _few_winners_of_maps(X, which, W, WcT, half, shift, wmax, tol32, tol64):
    """(m,) int64: :func:`_few_winner` of each row of X against map ``which[i]`` of the stacked maps
    (``W`` (n_maps, K, d), ``WcT`` (n_maps, d, K), ``half``, ``shift``, ``wmax``, ``tol32``, ``tol64``:
    each map's :func:`_few_winners` arguments, stacked)."""
    m, d = X.shape
    out = np.empty(m, np.int64)
    D, xc, dist = np.empty(W.shape[1]), np.empty(d), np.empty(1)
    for i in range(m):
        k = which[i]
        out[i] = _few_winner(X[i], W[k], WcT[k], half[k], shift[k], wmax[k], tol32[k], tol64[k], D, xc, dist)
    return out


class _Lookup:
    """Nearest-prototype search for one set of prototypes W (K, d) float64.

    One float32 matrix product per chunk gives, for every node,
    ``D = |w - c|^2 / 2 - (x - c).(w - c)`` (= (|x - w|^2 - |x - c|^2) / 2,
    the same argmin), c a float32 shift near the prototypes' mean; near-ties
    are re-decided exactly in float64 (``_argmin_rechecked``).
    """

    def __init__(self, W: np.ndarray) -> None:
        K, d = W.shape
        self.W = W
        self.shift32 = W.mean(axis=0).astype(np.float32)
        self.shift64 = self.shift32.astype(np.float64)
        with np.errstate(over="ignore"):  # huge prototypes: see _FLOAT32_SAFE
            wc = (W - self.shift64).astype(np.float32)
            w_sq = np.einsum("kd,kd->k", wc.astype(np.float64), wc.astype(np.float64))
            self.G = np.empty((d + 1, K), dtype=np.float32)  # [-(w - c); |w - c|^2/2]
            self.G[:d] = -wc.T
            self.G[d] = w_sq / 2.0
        self.w_norm_max = float(np.sqrt(w_sq.max()))
        self.tol32 = 2.0 * (d + 4) * float(np.finfo(np.float32).eps)
        self.tol64 = 2.0 * (d + 2) * float(np.finfo(np.float64).eps)
        self.chunk = max(1, _CHUNK_ELEMENTS // K)
        self._few: tuple | None = None  # few_winners' float64 prototypes, made on first use

    def _half_dists(
        self, Xc: np.ndarray, buf: np.ndarray, out: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """D (m, K) float32 and tol (m,) float64 for one chunk Xc (m, d).

        buf (>= m, d + 1) float32 scratch whose last column holds ones; D is
        written into out (>= m, K) float32 (reused: no page faults per chunk).
        Worst-case bounds, with u32, u64 the unit roundoffs, a = |x - c| and
        b = max_k |w_k - c|: the node-dependent error of D (rounding of the
        inputs to float32 and the (d + 1)-term products) is below
        (d + 4) u32 b (a + b); that of the brute-force half squared distance
        below (d + 2) u64 (a + b)^2 / 2. tol is four times their sum, twice
        what the exactness argument of ``_argmin_rechecked`` needs (a is
        summed in float32 and padded by 0.1 %, far above that sum's error).
        """
        m, d = Xc.shape
        xc = buf[:m, :d]
        with np.errstate(over="ignore", invalid="ignore"):  # see _FLOAT32_SAFE
            if Xc.dtype == np.float32:
                np.subtract(Xc, self.shift32, out=xc)
            else:
                xc[...] = Xc - self.shift64
            D = np.matmul(buf[:m], self.G, out=out[:m])
            a = np.sqrt(np.einsum("nd,nd->n", xc, xc).astype(np.float64)) * 1.001
            b = self.w_norm_max
            tol = self.tol32 * b * (a + b) + self.tol64 * (a + b) ** 2 + 1e-300
        # float32 could overflow: such rows get tol = inf, i.e. full brute force
        return D, np.where(a + b < _FLOAT32_SAFE, tol, np.inf)

    def few_arguments(self) -> tuple:
        """:func:`_few_winners`' arguments after X: its float64 copies of the shifted prototypes are made
        on first use (not for the lookups that batch training makes every epoch)."""
        if self._few is None:
            wc64 = self.W - self.shift64  # the same shift, in float64
            half = np.einsum("kd,kd->k", wc64, wc64) / 2.0
            self._few = (self.W, np.ascontiguousarray(wc64.T), half, self.shift64, float(np.sqrt(2.0 * half.max())),
                         self.tol32, self.tol64)
        return self._few

    def few_winners(self, X: np.ndarray) -> np.ndarray:
        """Exact best node ids for a few vectors X (n, d): :func:`_few_winners`."""
        return _few_winners(np.ascontiguousarray(X, np.float64), *self.few_arguments())

    def best_two(self, X: np.ndarray, second: bool) -> tuple[np.ndarray, np.ndarray]:
        """Exact best (and second-best) node ids for X (n, d): two (n,) int64."""
        n, d = X.shape
        best = np.empty(n, dtype=np.int64)
        nxt = np.empty(n if second else 0, dtype=np.int64)
        rows = min(self.chunk, max(n, 1))
        buf = np.ones((rows, d + 1), dtype=np.float32)
        out = np.empty((rows, len(self.W)), dtype=np.float32)
        for s in range(0, n, self.chunk):
            Xc = X[s : s + self.chunk]
            D, tol = self._half_dists(Xc, buf, out)
            b = _argmin_rechecked(Xc, self.W, D, tol)
            best[s : s + len(Xc)] = b
            if second:
                D[np.arange(len(Xc)), b] = np.inf
                nxt[s : s + len(Xc)] = _argmin_rechecked(Xc, self.W, D, tol)
        return best, nxt

    def sq_dists64(self, Xc: np.ndarray) -> np.ndarray:
        """Squared distances (m, K) float64 by the float64 expansion."""
        xc = Xc.astype(np.float64) - self.shift64
        wc = self.W - self.shift64
        d2 = xc @ (-2.0 * wc.T)
        d2 += np.einsum("nd,nd->n", xc, xc)[:, None]
        d2 += np.einsum("kd,kd->k", wc, wc)[None, :]
        return np.maximum(d2, 0.0, out=d2)


def _batch_epoch(
    X: np.ndarray, W: np.ndarray, rows: int, cols: int, sigma: float
) -> np.ndarray:
    """One batch-SOM epoch: new prototypes (K, d) float64 from X (n, d)."""
    win, _ = _Lookup(W).best_two(X, second=False)
    K, d = W.shape
    counts = np.bincount(win, minlength=K).astype(np.float64)
    sums = np.empty((K, d))
    for j in range(d):
        sums[:, j] = np.bincount(win, weights=X[:, j], minlength=K)
    hr, hc = _gauss_1d(rows, sigma), _gauss_1d(cols, sigma)
    num = np.einsum("ij,jkd->ikd", hr, sums.reshape(rows, cols, d))
    num = np.einsum("lk,ikd->ild", hc, num).reshape(K, d)
    den = (hr @ counts.reshape(rows, cols) @ hc.T).reshape(K)
    out = W.copy()
    ok = den > 0
    out[ok] = num[ok] / den[ok, None]
    return out


def _train_batch(
    X: np.ndarray, W: np.ndarray, rows: int, cols: int, sigmas: np.ndarray
) -> np.ndarray:
    """Batch SOM: one epoch per entry of ``sigmas``. Returns (K, d) float64."""
    X = X.astype(np.float64, copy=False)
    for sigma in sigmas:
        W = _batch_epoch(X, W, rows, cols, float(sigma))
    return W


def _train_online(
    X: np.ndarray,
    W: np.ndarray,
    rows: int,
    cols: int,
    sigmas: np.ndarray,
    lrs: np.ndarray,
    rng: np.random.Generator,
) -> np.ndarray:
    """Classic online SOM, one sample per step (len(sigmas) steps)."""
    X = X.astype(np.float64, copy=False)
    W = W.copy()
    steps = len(sigmas)
    passes = -(-steps // len(X))
    order = np.concatenate([rng.permutation(len(X)) for _ in range(passes)])
    pos_r = np.arange(rows, dtype=np.float64)
    pos_c = np.arange(cols, dtype=np.float64)
    for t in range(steps):
        diff = X[order[t]] - W
        k = int(np.einsum("kd,kd->k", diff, diff).argmin())
        r, c = divmod(k, cols)
        g = -0.5 / (sigmas[t] * sigmas[t])
        h = np.outer(np.exp(g * (pos_r - r) ** 2), np.exp(g * (pos_c - c) ** 2))
        W += (lrs[t] * h.reshape(-1, 1)) * diff
    return W


def _grid_neighbours(rows: int, cols: int, connectivity: int) -> np.ndarray:
    """Neighbour table (K, m) of node ids, -1 where off the grid."""
    steps = [(-1, 0), (1, 0), (0, -1), (0, 1)]
    if connectivity == 8:
        steps += [(-1, -1), (-1, 1), (1, -1), (1, 1)]
    r, c = np.divmod(np.arange(rows * cols), cols)
    table = np.full((rows * cols, len(steps)), -1, dtype=np.int64)
    for j, (dr, dc) in enumerate(steps):
        rr, cc = r + dr, c + dc
        inside = (rr >= 0) & (rr < rows) & (cc >= 0) & (cc < cols)
        table[inside, j] = rr[inside] * cols + cc[inside]
    return table


def _are_neighbours(
    a: np.ndarray, b: np.ndarray, cols: int, connectivity: int
) -> np.ndarray:
    """Whether grid nodes a and b (same shape, ids) are adjacent: bool."""
    dr = np.abs(a // cols - b // cols)
    dc = np.abs(a % cols - b % cols)
    if connectivity == 4:
        return dr + dc == 1
    return np.maximum(dr, dc) == 1


# --------------------------------------------------------------------------
# the map


class SOFM:
    """Kohonen self-organizing feature map on a rows x cols rectangular grid.

    Parameters
    ----------
    rows, cols : int >= 1
        Grid size; node ids are row-major, ``k = row * cols + col``.
    seed : int >= 0, default 0
        Builds ``np.random.default_rng(seed)`` afresh in every ``fit``.
    rng : np.random.Generator, optional
        Used (and advanced) by ``fit`` instead of ``seed``.
    sigma0 : float > 0, optional
        Initial neighbourhood radius in grid units; default
        ``max(rows, cols) / 4`` (at least 1).
    sigma_end : float > 0, default 0.15
        Final neighbourhood radius (last epoch / iteration).
    lr0, lr_end : float in (0, 1], default 0.5 and 0.01
        Online learning rate at the first and last iteration (batch mode has
        no learning rate and ignores them).
    decay : "exponential" (default) or "linear"
        Interpolation of sigma and the learning rate (module docstring).
    init : "pca" (default) or "random"
    mode : "batch" (default) or "online"
    epochs : int >= 1, default 50
        Batch epochs (passes over all data).
    iterations : int >= 1, optional
        Online steps (one sample each); default ``10 * len(X)``.

    The defaults (batch, PCA init, 50 epochs, sigma max(rows, cols)/4 down
    to 0.15) order the map at large radius and end close to k-means, which
    gives a lower quantisation error and a lower topographic error than
    MiniSom 2.3.6 with its defaults on the same data (docs/sofm.md). For a
    smoother, better-ordered map at some cost in quantisation error, end at
    ``sigma_end=0.5`` to ``1``.

    Methods: ``fit``, ``winner``, ``winner_rc``, ``distances``,
    ``quantization_error``, ``topographic_error``, ``u_matrix``, ``save``;
    ``SOFM.load`` and ``SOFM.from_weights`` build maps.
    """

    def __init__(
        self,
        rows: int,
        cols: int,
        seed: int = 0,
        rng: np.random.Generator | None = None,
        *,
        sigma0: float | None = None,
        sigma_end: float = 0.15,
        lr0: float = 0.5,
        lr_end: float = 0.01,
        decay: str = "exponential",
        init: str = "pca",
        mode: str = "batch",
        epochs: int = 50,
        iterations: int | None = None,
    ) -> None:
        if rng is not None and not isinstance(rng, np.random.Generator):
            raise PerceptionError(
                f"rng must be a numpy.random.Generator, got {type(rng).__name__}"
            )
        rows = _check_int("rows", rows, 1)
        cols = _check_int("cols", cols, 1)
        if sigma0 is None:
            sigma0 = max(1.0, max(rows, cols) / 4.0)
        self._settings = _Settings(
            rows=rows,
            cols=cols,
            sigma0=_check_positive("sigma0", sigma0),
            sigma_end=_check_positive("sigma_end", sigma_end),
            lr0=_check_positive("lr0", lr0, upper=1.0),
            lr_end=_check_positive("lr_end", lr_end, upper=1.0),
            decay=_check_choice("decay", decay, DECAYS),
            init=_check_choice("init", init, INITS),
            mode=_check_choice("mode", mode, MODES),
            epochs=_check_int("epochs", epochs, 1),
            iterations=None
            if iterations is None
            else _check_int("iterations", iterations, 1),
            seed=None if rng is not None else _check_int("seed", seed, 0),
        )
        self._rng = rng
        self._W: np.ndarray | None = None  # (K, d) float64
        self._lookup: _Lookup | None = None

    # ---- construction from prototypes ---------------------------------

    @classmethod
    def from_weights(cls, weights: Any, **settings: Any) -> "SOFM":
        """A map with the given prototypes (rows, cols, d); no training.

        ``settings`` are the constructor's keyword arguments except rows and
        cols (taken from the shape). Weights are copied as float64.
        """
        W = np.asarray(weights)
        if W.dtype.kind not in "iuf" or W.ndim != 3 or min(W.shape) < 1:
            raise PerceptionError(
                "weights must be a real array of shape (rows, cols, d) with all"
                f" sizes >= 1, got {W.dtype} {W.shape}"
            )
        if not np.isfinite(W).all():
            raise PerceptionError("weights must be finite; found NaN or inf")
        som = cls(W.shape[0], W.shape[1], **settings)
        som._set_weights(W.reshape(W.shape[0] * W.shape[1], -1).astype(np.float64))
        return som

    def _set_weights(self, W: np.ndarray) -> None:
        """Install prototypes (K, d) float64 and the lookup built on them."""
        self._W = np.ascontiguousarray(W, dtype=np.float64)
        self._W.flags.writeable = False
        self._lookup = _Lookup(self._W)

    def __setstate__(self, state: dict) -> None:
        """Unpickled (a map sent to a pool worker): the prototypes read-only again, as pickle makes every
        array writable; else the map could be changed in place there, and the few-vector kernel
        (``_few_winners``) would be compiled a second time, for writable prototypes."""
        self.__dict__.update(state)
        if getattr(self, "_W", None) is not None:
            self._W.flags.writeable = False  # the lookup's W: the same array (pickle keeps shared references)

    # ---- properties -------------------------------------------------------

    @property
    def rows(self) -> int:
        """Grid rows."""
        return self._settings.rows

    @property
    def cols(self) -> int:
        """Grid columns."""
        return self._settings.cols

    @property
    def n_nodes(self) -> int:
        """rows * cols."""
        return self.rows * self.cols

    @property
    def settings(self) -> dict:
        """The training settings (sigma0 resolved), as a plain dict."""
        return dataclasses.asdict(self._settings)

    @property
    def is_fitted(self) -> bool:
        """Whether the map has prototypes (trained, loaded or given)."""
        return self._W is not None

    @property
    def dim(self) -> int:
        """Vector dimension d of the prototypes."""
        return self._fitted_W().shape[1]

    @property
    def weights(self) -> np.ndarray:
        """Prototypes, (rows, cols, d) float64, a read-only view."""
        return self._fitted_W().reshape(self.rows, self.cols, -1)

    def _fitted_W(self) -> np.ndarray:
        """The (K, d) prototypes, or a ValueError if there are none yet."""
        if self._W is None:
            raise PerceptionError(
                "this SOFM has no prototypes yet; call fit(X), SOFM.load(path)"
                " or SOFM.from_weights(weights)"
            )
        return self._W

    def __repr__(self) -> str:
        s = self._settings
        state = f"dim={self.dim}" if self.is_fitted else "unfitted"
        return f"SOFM({s.rows}x{s.cols}, mode={s.mode!r}, init={s.init!r}, {state})"

    # ---- training ---------------------------------------------------------

    def fit(self, X: Any) -> "SOFM":
        """Initialise and train on X (n, d) real, finite; returns self."""
        X = _as_data(X)
        if len(X) < 1:
            raise PerceptionError("X must hold at least one vector, got shape (0, d)")
        s = self._settings
        rng = self._rng if self._rng is not None else np.random.default_rng(s.seed)
        if s.init == "pca":
            W = _pca_init(X, s.rows, s.cols)
        else:
            W = _random_init(X, self.n_nodes, rng)
        if s.mode == "batch":
            sigmas = _schedule(s.sigma0, s.sigma_end, s.epochs, s.decay)
            W = _train_batch(X, W, s.rows, s.cols, sigmas)
        else:
            steps = s.iterations if s.iterations is not None else 10 * len(X)
            sigmas = _schedule(s.sigma0, s.sigma_end, steps, s.decay)
            lrs = _schedule(s.lr0, s.lr_end, steps, s.decay)
            W = _train_online(X, W, s.rows, s.cols, sigmas, lrs, rng)
        self._set_weights(W)
        return self

    # ---- queries -----------------------------------------------------------

    def _data(self, X: Any) -> np.ndarray:
        """X validated against the map's dimension: (n, d)."""
        return _as_data(X, dim=self.dim)

    def winner(self, X: Any) -> np.ndarray:
        """Nearest node id per vector, X (n, d) -> (n,) int64, row-major.

        Exactly the brute-force ``argmin_k sum((x - w_k)^2)`` (lowest id
        among exact ties); see the module docstring for how.
        """
        X = self._data(X)
        if len(X) <= SMALL_BATCH and X.shape[1] <= _PAIRWISE_BLOCK:
            return self._lookup.few_winners(X)
        return self._lookup.best_two(X, second=False)[0]

    def winner_rc(self, X: Any) -> tuple[np.ndarray, np.ndarray]:
        """Nearest node as grid (row, col) arrays, each (n,) int64."""
        return np.divmod(self.winner(X), self.cols)

    def distances(self, X: Any, nodes: Any = None) -> np.ndarray:
        """Euclidean distances from X (n, d) to prototypes, float64.

        With ``nodes`` (n,) ids: (n,) distance of each x to its node,
        computed directly. Without: (n, K) to every node, from the expansion
        ``|x|^2 - 2 x.w + |w|^2`` (absolute error in the squared distance
        below about 1e-13 (|x - c| + |w - c|)^2, c the prototypes' mean).
        """
        X = self._data(X)
        W = self._fitted_W()
        if nodes is not None:
            nodes = np.asarray(nodes)
            if nodes.shape != (len(X),) or nodes.dtype.kind not in "iu":
                raise PerceptionError(
                    f"nodes must be ({len(X)},) integers, got {nodes.dtype} {nodes.shape}"
                )
            if len(nodes) and (nodes.min() < 0 or nodes.max() >= self.n_nodes):
                raise PerceptionError(f"nodes must lie in 0..{self.n_nodes - 1}")
            diff = X.astype(np.float64, copy=False) - W[nodes]
            return np.sqrt(np.einsum("nd,nd->n", diff, diff))
        out = np.empty((len(X), self.n_nodes))
        step = self._lookup.chunk
        for s in range(0, len(X), step):
            out[s : s + step] = np.sqrt(self._lookup.sq_dists64(X[s : s + step]))
        return out

    def quantization_error(self, X: Any) -> float:
        """Mean Euclidean distance from each vector to its winner's prototype."""
        X = self._data(X)
        if len(X) == 0:
            raise PerceptionError("X must hold at least one vector, got shape (0, d)")
        return float(self.distances(X, self.winner(X)).mean())

    def topographic_error(self, X: Any, connectivity: int = 4) -> float:
        """Share of vectors whose best and second-best nodes are not adjacent.

        ``connectivity=4`` (default): adjacent = one step along a row or a
        column. ``connectivity=8``: diagonal steps count too, which is
        MiniSom 2.3.6's rectangular definition (grid distance <= 1.42).
        Needs at least two nodes.
        """
        _check_choice("connectivity", connectivity, CONNECTIVITIES)
        X = self._data(X)
        if len(X) == 0:
            raise PerceptionError("X must hold at least one vector, got shape (0, d)")
        if self.n_nodes < 2:
            raise PerceptionError("the topographic error needs at least 2 nodes; map is 1x1")
        best, second = self._lookup.best_two(X, second=True)
        adjacent = _are_neighbours(best, second, self.cols, connectivity)
        return float(1.0 - adjacent.mean())

    def u_matrix(self, connectivity: int = 4) -> np.ndarray:
        """Mean prototype distance to grid neighbours: (rows, cols) float64.

        Neighbours as in ``topographic_error``; NaN on a 1x1 map.
        """
        _check_choice("connectivity", connectivity, CONNECTIVITIES)
        W = self._fitted_W()
        table = _grid_neighbours(self.rows, self.cols, connectivity)
        valid = table >= 0
        diff = W[:, None, :] - W[np.where(valid, table, 0)]
        dist = np.where(valid, np.sqrt((diff * diff).sum(axis=-1)), 0.0)
        n = valid.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = dist.sum(axis=1) / n
        return mean.reshape(self.rows, self.cols)

    # ---- persistence ---------------------------------------------------------

    def _meta(self) -> dict:
        """The JSON header of a saved map."""
        return {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "rows": self.rows,
            "cols": self.cols,
            "dim": self.dim,
            "weights_dtype": "float64",
            "settings": self.settings,
        }

    provenance: dict | None = None
    """Where a loaded map comes from, as saved with it (``save(path, provenance=...)``)."""

    def save(self, path: str | os.PathLike, provenance: dict | None = None) -> None:
        """Write one artifact (``watermaze_common/artifacts.py``; no pickle): ``weights``
        (rows, cols, d) float64 and ``meta``, the JSON header (with ``provenance``, JSON-ready,
        when given). Written atomically: a failure never leaves a half-written file at ``path``.
        """
        weights = np.array(self.weights)
        header = self._meta() if provenance is None else {**self._meta(), "provenance": provenance}
        artifacts.write_artifact(path, FORMAT_NAME, FORMAT_VERSION, header, {"weights": weights},
                                 compressed=False, error=SOFMFileError)

    @classmethod
    def load(
        cls,
        path: str | os.PathLike,
        expect_shape: tuple[int, int] | None = None,
        expect_dim: int | None = None,
    ) -> "SOFM":
        """Read a map written by ``save``; bitwise the same prototypes.

        ``expect_shape`` (rows, cols) and ``expect_dim`` d, when given, must
        match. Any problem raises SOFMFileError (a ValueError) with one line
        naming the file and what is wrong.
        """
        path = os.fspath(path)
        meta, arrays = artifacts.read_artifact(path, FORMAT_NAME, FORMAT_VERSION, _ARRAYS, "SOFM file",
                                               SOFMFileError)
        som = _from_meta(path, meta, arrays["weights"])
        som.provenance = meta.get("provenance")
        if expect_shape is not None and tuple(expect_shape) != (som.rows, som.cols):
            want = "x".join(str(v) for v in expect_shape)
            raise SOFMFileError(
                f"{path}: SOFM map is {som.rows}x{som.cols}, expected {want}"
            )
        if expect_dim is not None and expect_dim != som.dim:
            raise SOFMFileError(
                f"{path}: SOFM prototypes have {som.dim} features, expected {expect_dim}"
            )
        return som


# --------------------------------------------------------------------------
# reading saved maps


class MapSet:
    """Several maps asked at once: ``winner(X, which)`` is ``soms[which[i]].winner(X[i:i + 1])`` for every
    row, the same exact best-matching units. The rows of maps asked for at most :data:`SMALL_BATCH`
    vectors go through one compiled call for all of them (``_few_winners_of_maps``, where the maps share
    their node count and dimension), the others through their map's :meth:`SOFM.winner`: a lock step of one
    robot per map (TD's training of many seeds) costs one call, not one per map. The maps are taken as
    they are when the set is made."""

    def __init__(self, soms) -> None:
        self.soms = tuple(soms)
        if not self.soms:
            raise PerceptionError("a MapSet needs at least one SOFM")
        for som in self.soms:
            som._fitted_W()
        shapes = {(som.n_nodes, som.dim) for som in self.soms}
        self._stacked = None
        if len(shapes) == 1 and self.soms[0].dim <= _PAIRWISE_BLOCK:
            args = list(zip(*(som._lookup.few_arguments() for som in self.soms)))
            self._stacked = (*(np.ascontiguousarray(np.stack(a)) for a in args[:4]),
                             *(np.array(a, np.float64) for a in args[4:]))

    def winner(self, X: Any, which: Any) -> np.ndarray:
        """(n,) int64: row i's best node in map ``which[i]`` (X (n, d), which (n,) indices into the maps)."""
        X = _as_data(X)
        which = np.asarray(which)
        if which.shape != (len(X),) or which.dtype.kind not in "iu" or (
                len(which) and not 0 <= int(which.min()) <= int(which.max()) < len(self.soms)):
            raise PerceptionError(f"which must hold {len(X)} map indices in 0..{len(self.soms) - 1}, "
                                  f"got {which.dtype} {which.shape}")
        which = which.astype(np.int64, copy=False)
        if self._stacked is not None and X.shape[1] != self.soms[0].dim:
            self.soms[0]._data(X)  # the one-line error naming the dimensions
        if self._stacked is not None and len(X) <= SMALL_BATCH:  # every map asked for a few rows at most
            return _few_winners_of_maps(np.ascontiguousarray(X, np.float64), which, *self._stacked)
        out = np.empty(len(X), np.int64)
        counts = np.bincount(which, minlength=len(self.soms))
        few = counts[which] <= SMALL_BATCH if self._stacked is not None else np.zeros(len(X), bool)
        if few.any():
            out[few] = _few_winners_of_maps(np.ascontiguousarray(X[few], np.float64), which[few], *self._stacked)
        for k in np.unique(which[~few]).tolist():
            rows = np.flatnonzero(which == k)
            out[rows] = self.soms[k].winner(X[rows])
        return out


def _one_line(exc: BaseException) -> str:
    """An exception as a single line of text."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return f"{type(exc).__name__}: {text}"


_ARRAYS = {"weights": artifacts.Array(("rows", "cols", "dim"), np.float64, finite=True)}
"""What a map file holds: its prototypes, of the shape its header gives (``artifacts.Array``)."""


def _from_meta(path: str, meta: dict, W: np.ndarray) -> SOFM:
    """Build the map of a checked file (its header's settings, its weights)."""
    settings = dict(meta.get("settings") or {})
    for key in ("rows", "cols"):
        settings.pop(key, None)
    seed = settings.pop("seed", None)
    try:
        som = SOFM.from_weights(W, seed=0 if seed is None else seed, **settings)
    except (TypeError, ValueError) as exc:
        raise SOFMFileError(f"{path}: bad settings in header ({_one_line(exc)})") from None
    som._settings = dataclasses.replace(som._settings, seed=seed)  # None: rng-trained
    return som

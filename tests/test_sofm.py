"""Tests for perception.sofm: exact answers on hand-set maps, exactness of
the nearest-node search, training properties, determinism, files, errors."""

from __future__ import annotations

import ast
import json
import re
import math
from pathlib import Path

import numpy as np
import pytest

from perception import sofm as sofm_module
from perception.sofm import FORMAT_NAME, SOFM, SOFMFileError

# ---- helpers -------------------------------------------------------------


pytestmark = pytest.mark.xdist_group("test_sofm")  # one worker builds the module's fixtures, once

def brute_force_sq(X: np.ndarray, W: np.ndarray) -> np.ndarray:
    """sum((x - w)^2) for every pair, float64: (n, K)."""
    X = np.asarray(X, dtype=np.float64)
    return np.concatenate(
        [((X[s : s + 500, None, :] - W[None]) ** 2).sum(-1) for s in range(0, len(X), 500)]
    )


def brute_force_best_two(X: np.ndarray, W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Best and second-best node per row, ties to the lowest id."""
    d2 = brute_force_sq(X, W)
    best = d2.argmin(1)
    d2[np.arange(len(d2)), best] = np.inf
    return best, d2.argmin(1)


@pytest.fixture
def folded_1x3() -> SOFM:
    """1x3 map in 1-D with a fold: node 0 at 0, node 1 at 20, node 2 at 10."""
    return SOFM.from_weights(np.array([[[0.0], [20.0], [10.0]]]))


@pytest.fixture
def square_2x2() -> SOFM:
    """2x2 map in 2-D: nodes (r0c0, r0c1, r1c0, r1c1) at (0,0), (10,0), (0,10), (3,4)."""
    w = np.array([[[0.0, 0.0], [10.0, 0.0]], [[0.0, 10.0], [3.0, 4.0]]])
    return SOFM.from_weights(w)


# ---- hand-set maps, answers by hand -------------------------------------


def test_folded_1x3_exact_answers(folded_1x3: SOFM) -> None:
    X = np.array([[-1.0], [4.0], [14.0], [18.0]])
    # -1: best 0 (1), next 2 (11): not adjacent.  4: best 0 (4), next 2 (6): not.
    # 14: best 2 (4), next 1 (6): adjacent.     18: best 1 (2), next 2 (8): adjacent.
    np.testing.assert_array_equal(folded_1x3.winner(X), [0, 0, 2, 1])
    assert folded_1x3.quantization_error(X) == (1 + 4 + 4 + 2) / 4
    assert folded_1x3.topographic_error(X) == 0.5
    assert folded_1x3.topographic_error(X, connectivity=8) == 0.5
    # neighbours: 0-1 (20), 1-2 (10)
    np.testing.assert_array_equal(folded_1x3.u_matrix(), [[20.0, 15.0, 10.0]])


def test_square_2x2_exact_answers(square_2x2: SOFM) -> None:
    X = np.array([[0.0, 1.0], [9.0, 0.0], [3.0, 6.0], [0.0, 9.0]])
    # (0,1): best 0 (1), next 3 (sqrt 18): diagonal.  (9,0): 1 (1), next 3: adjacent.
    # (3,6): 3 (2), next 2 (5): adjacent.            (0,9): 2 (1), next 3: adjacent.
    np.testing.assert_array_equal(square_2x2.winner(X), [0, 1, 3, 2])
    assert square_2x2.quantization_error(X) == (1 + 1 + 2 + 1) / 4
    assert square_2x2.topographic_error(X, connectivity=4) == 0.25
    assert square_2x2.topographic_error(X, connectivity=8) == 0.0
    rows, cols = square_2x2.winner_rc(X)
    np.testing.assert_array_equal(rows, [0, 0, 1, 1])
    np.testing.assert_array_equal(cols, [0, 1, 1, 0])
    s65, s45 = math.sqrt(65.0), math.sqrt(45.0)  # |w1 - w3|, |w2 - w3|
    want = [[10.0, (10 + s65) / 2], [(10 + s45) / 2, (s65 + s45) / 2]]
    np.testing.assert_allclose(square_2x2.u_matrix(), want, rtol=1e-15)
    np.testing.assert_allclose(
        square_2x2.distances(X, [0, 1, 3, 2]), [1.0, 1.0, 2.0, 1.0], rtol=0, atol=0
    )


def test_exact_ties_go_to_the_lowest_node_id() -> None:
    som = SOFM.from_weights(np.array([[[0.0], [2.0], [4.0]]]))
    np.testing.assert_array_equal(som.winner([[1.0], [3.0], [2.0]]), [0, 1, 1])


def test_properties_and_shapes(square_2x2: SOFM) -> None:
    assert (square_2x2.rows, square_2x2.cols, square_2x2.n_nodes) == (2, 2, 4)
    assert square_2x2.dim == 2
    w = square_2x2.weights
    assert w.shape == (2, 2, 2) and w.dtype == np.float64
    assert not w.flags.writeable
    assert square_2x2.winner(np.zeros((0, 2))).shape == (0,)
    assert square_2x2.winner([[0.0, 0.0]]).dtype == np.int64
    assert square_2x2.distances([[0.0, 0.0]]).shape == (1, 4)


# ---- exactness of the nearest-node search -------------------------------


@pytest.fixture(scope="module")
def random_case() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """20x20x54 prototypes, 8000 float32 vectors, their brute-force winners."""
    rng = np.random.default_rng(3)
    W = rng.random((20, 20, 54)) * 100.0
    X = (rng.random((8000, 54)) * 100.0).astype(np.float32)
    return W, X, brute_force_sq(X, W.reshape(400, 54)).argmin(1)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_winner_equals_brute_force_on_random_data(random_case, dtype: type) -> None:
    W, X, want = random_case
    np.testing.assert_array_equal(SOFM.from_weights(W).winner(X.astype(dtype)), want)


def test_a_few_vectors_at_a_time_get_the_winners_of_the_whole_batch(random_case) -> None:
    """The compiled brute force for at most SMALL_BATCH vectors: numpy's own sums, bit for bit (for
    rows of 3 to 128 values), and the winners of the batch path, on random, tied, near-tied and
    float32 data."""
    rng = np.random.default_rng(7)
    for d in (3, 8, 9, 54, 128):
        W, x = rng.normal(0, 10, (50, d)), rng.normal(0, 10, d)
        got = np.empty(50)
        sofm_module._sq_dists(x, W, got)
        assert (got == ((x - W) * (x - W)).sum(axis=-1)).all(), d
    W, X, want = random_case
    som = SOFM.from_weights(W)
    for m in (1, 3, sofm_module.SMALL_BATCH):
        for dtype in (np.float32, np.float64):
            got = np.concatenate([som.winner(X[i:i + m].astype(dtype)) for i in range(0, 2000, m)])
            np.testing.assert_array_equal(got, want[:len(got)])
    ties = SOFM.from_weights(rng.integers(0, 4, size=(8, 8, 54)).astype(np.float64) + 1e5)
    Xt = rng.integers(0, 4, size=(400, 54)).astype(np.float64) + 1e5
    Xt[:64] = ties.weights.reshape(64, 54)
    batch = ties.winner(Xt)  # (400 rows: the float32 product and its re-check)
    assert [int(ties.winner(Xt[i:i + 1])[0]) for i in range(400)] == batch.tolist()


def test_a_map_set_gives_each_rows_winner_in_its_own_map(random_case) -> None:
    """MapSet.winner(X, which) is soms[which[i]].winner of each row: a few rows of several maps (one
    compiled call), a map asked for many rows beside them, maps of other shapes; bad indices in one line."""
    W, X, want = random_case
    rng = np.random.default_rng(11)
    maps = [SOFM.from_weights(W), SOFM.from_weights(W[::-1] + 0.5), SOFM.from_weights(rng.random((20, 20, 54)) * 100)]
    each = np.stack([m.winner(X[:600]) for m in maps])  # (3, 600)
    np.testing.assert_array_equal(each[0], want[:600])
    mapset = sofm_module.MapSet(maps)
    for which in (np.array([0, 1, 2]), np.array([2, 2, 0, 1, 1]), rng.integers(0, 3, 8)):  # a few rows each
        rows = rng.choice(600, len(which), replace=False)
        np.testing.assert_array_equal(mapset.winner(X[rows], which), each[which, rows])
    which = np.where(np.arange(600) < 590, 1, rng.integers(0, 3, 600))  # map 1 asked for many, the others few
    np.testing.assert_array_equal(mapset.winner(X[:600], which), each[which, np.arange(600)])
    half = SOFM.from_weights(W[:10])
    mixed = sofm_module.MapSet([maps[0], half])  # 400 and 200 nodes: no stack
    np.testing.assert_array_equal(mixed.winner(X[:4], [1, 0, 1, 0]),
                                  [half.winner(X[:1])[0], want[1], half.winner(X[2:3])[0], want[3]])
    with pytest.raises(sofm_module.PerceptionError, match=r"which must hold 2 map indices in 0\.\.2"):
        mapset.winner(X[:2], [0, 3])


def test_winner_and_second_best_exact_with_many_ties_and_offset() -> None:
    """Integer data: many exact ties; far from the origin: cancellation."""
    rng = np.random.default_rng(4)
    W = rng.integers(0, 4, size=(8, 8, 54)).astype(np.float64) + 1e5
    X = rng.integers(0, 4, size=(5000, 54)).astype(np.float64) + 1e5
    X[:64] = W.reshape(64, 54)  # vectors equal to prototypes
    som = SOFM.from_weights(W)
    best, second = brute_force_best_two(X, W.reshape(64, 54))
    np.testing.assert_array_equal(som.winner(X), best)
    adjacent = np.abs(best // 8 - second // 8) + np.abs(best % 8 - second % 8) == 1
    assert som.topographic_error(X) == 1.0 - adjacent.mean()


def test_winner_exact_on_near_ties_that_float32_cannot_split() -> None:
    """Vectors a hair off the midpoint of two prototypes (1e-9 relative)."""
    rng = np.random.default_rng(12)
    W = rng.random((4, 4, 54)) * 100.0
    flat = W.reshape(16, 54)
    j = rng.integers(0, 16, 4000)
    k = (j + rng.integers(1, 16, 4000)) % 16
    side = rng.choice([-1.0, 1.0], 4000)[:, None]
    X = (flat[j] + flat[k]) / 2 + side * 1e-9 * (flat[j] - flat[k])
    best, second = brute_force_best_two(X, flat)
    np.testing.assert_array_equal(best, np.where(side[:, 0] > 0, j, k))  # the set-up
    som = SOFM.from_weights(W)
    np.testing.assert_array_equal(som.winner(X), best)
    np.testing.assert_array_equal(np.concatenate([som.winner(X[i:i + 1]) for i in range(0, 4000, 4)]), best[::4])
    adjacent = np.abs(best // 4 - second // 4) + np.abs(best % 4 - second % 4) == 1
    assert som.topographic_error(X) == 1.0 - adjacent.mean()


def test_winner_exact_for_values_too_large_for_float32() -> None:
    rng = np.random.default_rng(13)
    W = rng.random((3, 3, 4)) * 1e25
    X = rng.random((300, 4)) * 1e25
    X[:5] *= 1e15  # |x| ~ 1e40: beyond float32
    want = brute_force_sq(X, W.reshape(9, 4)).argmin(1)
    np.testing.assert_array_equal(SOFM.from_weights(W).winner(X), want)
    huge = np.vstack([X[:5], rng.random((3, 4)) * 1e200])  # and beyond float64's squares: every node summed
    with np.errstate(over="ignore"):
        np.testing.assert_array_equal([int(SOFM.from_weights(W).winner(x[None])[0]) for x in huge],
                                      brute_force_sq(huge, W.reshape(9, 4)).argmin(1))


def test_distances_match_brute_force(square_2x2: SOFM) -> None:
    rng = np.random.default_rng(5)
    X = rng.normal(size=(100, 2)) * 5
    W = square_2x2.weights.reshape(4, 2)
    np.testing.assert_allclose(square_2x2.distances(X), np.sqrt(brute_force_sq(X, W)), rtol=1e-9)


# ---- training -------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs",
    [
        {"init": "pca", "mode": "batch"},
        {"init": "random", "mode": "batch"},
        {"init": "random", "mode": "online", "iterations": 3000},
        {"init": "pca", "mode": "online", "iterations": 3000, "decay": "linear"},
    ],
)
def test_training_reduces_quantization_error(kwargs: dict) -> None:
    rng = np.random.default_rng(6)
    centres = rng.random((12, 6)) * 10
    X = centres[rng.integers(0, 12, 1500)] + rng.normal(scale=0.3, size=(1500, 6))
    if kwargs["init"] == "pca":
        W0 = sofm_module._pca_init(X, 5, 6)
    else:
        W0 = sofm_module._random_init(X, 30, np.random.default_rng(0))
    qe0 = SOFM.from_weights(W0.reshape(5, 6, 6)).quantization_error(X)
    som = SOFM(5, 6, seed=0, **kwargs).fit(X)
    assert som.quantization_error(X) < 0.95 * qe0


@pytest.mark.slow
def test_topology_preserved_on_uniform_square() -> None:
    U = np.random.default_rng(7).random((2000, 2))
    ordered = SOFM(10, 10, sigma_end=1.0).fit(U)
    assert ordered.topographic_error(U) < 0.02
    default = SOFM(10, 10).fit(U)
    assert default.topographic_error(U, connectivity=8) < 0.02
    assert default.quantization_error(U) < ordered.quantization_error(U)
    # a flat 2-D sheet: neighbouring prototypes are about 1/9 apart
    assert 0.05 < float(np.median(ordered.u_matrix())) < 0.2


def test_online_mode_orders_a_line() -> None:
    U = np.random.default_rng(8).random((1000, 1))
    som = SOFM(1, 10, init="random", mode="online", iterations=5000, sigma0=3.0, sigma_end=0.8)
    som.fit(U)
    w = som.weights[0, :, 0]
    assert np.all(np.diff(w) > 0) or np.all(np.diff(w) < 0)


def test_map_with_one_node_and_one_vector() -> None:
    som = SOFM(1, 1).fit(np.array([[1.0, 2.0]]))
    np.testing.assert_array_equal(som.weights, [[[1.0, 2.0]]])
    assert np.isnan(som.u_matrix()).all()
    with pytest.raises(ValueError, match="at least 2 nodes"):
        som.topographic_error([[0.0, 0.0]])


# ---- determinism ------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"init": "random"}, {"mode": "online", "init": "random", "iterations": 2000}],
)
def test_same_seed_same_weights(kwargs: dict) -> None:
    X = np.random.default_rng(9).random((800, 5))
    a = SOFM(4, 5, seed=11, **kwargs).fit(X).weights
    b = SOFM(4, 5, seed=11, **kwargs).fit(X).weights
    assert a.tobytes() == b.tobytes()
    c = SOFM(4, 5, rng=np.random.default_rng(11), **kwargs).fit(X).weights
    d = SOFM(4, 5, rng=np.random.default_rng(11), **kwargs).fit(X).weights
    assert c.tobytes() == d.tobytes()


def test_different_seed_different_random_init() -> None:
    X = np.random.default_rng(9).random((800, 5))
    a = SOFM(4, 5, seed=1, init="random").fit(X).weights
    b = SOFM(4, 5, seed=2, init="random").fit(X).weights
    assert not np.array_equal(a, b)


def test_refit_with_seed_repeats() -> None:
    X = np.random.default_rng(9).random((300, 3))
    som = SOFM(3, 3, init="random", seed=5)
    first = som.fit(X).weights.copy()
    np.testing.assert_array_equal(som.fit(X).weights, first)


# ---- save / load ---------------------------------------------------------------


@pytest.fixture
def trained() -> SOFM:
    X = np.random.default_rng(10).random((500, 7))
    return SOFM(3, 4, seed=2, init="random", epochs=5).fit(X)


def test_save_load_round_trip_is_bitwise(trained: SOFM, tmp_path: Path) -> None:
    path = tmp_path / "map.npz"
    trained.save(path)
    loaded = SOFM.load(path, expect_shape=(3, 4), expect_dim=7)
    assert loaded.weights.tobytes() == trained.weights.tobytes()
    assert loaded.weights.dtype == np.float64
    assert loaded.settings == trained.settings
    X = np.random.default_rng(0).random((200, 7))
    np.testing.assert_array_equal(loaded.winner(X), trained.winner(X))
    with np.load(path, allow_pickle=False) as f:
        meta = json.loads(str(f["meta"]))
    assert meta["format"] == FORMAT_NAME and meta["version"] == 1
    assert (meta["rows"], meta["cols"], meta["dim"]) == (3, 4, 7)
    assert list(tmp_path.iterdir()) == [path]  # no temporary left behind


def test_round_trip_of_an_rng_trained_map(tmp_path: Path) -> None:
    X = np.random.default_rng(1).random((100, 2))
    som = SOFM(2, 2, rng=np.random.default_rng(3), init="random").fit(X)
    som.save(tmp_path / "m.npz")
    assert SOFM.load(tmp_path / "m.npz").settings["seed"] is None


def _assert_one_line_error(path: Path, match: str, **kwargs) -> None:
    with pytest.raises(SOFMFileError, match=match) as info:
        SOFM.load(path, **kwargs)
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    assert isinstance(info.value, ValueError)


def test_truncated_file(trained: SOFM, tmp_path: Path) -> None:
    path = tmp_path / "map.npz"
    trained.save(path)
    data = path.read_bytes()
    for cut in (len(data) // 2, len(data) - 10, 30):
        path.write_bytes(data[:cut])
        _assert_one_line_error(path, "truncated or corrupt")


def test_garbage_missing_and_not_npz(tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip file at all")
    _assert_one_line_error(garbage, "truncated or corrupt")
    npy = tmp_path / "plain.npy"
    np.save(npy, np.zeros(3))
    _assert_one_line_error(npy, "not an .npz archive")
    other = tmp_path / "other.npz"
    np.savez(other, vectors=np.zeros((2, 54)))
    _assert_one_line_error(other, "is not a SOFM file: it has no 'meta' header")
    _assert_one_line_error(tmp_path / "absent.npz", "does not exist")
    _assert_one_line_error(tmp_path, "is a folder, not a file")


def test_wrong_dim_and_shape(trained: SOFM, tmp_path: Path) -> None:
    path = tmp_path / "map.npz"
    trained.save(path)
    _assert_one_line_error(path, "7 features, expected 54", expect_dim=54)
    _assert_one_line_error(path, "map is 3x4, expected 20x20", expect_shape=(20, 20))


def _rewrite_meta(trained: SOFM, path: Path, **changes) -> None:
    meta = trained._meta()
    meta.update(changes)
    np.savez(path, weights=np.array(trained.weights), meta=np.array(json.dumps(meta)))


def test_wrong_version_format_and_header(trained: SOFM, tmp_path: Path) -> None:
    path = tmp_path / "map.npz"
    _rewrite_meta(trained, path, version=2)
    _assert_one_line_error(path, "version 2; expected 'watermaze-mj/sofm' version 1")
    _rewrite_meta(trained, path, format="something-else")
    _assert_one_line_error(path, "is not a SOFM file: its format is 'something-else'")
    _rewrite_meta(trained, path, dim=9)
    _assert_one_line_error(path, re.escape("array 'weights' has shape (3, 4, 7), expected (rows, cols, dim) = (3, 4, 9)"))
    meta = trained._meta()
    np.savez(path, meta=np.array(json.dumps(meta)))
    _assert_one_line_error(path, "lacks the array 'weights'")
    np.savez(path, weights=np.array(trained.weights, np.float32), meta=np.array(json.dumps(meta)))
    _assert_one_line_error(path, "array 'weights' is float32, expected float64")
    bad = np.array(trained.weights)
    bad[1, 2, 3] = np.nan
    np.savez(path, weights=bad, meta=np.array(json.dumps(meta)))
    _assert_one_line_error(path, "array 'weights' holds NaN or inf")
    np.savez(path, weights=np.array(trained.weights), meta=np.array(json.dumps(meta)[:-3]))
    _assert_one_line_error(path, "has a corrupt header")
    np.savez(path, weights=np.array(trained.weights), meta=np.array([json.dumps(meta)]))
    _assert_one_line_error(path, "has a malformed header")
    _rewrite_meta(trained, path, settings={**trained.settings, "init": "foo"})
    _assert_one_line_error(path, "unknown init 'foo'")


def test_save_unfitted_raises(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="no prototypes yet"):
        SOFM(2, 2).save(tmp_path / "x.npz")
    assert not list(tmp_path.iterdir())


# ---- bad arguments ------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"rows": 0}, "rows must be an integer >= 1, got 0"),
        ({"cols": -2}, "cols must be an integer >= 1, got -2"),
        ({"rows": 2.5}, "rows must be an integer >= 1, got 2.5"),
        ({"rows": True}, "rows must be an integer"),
        ({"init": "foo"}, "unknown init 'foo'; choose from 'pca', 'random'"),
        ({"mode": "mini"}, "unknown mode 'mini'; choose from 'batch', 'online'"),
        ({"decay": "step"}, "unknown decay 'step'; choose from 'exponential', 'linear'"),
        ({"sigma0": -1.0}, "sigma0 must be a finite number > 0"),
        ({"sigma_end": float("nan")}, "sigma_end must be a finite number > 0"),
        ({"lr0": 1.5}, r"lr0 must be a finite number > 0 and <= 1"),
        ({"epochs": 0}, "epochs must be an integer >= 1, got 0"),
        ({"iterations": 0}, "iterations must be an integer >= 1"),
        ({"seed": -1}, "seed must be an integer >= 0"),
        ({"rng": 42}, "rng must be a numpy.random.Generator, got int"),
    ],
)
def test_bad_constructor_arguments(kwargs: dict, match: str) -> None:
    args = {"rows": 3, "cols": 3, **kwargs}
    with pytest.raises(ValueError, match=match):
        SOFM(**args)


@pytest.mark.parametrize(
    "X, match",
    [
        (np.zeros(5), r"X must be 2-D \(n, d\), got shape \(5,\)"),
        (np.zeros((2, 3, 4)), "X must be 2-D"),
        (np.array([[1.0, np.nan]]), "X must be finite; row 0"),
        (np.array([[1.0, 2.0], [np.inf, 0.0]]), "X must be finite; row 1"),
        (np.array([["a", "b"]]), "X must be a real numeric array"),
        (np.zeros((0, 2)), "at least one vector"),
    ],
)
def test_bad_training_data(X: np.ndarray, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        SOFM(2, 2).fit(X)


def test_bad_query_data(square_2x2: SOFM) -> None:
    with pytest.raises(ValueError, match=r"X has 3 features per vector, the map expects 2"):
        square_2x2.winner(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="X must be finite"):
        square_2x2.quantization_error([[0.0, np.nan]])
    with pytest.raises(ValueError, match="unknown connectivity 6; choose from 4, 8"):
        square_2x2.topographic_error(np.zeros((1, 2)), connectivity=6)
    with pytest.raises(ValueError, match="nodes must lie in 0..3"):
        square_2x2.distances(np.zeros((1, 2)), [4])
    with pytest.raises(ValueError, match="no prototypes yet"):
        SOFM(2, 2).winner(np.zeros((1, 2)))
    with pytest.raises(ValueError, match="weights must be a real array of shape"):
        SOFM.from_weights(np.zeros((2, 2)))


def test_module_imports_only_numpy_and_stdlib() -> None:
    """(and perception.errors, the package's error class, the leaf watermaze_common, the one
    artifact format and choice check, and numba, which compiles the few-vector brute force as it does
    perception/runs.py's labelling: no OpenCV, no simulator)"""
    tree = ast.parse(Path(sofm_module.__file__).read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module if node.module == "perception.errors" else node.module.split(".")[0])
    allowed = {"numpy", "numba", "__future__", "dataclasses", "math", "os", "typing", "perception.errors", "watermaze_common"}
    assert names <= allowed, names - allowed


def test_a_pickled_map_keeps_its_prototypes_read_only_and_its_answers():
    """A map sent to a pool worker (pickled) cannot be changed in place there, and its few-vector kernel
    is the one compiled for read-only prototypes (pickle makes every array writable: without
    ``SOFM.__setstate__`` each worker would compile ``_few_winners`` again)."""
    import pickle

    som = SOFM(3, 4, seed=1).fit(np.random.default_rng(0).random((200, 5)))
    twin = pickle.loads(pickle.dumps(som))
    X = np.random.default_rng(1).random((3, 5))
    assert not twin.weights.flags.writeable and twin._lookup.W is twin._W
    with pytest.raises(ValueError, match="read-only"):
        twin.weights[0, 0] = 1.0
    np.testing.assert_array_equal(twin.winner(X), som.winner(X))
    assert sofm_module._few_winners.signatures
    assert not any(sig[1].mutable for sig in sofm_module._few_winners.signatures)

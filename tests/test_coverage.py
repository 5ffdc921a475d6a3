"""Table I (node coverage vs SOFM size): exact statistics, the trend, the commands and their figures."""

import math

import imageio.v3 as iio
import numpy as np
import pytest

from perception.sofm import SOFM
from watermaze_mj import Config, io
from watermaze_mj.config import parse_size
from watermaze_mj.cli import build_parser, main
from watermaze_mj.analysis import coverage as cov
from watermaze_mj.experiments import coverage as vectors_cache
from watermaze_mj.experiments.coverage import cached_samples
from watermaze_mj.experiments.maps import train_maps
from watermaze_mj.experiments.sampling import draw_poses, load_samples, sample, vectors_of
from watermaze_mj.reports.table1 import COLUMNS
from watermaze_mj.reports.sofm_figures import DPI, FIG3_SIZE, NODE_SIZE, UMATRIX_SIZE, closeness_terciles

TINY = ["--vectors", "3000", "--camera", "analytic", "--sizes", "4x4,8x8", "--train", "2000"]


def hand_made():
    """Six nodes, hand-placed poses (x, y, heading), node 2 empty."""
    groups = {
        0: [(1, 1, 0.5), (2, 1, 0.5), (1, 3, 0.5), (2, 3, 0.5)],  # corners of a 1 x 2 m rectangle
        1: [(0, 0, 0.0), (3, 4, math.pi / 2)],  # two poses: no area
        3: [(0, 0, 1.0), (1, 1, 1.0), (2, 2, 1.0)],  # collinear: no area
        4: [(5, 5, -2.0)],  # one pose
        5: [(0, 0, 0.0), (4, 0, 0.0), (0, 3, 0.0), (1, 1, 0.0), (4, 0, 0.0)],  # a 4 x 3 triangle, inside + duplicate
    }
    nodes = np.array([k for k, ps in groups.items() for _ in ps])
    poses = np.array([p for ps in groups.values() for p in ps], float)
    return nodes, poses


def test_hand_made_nodes_give_exact_statistics():
    nodes, poses = hand_made()
    c = cov.coverage_of_nodes(nodes, poses, n_nodes=6)
    np.testing.assert_array_equal(c.counts, [4, 2, 0, 3, 1, 5])
    np.testing.assert_allclose(c.sigma_x[[0, 1, 3, 4]], [0.5, 1.5, math.sqrt(2 / 3), 0.0])
    np.testing.assert_allclose(c.sigma_y[[0, 1, 3, 4]], [1.0, 2.0, math.sqrt(2 / 3), 0.0])
    np.testing.assert_allclose(c.area_m2[[0, 1, 3, 4, 5]], [2.0, 0.0, 0.0, 0.0, 6.0])
    # identical headings spread 0; east and north: R = sqrt(2)/2, sqrt(-2 ln R) = sqrt(ln 2) rad
    np.testing.assert_allclose(c.heading_spread_deg[[0, 3, 4, 5]], 0.0, atol=1e-6)
    assert c.heading_spread_deg[1] == pytest.approx(math.degrees(math.sqrt(math.log(2))))
    assert all(math.isnan(a[2]) for a in (c.sigma_x, c.sigma_y, c.area_m2, c.heading_spread_deg))


def test_averages_skip_empty_nodes_and_count_them():
    nodes, poses = hand_made()
    row = cov.coverage_of_nodes(nodes, poses, n_nodes=6).averages()
    assert row["area_m2"] == pytest.approx((2.0 + 0 + 0 + 0 + 6.0) / 5)
    assert row["sigma_x"] == pytest.approx((0.5 + 1.5 + math.sqrt(2 / 3) + 0 + np.std([0, 4, 0, 1, 4])) / 5)
    assert row["empty_share"] == pytest.approx(1 / 6)
    assert row["nodes_used"] == 5 and row["vectors"] == 15


def test_statistics_ignore_the_order_of_the_poses():
    nodes, poses = hand_made()
    perm = np.random.default_rng(0).permutation(len(nodes))
    a = cov.coverage_of_nodes(nodes, poses, 6).averages()
    b = cov.coverage_of_nodes(nodes[perm], poses[perm], 6).averages()
    assert a == pytest.approx(b)


def test_heading_spread_wraps_around_west():
    nodes = np.zeros(2, np.int64)
    poses = np.array([[1, 1, math.pi - 0.01], [1, 1, -math.pi + 0.01]])
    assert cov.coverage_of_nodes(nodes, poses, 1).heading_spread_deg[0] == pytest.approx(0.573, abs=1e-3)


def test_bad_assignments_name_the_problem():
    with pytest.raises(ValueError, match=r"node ids must lie in 0..3, got 0..4"):
        cov.coverage_of_nodes(np.array([0, 4]), np.zeros((2, 3)), 4)
    with pytest.raises(ValueError, match=r"poses must be \(n, 3\)"):
        cov.coverage_of_nodes(np.array([0]), np.zeros((1, 2)), 4)


def test_terciles_rank_closest_third_first():
    np.testing.assert_array_equal(closeness_terciles(np.array([5.0, 1, 3, 2, 4, 6])), [2, 0, 1, 0, 1, 2])


@pytest.mark.parametrize("text,size", [("20x20", (20, 20)), ("4X8", (4, 8)), (" 12x14 ", (12, 14))])
def test_sizes_parse(text, size):
    assert parse_size(text) == size


@pytest.mark.parametrize("text", ["20by20", "0x5", "5x0", "20", "x20", "-4x4", "4x4x4", ""])
def test_bad_sizes_name_the_form(text):
    with pytest.raises(ValueError, match="expected ROWSxCOLS"):
        parse_size(text)


@pytest.mark.slow
def test_coverage_falls_as_the_map_grows():
    cfg = Config.default()
    poses = draw_poses(cfg, 10_000, seed=1)
    vectors = vectors_of(cfg, poses, camera="analytic", progress=False)
    rows = cov.table1_rows(train_maps(vectors, [(4, 4), (8, 8), (16, 16)], 5000, seed=1), poses, vectors)
    for key in ("sigma_x", "sigma_y", "area_m2", "heading_spread_deg"):
        assert cov.falls_with_size(rows, key), [r[key] for r in rows]


def test_cached_vectors_are_reused_and_a_foreign_cache_is_refused(tmp_path, monkeypatch):
    cfg = Config.default()
    poses, vectors, path = cached_samples(cfg, 200, 4, "analytic", tmp_path, progress=False)
    assert path.name == "vectors-analytic-200-4.npz"
    monkeypatch.setattr(vectors_cache, "sample", lambda *a, **k: pytest.fail("recomputed a cached file"))
    again = cached_samples(cfg, 200, 4, "analytic", tmp_path, progress=False)
    np.testing.assert_array_equal(again[1], vectors)
    other = cfg.replace(episode={"max_moves": 20})  # does not change the vectors
    np.testing.assert_array_equal(cached_samples(other, 200, 4, "analytic", tmp_path)[1], vectors)
    with pytest.raises(ValueError, match="made with another config sections platform"):
        cached_samples(cfg.replace(platform={"x": 2.5}), 200, 4, "analytic", tmp_path)


def png_shape(path):
    return iio.imread(path).shape[:2]


@pytest.mark.slow
def test_table1_writes_the_table_and_figures_and_repeats_with_the_seed(tmp_path, capsys, monkeypatch):
    from watermaze_mj.pipelines import table1 as t1

    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["table1", *TINY, "--out", str(a), "--seed", "3"]) == 0
    assert "sigma_x falls as the map grows" in capsys.readouterr().out
    with monkeypatch.context() as m:  # the repeat is about the table: its figures are left undrawn
        m.setattr(t1, "table1_figures", lambda *a, **k: tuple(io.write_text(a[5] / f, "figure") for f in t1.FILES[2:]))
        assert main(["table1", *TINY, "--out", str(b), "--cache", str(tmp_path / "cache"), "--seed", "3"]) == 0
    assert (a / "vectors-analytic-3000-3.npz").exists() and not (b / "vectors-analytic-3000-3.npz").exists()
    csv = (a / "table1.csv").read_text().splitlines()
    assert csv[0] == ",".join(COLUMNS) and [r.split(",")[:2] for r in csv[1:]] == [["4", "4"], ["8", "8"]]
    assert (a / "table1.csv").read_bytes() == (b / "table1.csv").read_bytes()
    assert "| 8 x 8 |" in (a / "table1.md").read_text()
    before = {f.name: f.stat().st_mtime_ns for f in a.iterdir()}
    assert main(["table1", *TINY, "--out", str(a), "--seed", "3"]) == 0  # the same inputs: reused, nothing written
    assert "reused the Table I" in capsys.readouterr().out
    assert {f.name: f.stat().st_mtime_ns for f in a.iterdir()} == before
    for name, size in (("fig3", FIG3_SIZE), ("fig4", NODE_SIZE), ("fig7", NODE_SIZE), ("umatrix", UMATRIX_SIZE)):
        assert png_shape(a / f"{name}.png") == (round(size[1] * DPI), round(size[0] * DPI)), name


def test_train_sofm_saves_a_map_and_reads_a_samples_file(tmp_path, capsys):
    out = tmp_path / "som.npz"
    assert main(["train-sofm", "--size", "4x5", "--samples", "500", "--camera", "analytic", "--out", str(out)]) == 0
    assert "QE" in capsys.readouterr().out
    assert SOFM.load(out, expect_shape=(4, 5), expect_dim=54).is_fitted
    data = tmp_path / "s.npz"
    sample(Config.default(), 300, data, seed=0, camera="analytic", progress=False)
    assert main(["train-sofm", "--size", "3x3", "--data", str(data), "--out", str(tmp_path / "d.npz")]) == 0
    assert "on 300 analytic vectors" in capsys.readouterr().out
    assert len(load_samples(data)[1]) == 300


@pytest.mark.parametrize("args,message", [
    (["train-sofm", "--size", "20by20", "--out", "OUT.npz"],
     "argument --size: expected ROWSxCOLS with positive integers (e.g. 20x20), got '20by20'"),
    (["train-sofm", "--size", "0x5", "--out", "OUT.npz"], "argument --size: expected ROWSxCOLS"),
    (["train-sofm", "--data", "NOPE.npz", "--out", "OUT.npz"], "does not exist"),
    (["table1", "--sizes", "4x4,8by8", "--out", "OUT"],
     "argument --sizes: expected a comma-separated list of ROWSxCOLS"),
    (["table1", "--sizes", "4x4,4x4", "--out", "OUT"], "argument --sizes: expected each ROWSxCOLS once"),
    (["table1", "--vectors", "100", "--train", "200", "--out", "OUT"], "--train 200 exceeds --vectors 100"),
    (["table1", "--fig7-node", "64", "--out", "OUT"], "argument --fig7-node: expected a node id in 0..63, got 64"),
    (["table1", "--camera", "fisheye", "--out", "OUT"], "argument --camera: invalid choice: 'fisheye'"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, message):
    args = [a.replace("OUT", str(tmp_path / "o")).replace("NOPE", str(tmp_path / "nope")) for a in args]
    assert main(args) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], lines


def test_rendered_is_the_default_camera():
    parser = build_parser()
    args = parser.parse_args(["table1", "--out", "x"])
    assert args.camera == "rendered" and args.sizes == list(cov.PAPER_SIZES)
    assert args.vectors == 300_000 and args.train == 10_000
    assert parser.parse_args(["train-sofm", "--out", "x.npz", "--size", "3X4"]).size == (3, 4)


def test_train_sofm_makes_the_map_the_navigation_commands_make(tmp_path, capsys):
    from watermaze_mj.experiments.maps import train_sofm

    cfg = Config.default().replace(sofm={"rows": 3, "cols": 4, "train_samples": 400})
    toml = tmp_path / "small.toml"
    toml.write_text("[sofm]\nrows = 3\ncols = 4\ntrain_samples = 400\n")
    out = tmp_path / "som.npz"
    assert main(["train-sofm", "--camera", "analytic", "--config", str(toml), "--seed", "2", "--out", str(out)]) == 0
    np.testing.assert_array_equal(SOFM.load(out).weights, train_sofm(cfg, 2, "analytic").weights)


def test_train_sofm_renders_unless_told_otherwise(tmp_path, monkeypatch, capsys):
    from watermaze_mj.experiments import maps, sampling

    seen = []
    real = sampling.vectors_of

    def spy(cfg, poses, camera="rendered", *a, **k):
        seen.append(camera)
        return real(cfg, poses, "analytic", progress=False)  # the rendered path itself is tested in test_sampling

    monkeypatch.setattr(maps, "vectors_of", spy)
    assert main(["train-sofm", "--size", "2x2", "--samples", "50", "--out", str(tmp_path / "s.npz")]) == 0
    assert seen == ["rendered"] and "on 50 rendered vectors" in capsys.readouterr().out

"""Reports: the claims of the paper judged on hand-made points, Fig. 6, and trial videos."""

import imageio.v2 as imageio
import numpy as np
import pytest

from navigation import RandomNavigator
from watermaze_mj import Config
from watermaze_mj.experiments.maps import train_sofm
from watermaze_mj import io
from watermaze_mj.reports.fig6 import (Point, SizeAxis, aggregate, claims, fig6_figure, mdp_check, plot_fig6,
                                      size_label)
from watermaze_mj.maze import Backends
from watermaze_mj.pipelines.video import record_trials


def P(method, size, mean, half=1.0):
    return Point(method, size, mean, mean - half, mean + half, 1)


def points(**means):
    out = {}
    for key, mean in means.items():
        method, size = key.rsplit("_", 1)
        out[(method, int(size))] = P(method, int(size), mean)
    return out


def test_all_three_claims_hold():
    c = claims(points(graph_0=36.0, td_0=37.0, random_0=36.5, graph_1000=20.0, td_1000=30.0, graph_10000=18.0,
                      td_10000=12.0))
    assert [x.held for x in c] == ["held", "held", "held"]


def test_claims_that_fail_or_cannot_be_told_apart():
    c = claims(points(graph_0=30.0, td_0=37.0, random_0=37.0, graph_1000=25.0, td_1000=25.5, graph_10000=10.0,
                      td_10000=15.0))
    assert [x.held for x in c] == ["not held", "not distinguishable", "not held"]
    assert "graph 30.0 [29.0, 31.0]" in c[0].evidence


def test_no_large_sizes_means_not_measured():
    c = claims(points(graph_0=36.0, td_0=36.0, random_0=36.0))
    assert [x.held for x in c] == ["held", "not measured", "not measured"]


def seed_rows(**per_seed):
    """Rows of fig6.csv: method_size=[mean moves of seed 0, seed 1, ...]."""
    out = []
    for key, means in per_seed.items():
        method, size = key.rsplit("_", 1)
        out += [{"method": method, "training_size": int(size), "seed": s, "mean_moves": m} for s, m in enumerate(means)]
    return out


def test_claims_are_judged_on_paired_per_seed_differences():
    """Seed to seed the levels move together: unpaired intervals overlap, paired differences do not."""
    # graph - random: +0.1, -0.1, 0.0; td - random: +0.2, +0.1, 0.0 -- within +-1 move on every seed (TOST)
    rows = seed_rows(graph_0=[38.6, 30.4, 41.5], td_0=[38.7, 30.6, 41.5], random_0=[38.5, 30.5, 41.5],
                     graph_1000=[30, 22, 34], td_1000=[31, 23, 35.5], graph_10000=[20, 14, 26],
                     td_10000=[19, 13, 25.2])
    c = claims(aggregate(rows), rows)
    assert [x.held for x in c] == ["held", "held", "held"]
    assert "graph - td: -1.2 [" in c[1].evidence and "(3 seeds)" in c[1].evidence
    like = {x["a"]: x for x in c[0].comparisons}
    assert like["graph"]["verdict"] == like["td"]["verdict"] == "held"
    # Holm over claim 1's two comparisons: the smaller p doubled, the larger kept (and never below it)
    ps = sorted((x["p_equivalence"], x["p_equivalence_holm"]) for x in c[0].comparisons)
    assert ps[0][1] == pytest.approx(2 * ps[0][0]) and ps[1][1] == pytest.approx(max(ps[1][0], 2 * ps[0][0]))
    flipped = seed_rows(graph_1000=[31, 23, 35.5], td_1000=[30, 22, 34], td_0=[39, 31, 41], graph_0=[38, 30, 42],
                        random_0=[30, 25, 33])
    c = claims(aggregate(flipped), flipped)
    assert [x.held for x in c[:2]] == ["not held", "not held"]


def test_like_random_needs_equivalence_not_an_interval_that_holds_0():
    """Differences of -3, +0.5, +3 moves: the paired interval holds 0, yet nothing shows them within
    +-1 move; three seeds cannot tell, and the report says how many would."""
    rows = seed_rows(graph_0=[35, 31, 44.5], td_0=[38.6, 30.4, 41.5], random_0=[38.5, 30.5, 41.5])
    c = claims(aggregate(rows), rows)
    assert c[0].held == "not distinguishable"
    graph = next(x for x in c[0].comparisons if x["a"] == "graph")
    assert graph["low"] < 0 < graph["high"] and graph["verdict"] == "not distinguishable"
    assert graph["seeds_for_power"] is None or graph["seeds_for_power"] > 3


def test_each_size_of_claim_3_has_its_own_verdict():
    """TD better at 10,000 on every seed, tied at 30,000: the claim fails to hold, and the report shows
    which size holds."""
    rows = seed_rows(graph_10000=[20, 14, 26, 18], td_10000=[17, 11.5, 23, 15.2],
                     graph_30000=[15, 12, 18, 14], td_30000=[16, 11, 18.5, 13.6])
    c = claims(aggregate(rows), rows)[2]
    assert c.held == "not distinguishable"
    assert [(x["size"], x["verdict"]) for x in c.comparisons] == [(10_000, "held"), (30_000, "not distinguishable")]
    assert "at 10,000: td - graph: -2.8 [" in c.evidence and "(Holm" in c.evidence
    assert c.comparisons[0]["seeds_for_power"] <= 4


def test_the_mdp_navigator_is_judged_against_the_best_other_method_and_its_targets():
    rows = seed_rows(graph_1000=[30, 22, 34], td_1000=[31, 23, 35], mdp_1000=[29.5, 21, 33.8],
                     graph_3000=[24, 20, 26], td_3000=[23, 21, 25], mdp_3000=[21, 19, 22],
                     graph_100000=[13, 12, 14], td_100000=[16, 15, 17], mdp_100000=[13.5, 12.6, 14.4])
    checks = {s: (v, ev) for s, v, ev in mdp_check(aggregate(rows), rows)}
    assert checks[1000][0] == "held" and "mdp - graph: -0.6 [" in checks[1000][1]
    # at 3000 below the best (td) on every seed, but its mean 20.7 misses the target of 20
    assert checks[3000][0] == "not held" and "target <= 20: 20.7" in checks[3000][1]
    # at 100,000 worse than the graph on every seed by 0.4-0.6: the paired interval lies above 0
    assert checks[100000][0] == "not held" and "mdp - graph: +0.5 [" in checks[100000][1]


def test_aggregate_uses_a_t_interval_across_seeds(tmp_path):
    rows = [{"method": "graph", "training_size": 10, "seed": s, "mean_moves": m, "success_rate": 0.5,
             "episodes": 10, "ci_low": m - 1, "ci_high": m + 1} for s, m in enumerate([30.0, 32.0, 34.0])]
    p = aggregate(rows)[("graph", 10)]
    assert p.mean == pytest.approx(32.0) and p.seeds == 3
    assert p.high - p.mean == pytest.approx(4.302653 * 2.0 / np.sqrt(3), rel=1e-5)
    plot_fig6(aggregate(rows), tmp_path / "f.png", Config.default())
    assert (tmp_path / "f.png").stat().st_size > 0


def _points(methods, sizes):
    return {(m, n): Point(m, n, 30.0 - k, 28.0 - k, 32.0 - k, 2) for k, m in enumerate(methods) for n in sizes}


PAPER_SIZES = (0, 10, 30, 100, 300, 1000, 3000, 10_000, 30_000, 100_000)


def test_fig6_is_ticked_at_the_sample_counts_with_0_set_apart():
    fig = fig6_figure(_points(("graph", "td"), PAPER_SIZES), Config.default())
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_xticklabels()]
    assert labels == ["0", "10", "100", "1k", "10k", "100k"]
    ticks = list(ax.get_xticks())
    assert ticks[1:] == pytest.approx([1, 2, 3, 4, 5])  # log10 of the counts
    assert ticks[1] - ticks[0] >= 1.0  # the 0 slot a decade left of 10, not where 10^0 would be
    assert sorted(ax.get_xticks(minor=True)) == pytest.approx(np.log10([30, 300, 3000, 30_000]))
    quick = fig6_figure(_points(("graph",), (0, 10, 100, 1000, 10_000)), Config.default()).axes[0]
    assert [t.get_text() for t in quick.get_xticklabels()] == ["0", "10", "100", "1k", "10k"]
    assert SizeAxis.of((0, 30, 300)).major() == [0, 10, 100, 1000]  # the decades the sizes span
    assert [size_label(n) for n in (0, 30, 2500, 3000, 1_000_000)] == ["0", "30", "2,500", "3k", "1M"]


def test_fig6_sets_the_methods_apart_so_that_no_interval_hides_another():
    methods = ("graph", "td", "hybrid", "mdp")
    ax = fig6_figure(_points(methods, (0, 10, 100)), Config.default()).axes[0]
    bars = [c for c in ax.containers if c.__class__.__name__ == "ErrorbarContainer"]
    assert len(bars) == len(methods)
    xs = np.array([c.lines[0].get_xdata() for c in bars])  # (method, size)
    for col in xs.T:  # at each size: four distinct x, within a fifth of a decade
        assert len(set(np.round(col, 9))) == len(methods) and np.ptp(col) < 0.2


def test_fig6_axis_text_comes_from_the_config():
    cfg = Config.default().replace(episode={"max_moves": 60}, sofm={"rows": 12, "cols": 12})
    ax = fig6_figure(_points(("graph",), (0, 10)), cfg).axes[0]
    assert "60" in ax.get_ylabel() and ax.get_ylim()[1] >= 60 and "50" not in ax.get_ylabel()
    assert "12 x 12" in ax.get_xlabel()


def test_figures_are_written_atomically(tmp_path, monkeypatch):
    fig = fig6_figure(_points(("graph",), (0, 10)), Config.default())
    path = tmp_path / "f.png"
    path.write_bytes(b"old")

    def broken(fh, **kw):  # fails half-way through the file
        fh.write(b"\x89PNG half")
        raise RuntimeError("disk gone")

    monkeypatch.setattr(fig, "savefig", broken)
    with pytest.raises(RuntimeError, match="disk gone"):
        io.save_figure(fig, path)
    assert path.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["f.png"]
    monkeypatch.undo()
    io.save_figure(fig, path)
    assert path.read_bytes()[:4] == b"\x89PNG" and sorted(p.name for p in tmp_path.iterdir()) == ["f.png"]


@pytest.mark.slow
def test_trial_video_has_one_frame_per_pose(tmp_path):
    cfg = Config.default().replace(sofm={"rows": 6, "cols": 6, "train_samples": 600})
    som = train_sofm(cfg, 0, "analytic")
    path = tmp_path / "t.mp4"
    frames = record_trials(cfg, som, RandomNavigator(som.n_nodes), 2, 0, Backends("kinematic", "rendered"), path)
    reader = imageio.get_reader(path)
    read = [f for f in reader]
    assert len(read) == frames >= 2
    assert read[0].shape == (544, 496, 3)
    gif = tmp_path / "t.gif"
    assert record_trials(cfg, som, RandomNavigator(som.n_nodes), 1, 0, Backends("kinematic", "analytic"), gif) >= 2
    with pytest.raises(ValueError, match="must end in .mp4 or .gif"):
        record_trials(cfg, som, RandomNavigator(som.n_nodes), 1, 0, Backends("kinematic", "analytic"), tmp_path / "t.avi")


def test_the_sensitivity_figure_shares_fig6s_axis_and_the_configs_move_cap(tmp_path):
    from watermaze_mj.pipelines.sensitivity import Grid, graph_name, td_name
    from watermaze_mj.reports.sensitivity import plot_small_multiples

    grid = Grid()
    names = [graph_name(g) for g in grid.graph] + [td_name(lam, p) for lam in grid.lambdas for p in grid.policies]
    pts = _points(names + ["random"], (0, 10, 100, 1000))
    fig = plot_small_multiples(pts, grid, tmp_path / "s.png", graph_name, td_name, max_moves=60)
    assert (tmp_path / "s.png").stat().st_size > 0 and sorted(p.name for p in tmp_path.iterdir()) == ["s.png"]
    for ax in fig.axes:
        assert ax.get_ylim()[1] >= 60 and list(ax.get_xticks()) == pytest.approx([0, 1, 2, 3])  # 0 a decade left
    assert [t.get_text() for t in fig.axes[-1].get_xticklabels()] == ["0", "10", "100", "1k"]
    assert "60" in fig.axes[0].get_ylabel()

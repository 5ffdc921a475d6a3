"""watermaze_mj/reports/compare.py: one run's Fig. 6 points beside another's (hand-computed cases)."""

import math

import pytest

from watermaze_mj.reports.compare import compare, main, markdown
from watermaze_mj.reports.fig6 import write_fig6_csv


def row(method, size, seed, mean, low, high):
    return {"method": method, "training_size": size, "seed": seed, "mean_moves": mean, "success_rate": 0.5,
            "episodes": 1000, "ci_low": low, "ci_high": high}


A = [row("graph", 1000, 0, 30.0, 29.0, 31.0), row("td", 1000, 0, 20.0, 19.0, 21.0),
     row("td", 1000, 1, 99.0, 98.0, 99.5)]
# B: graph seeds 0..2 at 28, 30, 32 (mean 30, t-interval 30 +- 4.303 * 2 / sqrt(3)); td seed 0 only
B = [row("graph", 1000, 0, 28.0, 27.5, 28.5), row("graph", 1000, 1, 30.0, 29.0, 31.0),
     row("graph", 1000, 2, 32.0, 31.0, 33.0), row("td", 1000, 0, 21.5, 21.1, 22.0)]


@pytest.mark.slow
def test_each_point_of_the_seed_beside_the_same_seed_and_the_seeds_interval():
    rows = {(r["method"], r["training_size"]): r for r in compare(A, B, seed=0)}
    assert set(rows) == {("graph", 1000), ("td", 1000)}  # seed 1 of A is not compared
    g = rows["graph", 1000]
    assert (g["a"], g["b"]) == (30.0, 28.0)
    assert g["overlap"] is False  # [29, 31] and [27.5, 28.5]
    half = 4.302652729911275 * 2.0 / math.sqrt(3)
    assert g["b_seeds"] == pytest.approx(30.0)
    assert (g["b_seeds_low"], g["b_seeds_high"]) == pytest.approx((30 - half, 30 + half))
    assert g["inside"] is True and g["n_seeds"] == 3

@pytest.mark.slow
def test_overlap_is_false_when_the_intervals_are_apart_and_inside_needs_two_seeds():
    t = {(r["method"], r["training_size"]): r for r in compare(A, B, seed=0)}["td", 1000]
    assert t["overlap"] is False  # [19, 21] against [21.1, 22.0]
    assert t["inside"] is None and t["n_seeds"] == 1


def test_markdown_counts_and_the_command_line(tmp_path, capsys):
    text = markdown(compare(A, B), ("default path", "fast path"))
    assert "| graph | 1,000 | 30.00 [29.00, 31.00] | 28.00 [27.50, 28.50] | no | 30.0 [25.0, 35.0] | yes |" in text
    assert "2 points; default path's mean inside fast path's interval over its seeds at 1 of 1" in text
    assert "overlap at 0 of 2" in text
    write_fig6_csv(tmp_path / "a.csv", A)
    write_fig6_csv(tmp_path / "b.csv", B)
    assert main([str(tmp_path / "a.csv"), str(tmp_path / "b.csv"), "--out", str(tmp_path / "c.md")]) == 0
    assert (tmp_path / "c.md").read_text() == markdown(compare(A, B), ("A", "B"))
    with pytest.raises(SystemExit) as exc:
        main([str(tmp_path / "missing.csv"), str(tmp_path / "b.csv")])
    assert exc.value.code == 2
    assert "a: " in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main([str(tmp_path / "a.csv"), str(tmp_path / "b.csv"), "--seed", "7"])
    assert exc.value.code == 2


def _acq_csv(path, rows, header=("seed", "navigator", "phase", "day", "trial", "moves")):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(",".join(header) + "\n" + "".join(",".join(map(str, r)) + "\n" for r in rows))
    return path


def test_an_acquisition_is_compared_per_navigator_seed_by_seed_against_the_others_range(tmp_path, capsys):
    # A: seed 0, two days of two trials, one reversal day; B: seeds 0-2
    a = _acq_csv(tmp_path / "a" / "acquisition.csv",
                 [(0, "graph", "acquisition", 1, 1, 40), (0, "graph", "acquisition", 1, 2, 30),
                  (0, "graph", "acquisition", 2, 1, 20), (0, "graph", "acquisition", 2, 2, 10),
                  (0, "graph", "reversal", 3, 1, 50), (0, "graph", "reversal", 3, 2, 44)])
    _acq_csv(tmp_path / "a" / "acquisition-probe.csv", [(0, "graph", 0.5), (0, "graph", 0.3)],
             header=("seed", "navigator", "target_share"))
    b = _acq_csv(tmp_path / "b" / "acquisition.csv",
                 [(s, "graph", "acquisition", d, t, m) for s, m in ((0, 30), (1, 20), (2, 40)) for d in (1, 2) for t in (1, 2)])
    assert main([str(a), str(b), "--labels", "physics", "fast", "--out", str(tmp_path / "c.md")]) == 0
    text = (tmp_path / "c.md").read_text()
    assert "| graph | all acquisition trials | 25.0 | 30.0 | 30.0 [5.2, 54.8] | 20.0 to 40.0 | 1 of 1 |" in text
    assert "| graph | last day of acquisition | 15.0 | 30.0 | 30.0 [5.2, 54.8] | 20.0 to 40.0 | 0 of 1 |" in text
    assert "| graph | reversal trials | 47.0 | n/a | n/a [n/a, n/a] | n/a to n/a | - |" in text  # B has none
    assert "| graph | probe: time in the quadrant | 40.0 % |" in text
    assert "1 of 2 of physics's seed values lie within fast's range of seeds." in text
    bad = tmp_path / "fig6.csv"
    bad.write_text("method,training_size\ngraph,0\n")
    with pytest.raises(SystemExit) as exc:
        main([str(a), str(bad)])
    assert exc.value.code == 2 and "b: " in capsys.readouterr().err  # one line naming which file is not one

"""Table I's one pipeline (pipelines/table1.py): reused when its inputs match, made again when they do not;
and a tiny reproduction whose report and Fig. 6 restate its own settings (max_moves, the SOFM's size)."""

import json

import pytest

from watermaze_mj import Config, io
from watermaze_mj.maze import FAST
from watermaze_mj.pipelines import reproduce as rp
from watermaze_mj.pipelines import table1 as t1
from watermaze_mj.pipelines.table1 import FILES, RECORD, Table1Settings, make_table1

ST = Table1Settings(vectors=800, sizes=((4, 4), (8, 8)), train=600, seed=1, camera="analytic", walk_moves=1000)


def _no_training(*a, **k):
    pytest.fail("Table I was computed again")


def _mtimes(out):
    return {f: (out / f).stat().st_mtime_ns for f in (*FILES, RECORD)}


def _quick_figures(cfg, small, large, poses, vectors, out, *a):
    """The four figure files, without drawing them (the figures themselves: test_coverage, test_sofm_figures):
    this test is about when Table I is made, and drawing is most of its cost."""
    assert (small.rows, small.cols, large.rows, large.cols) == (8, 8, 20, 20)
    return tuple(io.write_text(out / name, "figure") for name in FILES[2:])


@pytest.mark.slow
def test_table1_is_reused_when_its_inputs_match_and_made_again_when_not(tmp_path, monkeypatch, capsys):
    cfg = Config.default()
    monkeypatch.setattr(t1, "table1_figures", _quick_figures)
    first = make_table1(cfg, ST, tmp_path, progress=False)
    assert not first.reused and [(r["rows"], r["cols"]) for r in first.rows] == [(4, 4), (8, 8)]
    before = _mtimes(tmp_path)
    real = t1.train_maps
    monkeypatch.setattr(t1, "train_maps", _no_training)
    again = make_table1(cfg.replace(td={"lr": 0.5}, sofm={"rows": 5}), ST, tmp_path, progress=False)  # not inputs
    assert again.reused and again.rows == first.rows and _mtimes(tmp_path) == before
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(t1, "train_maps", real)
    small = Table1Settings(**{**ST.__dict__, "sizes": ((3, 3),)})  # neither map of the figures among the sizes
    moved = cfg.replace(platform={"x": 2.5})
    for changed_cfg, st, why in ((moved, ST, "config.platform.x"), (moved, small, "settings.sizes")):
        remade = make_table1(changed_cfg, st, tmp_path, progress=False, stale="recompute")
        err = capsys.readouterr().err.splitlines()
        assert not remade.reused and "Table I" in err[0] and why in err[0], err
        assert json.loads((tmp_path / RECORD).read_text())["inputs"] == t1.inputs(changed_cfg, st)
        assert all((tmp_path / f).exists() for f in FILES)
    assert [(r["rows"], r["cols"]) for r in remade.rows] == [(3, 3)]
    (tmp_path / "fig7.png").unlink()  # a table missing a file is made again
    assert not make_table1(moved, small, tmp_path, progress=False).reused
    assert "lacks fig7.png" in capsys.readouterr().err and (tmp_path / "fig7.png").exists()


TINY = rp.Scale(sizes=(0, 30), episodes=4, table1_vectors=600, table1_sizes=((4, 4), (12, 12)), video_episodes=1)


@pytest.mark.slow
def test_a_run_states_its_own_settings_and_resumes_without_recomputing_table1(tmp_path, monkeypatch):
    cfg = Config.default().replace(episode={"max_moves": 60}, sofm={"rows": 12, "cols": 12, "train_samples": 600},
                                   graph={"walk_block": 100})
    figures = []
    real_plot = rp.plot_fig6

    def spy(*a, **k):
        figures.append(real_plot(*a, **k))
        return figures[-1]

    monkeypatch.setattr(rp, "plot_fig6", spy)
    monkeypatch.setattr(t1, "table1_figures", _quick_figures)  # (its own sizes checked there)
    rp.reproduce(cfg, TINY, tmp_path, backends=FAST, workers=1, video=False, progress=False)
    report = (tmp_path / "report.md").read_text()
    assert "fails after 60 moves and then counts 60" in report and "SOFM (12 x 12, 600 random poses)" in report
    assert "50 moves" not in report and "20 x 20, 10,000" not in report
    ax = figures[0].axes[0]
    assert "60" in ax.get_ylabel() and ax.get_ylim()[1] >= 60 and "12 x 12" in ax.get_xlabel()
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0", "10", "100"]
    assert (tmp_path / "fig6.png").exists() and not list(tmp_path.glob(".*.tmp"))
    before = _mtimes(tmp_path)
    monkeypatch.setattr(t1, "train_maps", _no_training)
    rp.reproduce(cfg, TINY, tmp_path, backends=FAST, workers=1, video=False, progress=False)
    assert _mtimes(tmp_path) == before and "## Table I" in (tmp_path / "report.md").read_text()

"""`watermaze experiment`: the protocols' rules by hand, a tiny seeded run of each, bad input."""

import json
import math

import pytest

from watermaze_mj import Config
from watermaze_mj.cli import main
from watermaze_mj.maze import FAST as FAST_PATH
from watermaze_mj.experiments.protocols import probe_starts, reacquisition
from watermaze_mj.pipelines.protocols import ProtocolSettings, run_protocol

CFG = Config.default().replace(sofm={"rows": 6, "cols": 6, "train_samples": 600}, graph={"walk_block": 100})
TINY = ProtocolSettings(train=400, baseline=4, after=8, window=3, probe_moves=12, days=2, trials=2)
FAST = {"backends": FAST_PATH, "workers": 2, "progress": False}


def test_reacquisition_is_the_first_window_back_under_the_criterion():
    moves = [50, 50, 40, 30, 20, 20, 20, 50]
    # windows of 3: 46.7, 40, 30, 23.3, 20, 30 -> first <= 1.2 * 20 = 24 is the 4th
    assert reacquisition(moves, 20.0, 3, 1.2) == 4
    assert reacquisition(moves, 10.0, 3, 1.2) is None
    assert reacquisition([5], 10.0, 3, 1.2) is None


def test_probe_starts_are_wall_middles_facing_the_centre():
    s = probe_starts(Config.default())
    m = Config.default().start.wall_margin
    assert s["N"][:2] == (5.0, 8.0 - m) and s["S"][:2] == (5.0, m)
    assert s["E"][:2] == (10.0 - m, 4.0) and s["W"][:2] == (m, 4.0)
    assert s["N"][2] == pytest.approx(-math.pi / 2) and s["W"][2] == pytest.approx(0.0)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["reversal", "probe", "dmp"])
def test_each_protocol_runs_and_repeats_exactly(tmp_path, name):
    """Two seeds, twice: the same results. The reversal's first run has a worker process per seed (the
    task goes through the pool); the others run in this process."""
    pool = {"workers": 2 if name == "reversal" else 1}
    a = run_protocol(CFG, name, tmp_path / "a", seeds=2, settings=TINY, **{**FAST, **pool})
    b = run_protocol(CFG, name, tmp_path / "b", seeds=2, settings=TINY, **{**FAST, "workers": 1})
    assert json.dumps(a["summary"]) == json.dumps(b["summary"])  # (NaN intervals where a seed never re-acquires)
    for s in (0, 1):
        ra = json.loads((tmp_path / "a" / f"seed-{s}" / f"{name}.json").read_text())
        rb = json.loads((tmp_path / "b" / f"seed-{s}" / f"{name}.json").read_text())
        assert ra == rb
    report = (tmp_path / "a" / "report.md").read_text()
    assert f"({name}.png)" in report and (tmp_path / "a" / f"{name}.png").stat().st_size > 1000
    assert (tmp_path / "a" / f"{name}.csv").exists()
    if name == "probe":
        recs = ra["records"]
        assert {r["navigator"] for r in recs} == {"graph", "td", "random"} and len(recs) == 12
        for r in recs:
            shares = [r[f"quadrant_{q}"] for q in ("NE", "NW", "SW", "SE")]
            assert sum(shares) == pytest.approx(1.0) and r["target_share"] == r["quadrant_NE"]
            assert r["moves_made"] == 12  # the platform is gone: every trial runs its full length
    if name == "reversal":
        assert ra["platforms"] == [[7.5, 6.0], [2.5, 2.0]]
        assert len([r for r in ra["records"] if r["phase"] == "after"]) == 3 * 8


def test_bad_settings_are_one_line_with_exit_code_2(tmp_path, capsys):
    assert main(["experiment", "dmp", "--trials", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--trials must be >= 2 (savings compare the first and the last), got 1" in err[0]
    assert main(["experiment", "maze", "--out", str(tmp_path)]) == 2
    assert "invalid choice: 'maze'" in capsys.readouterr().err

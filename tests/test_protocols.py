"""`watermaze experiment`: the protocols' rules by hand, a tiny seeded run of each, bad input."""

import json
import math

import numpy as np
import pytest

from watermaze_mj import Config
from watermaze_mj.cli import main
from watermaze_mj.maze import FAST as FAST_PATH
from watermaze_mj.experiments.protocols import (PROTOCOLS, RELEASE_DISTANCE, probe_starts, reacquisition,
                                                release_order, release_points)
from watermaze_mj.pipelines.protocols import ProtocolSettings, run_protocol
from watermaze_mj.reports.protocols import _commonest, criterion_day

CFG = Config.default().replace(sofm={"rows": 6, "cols": 6, "train_samples": 600}, graph={"walk_block": 100})
TINY = ProtocolSettings(train=400, baseline=4, after=8, window=3, probe_moves=12, days=2, trials=2, reversal_days=1)
FAST = {"backends": FAST_PATH, "workers": 2, "progress": False}


def test_reacquisition_is_the_first_window_back_under_the_criterion():
    moves = [50, 50, 40, 30, 20, 20, 20, 50]
    # windows of 3: 46.7, 40, 30, 23.3, 20, 30 -> first <= 1.2 * 20 = 24 is the 4th
    assert reacquisition(moves, 20.0, 3, 1.2) == 4
    assert reacquisition(moves, 10.0, 3, 1.2) is None
    assert reacquisition([5], 10.0, 3, 1.2) is None


def test_the_reversal_report_shows_re_acquisition_only_below_randoms_pre_move_mean(tmp_path):
    """A navigator no better than random before the move meets the relative criterion at once: its
    episodes to re-acquire are bracketed in report.md, not shown as re-learning; one whose pre-move
    mean is below random's in every seed (paired t-test) keeps its number."""
    from watermaze_mj.reports.protocols import write_protocol_outputs

    def recs(name, moves):
        return [{"navigator": name, "phase": ph, "episode": i + 1, "moves": m}
                for ph in ("before", "after") for i, m in enumerate(moves)]

    results = []
    for seed, (learner, flat) in enumerate([(14.0, 39.0), (16.0, 41.0), (15.0, 38.0)]):
        pre = {"td": learner, "graph (old + new)": flat, "random": flat + 0.5 * (-1) ** seed}
        results.append({"seed": seed, "platforms": [[7.5, 6.0], [2.5, 2.0]], "pre_move_mean": pre,
                        "episodes_to_reacquire": {"td": 2 + seed, "graph (old + new)": 1, "random": 1},
                        "records": recs("td", [50] * 4) + recs("graph (old + new)", [40] * 4) + recs("random", [40] * 4)})
    st = ProtocolSettings(baseline=4, after=4, window=2)
    summary = write_protocol_outputs("reversal", results, tmp_path, st)
    assert summary["td"]["learned"] and not summary["graph (old + new)"]["learned"]
    assert summary["td"]["pre_minus_random"][0] == pytest.approx((14 + 16 + 15) / 3 - (39.5 + 40.5 + 38.5) / 3)
    rows = {line.split(" | ")[0].strip("| "): line for line in (tmp_path / "report.md").read_text().splitlines()
            if line.startswith("| ") and "---" not in line}
    assert " | 3.00 [" in rows["td"] and "(" not in rows["td"].split(" | ")[4]
    assert "(1.00 [1.00, 1.00]: not below random before the move)" in rows["graph (old + new)"]
    assert "(1.00 [1.00, 1.00]: the reference)" in rows["random"]


def test_probe_starts_are_wall_middles_facing_the_centre():
    s = probe_starts(Config.default())
    m = Config.default().start.wall_margin
    assert s["N"][:2] == (5.0, 8.0 - m) and s["S"][:2] == (5.0, m)
    assert s["E"][:2] == (10.0 - m, 4.0) and s["W"][:2] == (m, 4.0)
    assert s["N"][2] == pytest.approx(-math.pi / 2) and s["W"][2] == pytest.approx(0.0)


def test_release_points_are_wall_middles_a_metre_out_facing_the_wall():
    p = release_points(Config.default())
    assert RELEASE_DISTANCE == 1.0
    assert p["N"] == pytest.approx((5.0, 7.0, math.pi / 2)) and p["S"] == pytest.approx((5.0, 1.0, -math.pi / 2))
    assert p["E"] == pytest.approx((9.0, 4.0, 0.0)) and p["W"] == pytest.approx((1.0, 4.0, math.pi))


def test_the_release_order_is_shuffled_each_day_from_the_seed():
    cfg = Config.default()
    days = release_order(cfg, 3, days=8, trials=4)
    assert all(sorted(d) == ["E", "N", "S", "W"] for d in days)  # each point once a day
    assert len({tuple(d) for d in days}) > 1  # not one fixed order
    assert days == release_order(cfg, 3, days=8, trials=4) and days != release_order(cfg, 4, days=8, trials=4)
    six = release_order(cfg, 3, days=2, trials=6)
    assert all(sorted(d[:4]) == ["E", "N", "S", "W"] and len(set(d[4:])) == 2 for d in six)  # a second round begun
    assert release_order(cfg, 3, days=8, trials=4)[:2] == release_order(cfg, 3, days=2, trials=4)


def test_the_commonest_strategy_names_every_tied_one_in_the_order_first_seen():
    assert _commonest(["b", "a", "a", "b", "c"]) == ("b / a", 0.4)
    assert _commonest(["c", "a", "c"]) == ("c", pytest.approx(2 / 3)) and _commonest([]) == ("", 0.0)


def test_criterion_is_the_first_day_within_twice_the_floor():
    assert criterion_day([40.0, 25.0, 19.9, 12.0], floor=10.0) == 3
    assert criterion_day([40.0, 25.0], floor=10.0) is None
    assert criterion_day([20.0], floor=10.0) == 1


@pytest.mark.slow
def test_acquisition_starts_naive_whatever_train_says(tmp_path):
    """Naive robots: --train plays no part; every navigator makes every trial from the day's release
    points, then its probe trials with the platform gone, then the reversal days at the opposite place."""
    st = ProtocolSettings(train=400, days=2, trials=4, reversal_days=1, probe_moves=20)
    a = run_protocol(CFG, "acquisition", tmp_path / "a", seeds=1, settings=st, **{**FAST, "workers": 1})
    b = run_protocol(CFG, "acquisition", tmp_path / "b", seeds=1,
                     settings=ProtocolSettings(train=0, days=2, trials=4, reversal_days=1, probe_moves=20),
                     **{**FAST, "workers": 1})
    assert json.dumps(a["summary"]) == json.dumps(b["summary"])
    result = json.loads((tmp_path / "a" / "seed-0" / "acquisition.json").read_text())
    recs = result["records"]
    assert [r["navigator"] for r in recs][::12] == ["graph", "td", "mdp", "random", "oracle"]
    assert result["platforms"] == [[7.5, 6.0], [2.5, 2.0]]
    order = release_order(CFG, 0, days=3, trials=4)  # the reversal day's order follows the acquisition's
    for r in recs:
        assert r["release"] == order[r["day"] - 1][r["trial"] - 1] and r["index"] == (r["day"] - 1) * 4 + r["trial"]
        assert r["phase"] == ("acquisition" if r["day"] <= 2 else "reversal")
        assert 1 <= r["moves"] <= 50 and isinstance(r["strategy"], str)
    oracle = [r["moves"] for r in recs if r["navigator"] == "oracle"]
    assert max(oracle) < 20  # the oracle is told the new place: it finds the moved platform at once
    probe = result["probe"]
    assert len(probe) == 5 * 4 and {r["release"] for r in probe} == {"N", "E", "S", "W"}
    assert all(r["moves_made"] == 20 for r in probe)  # the platform is gone: every trial runs its full length
    assert np.mean([r["target_share"] for r in probe if r["navigator"] == "oracle"]) > 0.5  # it knows where it was
    report = (tmp_path / "a" / "report.md").read_text()
    assert "first day at criterion" in report and "Krichmar" in report
    assert "## Probe trials after acquisition" in report and "## Reversal after the probe" in report
    assert report.count("| p vs random |") == 2 and "McNemar" in report
    assert a["summary"]["oracle"]["reversal"]["seeds_reacquired"] == 1  # the oracle, told the new place, is back at once
    assert (tmp_path / "a" / "acquisition-probe.csv").exists()
    run_protocol(CFG, "acquisition", tmp_path / "c", seeds=1, settings=ProtocolSettings(days=2, trials=4, reversal_days=0),
                 **{**FAST, "workers": 1})
    alone = json.loads((tmp_path / "c" / "seed-0" / "acquisition.json").read_text())["records"]
    assert alone == [r for r in recs if r["phase"] == "acquisition"]  # the later phases change none of its trials


def test_reacquisition_after_a_reversal_is_the_first_day_long_window_within_twice_the_floor():
    from watermaze_mj.reports.protocols import reacquisition_trial

    moves = [50, 50, 40, 12, 15, 20, 10, 50]
    assert reacquisition_trial(moves, floor=10.0, window=4) == 4  # trials 4-7 average 14.25 <= 20
    assert reacquisition_trial(moves, floor=10.0, window=2) == 4  # (12 + 15) / 2
    assert reacquisition_trial(moves, floor=5.0, window=4) is None
    assert reacquisition_trial([10, 10], floor=10.0, window=4) is None  # fewer trials than the window


def test_a_method_built_from_a_training_run_is_refused_for_naive_robots(tmp_path, capsys):
    from watermaze_mj.errors import InputError

    assert main(["experiment", "acquisition", "--methods", "mdp,hybrid", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "method 'hybrid' learns 'td'" in err[0]
    assert not (tmp_path / "run").exists()  # refused before anything was made
    with pytest.raises(InputError, match="method 'hybrid' learns 'td'"):  # and from Python, before any work
        run_protocol(CFG, "acquisition", tmp_path / "api", seeds=1,
                     settings=ProtocolSettings(days=1, trials=2, methods=("hybrid",)), **{**FAST, "workers": 1})


@pytest.mark.slow
@pytest.mark.parametrize("name", PROTOCOLS)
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
        # TD, the graph twice and the random policy, the reference its pre-move mean is held to
        assert [r["navigator"] for r in ra["records"] if r["phase"] == "after"][::8] == \
            ["td", "graph (old + new)", "graph (new only)", "random"]


def test_bad_settings_are_one_line_with_exit_code_2(tmp_path, capsys):
    assert main(["experiment", "dmp", "--trials", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--trials must be >= 2 (savings compare the first and the last), got 1" in err[0]
    assert main(["experiment", "maze", "--out", str(tmp_path)]) == 2
    assert "invalid choice: 'maze'" in capsys.readouterr().err


@pytest.mark.slow
def test_dmp_with_train_0_runs_naive_robots_and_tests_one_trial_learning(tmp_path, capsys):
    """--train 0: the protocol's navigators and the added ones start empty; the report sets trial 1
    against trial 2 over the last days, paired over seeds."""
    st = ProtocolSettings(train=0, days=2, trials=2, methods=("dyna",))
    run = run_protocol(CFG, "dmp", tmp_path / "a", seeds=2, settings=st, **{**FAST, "workers": 1})
    assert {"td", "graph", "random", "dyna"} <= set(run["summary"])
    d = run["summary"]["dyna"]
    assert d["trial1_minus_trial2_late"][3] == 2  # one value per seed
    report = (tmp_path / "a" / "report.md").read_text()
    assert "naive navigators" in report and "trial 1 - trial 2, last 1 day" in report
    assert main(["experiment", "dmp", "--train", "0", "--methods", "hybrid", "--out", str(tmp_path / "b")]) == 2
    assert "method 'hybrid' learns 'td'" in capsys.readouterr().err and not (tmp_path / "b").exists()

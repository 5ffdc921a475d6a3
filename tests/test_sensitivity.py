"""`watermaze experiment sensitivity`: a tiny grid run end to end, its shared parts, resume and refusal, bad input."""

import csv
import json

import pytest

from watermaze_mj import Config
from watermaze_mj.cli import main
from watermaze_mj.errors import InputError
from watermaze_mj.maze import FAST
from watermaze_mj.pipelines.sensitivity import DEFAULT_READING, GRAPH_READINGS, TD_LAMBDAS, TD_POLICIES, Grid, readings, run_sensitivity

pytestmark = pytest.mark.xdist_group("test_sensitivity")  # one worker makes the module's run, once

CFG = Config.default().replace(sofm={"rows": 6, "cols": 6, "train_samples": 600}, graph={"walk_block": 100})
GRID = Grid(sizes=(0, 60, 300), episodes=6)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("sensitivity")
    summary = run_sensitivity(CFG, out, seeds=2, backends=FAST, grid=GRID, workers=1, progress=False)
    return out, summary


def _rows(out):
    with open(out / "fig6.csv") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_every_reading_is_judged_on_every_claim_the_defaults_first(study):
    out, summary = study
    table = summary["readings"]
    assert len(table) == len(GRAPH_READINGS) * len(TD_LAMBDAS) * len(TD_POLICIES) == len(readings(GRID))
    assert (table[0]["graph"], table[0]["lambda"], table[0]["test_policy"]) == ("state", 0.0, "softmax")
    assert all(len(t["claims"]) == 3 for t in table)
    with open(out / "claims.csv") as f:
        assert len(list(csv.DictReader(f))) == 3 * len(table)
    report = (out / "report.md").read_text()
    assert "| state (defaults) | 0 (0.3) | softmax |" in report and "(sensitivity.png)" in report
    assert (out / "sensitivity.png").stat().st_size > 1000
    # one row per seed and point: random, 3 graph readings x 3 sizes, 3 lambdas x 2 policies x 3 sizes
    assert len(_rows(out)) == 2 * (1 + 3 * 3 + 3 * 2 * 3)


@pytest.mark.slow
def test_the_shared_parts_agree_where_they_must(study):
    """Untrained, every graph reading acts as the random policy does (the same decision stream); TD's
    initial values come from its seed alone, so every lambda's untrained TD acts alike under one policy;
    the readings differ once they have data."""
    out, _ = study
    rows = {(r["method"], int(r["training_size"]), int(r["seed"])): float(r["mean_moves"]) for r in _rows(out)}
    for s in (0, 1):
        for g in GRAPH_READINGS:
            assert rows[(f"graph:{g}", 0, s)] == rows[("random", 0, s)]
        for p in TD_POLICIES:
            assert len({rows[(f"td:lambda={lam:g},{p}", 0, s)] for lam in TD_LAMBDAS}) == 1
    assert len({rows[(f"graph:{g}", 300, s)] for g in GRAPH_READINGS for s in (0, 1)}) > 1
    # the two test policies of one lambda test the same checkpoint files
    seed0 = out / "seed-0"
    assert sorted(p.name for p in (seed0 / "td-lambda=0.9").glob("td-*.npz")) == ["td-0.npz", "td-300.npz", "td-60.npz"]


@pytest.mark.slow
def test_the_world_readings_run_the_default_reading_in_their_worlds(study):
    """body detection and half-move recording: each its own study of the default reading, beside the
    defaults in worlds.csv and the report; half moves stay in their node more often, seed by seed."""
    out, summary = study
    with open(out / "worlds.csv") as f:
        worlds = {r["world"]: r for r in csv.DictReader(f)}
    assert list(worlds) == ["defaults", "body", "half-move"]
    assert all(r["seeds"] == "2" and r["claim_1"] for r in worlds.values())
    assert worlds["defaults"]["random_minus_defaults"] == "" and worlds["body"]["random_minus_defaults"] != ""
    body = json.loads((out / "world-body" / "run.json").read_text())
    assert body["config"]["platform"]["detection"] == "body" and len(body["readings"]) == 1
    shares = {}
    for world, folder in (("defaults", out), ("half-move", out / "world-half-move")):
        shares[world] = [json.loads(p.read_text())["diagnostics"]["training_self_share"]
                         for p in sorted((folder / "results").glob("graph_state-300-seed*.json"))]
    assert len(shares["defaults"]) == 2 and all(h > d for h, d in zip(shares["half-move"], shares["defaults"]))
    assert "## The two gaps: readings of the world" in (out / "report.md").read_text()


@pytest.mark.slow
def test_a_rerun_resumes_and_other_settings_are_refused(study):
    out, summary = study
    stamp = {p: p.stat().st_mtime_ns for p in (out / "results").glob("*.json")}
    again = run_sensitivity(CFG, out, seeds=2, backends=FAST, grid=GRID, workers=1, progress=False)
    assert again["readings"] == summary["readings"]
    assert {p: p.stat().st_mtime_ns for p in (out / "results").glob("*.json")} == stamp  # nothing recomputed
    sessions = json.loads((out / "run.json").read_text())["sessions"]
    assert [x["tasks_run"] for x in sessions] == [again["sessions"][0]["tasks"], 0]  # the first session did it all
    with pytest.raises(InputError, match="episodes"):
        run_sensitivity(CFG, out, seeds=2, backends=FAST, grid=Grid(sizes=(0, 60, 300), episodes=7), workers=1,
                        progress=False)


@pytest.mark.parametrize("argv, message", [
    (["--sizes", "0,-5"], "--sizes: expected comma-separated non-negative integers"),
    (["--sizes", "0"], "the largest > 0"),
    (["--train", "500"], "--train is a setting of the protocols"),
    (["--episodes", "0"], "--episodes: expected a positive integer"),
])
def test_bad_arguments_are_one_line_with_exit_code_2(tmp_path, capsys, argv, message):
    assert main(["experiment", "sensitivity", "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert message in err[-1]
    assert not list(tmp_path.iterdir())  # nothing started


def test_grid_settings_belong_to_the_sensitivity_study(tmp_path, capsys):
    assert main(["experiment", "probe", "--out", str(tmp_path), "--sizes", "0,10"]) == 2
    assert "--sizes is a setting of `experiment sensitivity`" in capsys.readouterr().err


def test_the_first_reading_is_the_defaults():
    """Its graph reading, lambda, learning rate and test policy are default.toml's: the Working Memory
    Toolkit's lambda 0 with its learning rate."""
    cfg = Config.default()
    graph, lam, policy = DEFAULT_READING
    assert (cfg.graph.normalisation, cfg.td.lam, cfg.td.test_policy) == (graph, lam, policy) == ("state", 0.0, "softmax")
    assert TD_LAMBDAS[lam] == cfg.td.lr
    assert readings(Grid())[0] == DEFAULT_READING


def test_the_setting_that_decides_a_claim_is_named():
    from watermaze_mj.pipelines.sensitivity import Grid as G
    from watermaze_mj.reports.sensitivity import deciders

    def row(g, lam, p, v1, v2, v3):
        return {"graph": g, "lambda": lam, "test_policy": p, "claims": [{"held": v} for v in (v1, v2, v3)]}

    table = [row(g, lam, p, "held" if p == "softmax" else "not held", "held" if g == "state" else "n.d.",
                 "not held" if (g, lam) != ("state", 0.0) else "held")
             for g in ("state", "state-action") for lam in (0.0, 0.9) for p in ("greedy-ties", "softmax")]
    lines = deciders(table)
    assert ("decided by TD's test policy (the graph's normalisation, TD's lambda: no part): greedy-ties: not held; "
            "softmax: held.") in lines[0]
    assert "decided by the graph's normalisation (TD's lambda, TD's test policy: no part): state: held; " in lines[1]
    assert ("decided by the graph's normalisation and TD's lambda (TD's test policy: no part): state, lambda 0: "
            "held; state, lambda 0.9: not held;") in lines[2]
    table[0]["claims"][2]["held"] = "n.d."  # now one reading differs from its twin of the other test policy
    assert "every setting plays a part; not held except state, lambda 0, greedy-ties: n.d.; " in deciders(table)[2]
    assert G().sizes[-1] == 100_000

"""`watermaze export` and the `pathfinder` rule set (docs/export.md).

Fast tests check the export on hand-computed tracks (the room's centre at the origin, the scale, the
10 Hz frames along the driven path, the sidecars) and the rule set's measures and rule order. The
agreement test runs jsl-pathfinder 1.5.0's batch core itself, headless under Xvfb (tests/pathfinder_batch.py),
on 300 exported episodes of the graph, TD and random navigators (tests/fixtures/pathfinder-episodes.csv.gz,
made by tests/fixtures/make_pathfinder_episodes.py), and compares its labels and measures with ours (and on two synthetic
tracks, chaining and thigmotaxis, which the robot's episodes never are);
``pytest -s`` prints the confusion matrices. It is skipped, saying why, without jsl-pathfinder, pandas,
tkinter or Xvfb (``make test`` installs them: the dev extra and the Makefile's system-deps).
"""

from __future__ import annotations

import csv
import gzip
import importlib.util
import json
import math
import os
import select
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from watermaze_mj import Config
from watermaze_mj.cli import main
from watermaze_mj.errors import InputError
from watermaze_mj.analysis.episodes import Episode, episodes_from_csv
from watermaze_mj.analysis.export import export, tool_track
from watermaze_mj.analysis.metrics import episode_metrics
from watermaze_mj.analysis.pathfinder import (
    PATHFINDER_STRATEGIES,
    TOOL_LABELS,
    PathfinderGeometry,
    PathfinderRules,
    fixed_rate,
    pathfinder_classify,
    pathfinder_measures,
    pool_geometry,
    room_scale,
    to_pool,
)

HERE = Path(__file__).resolve().parent
FIXTURE = HERE / "fixtures" / "pathfinder-episodes.csv.gz"
BATCH = HERE / "pathfinder_batch.py"
CFG = Config.default()  # 10 x 8 m, platform (7.5, 6.0) radius 0.8 m, 1 m/s, 4 rad/s
S = 150.0 / math.sqrt(80.0 / math.pi)  # units per metre: R = 5.0463 m -> 150


# --- the export, by hand ------------------------------------------------------------------------------

def test_the_room_is_centred_and_its_circle_of_equal_area_becomes_the_300_unit_pool():
    assert room_scale(10.0, 8.0) == pytest.approx(S) == pytest.approx(29.72495, abs=1e-5)
    x, y = to_pool([5.0, 0.0, 10.0, 5.0 + 80.0 / math.sqrt(80.0 * math.pi)], [4.0, 0.0, 8.0, 4.0], 10.0, 8.0)
    np.testing.assert_allclose(x, [0.0, -5 * S, 5 * S, 150.0])
    np.testing.assert_allclose(y, [0.0, -4 * S, 4 * S, 0.0], atol=1e-12)
    geo = pool_geometry(10.0, 8.0, (7.5, 6.0, 0.8))
    assert geo.goal == (round(2.5 * S, 2), round(2.0 * S, 2)) == (74.31, 59.45)
    assert geo.goal_diameter == round(1.6 * S, 2) == 47.56
    assert geo.pool_diameter == 300.0 and geo.radius == 150.0 and geo.centre == (0.0, 0.0)


def test_frames_are_10_hz_along_the_path_and_the_last_holds_the_end():
    # 0.25 s turning in place at (0, 0), then 1 m east in 1 s: frames at 0, 0.1, ..., 1.3 s
    t, x, y = fixed_rate([0.0, 0.25, 1.25], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0], 10.0)
    assert len(t) == 14
    np.testing.assert_array_equal(t, np.arange(14) / 10.0)
    np.testing.assert_allclose(x, [0, 0, 0, 0.05, 0.15, 0.25, 0.35, 0.45, 0.55, 0.65, 0.75, 0.85, 0.95, 1.0],
                               atol=1e-12)
    assert np.all(y == 0)
    t, x, y = fixed_rate([0.0, 0.5], [0.0, 1.0], [0.0, 2.0], 10.0)  # ends on a frame: no extra frame
    assert len(t) == 6 and (x[-1], y[-1]) == (1.0, 2.0)
    with pytest.raises(InputError, match="frame rate"):
        fixed_rate([0.0, 1.0], [0.0, 1.0], [0.0, 0.0], 0.0)


def one_episode() -> Episode:
    """From (2, 2) facing east: hard left (30 degrees: 0.1309 s in place at 4 rad/s), then 0.5 m in 0.6309 s;
    forward 0.5 m east in 0.5 s."""
    c, s = 2.0 + 0.5 * math.cos(math.radians(30)), 2.0 + 0.5 * math.sin(math.radians(30))
    turn = math.radians(30) / 4.0
    return Episode(poses=np.array([[2.0, 2.0, 0.0], [c, s, math.radians(30)], [c + 0.5, s, 0.0]]),
                   nodes=np.array([0, 0, 0]), actions=np.array([0, 2]), avoided=np.zeros(2, bool),
                   on_platform=np.zeros(2, bool), sim_time=np.array([turn + 0.5, 0.5]))


def test_an_episode_is_exported_turning_in_place_then_driving_at_10_hz():
    ep = one_episode()
    turn = math.radians(30) / 4.0
    t, X, Y = tool_track(ep, CFG)
    total = turn + 1.0  # 1.1309 s -> frames 0..12
    assert len(t) == math.ceil(total * 10) + 1 == 13
    np.testing.assert_array_equal(t, np.arange(13) / 10.0)
    # in the room: at the start until the turn ends (0.1309 s), then along the two straight legs
    x, y = X / S + 5.0, Y / S + 4.0
    np.testing.assert_allclose([x[0], y[0], x[1], y[1]], [2.0, 2.0, 2.0, 2.0], atol=1e-12)
    for k in range(2, 13):
        tk = min(k / 10.0, total)
        if tk <= turn + 0.5:
            f = (tk - turn) / 0.5
            want = (2.0 + f * 0.5 * math.cos(math.radians(30)), 2.0 + f * 0.5 * math.sin(math.radians(30)))
        else:
            f = (tk - turn - 0.5) / 0.5
            want = (ep.poses[1, 0] + 0.5 * f, ep.poses[1, 1])
        np.testing.assert_allclose([x[k], y[k]], want, atol=1e-12)
    assert (x[-1], y[-1]) == pytest.approx((ep.poses[2, 0], ep.poses[2, 1]))


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_the_pathfinder_export_writes_eztrack_tracks_and_a_sidecar(tmp_path):
    ep = one_episode()
    (tmp_path / "tracks").mkdir()
    (tmp_path / "tracks" / "episode-0007.csv").write_text("stale\n")  # a former, longer export's track
    side = export([ep, ep], CFG, "pathfinder", tmp_path, source="src.csv")
    assert sorted(p.name for p in (tmp_path / "tracks").iterdir()) == ["episode-0000.csv", "episode-0001.csv"]
    rows = _rows(tmp_path / "tracks" / "episode-0000.csv")
    assert list(rows[0]) == ["File", "FPS", "Frame", "X", "Y"]
    assert [int(r["Frame"]) for r in rows] == list(range(13)) and {r["FPS"] for r in rows} == {"10.0"}
    t, X, Y = tool_track(ep, CFG)
    assert [float(r["X"]) for r in rows] == X.tolist() and [float(r["Y"]) for r in rows] == Y.tolist()  # exact
    assert json.loads((tmp_path / "pathfinder.json").read_text()) == side
    assert side["source"] == "src.csv" and side["episodes"] == 2 and side["frame_rate_hz"] == 10.0
    assert side["pool_diameter"] == 300.0 and side["pool_centre"] == [0.0, 0.0]
    assert side["goal"] == [74.31, 59.45] and side["goal_diameter"] == 47.56
    assert side["units_per_m"] == pytest.approx(S)
    assert side["enter"]["Goal Position (x,y)"] == "74.31,59.45" and side["enter"]["Goal Diameter (cm)"] == "47.56"
    assert side["enter"]["Maze Diameter (cm)"] == "300" and side["enter"]["Software"] == "ezTrack"


def test_the_rtrack_export_writes_raw_csv_tracks_an_arena_and_an_experiment_sheet(tmp_path):
    ep = one_episode()
    side = export([ep], CFG, "rtrack", tmp_path)
    rows = _rows(tmp_path / "tracks" / "episode-0000.csv")
    assert list(rows[0]) == ["Time", "X", "Y"]
    assert [float(r["Time"]) for r in rows] == (np.arange(13) / 10.0).tolist()
    t, X, Y = tool_track(ep, CFG)  # Rtrack's tracks are the same path in cm (tests/test_hostile_exports.py)
    np.testing.assert_allclose([float(r["X"]) for r in rows], X / S * 100, atol=1e-9)
    np.testing.assert_allclose([float(r["Y"]) for r in rows], Y / S * 100, atol=1e-9)
    assert (tmp_path / "arena.txt").read_text().splitlines() == [  # the circle through the corners, cm
        "type = mwm", "time.units = s", "trial.length = 2", "arena.bounds = circle 0 0 643.0",
        "goal = circle 250.0 200.0 80.0"]
    assert _rows(tmp_path / "experiment.csv") == [
        {"_TrackID": "episode-0000", "_TargetID": "robot", "_Day": "1", "_Trial": "1", "_Arena": "arena.txt",
         "_TrackFile": "tracks/episode-0000.csv", "_TrackFileFormat": "raw.csv"}]
    assert side["goal"] == [250.0, 200.0] and side["trial_length_s"] == 2 and side["units"] == "cm"
    with pytest.raises(ValueError, match="unknown export format 'ethovision'; choose from 'pathfinder', 'rtrack'"):
        export([ep], CFG, "ethovision", tmp_path)


def test_the_export_command_writes_the_files(tmp_path, capsys):
    src = tmp_path / "episodes.csv"
    with gzip.open(FIXTURE, "rt") as fh:
        src.write_text("".join(line for i, line in zip(range(60), fh)))  # the first episodes
    n = len(episodes_from_csv(src))
    assert main(["export", "--format", "rtrack", "--episodes", str(src), "--out", str(tmp_path / "o")]) == 0
    assert len(list((tmp_path / "o" / "tracks").glob("*.csv"))) == n >= 1
    assert json.loads((tmp_path / "o" / "rtrack.json").read_text())["source"] == str(src)
    assert f"wrote {n} tracks" in capsys.readouterr().out


@pytest.mark.parametrize("args,message", [
    (["--format", "ethovision", "--episodes", "E", "--out", "O"],
     "argument --format: invalid choice: 'ethovision' (choose from 'pathfinder', 'rtrack')"),
    (["--format", "rtrack", "--episodes", "MISSING", "--out", "O"], "--episodes 'MISSING' does not exist"),
    (["--format", "rtrack", "--episodes", "JSON", "--out", "O"],
     "--episodes 'JSON' is not a trajectory CSV: it has no 'episode' column; it needs the columns episode, step"),
    (["--format", "rtrack", "--episodes", "HEADER", "--out", "O"], "--episodes 'HEADER' holds no episodes"),
])
def test_bad_export_input_is_one_line_and_exit_2(tmp_path, capsys, args, message):
    files = {"E": tmp_path / "e.csv", "MISSING": tmp_path / "missing.csv", "JSON": tmp_path / "x.json",
             "HEADER": tmp_path / "h.csv", "O": tmp_path / "o"}
    files["E"].write_text("episode\n")
    files["JSON"].write_text("{}\n")
    files["HEADER"].write_text("episode,step,t,x,y,heading,action,node,on_platform,avoided,move_time\n")
    args = [str(files.get(a, a)) for a in args]
    message = message.replace("'MISSING'", repr(str(files["MISSING"]))).replace("'JSON'", repr(str(files["JSON"])))
    message = message.replace("'HEADER'", repr(str(files["HEADER"])))
    capsys.readouterr()
    assert main(["export", *args]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], lines


# --- the rule set's measures and order ----------------------------------------------------------------

def test_pathfinder_measures_keep_its_quirks():
    geo = PathfinderGeometry(goal=(100.0, 0.0), goal_diameter=10.0)
    # 1 Hz along y = 0 from x = 10 to 40 (units): the first step counts from (0, 0), as in Pathfinder
    m = pathfinder_measures([0, 1, 2, 3], [10.0, 20.0, 30.0, 40.0], [0.0, 0.0, 0.0, 0.0], geo)
    assert m["path_length"] == 40.0 and m["velocity"] == pytest.approx(40 / 3) and m["latency"] == 3.0
    assert m["goal_distance"] == (90 + 80 + 70 + 60) / 4
    # heading error: 0 for the first point (no previous one), then 0 (straight at the goal); the first point
    # is outside the corridor (its angle to the start is not computed)
    assert m["heading_error"] == 0.0 and m["corridor_share"] == 3 / 4
    # the ideal path moves at the mean speed: 90, 76.67, 63.33, ..., down to the goal's ceil(radius) 5
    ideal, d = 0.0, 90.0
    while d > 5:
        ideal, d = ideal + d, d - 40 / 3
    assert m["ipe"] == pytest.approx(max((300.0 - ideal) * 1.0, 0.0))
    # coverage: the points of the 11 x 11 lattice of round((x - R) / 2R * 10) * 10 (here 2 of them)
    assert m["coverage"] == 2  # x: -4.67, -4.33, -4, -3.67 -> -50, -40, -40, -40; y: -5 -> -50
    assert m["quadrants"] == 1 and m["points"] == 4
    # a point with the previous point's x repeats the previous heading error (p2 moves north: it keeps p1's)
    m2 = pathfinder_measures([0, 1, 2, 3], [10.0, 20.0, 20.0, 30.0], [0.0, 5.0, 15.0, 15.0], geo)
    def angle(u, v):
        return math.degrees(math.acos((u[0] * v[0] + u[1] * v[1]) / math.hypot(*u) / math.hypot(*v)))

    h1, h3 = angle((80, -5), (10, 5)), angle((70, -15), (10, 0))
    assert m2["heading_error"] == pytest.approx((0 + h1 + h1 + h3) / 4)


def test_pathfinder_rules_are_tested_in_its_order():
    geo = PathfinderGeometry(goal=(0.0, 0.0), goal_diameter=10.0)
    base = {"ipe": 5000.0, "heading_error": 90.0, "path_length": 1000.0, "coverage": 50, "centroid_distance": 100.0,
            "goal_distance": 100.0, "corridor_share": 0.0, "annulus_share": 0.0, "quadrants": 4,
            "centre_distance": 100.0, "full_thigmo_share": 0.0, "small_thigmo_share": 0.0}
    label = lambda **kw: pathfinder_classify({**base, **kw}, geo)  # noqa: E731
    assert label() == "random"
    assert label(ipe=125.0, heading_error=40.0, centroid_distance=10.0, goal_distance=10.0, path_length=200.0) \
        == "direct path"  # before focal
    assert label(ipe=126.0, heading_error=40.0) == "indirect search"
    assert label(ipe=299.0, heading_error=69.9, corridor_share=0.7, path_length=399.0) == "directed search"
    assert label(centroid_distance=44.9, goal_distance=44.9, path_length=399.0) == "focal search"
    assert label(centroid_distance=45.0, goal_distance=44.9, path_length=399.0) == "random"  # < 30 % of R
    assert label(annulus_share=0.91, coverage=39) == "chaining"
    assert label(coverage=19, centre_distance=90.0) == "scanning"
    assert label(coverage=5, centre_distance=90.1, full_thigmo_share=0.65, small_thigmo_share=0.35,
                 path_length=401.0) == "thigmotaxis"
    assert label(coverage=9) == "not recognised"
    semi = PathfinderRules(use_semi_focal=True)
    assert pathfinder_classify({**base, "centroid_distance": 70.0, "goal_distance": 70.0, "path_length": 450.0},
                               geo, semi) == "semi-focal search"
    assert set(TOOL_LABELS.values()) == set(PATHFINDER_STRATEGIES)


def test_episode_metrics_takes_the_pathfinder_rule_set_by_name():
    ep = one_episode()
    m = episode_metrics(ep, CFG, rules="pathfinder")
    geo = pool_geometry(10.0, 8.0, (7.5, 6.0, 0.8))
    pm = pathfinder_measures(*tool_track(ep, CFG), geo)
    assert m["strategy"] == pathfinder_classify(pm, geo) and m["pf_ipe"] == pm["ipe"]
    assert episode_metrics(ep, CFG, rules=PathfinderRules())["strategy"] == m["strategy"]
    assert episode_metrics(ep, CFG)["strategy"] == episode_metrics(ep, CFG, rules="robot")["strategy"]
    with pytest.raises(InputError, match="unknown strategy rule set 'nope'; choose from 'robot', 'pathfinder'"):
        episode_metrics(ep, CFG, rules="nope")


# --- agreement with jsl-pathfinder 1.5.0 itself -------------------------------------------------------

def _skip_reason() -> str | None:
    for module, what in (("SearchStrategyAnalysis", "jsl-pathfinder==1.5.0 (the dev extra)"),
                         ("pandas", "pandas (the dev extra)"), ("tkinter", "python3-tk (make system-deps)")):
        if importlib.util.find_spec(module) is None:
            return f"{what} is not installed"
    if shutil.which("Xvfb") is None:
        return "Xvfb is not installed (the xvfb package: make system-deps)"
    return None


@pytest.fixture(scope="module")
def xvfb_display():
    """A private Xvfb display (Pathfinder builds a Tk window when imported), stopped after the module."""
    reason = _skip_reason()
    if reason:
        pytest.skip(reason)
    read, write = os.pipe()
    proc = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-nolisten", "tcp", "-screen", "0", "640x480x24"],
                            pass_fds=(write,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write)
    try:
        ready, _, _ = select.select([read], [], [], 30)
        number = os.read(read, 64).decode().strip() if ready else ""
        if not number:
            pytest.fail("Xvfb did not report a display within 30 s")
        yield f":{number}"
    finally:
        os.close(read)
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _matrix(pairs: list[tuple[str, str]], rows_name: str, cols_name: str) -> str:
    rows = [s for s in PATHFINDER_STRATEGIES if any(a == s for a, _ in pairs)]
    cols = [s for s in dict.fromkeys([*PATHFINDER_STRATEGIES, *sorted({b for _, b in pairs})])
            if any(b == s for _, b in pairs)]
    count = Counter(pairs)
    head = f"| {rows_name} \\ {cols_name} | " + " | ".join(cols) + " | total |"
    lines = [head, "|" + "---|" * (len(cols) + 2)]
    for r in rows:
        cells = [count[(r, c)] for c in cols]
        lines.append(f"| {r} | " + " | ".join(map(str, cells)) + f" | {sum(cells)} |")
    n = len(pairs)
    agree = sum(a == b for a, b in pairs)
    pa = Counter(a for a, _ in pairs)
    pb = Counter(b for _, b in pairs)
    pe = sum(pa[s] * pb[s] for s in pa) / n / n
    kappa = (agree / n - pe) / (1 - pe) if pe < 1 else 1.0
    return "\n".join(lines) + f"\n\nagreement {agree}/{n} = {100 * agree / n:.1f} %, Cohen's kappa {kappa:.2f}"


@pytest.mark.slow
def test_the_pathfinder_rule_set_agrees_with_jsl_pathfinder_on_300_exported_episodes(tmp_path, xvfb_display):
    src = tmp_path / "episodes.csv"
    src.write_bytes(gzip.decompress(FIXTURE.read_bytes()))
    episodes = episodes_from_csv(src)
    assert len(episodes) == 300
    side = export(episodes, CFG, "pathfinder", tmp_path / "export", source=str(src))
    # and two synthetic tracks for the rules the robot's episodes never meet: circles about the centre, 10 Hz,
    # at the goal's distance (chaining) and at 145 of the pool's 150 (thigmotaxis)
    synthetic = {"synthetic-chaining.csv": (math.hypot(*side["goal"]), "chaining"),
                 "synthetic-thigmotaxis.csv": (145.0, "thigmotaxis")}
    for name, (radius, _) in synthetic.items():
        a = np.linspace(0, 2 * math.pi, 301)
        with open(tmp_path / "export" / "tracks" / name, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["File", "FPS", "Frame", "X", "Y"])
            w.writerows([name, "10.0", k, repr(radius * math.cos(v)), repr(radius * math.sin(v))]
                        for k, v in enumerate(a))
    work = tmp_path / "pathfinder"  # Pathfinder writes output/ (logs, results) into its working folder
    work.mkdir()
    res = subprocess.run([sys.executable, str(BATCH), str(tmp_path / "export" / "tracks"),
                          str(tmp_path / "export" / "pathfinder.json"), str(tmp_path / "tool.csv")],
                         cwd=work, env={**os.environ, "DISPLAY": xvfb_display, "MPLBACKEND": "Agg"},
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    tool = {r["Name"]: r for r in _rows(tmp_path / "tool.csv")}
    assert len(tool) == 300 + len(synthetic)
    geo = PathfinderGeometry(tuple(side["goal"]), side["goal_diameter"], side["pool_diameter"])
    columns = {"ipe": "IPE", "velocity": "Velocity", "path_length": "Distance covered",
               "goal_distance": "Average distance to goal", "heading_error": "Average heading error",
               "coverage": "Percent of maze traversed", "latency": "Latency",
               "centroid_distance": "Distance to swim path centroid",
               "centre_distance": "Average distance to centre of maze", "corridor_share": "Percent in angular corridor",
               "annulus_share": "Percent in annulus zone", "small_thigmo_share": "Percent in smaller thigmotaxis zone",
               "full_thigmo_share": "Percent in full thigmotaxis zone"}
    pairs, robot_pairs, off = [], [], []
    for i, ep in enumerate(episodes):
        name = f"episode-{i:04d}.csv"
        rows = _rows(tmp_path / "export" / "tracks" / name)  # the very files Pathfinder read
        t = [int(r["Frame"]) / float(r["FPS"]) for r in rows]
        m = pathfinder_measures(t, [float(r["X"]) for r in rows], [float(r["Y"]) for r in rows], geo)
        theirs = TOOL_LABELS[tool[name]["Strategy"]]
        pairs.append((theirs, pathfinder_classify(m, geo)))
        robot_pairs.append((theirs, episode_metrics(ep, CFG)["strategy"]))
        off += [(name, k, m[k], tool[name][c]) for k, c in columns.items()
                if abs(round(m[k], 2) - float(tool[name][c])) > 0.011]
    for name, (_, kind) in synthetic.items():
        rows = _rows(tmp_path / "export" / "tracks" / name)
        m = pathfinder_measures([int(r["Frame"]) / 10.0 for r in rows], [float(r["X"]) for r in rows],
                                [float(r["Y"]) for r in rows], geo)
        assert TOOL_LABELS[tool[name]["Strategy"]] == pathfinder_classify(m, geo) == kind, (name, tool[name])
    table = _matrix(pairs, "jsl-pathfinder 1.5.0", "pathfinder rule set")
    robot = _matrix(robot_pairs, "jsl-pathfinder 1.5.0", "robot rules (default)")
    print(f"\n{len(pairs)} exported episodes (graph, TD, random; {side['frame_rate_hz']:g} Hz, pool 300):"
          f"\n\n{table}\n\n"
          f"the project's default robot-scaled rules against the tool:\n\n{robot}\n")
    agree = sum(a == b for a, b in pairs) / len(pairs)
    assert agree >= 0.9, table
    assert not off[:5], off[:5]  # every measure as the tool rounds it (2 decimals)


@pytest.mark.slow
def test_pathfinder_imports_where_setuptools_has_no_pkg_resources():
    """setuptools 81 removed pkg_resources, which jsl-pathfinder imports (unused); the harness's stand-in
    lets it import all the same, whatever setuptools the extras' install order left (tests/pathfinder_batch.py)."""
    if importlib.util.find_spec("SearchStrategyAnalysis") is None:
        pytest.skip("jsl-pathfinder==1.5.0 (the dev extra) is not installed")
    code = ("import sys; sys.modules['pkg_resources'] = None; sys.path.insert(0, sys.argv[1]); "  # None: the import fails
            "import pathfinder_batch; pathfinder_batch.stand_in_for_pkg_resources(); "
            "import SearchStrategyAnalysis.appTrial; print('imported')")
    r = subprocess.run([sys.executable, "-c", code, str(Path(__file__).parent)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "imported", r.stderr[-2000:]

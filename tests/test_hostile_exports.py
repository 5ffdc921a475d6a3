"""`watermaze export` fed hostile trajectory CSVs, and the export as a whole (issue 24, items 1 and 5).

Each bad file is one line on stderr and exit code 2, naming the line, the column, the value and what is
allowed, and leaves the folder as it was: a former export there stays byte for byte, and no file is added
(the temporary folder included). A good export replaces a former one as a whole, only once it is complete.
Rtrack's tracks are in centimetres, and its declared arena (the circle through the room's corners) holds
every point of a random walk that reaches every corner (docs/export.md).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from watermaze_mj import Config
from watermaze_mj.analysis import export as export_module
from watermaze_mj.analysis.episodes import Episode, write_episodes_csv
from watermaze_mj.analysis.export import POSE_TOLERANCE, export, longest_move, rtrack_arena_radius
from watermaze_mj.cli import main
from watermaze_mj.errors import InputError, OutputError

CFG = Config.default()  # 10 x 8 m, platform (7.5, 6.0) radius 0.8 m
W, D = CFG.room.width, CFG.room.depth


def walk(rng: np.random.Generator, moves: int, start=(5.0, 4.0), corners: bool = False) -> Episode:
    """A random walk: 0.5 m steps in random directions, kept inside the room; ``corners``: it also visits the
    four corners (and a point just outside one, within the tolerance)."""
    pts = [np.array(start, float)]
    for _ in range(moves):
        a = rng.uniform(-math.pi, math.pi)
        pts.append(np.clip(pts[-1] + 0.5 * np.array([math.cos(a), math.sin(a)]), 0.0, [W, D]))
    if corners:
        t = POSE_TOLERANCE * 0.99
        pts += [np.array(c, float) for c in ((0.0, 0.0), (W, 0.0), (W, D), (0.0, D), (W + t, D + t), (-t, -t))]
    p = np.array(pts)
    heading = np.r_[0.0, np.arctan2(np.diff(p[:, 1]), np.diff(p[:, 0]))]
    n = len(p) - 1
    step = np.hypot(*np.diff(p, axis=0).T)
    return Episode(np.column_stack([p, heading]), np.zeros(n + 1, np.int64), rng.integers(0, 5, n),
                   np.zeros(n, bool), np.zeros(n, bool), 0.2 + step / CFG.motion.drive_speed)


def write_csv(path: Path, episodes, ids=None) -> Path:
    """A trajectory CSV of ``episodes`` (their ``episode`` values ``ids``, default 0, 1, ...)."""
    write_episodes_csv(path, episodes)
    if ids is not None:
        rows = list(csv.reader(path.open(newline="")))
        for r in rows[1:]:
            r[0] = str(ids[int(r[0])])
        with path.open("w", newline="") as fh:
            csv.writer(fh).writerows(rows)
    return path


def edit(path: Path, line: int, column: str, value: str) -> Path:
    """Set ``column`` of the CSV's ``line`` (the header is line 1) to the text ``value``."""
    rows = list(csv.reader(path.open(newline="")))
    rows[line - 1][rows[0].index(column)] = value
    with path.open("w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    return path


def snapshot(folder: Path) -> dict:
    """Every entry under ``folder`` (hidden ones too): bytes and modification time of each file."""
    return {str(p.relative_to(folder)): (p.read_bytes(), p.stat().st_mtime_ns) if p.is_file() else "dir"
            for p in sorted(folder.rglob("*"))}


def run(args, capsys) -> tuple[int, list[str], str]:
    capsys.readouterr()
    rc = main(["export", *map(str, args)])
    cap = capsys.readouterr()
    return rc, cap.err.strip().splitlines(), cap.out


@pytest.fixture
def episodes():
    rng = np.random.default_rng(0)
    return [walk(rng, 12), walk(rng, 8, start=(2.0, 2.0)), walk(rng, 5, start=(8.0, 6.0))]


@pytest.fixture
def former(tmp_path, episodes, capsys):
    """A folder with a complete former export (rtrack) of three episodes; (folder, its snapshot)."""
    out = tmp_path / "out"
    src = write_csv(tmp_path / "good.csv", episodes)
    rc, err, _ = run(["--format", "rtrack", "--episodes", src, "--out", out], capsys)
    assert rc == 0 and not err
    assert len(list((out / "tracks").iterdir())) == 3
    return out, snapshot(out)


# --- bad files: one line, exit 2, the former export intact, nothing new ------------------------------

@pytest.mark.parametrize("line,column,value,message", [
    (5, "x", "nan", "line 5 (episode 0, step 3): x = nan; it must be a finite number inside the room (0 to 10 m"),
    (5, "y", "inf", "line 5 (episode 0, step 3): y = inf; it must be a finite number inside the room (0 to 8 m"),
    (20, "heading", "-inf", "(episode 1, step 5): heading = -inf; it must be a finite number (rad)"),
    (20, "x", "60.0", "x = 60.0; it must be a finite number inside the room (0 to 10 m, within 0.01 m)"),  # 50 m out
    (5, "x", "1e300", "x = 1e+300; it must be a finite number inside the room"),
    (5, "y", "-0.02", "y = -0.02; it must be a finite number inside the room (0 to 8 m, within 0.01 m)"),
    (5, "move_time", "1e9", "move_time = 1000000000.0; it must be a finite number of seconds from 0 to 20 "
                            "(twice the longest move the config allows: motion.max_move_time 10 s)"),
    (5, "move_time", "-1", "move_time = -1.0; it must be a finite number of seconds from 0 to 20"),
    (5, "move_time", "nan", "move_time = nan; it must be a finite number of seconds"),
])
def test_a_bad_pose_or_move_time_is_one_line_and_leaves_the_former_export_intact(
        tmp_path, capsys, episodes, former, line, column, value, message):
    out, before = former
    bad = edit(write_csv(tmp_path / "bad.csv", episodes), line, column, value)
    for fmt in ("rtrack", "pathfinder"):
        rc, err, printed = run(["--format", fmt, "--episodes", bad, "--out", out], capsys)
        assert rc == 2 and len(err) == 1 and not printed, err
        assert err[0].startswith(f"watermaze: error: --episodes {str(bad)!r}: ") and message in err[0], err
        assert snapshot(out) == before  # the same files, bytes and times; no temporary folder left


def test_move_time_1e9_is_refused_before_any_allocation(tmp_path, capsys):
    # the whole file implies at most longest_move(cfg) * 10 Hz frames per move: a 1e9 s move is refused, not
    # 74.5 GiB allocated
    assert longest_move(CFG) == 20.0
    bad = edit(write_csv(tmp_path / "bad.csv", [walk(np.random.default_rng(1), 3)]), 3, "move_time", "1e9")
    rc, err, _ = run(["--format", "rtrack", "--episodes", bad, "--out", tmp_path / "new"], capsys)
    assert rc == 2 and len(err) == 1 and "line 3 (episode 0, step 1): move_time = 1000000000.0" in err[0]
    assert not (tmp_path / "new").exists()  # not even the folder


def test_repeated_step_rows_are_refused(tmp_path, capsys, episodes, former):
    out, before = former
    src = write_csv(tmp_path / "dup.csv", episodes)
    lines = src.read_text().splitlines(keepends=True)
    src.write_text("".join(lines + [lines[4]]))  # episode 0 step 3 again, at the end
    rc, err, _ = run(["--format", "pathfinder", "--episodes", src, "--out", out], capsys)
    assert rc == 2 and len(err) == 1
    assert f"--episodes {str(src)!r}: lines 5 and {len(lines) + 1} are both episode 0 step 3; each (episode, " \
           "step) must appear once" in err[0]
    assert snapshot(out) == before


def test_a_pose_within_the_tolerance_is_accepted(tmp_path, capsys):
    src = edit(write_csv(tmp_path / "e.csv", [walk(np.random.default_rng(2), 3)]), 3, "x", repr(W + 0.009))
    rc, err, _ = run(["--format", "rtrack", "--episodes", src, "--out", tmp_path / "o"], capsys)
    assert rc == 0 and not err


def test_the_python_api_checks_episodes_too(tmp_path):
    ep = walk(np.random.default_rng(3), 4)
    ep.poses[2, 0] = 3e301
    with pytest.raises(InputError, match=r"^episode 7 pose 2: x = 3e\+301; it must be a finite number inside"):
        export([ep], CFG, "pathfinder", tmp_path / "o", episode_ids=[7])
    ep = walk(np.random.default_rng(3), 4)
    ep.sim_time[1] = math.inf
    with pytest.raises(InputError, match=r"^episode 0 move 1: move_time = inf"):
        export([ep], CFG, "rtrack", tmp_path / "o")
    assert not (tmp_path / "o").exists()


# --- the id map ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("fmt", ["pathfinder", "rtrack"])
def test_filtered_episode_ids_get_a_map_in_the_sidecar(tmp_path, capsys, episodes, fmt):
    src = write_csv(tmp_path / "filtered.csv", episodes, ids=[12, 3, 7])  # episodes 3, 7, 12 of a larger run
    rc, err, _ = run(["--format", fmt, "--episodes", src, "--out", tmp_path / "o"], capsys)
    assert rc == 0 and not err
    side = json.loads((tmp_path / "o" / f"{fmt}.json").read_text())
    assert side["episode_of_track"] == {"episode-0000": 3, "episode-0001": 7, "episode-0002": 12}
    assert sorted(p.name for p in (tmp_path / "o" / "tracks").iterdir()) == [
        "episode-0000.csv", "episode-0001.csv", "episode-0002.csv"]
    # track 0 is episode 3 (the second written above): its first point is that episode's start
    first = next(csv.DictReader((tmp_path / "o" / "tracks" / "episode-0000.csv").open(newline="")))
    x0 = episodes[1].poses[0, 0]
    scale = 100.0 if fmt == "rtrack" else side["units_per_m"]
    assert float(first["X"]) == pytest.approx((x0 - W / 2) * scale)


# --- atomic as a whole --------------------------------------------------------------------------------

@pytest.mark.parametrize("fail", [RuntimeError("boom"), KeyboardInterrupt()])
def test_a_failure_while_writing_leaves_the_former_export_intact(tmp_path, episodes, former, monkeypatch, fail):
    out, before = former
    real, calls = export_module.rtrack_track, []

    def failing(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise fail
        return real(*args, **kwargs)

    monkeypatch.setattr(export_module, "rtrack_track", failing)
    with pytest.raises(type(fail)):
        export(episodes[:2], CFG, "rtrack", out)
    assert len(calls) == 2 and snapshot(out) == before


@pytest.mark.parametrize("at", [1, 2, 5, 6])  # moving the former export aside, or the new one in
def test_a_failed_rename_undoes_the_others(tmp_path, episodes, former, monkeypatch, at):
    out, before = former
    real, calls = export_module.os.rename, []

    def rename(src, dst):
        calls.append(1)
        if len(calls) == at:
            raise OSError(28, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(export_module.os, "rename", rename)
    with pytest.raises(OutputError, match=f"^cannot write the export into {str(out)!r}: No space left on device$"):
        export(episodes[:2], CFG, "pathfinder", out)
    assert snapshot(out) == {k: v for k, v in before.items()}


def test_a_new_export_replaces_the_former_one_as_a_whole(tmp_path, capsys, episodes, former):
    out, before = former
    src = write_csv(tmp_path / "two.csv", episodes[:2])
    rc, err, printed = run(["--format", "pathfinder", "--episodes", src, "--out", out], capsys)
    assert rc == 0 and not err and "wrote 2 tracks" in printed
    # the former rtrack export's files are gone with its tracks: nothing describes tracks that are not there
    assert sorted(p.name for p in out.iterdir()) == ["pathfinder.json", "tracks"]
    assert sorted(p.name for p in (out / "tracks").iterdir()) == ["episode-0000.csv", "episode-0001.csv"]
    assert next(csv.reader((out / "tracks" / "episode-0000.csv").open()))[0] == "File"


def test_files_no_export_made_are_never_replaced(tmp_path, capsys, episodes):
    src = write_csv(tmp_path / "e.csv", episodes)
    out = tmp_path / "mine"
    (out / "tracks").mkdir(parents=True)
    (out / "tracks" / "notes.txt").write_text("mine\n")
    before = snapshot(out)
    rc, err, _ = run(["--format", "pathfinder", "--episodes", src, "--out", out], capsys)
    assert rc == 2 and len(err) == 1 and "'tracks/notes.txt' was not written by an export" in err[0], err
    assert snapshot(out) == before
    (out / "tracks" / "notes.txt").unlink()
    (out / "experiment.csv").write_text("my own experiment sheet\n")  # no rtrack export's rtrack.json beside it
    before = snapshot(out)
    rc, err, _ = run(["--format", "rtrack", "--episodes", src, "--out", out], capsys)
    assert rc == 2 and len(err) == 1 and "it holds 'experiment.csv', which no export made" in err[0], err
    assert snapshot(out) == before
    rc, err, _ = run(["--format", "pathfinder", "--episodes", src, "--out", out], capsys)  # not in its way
    assert rc == 0 and (out / "experiment.csv").read_text() == "my own experiment sheet\n"


def test_arena_is_an_rtrack_option(tmp_path, capsys, episodes):
    src = write_csv(tmp_path / "e.csv", episodes)
    rc, err, _ = run(["--format", "pathfinder", "--arena", "equal-area", "--episodes", src, "--out",
                      tmp_path / "o"], capsys)
    assert rc == 2 and err == ["watermaze: error: --arena equal-area is for --format rtrack; Pathfinder's pool is "
                               "the circle with the room's area"]
    assert not (tmp_path / "o").exists()


# --- Rtrack: centimetres, an arena that holds every point ----------------------------------------------

def _inside_rtracks_polygon(X, Y, radius: float) -> np.ndarray:
    """Rtrack's test of a point in its pool (R/read_mwm_path.R, R/shapes.R): coordinates divided by the
    arena's radius, inside the 360-gon inscribed in the unit circle whose vertices are rounded to 4
    significant digits; conservatively, within its inscribed circle, cos(pi / 360) - 1e-4."""
    return np.hypot(X, Y) / radius <= math.cos(math.pi / 360) - 1e-4


def test_every_point_of_an_exported_random_walk_lies_inside_rtracks_arena_in_cm(tmp_path, capsys):
    rng = np.random.default_rng(4)
    eps = [walk(rng, 400, corners=True), walk(rng, 200, start=(0.5, 7.5), corners=True)]
    src = write_csv(tmp_path / "walk.csv", eps)
    rc, err, _ = run(["--format", "rtrack", "--episodes", src, "--out", tmp_path / "o"], capsys)
    assert rc == 0 and not err
    arena = dict(line.split(" = ") for line in (tmp_path / "o" / "arena.txt").read_text().splitlines())
    shape, cx, cy, radius = arena["arena.bounds"].split()
    assert (shape, float(cx), float(cy), float(radius)) == ("circle", 0.0, 0.0, 643.0)
    assert float(radius) == rtrack_arena_radius(W, D) >= 100 * math.hypot(W / 2, D / 2)  # 640.31 cm, widened
    assert arena["goal"].split() == ["circle", "250.0", "200.0", "80.0"]  # (7.5, 6.0) m, radius 0.8 m, in cm
    side = json.loads((tmp_path / "o" / "rtrack.json").read_text())
    assert side["units"] == "cm" and side["units_per_m"] == 100.0 and side["points_outside_arena"] == 0
    points = 0
    for i, ep in enumerate(eps):
        rows = list(csv.DictReader((tmp_path / "o" / "tracks" / f"episode-{i:04d}.csv").open(newline="")))
        X, Y = (np.array([float(r[c]) for r in rows]) for c in ("X", "Y"))
        assert _inside_rtracks_polygon(X, Y, float(radius)).all()
        # centimetres: the poses, centred; the corners at +-500, +-400 cm
        assert (X[0], Y[0]) == pytest.approx(((ep.poses[0, 0] - 5) * 100, (ep.poses[0, 1] - 4) * 100))
        assert X.min() < -500 and X.max() > 500 and Y.min() < -400 and Y.max() > 400
        points += len(rows)
    assert side["points"] == points
    # the alternative: the circle with the room's area; the corners stick out, and the sidecar and a warning
    # say how many points Rtrack will remove
    rc, err, _ = run(["--format", "rtrack", "--arena", "equal-area", "--episodes", src, "--out", tmp_path / "e"],
                     capsys)
    side = json.loads((tmp_path / "e" / "rtrack.json").read_text())
    assert rc == 0 and side["arena_radius_cm"] == pytest.approx(100 * math.sqrt(W * D / math.pi))  # 504.63 cm
    assert 0 < side["points_outside_arena"] < points and len(err) == 1
    assert f"warning: {side['points_outside_arena']} of the {points} points lie outside the equal-area arena" in err[0]

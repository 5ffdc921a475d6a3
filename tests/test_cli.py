"""The `watermaze` command: outputs and one-line errors with exit code 2."""

import subprocess
import sys

import pytest

from watermaze_mj.cli import main


def run(*args):
    return subprocess.run([sys.executable, "-m", "watermaze_mj.cli", *args], capture_output=True, text=True, timeout=300)


def test_render_writes_the_three_cameras_and_a_top_down_view(tmp_path):
    assert main(["render", "--pose", "5", "4", "90", "--out", str(tmp_path)]) == 0
    for name in ("cam_left", "cam_forward", "cam_right", "cameras", "overhead"):
        assert (tmp_path / f"{name}.png").stat().st_size > 0


@pytest.mark.slow
def test_help_lists_every_command():
    res = run("--help")
    assert res.returncode == 0
    for name in ("render", "demo"):
        assert name in res.stdout


@pytest.mark.parametrize("args,message", [
    (["render", "--pose", "5", "4", "x", "--out", "OUT"], "argument --pose: expected a number, got 'x'"),
    (["render", "--pose", "50", "4", "0", "--out", "OUT"], "is outside the room"),
    (["render", "--pose", "5", "4", "0", "--out", "/proc/nope/x"], "--out '/proc/nope/x' is not a writable folder"),
    (["render", "--pose", "5", "4", "0", "--out", "OUT", "--config", "BAD"], "unknown config key 'platform.radus'"),
    (["render", "--pose", "5", "4", "0", "--out", "OUT", "--seed", "-3"], "argument --seed: expected a non-negative integer, got -3"),
    (["demo", "--episodes", "0", "--out", "OUT"], "argument --episodes: expected a positive integer, got 0"),
    (["nosuch"], "invalid choice: 'nosuch'"),
    (["sample", "--n", "-5", "--out", "OUT.npz"], "argument --n: expected a positive integer, got -5"),
    (["sample", "--n", "ten", "--out", "OUT.npz"], "argument --n: expected a positive integer, got 'ten'"),
    (["sample", "--n", "10", "--out", "/proc/nope/s.npz"], "--out '/proc/nope' is not a writable folder"),
    (["sample", "--n", "10", "--out", "OUT.csv"], "must end in .npz"),
    (["sample", "--n", "10", "--out", "OUT.npz", "--camera", "fisheye"], "argument --camera: invalid choice: 'fisheye'"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, message):
    bad = tmp_path / "bad.toml"
    bad.write_text("[platform]\nradus = 1.0\n")
    args = [str(tmp_path / "o") if a == "OUT" else str(bad) if a == "BAD" else
            a.replace("OUT", str(tmp_path / "o")) if a.startswith("OUT.") else a for a in args]
    capsys.readouterr()
    assert main(args) == 2  # the command's own code path, in this process (an exception would fail the test)
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    assert message in lines[0]


@pytest.mark.slow
@pytest.mark.parametrize("args,message", [
    (["render", "--pose", "5", "4", "x", "--out", "OUT"], "argument --pose: expected a number, got 'x'"),
    (["render", "--pose", "5", "4", "0", "--out", "OUT", "--config", "BAD"], "unknown config key 'platform.radus'"),
    (["sample", "--n", "10", "--out", "/proc/nope/s.npz"], "--out '/proc/nope' is not a writable folder"),
])
def test_the_command_itself_prints_one_line_and_exits_2(tmp_path, args, message):
    """The same in a process of its own: stderr holds the one line and no traceback."""
    bad = tmp_path / "bad.toml"
    bad.write_text("[platform]\nradus = 1.0\n")
    args = [str(tmp_path / "o") if a == "OUT" else str(bad) if a == "BAD" else a for a in args]
    res = run(*args)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert message in lines[0]
    assert "Traceback" not in res.stderr


def test_demo_writes_images_and_a_csv_into_demo_out_by_default(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["demo", "--episodes", "2", "--seed", "1"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo-out"]
    assert (tmp_path / "demo-out" / "cameras.png").stat().st_size > 0
    rows = (tmp_path / "demo-out" / "episodes.csv").read_text().splitlines()
    assert rows[0].startswith("episode,step,t,x,y,heading,action,node,on_platform")
    assert len(rows) > 3


@pytest.mark.slow
def test_the_demo_default_folder_is_not_the_folder_of_make_run():
    """`make run` is `reproduce --out $(OUT)` (Makefile), and `reproduce`'s own default is out/ too."""
    import re
    from pathlib import Path

    from watermaze_mj.cli import build_parser

    makefile = (Path(__file__).resolve().parents[1] / "Makefile").read_text()
    make_out = re.search(r"^OUT \?= (\S+)$", makefile, re.M).group(1)
    assert "reproduce --scale quick --out $(OUT)" in makefile
    parser = build_parser()
    demo = parser.parse_args(["demo"]).out
    reproduce = parser.parse_args(["reproduce"]).out
    assert demo == Path("demo-out")
    assert demo.resolve() not in (Path(make_out).resolve(), reproduce.resolve())
    help_text = " ".join(run("demo", "--help").stdout.split())  # argparse wraps lines
    assert "default demo-out/" in help_text and "make run" in help_text


# --------------------------------------------------------------------------- --set


def parsed(*argv):
    from watermaze_mj.cli import build_parser
    from watermaze_mj.commands import load_cfg

    return load_cfg(build_parser().parse_args(["render", "--pose", "5", "4", "0", "--out", "x", *argv]))


def test_set_overrides_keys_as_a_toml_file_would(tmp_path):
    toml = tmp_path / "c.toml"
    toml.write_text("[td]\nlam = 0.5\n[platform]\nx = 3.0\n")
    cfg = parsed("--config", str(toml), "--set", "td.lam=0", "--set", "graph.normalisation=state-action",
                 "--set", 'td.test_policy="greedy"', "--set", "panels.north.widths=[0.6, 1.2, 0.8, 1.0, 0.4]",
                 "--set", "episode.max_moves=40")
    assert cfg.td.lam == 0.0 and cfg.platform.x == 3.0  # --set after --config; the file's other keys stay
    assert cfg.graph.normalisation == "state-action" and cfg.td.test_policy == "greedy"
    assert cfg.panels.north.widths[-1] == 0.4 and cfg.episode.max_moves == 40


@pytest.mark.parametrize("args,message", [
    (["--set", "td"], "argument --set: expected SECTION.KEY=VALUE (e.g. td.lam=0), got 'td'"),
    (["--set", "lam=0"], "argument --set: expected SECTION.KEY=VALUE (e.g. td.lam=0), got 'lam=0'"),
    (["--set", "td.lamda=0"], "unknown config key 'td.lamda'; allowed keys here: gamma, lam"),
    (["--set", "td.lam=abc"], "config key 'td.lam' must be a finite number, got 'abc'"),
    (["--set", "td.lam=2"], "config key 'td.lam' must be in [0, 1], got 2.0"),
    (["--set", "graph.normalisation=nodes"], "config key 'graph.normalisation' is 'nodes'; choose from"),
    (["--set", "panels.north=1", "--set", "panels.north.widths=[1]"], "'north' is set as a value and as a table"),
])
def test_a_bad_set_is_one_line_and_exit_2(tmp_path, capsys, args, message):
    assert main(["render", "--pose", "5", "4", "0", "--out", str(tmp_path), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err

"""Results that cannot lie: a folder belongs to one set of settings, a file is reused only where its
fingerprint matches, user files are checked against the SOFM and world given, bad input and failing
disks are one line with exit code 2, nothing hangs, workers die with their parent."""

import errno
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from watermaze_mj import Config
from watermaze_mj.cli import main
from watermaze_mj.errors import InputError
from watermaze_mj.analysis.episodes import mean_interval
from watermaze_mj.maze import FAST, Backends
from watermaze_mj.pipelines.protocols import ProtocolSettings, run_protocol
from watermaze_mj.pipelines.reproduce import Scale, reproduce

pytestmark = pytest.mark.xdist_group("test_integrity")  # one worker makes the module's runs, once

TINY = Scale(sizes=(0, 30, 300), episodes=6, table1_vectors=1500, table1_sizes=((4, 4), (8, 8), (20, 20)),
             video_episodes=1)
OVERRIDES = {"sofm": {"train_samples": 1500, "rows": 6, "cols": 6}, "graph": {"walk_block": 100}}
CFG = Config.default().replace(**OVERRIDES)


def tiny(out, cfg=CFG, **kw):
    args = {"seeds": 1, "backends": FAST, "workers": 1, "progress": False, "video": False, "table1": False, **kw}
    return reproduce(cfg, TINY, out, **args)


@pytest.fixture(scope="module")
def done(tmp_path_factory):
    out = tmp_path_factory.mktemp("done")
    tiny(out)
    return out


def copy_run(done, tmp_path) -> Path:
    out = tmp_path / "run"
    shutil.copytree(done, out)
    return out


# --------------------------------------------------------------------------- a folder, one set of settings


@pytest.mark.slow
@pytest.mark.parametrize("change,message", [
    ({"seed": 1}, r"seeds = \[0\] there, \[1\] here"),
    ({"backends": Backends("physics", "rendered")}, r"backends.camera = 'analytic' there, 'rendered' here"),
    ({"cfg": CFG.replace(platform={"x": 2.5})}, r"config.platform.x = 7.5 there, 2.5 here"),
])
def test_a_rerun_with_other_settings_refuses_naming_the_first_difference(done, tmp_path, change, message):
    out = copy_run(done, tmp_path)
    before = (out / "fig6.csv").read_bytes()
    with pytest.raises(InputError, match=message) as err:
        tiny(out, **change)
    assert "choose another --out, or add --restart" in str(err.value) and "\n" not in str(err.value)
    assert (out / "fig6.csv").read_bytes() == before  # nothing lost


@pytest.mark.slow
def test_restart_clears_the_old_results_and_labels_only_what_it_ran(done, tmp_path):
    out = copy_run(done, tmp_path)
    (out / "notes.txt").write_text("mine")
    tiny(out, seed=1, restart=True)
    seeds = {line.split(",")[2] for line in (out / "fig6.csv").read_text().splitlines()[1:]}
    assert seeds == {"1"} and not (out / "seed-0").exists()
    assert (out / "notes.txt").read_text() == "mine"  # only the run's own files are removed


def test_the_command_line_refuses_another_run_before_any_work(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "settings.json").write_text(json.dumps({"format": "watermaze-mj run settings", "version": 1,
                                                   "settings": {"command": "reproduce", "seeds": [0]}}))
    t0 = time.perf_counter()
    assert main(["reproduce", "--scale", "quick", "--out", str(out), "--seed", "3", "--no-video"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds a run made with other settings" in err[0] and "--restart" in err[0]
    assert time.perf_counter() - t0 < 10 and sorted(p.name for p in out.iterdir()) == ["settings.json"]


@pytest.mark.slow
def test_results_without_settings_are_refused(done, tmp_path):
    out = copy_run(done, tmp_path)
    (out / "settings.json").unlink()
    with pytest.raises(InputError, match="holds results without a settings.json"):
        tiny(out)


@pytest.mark.slow
def test_a_result_copied_over_another_is_computed_again_with_a_warning(done, tmp_path, capsys):
    out = copy_run(done, tmp_path)
    results = out / "results"
    shutil.copy(results / "graph-30-seed0.json", results / "graph-300-seed0.json")
    (results / "td-300-seed0.json").write_text("{not json")
    (results / "stray.json").write_text("{}")
    (results / "list.json").write_text("[1, 2]")
    capsys.readouterr()
    tiny(out)
    err = capsys.readouterr().err
    assert "graph-300-seed0.json was not made by this task" in err and "computing it again" in err
    assert "td-300-seed0.json was not made by this task" in err
    assert (out / "fig6.csv").read_bytes() == (done / "fig6.csv").read_bytes()  # strays ignored
    assert json.loads((results / "graph-300-seed0.json").read_text())["training_size"] == 300


@pytest.mark.slow
def test_a_checkpoint_copied_over_another_is_retrained(done, tmp_path, capsys):
    out = copy_run(done, tmp_path)
    td = out / "seed-0" / "td"
    shutil.copy(td / "td-30.npz", td / "td-300.npz")
    capsys.readouterr()
    tiny(out)
    assert "td-300.npz was not made by this task" in capsys.readouterr().err
    assert (out / "fig6.csv").read_bytes() == (done / "fig6.csv").read_bytes()


@pytest.mark.slow
def test_a_protocol_folder_of_another_training_size_refuses(tmp_path):
    cfg = Config.default().replace(sofm={"rows": 4, "cols": 4, "train_samples": 300}, graph={"walk_block": 100})
    st = ProtocolSettings(train=200, probe_moves=5)
    kw = {"seeds": 1, "backends": FAST, "workers": 1, "progress": False}
    run_protocol(cfg, "probe", tmp_path, settings=st, **kw)
    with pytest.raises(InputError, match="settings.train = 200 there, 500 here"):
        run_protocol(cfg, "probe", tmp_path, settings=ProtocolSettings(train=500, probe_moves=5), **kw)
    with pytest.raises(InputError, match="command = 'experiment probe' there, 'experiment dmp' here"):
        run_protocol(cfg, "dmp", tmp_path, settings=st, **kw)


# --------------------------------------------------------------------------- user files


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A 4x4 SOFM, transitions and TD checkpoints from the commands; another 4x4 SOFM; a config that
    moves the platform."""
    d = tmp_path_factory.mktemp("made")
    toml = d / "tiny.toml"
    toml.write_text("[sofm]\nrows = 4\ncols = 4\ntrain_samples = 300\n[graph]\nwalk_block = 50\n")
    moved = d / "moved.toml"
    moved.write_text(toml.read_text() + "[platform]\nx = 2.5\ny = 2.0\n")
    steps = d / "steps.toml"  # another world that the SOFM does not see: 0.4 m moves
    steps.write_text(toml.read_text() + "[motion]\nstep = 0.4\n")
    fast = ["--sim", "kinematic", "--camera", "analytic", "--workers", "1", "--config", str(toml)]
    assert main(["collect", "--transitions", "60", "--out", str(d), *fast]) == 0
    assert main(["train-td", "--moves", "30", "--som", str(d / "som.npz"), "--out", str(d), *fast]) == 0
    assert main(["train-sofm", "--camera", "analytic", "--size", "4x4", "--samples", "300", "--seed", "5",
                 "--out", str(d / "other.npz")]) == 0
    assert main(["sample", "--n", "50", "--camera", "analytic", "--out", str(d / "samples.npz")]) == 0
    return d


@pytest.mark.parametrize("args,message", [
    (["evaluate", "--navigator", "td", "--load", "MADE/td-30.npz", "--som", "MADE/other.npz"],
     "td-30.npz' was trained with another SOFM"),
    (["evaluate", "--navigator", "graph", "--load", "MADE/graph.npz", "--som", "MADE/other.npz"],
     "graph.npz' was trained with another SOFM"),
    (["evaluate", "--navigator", "td", "--load", "MADE/td-30.npz", "--som", "MADE/som.npz", "--config",
      "MADE/steps.toml"], "td-30.npz' was trained in another world (motion.step = 0.5 there, 0.4 here)"),
    (["evaluate", "--navigator", "graph", "--transitions", "MADE/transitions.npz", "--som", "MADE/som.npz",
      "--config", "MADE/steps.toml"], "was collected in another world (motion.step = 0.5 there, 0.4 here)"),
    (["evaluate", "--navigator", "graph", "--transitions", "MADE", "--som", "MADE/som.npz"],
     "--transitions 'MADE' is a folder, not a file"),
    (["evaluate", "--navigator", "random", "--som", "MADE/som.npz", "--config", "MADE/moved.toml"],
     "som.npz' was trained on the vectors of another room (platform.x = 7.5 there, 2.5 here)"),
    (["train-sofm", "--data", "MADE/samples.npz", "--config", "MADE/moved.toml", "--out", "OUT.npz"],
     "holds the vectors of another room (platform.x = 7.5 there, 2.5 here)"),
    (["video", "--navigator", "random", "--episodes", "1", "--som", "MADE/som.npz", "--fps", "0",
      "--out", "OUT.mp4"], "argument --fps: expected a positive number, got '0'"),
    (["video", "--navigator", "random", "--episodes", "1", "--som", "MADE/som.npz", "--fps", "nan",
      "--out", "OUT.mp4"], "argument --fps: expected a finite number, got 'nan'"),
    (["video", "--navigator", "random", "--episodes", "1", "--som", "MADE/som.npz", "--fps", "-1",
      "--out", "OUT.mp4"], "argument --fps: expected a positive number, got '-1'"),
    (["video", "--navigator", "random", "--episodes", "1", "--som", "MADE/som.npz", "--fps", "inf",
      "--out", "OUT.mp4"], "argument --fps: expected a finite number, got 'inf'"),
])
def test_user_files_that_do_not_match_are_one_line_and_exit_2(made, tmp_path, capsys, args, message):
    args = [a.replace("MADE", str(made)).replace("OUT", str(tmp_path / "o")) for a in args]
    if args[0] == "evaluate":
        args += ["--out", str(tmp_path / "e"), "--episodes", "2", "--sim", "kinematic", "--camera", "analytic"]
        if "--config" not in args:
            args += ["--config", str(made / "tiny.toml")]
    capsys.readouterr()
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message.replace("MADE", str(made)) in err[0], err


# --------------------------------------------------------------------------- failing disks, odd paths


def error_lines(err: str) -> list[str]:
    """The error lines of stderr (progress bars aside); the error is the last line."""
    lines = [line for line in err.strip().splitlines() if line.startswith("watermaze")]
    assert lines and err.strip().splitlines()[-1] == lines[-1], err
    return lines


def _no_temp_files(folder: Path) -> list[str]:
    return [p.name for p in folder.rglob("*") if ".tmp" in p.name]


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EROFS, errno.EACCES])
def test_a_failing_disk_is_one_line_naming_the_file_and_leaves_no_temp_file(tmp_path, capsys, monkeypatch, code):
    def full(fh, **arrays):
        fh.write(b"partial")
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(np, "savez", full)
    capsys.readouterr()
    assert main(["sample", "--n", "20", "--camera", "analytic", "--out", str(tmp_path / "s.npz")]) == 2
    err = error_lines(capsys.readouterr().err)
    assert len(err) == 1 and "cannot write" in err[0] and "s.npz" in err[0] and os.strerror(code) in err[0]
    assert _no_temp_files(tmp_path) == [] and not (tmp_path / "s.npz").exists()


def test_a_broken_encoder_pipe_leaves_no_video(made, tmp_path, capsys, monkeypatch):
    import imageio.v2 as imageio

    real = imageio.get_writer

    def breaking(*a, **k):
        writer = real(*a, **k)

        def append(frame):
            raise BrokenPipeError(errno.EPIPE, "Broken pipe")

        writer.append_data = append
        return writer

    monkeypatch.setattr(imageio, "get_writer", breaking)
    out = tmp_path / "t.mp4"
    capsys.readouterr()
    assert main(["video", "--navigator", "random", "--episodes", "1", "--som", str(made / "som.npz"), "--sim",
                 "kinematic", "--camera", "analytic", "--config", str(made / "tiny.toml"), "--out", str(out)]) == 2
    err = error_lines(capsys.readouterr().err)
    assert len(err) == 1 and "cannot write" in err[0] and "t.mp4" in err[0]
    assert not out.exists() and _no_temp_files(tmp_path) == []


def test_an_unreadable_config_is_one_line(tmp_path, capsys, monkeypatch):
    from watermaze_mj import config as config_module

    path = tmp_path / "c.toml"
    path.write_text("[platform]\nx = 2.0\n")

    def denied(*a, **k):
        raise PermissionError(errno.EACCES, "Permission denied", str(path))

    monkeypatch.setattr(config_module, "open", denied, raising=False)
    assert main(["render", "--pose", "5", "4", "0", "--out", str(tmp_path / "o"), "--config", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot read" not in err[0] and "cannot be read: Permission denied" in err[0]


@pytest.mark.parametrize("args,message", [
    (["demo", "--config", "DIR", "--out", "OUT"], "is a folder, not a TOML file"),
    (["sample", "--n", "10", "--out", "DIR.npz"], "is a folder; give a file name ending in .npz"),
    (["sample", "--n", "1000000000000", "--out", "OUT.npz"], "needs about 600 TB of memory"),
    (["evaluate", "--navigator", "random", "--episodes", "100000000000", "--out", "OUT"], "of memory"),
    (["table1", "--sizes", "300x300", "--out", "OUT"], "expected ROWSxCOLS of at most 100 each"),
    (["train-sofm", "--size", "2000x2000", "--out", "OUT.npz"], "expected ROWSxCOLS of at most 100 each"),
])
def test_odd_paths_and_impossible_sizes_are_refused_before_work(tmp_path, capsys, args, message):
    (tmp_path / "d").mkdir()
    (tmp_path / "d.npz").mkdir()
    args = [a.replace("DIR", str(tmp_path / "d")).replace("OUT", str(tmp_path / "o")) for a in args]
    t0 = time.perf_counter()
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert time.perf_counter() - t0 < 10


# --------------------------------------------------------------------------- the config: no hang


@pytest.mark.parametrize("overrides,message", [
    ({"start": {"wall_margin": 3.9}, "platform": {"x": 5.0, "y": 4.0, "radius": 1.2}},
     "'start.wall_margin' = 3.9 leaves a start region (3.9..6.1 x 3.9..4.1 m) that the platform"),
    ({"rangefinder": {"rays": 100000}}, "config key 'rangefinder.rays' must be in 3..360, got 100000"),
    ({"panels": {"north": {"centres": [1.0, 1.5, 5.0, 7.1, 9.0]}}},
     "panels 0 and 1 overlap (0.7 to 1.3 m and 0.9 to 2.1 m)"),
])
def test_impossible_set_ups_fail_at_load(overrides, message):
    with pytest.raises(InputError) as err:
        Config.default().replace(**overrides)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_a_bug_is_not_dressed_up_as_bad_input(tmp_path, monkeypatch):
    """Only bad input is exit 2: an exception the command does not expect propagates (the interpreter
    then prints its traceback and exits with 1)."""
    from watermaze_mj import cli

    cli.build_parser()  # loads the commands
    help_, fn = cli.COMMANDS["render"]

    def buggy(args):
        return {}["missing"]

    buggy.configure = fn.configure
    monkeypatch.setitem(cli.COMMANDS, "render", (help_, buggy))
    with pytest.raises(KeyError, match="missing"):
        main(["render", "--pose", "5", "4", "0", "--out", str(tmp_path)])


def test_intervals_stay_within_what_is_possible_and_are_absent_below_two_samples():
    assert mean_interval([50.0, 50.0, 49.0], low=0.0, high=50.0)[2] == 50.0
    assert mean_interval([0.0, 0.0, 1.0], low=0.0, high=50.0)[1] == 0.0
    assert mean_interval([12.0]) == (12.0, None, None)


# --------------------------------------------------------------------------- workers die with their parent

@pytest.mark.slow
def test_the_pool_asks_the_kernel_to_kill_workers_with_their_parent():
    """(the mechanism tests/test_reproduce.py's SIGKILL of a run relies on: a worker whose parent is gone
    exits at once)"""
    from watermaze_mj.infra.pool import die_with_parent

    code = ("import os, sys; sys.path.insert(0, os.getcwd()); from watermaze_mj.infra.pool import "
            "die_with_parent; die_with_parent(1)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=60)
    assert res.returncode == 1  # "parent" 1 is not its parent, so it is taken for dead: the worker exits
    assert callable(die_with_parent)

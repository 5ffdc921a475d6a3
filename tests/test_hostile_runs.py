"""Hostile runs (issue 24, items 0 and 3): two runs into one folder, a Ray cluster that is not
there, a navigator command into a folder of the user's files, and the mode of every output. SIGTERM to a
run: tests/test_reproduce.py, where one run is stopped by SIGINT, SIGTERM and SIGKILL and resumed."""

import importlib.util
import json
import os
import socket
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import RL_WORKER

from watermaze_mj.cli import main
from watermaze_mj.infra import runfolder

FAST = ["--sim", "kinematic", "--camera", "analytic"]
RL = [pytest.mark.slow, RL_WORKER]
"""A command that imports torch (conftest.RL_WORKER)."""


def _listing(folder: Path) -> dict[str, int]:
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns for p in sorted(folder.rglob("*"))}


def _stderr_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


# --------------------------------------------------------------------------- the run folder's lock

HOLDER = ("import fcntl, os, sys; fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT); fcntl.flock(fd, fcntl.LOCK_EX); "
          "os.write(fd, str(os.getpid()).encode()); print('held', flush=True); sys.stdin.read()")
"""Another run holding a folder's lock, as :func:`watermaze_mj.infra.runfolder.locked` does (flock, pid)."""


@pytest.fixture
def held(tmp_path):
    """A run folder whose lock another process holds: (folder, that process)."""
    out = tmp_path / "run"
    out.mkdir()
    proc = subprocess.Popen([sys.executable, "-c", HOLDER, str(out / runfolder.LOCK_FILE)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    yield out, proc
    proc.kill()
    proc.wait()


@pytest.mark.parametrize("command", [["reproduce", *FAST], ["experiment", "probe", *FAST],
                                     ["experiment", "sensitivity"]], ids=["reproduce", "probe", "sensitivity"])
def test_a_second_run_into_a_folder_in_use_is_refused_naming_the_first_process(held, command, capsys):
    out, proc = held
    before = _listing(out)
    assert main([*command, "--out", str(out)]) == 2
    assert _stderr_line(capsys) == (f"watermaze: error: --out {str(out)!r} is in use by another run (process "
                                    f"{proc.pid}); wait for it to end, or choose another --out")
    assert _listing(out) == before  # nothing written, the other run's lock left as it is


def test_a_lock_left_by_a_killed_run_is_taken_over_with_one_line_and_released(held, capsys):
    out, proc = held
    proc.kill()  # SIGKILL: no cleanup; the kernel releases the flock, the file stays with its pid
    proc.wait()
    with runfolder.locked(out):
        assert (out / runfolder.LOCK_FILE).read_text().strip() == str(os.getpid())
        with runfolder.locked(out):  # reentrant within a process (a pipeline inside another)
            pass
        assert (out / runfolder.LOCK_FILE).exists()
    assert _stderr_line(capsys) == (f"watermaze: warning: took over the lock {str(out / runfolder.LOCK_FILE)!r} "
                                    f"left by process {proc.pid}, which ended without releasing it")
    assert list(out.iterdir()) == []


def test_the_lock_is_released_when_the_run_fails(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with runfolder.locked(tmp_path):
            raise KeyboardInterrupt  # Ctrl-C; SIGTERM is the same exception's subclass (watermaze_mj/cli.py)
    assert list(tmp_path.iterdir()) == []
    assert runfolder._HELD == {}


# --------------------------------------------------------------------------- Ray


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_ray_address_without_executor_ray_is_refused(tmp_path, capsys):
    assert main(["reproduce", "--ray-address", "127.0.0.1:6379", "--out", str(tmp_path / "run")]) == 2
    assert _stderr_line(capsys) == "watermaze: error: --ray-address goes with --executor ray, not --executor local"
    assert list(tmp_path.iterdir()) == []


def test_a_ray_cluster_that_is_not_there_is_one_line_and_exit_1_within_seconds(tmp_path, capsys):
    if importlib.util.find_spec("ray") is None:  # not imported: the refusal comes before Ray is
        pytest.skip("needs Ray (the [ray] extra)")
    address = f"127.0.0.1:{_closed_port()}"
    t0 = time.perf_counter()
    assert main(["reproduce", *FAST, "--executor", "ray", "--ray-address", address, "--out", str(tmp_path / "r")]) == 1
    assert time.perf_counter() - t0 < 30
    assert _stderr_line(capsys) == (f"watermaze: error: --ray-address {address!r}: no Ray cluster at {address} "
                                    "(Connection refused); start one (ray start --head), or leave out --ray-address "
                                    "for a local Ray")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- files a command did not make


def _contents(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _a_map(side: int):
    import numpy as np
    from watermaze_mj.experiments.maps import fit_sofm

    return fit_sofm(np.random.default_rng(0).random((60, 54)), (side, side), 0)


@pytest.fixture
def users_map(tmp_path):
    """A folder holding the user's own 8 x 8 map as som.npz, and a TD navigator file for ``--load`` (its
    header is read before anything is made; the refusal comes before the navigator itself is loaded)."""
    from navigation import TDNavigator

    out = tmp_path / "out"
    out.mkdir()
    _a_map(8).save(out / "som.npz")
    TDNavigator(64).save(str(tmp_path / "nav.npz"))
    return out


@pytest.mark.parametrize("command", [
    ["evaluate", "--navigator", "td", "--load", "NAV"],
    ["video", "--navigator", "td", "--load", "NAV", "--episodes", "1"],
    pytest.param(["train-rl", "--algo", "ppo-node", "--steps", "10"], marks=RL)],
    ids=["evaluate", "video", "train-rl"])
def test_without_som_the_users_som_npz_is_refused_not_replaced(users_map, command, capsys):
    if command[0] == "train-rl":
        pytest.importorskip("stable_baselines3")
    out, before = users_map, _contents(users_map)
    command = [str(users_map.parent / "nav.npz") if a == "NAV" else a for a in command]
    target = str(out / "v.gif") if command[0] == "video" else str(out)
    assert main([*command, *FAST, "--out", target]) == 2
    path = str(out / "som.npz")
    assert _stderr_line(capsys) == (f"watermaze: error: {path!r} exists and is not the map this command would "
                                    f"train (it records other settings, or none); pass --som {path!r} to use it, "
                                    "or choose another --out")
    assert _contents(out) == before


@pytest.mark.parametrize("command, name", [
    (["evaluate", "--navigator", "random"], "evaluate-random.json"),
    (["evaluate", "--navigator", "random"], "episodes-random.csv"),
    pytest.param(["train-rl", "--algo", "ppo", "--steps", "10"], "ppo-10.npz", marks=RL),
    pytest.param(["train-rl", "--algo", "ppo", "--steps", "10"], "train-rl.json", marks=RL),
    (["collect", "--transitions", "10"], "walks.csv"),
    (["train-td", "--moves", "10"], "training.csv")])
def test_an_output_the_command_did_not_make_is_refused_before_anything_is_computed(tmp_path, command, name, capsys):
    if command[0] == "train-rl":
        pytest.importorskip("stable_baselines3")
    (tmp_path / name).write_text("the user's\n")
    before = _contents(tmp_path)
    assert main([*command, *FAST, "--out", str(tmp_path)]) == 2
    record = {"evaluate": "evaluate-random.json", "train-rl": "train-rl.json", "collect": "collect.json",
              "train-td": "train-td.json"}[command[0]]
    assert _stderr_line(capsys) == (
        f"watermaze: error: {str(tmp_path / name)!r} exists and is not an output of `watermaze {command[0]}` in this "
        f"folder (no {record} of it names the file); move it away, or choose another --out")
    assert _contents(tmp_path) == before


def test_an_existing_video_file_is_refused(tmp_path, capsys):
    (tmp_path / "trial.gif").write_bytes(b"GIF89a the user's")
    assert main(["video", "--navigator", "random", "--episodes", "1", *FAST, "--out", str(tmp_path / "trial.gif")]) == 2
    assert _stderr_line(capsys) == (f"watermaze: error: --out {str(tmp_path / 'trial.gif')!r} exists; move it "
                                    "away, or give another file name")
    assert _contents(tmp_path) == {"trial.gif": b"GIF89a the user's"}


SMALL_MAP = ["--set", "sofm.rows=4", "--set", "sofm.cols=4", "--set", "sofm.train_samples=300",
             "--set", "graph.walk_block=20"]


@pytest.mark.slow
def test_a_rerun_replaces_its_own_outputs_and_reuses_its_own_map(tmp_path, capsys):
    old = os.umask(0o027)  # and every output gets the umask's mode, som.npz too (issue 24: it was 0600)
    try:
        for _ in range(2):
            assert main(["collect", "--transitions", "20", *FAST, *SMALL_MAP, "--workers", "1",
                         "--out", str(tmp_path)]) == 0
            assert main(["evaluate", "--navigator", "graph", "--transitions", str(tmp_path / "transitions.npz"),
                         "--episodes", "2", *FAST, *SMALL_MAP, "--workers", "1", "--out", str(tmp_path)]) == 0
            made = _contents(tmp_path)
    finally:
        os.umask(old)
    out = capsys.readouterr().out
    assert out.count(f"wrote {tmp_path / 'som.npz'}") == 1 and out.count(f"reused {tmp_path / 'som.npz'}") == 3
    assert sorted(made) == ["collect.json", "episodes-graph.csv", "evaluate-graph.json", "graph.npz", "som.npz",
                            "transitions.npz", "walks.csv"]
    record = json.loads((tmp_path / "evaluate-graph.json").read_text())
    assert record["command"] == "evaluate" and record["files"] == ["episodes-graph.csv"]
    assert {p.name: stat.S_IMODE(p.stat().st_mode) for p in tmp_path.iterdir()} == {n: 0o640 for n in made}


def test_every_atomic_write_gets_the_umasks_mode(tmp_path):
    from watermaze_mj import io

    old = os.umask(0o002)
    try:
        _a_map(3).save(tmp_path / "som.npz")
        io.write_json(tmp_path / "a.json", {"x": 1})
        io.write_artifact(tmp_path / "b.npz", "test", 1, {}, {"w": __import__("numpy").zeros(2)})
    finally:
        os.umask(old)
    assert {p.name: stat.S_IMODE(p.stat().st_mode) for p in tmp_path.iterdir()} == \
        {"som.npz": 0o664, "a.json": 0o664, "b.npz": 0o664}

"""`watermaze reproduce`: outputs, resume after SIGINT / SIGKILL, and the same results on Ray."""

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from watermaze_mj import Config
from watermaze_mj.infra import runfolder
from watermaze_mj.infra.pool import BLAS_THREAD_VARIABLES
from watermaze_mj.maze import FAST, Backends
from watermaze_mj.pipelines.reproduce import Scale, reproduce

from conftest import made_once

TINY = Scale(sizes=(0, 30, 300), episodes=8, table1_vectors=1500, table1_sizes=((4, 4), (8, 8), (20, 20)),
             video_episodes=1)
OVERRIDES = {"sofm": {"train_samples": 1500}, "graph": {"walk_block": 100}}
TINY_TOML = """\
[sofm]
train_samples = 1500
[graph]
walk_block = 100
[scale.quick]
sizes = [0, 30, 300]
episodes = 8
"""
"""The tiny run as a config for the command line (``--scale quick`` shrunk to :data:`TINY`): seed 0 of it,
interrupted and resumed, writes the clean run's seed-0 rows (:func:`seed0_lines`)."""
FAST_ARGS = ["--sim", "kinematic", "--camera", "analytic"]


def tiny_cfg():
    return Config.default().replace(**OVERRIDES)


def run_tiny(out, **kw):
    return reproduce(tiny_cfg(), TINY, out, backends=FAST, progress=False,
                     **{"seeds": 2, "workers": 2, "video": False, "table1": False, **kw})


@pytest.fixture(scope="session")
def clean(tmp_path_factory, request):
    """The clean run, made once for the session and shared by both xdist workers (conftest.made_once),
    so that the interrupted run and the Ray run, each compared with it, can run on different workers. It
    runs its tasks in this process, the interrupted run in a pool of two and the Ray run on Ray: each
    seed's results are the same wherever its tasks run."""
    return made_once(tmp_path_factory, request, "reproduce-clean", lambda out: run_tiny(out, workers=1))


def rows(path):
    return list(csv.DictReader(open(path)))


def seed0_lines(path) -> list[str]:
    """The header and the seed-0 rows of a fig6.csv: what a one-seed run of seed 0 writes (each seed has
    its own random streams, so its results do not depend on how many seeds run)."""
    lines = Path(path).read_text().splitlines()
    return [lines[0]] + [r for r in lines[1:] if r.split(",")[2] == "0"]


@pytest.mark.slow
def test_fig6_csv_has_every_method_size_and_seed(clean):
    r = rows(clean / "fig6.csv")
    assert list(r[0]) == ["method", "training_size", "seed", "mean_moves", "success_rate", "episodes", "ci_low", "ci_high"]
    keys = {(x["method"], int(x["training_size"]), int(x["seed"])) for x in r}
    want = {(m, n, s) for m in ("graph", "td", "hybrid", "mdp") for n in TINY.sizes for s in (0, 1)} | \
        {(m, 0, s) for m in ("random", "oracle") for s in (0, 1)}
    assert keys == want
    for x in r:
        assert 1 <= float(x["mean_moves"]) <= 50 and int(x["episodes"]) == 8
    report = (clean / "report.md").read_text()
    assert "The paper's claims" in report and "fig6.png" in report
    assert "## The hybrid navigator" in report and "## Search strategies by training size" in report
    # two seeds: every comparison of the three claims tested, one row each (claim 1: two, 2: one, 3: none)
    comparisons = rows(clean / "comparisons.csv")
    assert [(x["claim"], x["size"], x["a"], x["b"], x["test"]) for x in comparisons] == [
        ("1", "0", "graph", "random", "TOST +-1"), ("1", "0", "td", "random", "TOST +-1")]
    assert all(x["seeds"] == "2" and x["verdict"] in ("held", "not held", "not distinguishable") for x in comparisons)
    assert "| 1 | 0 | graph - random |" in report
    shares = {}
    for x in rows(clean / "strategies.csv"):
        key = (x["method"], int(x["training_size"]), int(x["seed"]))
        shares[key] = shares.get(key, 0.0) + float(x["share"])
        assert int(x["episodes"]) == 8
    assert set(shares) == keys and all(abs(v - 1) < 1e-6 for v in shares.values())
    run = json.loads((clean / "run.json").read_text())
    assert run["seeds"] == [0, 1] and "mujoco" in run["versions"] and "training + evaluation" in run["timings_s"]


@pytest.mark.slow
def test_rerun_skips_what_is_done(clean, tmp_path):
    out = tmp_path / "run"  # a copy: the clean run is shared with other tests, and a copy resumes the same
    shutil.copytree(clean, out)
    before = {p.name: p.stat().st_mtime_ns for p in (out / "results").glob("*.json")}
    run_tiny(out)
    after = {p.name: p.stat().st_mtime_ns for p in (out / "results").glob("*.json")}
    assert before == after


def _sigint_default() -> None:
    """In the child: SIGINT at its default, so that Python installs its KeyboardInterrupt handler (it keeps
    an inherited SIG_IGN, and something earlier in the same test worker can leave SIGINT ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _group(pgid: int) -> list[int]:
    """The processes of process group ``pgid`` (/proc), zombies left out."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            out.append(int(stat.parent.name))
    return out


def _start_and_wait(cmd, out, results: int, workers: bool) -> subprocess.Popen:
    """The run started in a process group of its own, once ``results`` result files are on disk (and, with
    ``workers``, its two pool workers are up): what the signal will interrupt."""
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=_sigint_default)
    deadline = time.time() + 120
    while time.time() < deadline and (len(list((out / "results").glob("*.json"))) < results
                                      or (workers and len(_group(proc.pid)) < 3)):
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    return proc


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_run_stopped_by_sigint_sigterm_and_sigkill_resumes_to_the_same_csv(clean, tmp_path):
    """One command-line run stopped three ways, each time after progress and before the end, then run to
    its end in one process (a resume need not have the cores of the run it resumes); its fig6.csv is the
    clean run's seed-0 rows, and nothing written before the last rerun is made again:

    - SIGINT (Ctrl-C): a non-zero exit, whatever is on disk is whole;
    - SIGTERM (``kill PID``, a scheduler's stop): exit 143 with one line on stderr, no traceback, no leaked
      semaphore, the folder's lock released (issue 24);
    - SIGKILL of the main process alone (the workers are not signalled): no process of the run outlives it
      by more than 5 s (infra/pool.die_with_parent), and the lock left behind is taken over."""
    (tmp_path / "tiny.toml").write_text(TINY_TOML)
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "watermaze_mj.cli", "reproduce", "--scale", "quick", "--config",
           str(tmp_path / "tiny.toml"), *FAST_ARGS, "--workers", "2", "--no-video", "--no-table1", "--out", str(out)]
    total = len(seed0_lines(clean / "fig6.csv")) - 1
    done = 0
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        proc = _start_and_wait(cmd, out, done + (2 if sig == signal.SIGKILL else 3), sig == signal.SIGKILL)
        proc.send_signal(sig)  # the main process alone
        err = proc.communicate(timeout=60)[1]
        if sig == signal.SIGTERM:
            lines = [line for line in err.replace("\r", "\n").splitlines() if line.strip() and "%|" not in line]
            assert proc.returncode == 143
            assert lines == ["watermaze: terminated (SIGTERM); results written so far are kept and a rerun resumes"]
            assert "leaked semaphore" not in err and "Traceback" not in err
            assert not (out / runfolder.LOCK_FILE).exists()
        if sig == signal.SIGKILL:
            deadline = time.time() + 5  # the workers have 5 s to notice and exit
            while _group(proc.pid) and time.time() < deadline:
                time.sleep(0.1)
            left = _group(proc.pid)
            for pid in left:  # do not leave them running, whatever the verdict
                os.kill(pid, signal.SIGKILL)
            assert left == []
        results = list((out / "results").glob("*.json"))
        assert proc.returncode != 0 and not (out / "fig6.csv").exists()  # the signal landed mid-run ...
        assert done + 2 <= len(results) < total  # ... after progress, before the end
        for f in results:  # whatever is on disk is whole
            json.loads(f.read_text())
        done = len(results)
    kept = {p.name: p.stat().st_mtime_ns for p in (out / "results").glob("*.json")}
    w = cmd.index("--workers")
    rerun = subprocess.run([*cmd[:w], "--workers", "1", *cmd[w + 2:]],  # the rest in one process: any cores resume
                           capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr[-2000:]
    assert {n: (out / "results" / n).stat().st_mtime_ns for n in kept} == kept  # resumed: nothing made again
    assert (out / "fig6.csv").read_text().splitlines() == seed0_lines(clean / "fig6.csv")
    assert not (out / runfolder.LOCK_FILE).exists()


def _blas_variables() -> dict:
    """In a Ray worker: its BLAS thread variables."""
    return {v: os.environ.get(v) for v in BLAS_THREAD_VARIABLES}


@pytest.mark.slow
def test_ray_gives_the_same_results_as_the_local_pool(clean, tmp_path, ray_cluster):
    """Seed 0 alone on Ray, with the graph and mdp navigators (the walks, the map and their evaluations go
    through Ray's tasks; TD's training, the tiny run's longest task, is left out), gives the clean two-seed
    local run's rows of those methods and the baselines, byte for byte: the same results on Ray, and a
    seed's results independent of how many seeds and which other methods run (each has its own streams)."""
    # a local Ray's workers inherit one BLAS thread each from the environment (infra/executor._init_ray)
    assert ray_cluster.get(ray_cluster.remote(_blas_variables).remote()) == {v: "1" for v in BLAS_THREAD_VARIABLES}
    out = tmp_path / "ray"
    methods = ("graph", "mdp")
    run_tiny(out, executor="ray", seeds=1, methods=methods)
    want = [r for r in seed0_lines(clean / "fig6.csv") if r.split(",")[0] in (*methods, "random", "oracle", "method")]
    assert len(want) == 1 + 2 * len(TINY.sizes) + 2
    assert (out / "fig6.csv").read_text().splitlines() == want


def test_bad_choices_name_the_argument(tmp_path):
    with pytest.raises(ValueError, match="unknown scale 'huge'; choose from 'quick', 'paper'"):
        reproduce(tiny_cfg(), "huge", tmp_path)
    with pytest.raises(ValueError, match="unknown sim 'warp'"):
        reproduce(tiny_cfg(), TINY, tmp_path, backends=Backends(sim="warp"))


@pytest.mark.slow
def test_maps_equal_the_navigation_commands_map(clean):
    from perception.sofm import SOFM
    from watermaze_mj.experiments.maps import train_sofm

    ours = SOFM.load(clean / "seed-0" / "som.npz")
    theirs = train_sofm(tiny_cfg(), 0, "analytic")
    assert (ours.weights == theirs.weights).all()


@pytest.mark.parametrize("scale,seeds", [("paper", list(range(20))), ("quick", [0])])
def test_the_paper_scale_runs_20_seeds_unless_told(tmp_path, monkeypatch, scale, seeds):
    """The power the claims need by default at the paper scale; quick stays one seed."""
    import watermaze_mj.pipelines.reproduce as pipeline

    class Seen(Exception):
        pass

    def settings(cfg, sc, seed_list, backends, methods):
        raise Seen(seed_list)

    monkeypatch.setattr(pipeline, "run_settings", settings)
    with pytest.raises(Seen) as seen:
        reproduce(tiny_cfg(), scale, tmp_path / "out", backends=FAST, progress=False)
    assert seen.value.args[0] == seeds
    with pytest.raises(Seen) as seen:
        reproduce(tiny_cfg(), scale, tmp_path / "out", seeds=3, seed=5, backends=FAST, progress=False)
    assert seen.value.args[0] == [5, 6, 7]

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
from watermaze_mj.maze import FAST, Backends
from watermaze_mj.pipelines.reproduce import Scale, reproduce

from conftest import made_once

TINY = Scale(sizes=(0, 30, 300), episodes=8, table1_vectors=1500, table1_sizes=((4, 4), (8, 8), (20, 20)),
             video_episodes=1)
OVERRIDES = {"sofm": {"train_samples": 1500}, "graph": {"walk_block": 100}}
RUN = ("import sys; from pathlib import Path; from watermaze_mj import Config; "
       "from watermaze_mj.maze import FAST; from watermaze_mj.pipelines.reproduce import Scale, reproduce; "
       f"reproduce(Config.default().replace(**{OVERRIDES!r}), Scale(**{{**{TINY.__dict__!r}}}), Path(sys.argv[1]), "
       "seeds=1, backends=FAST, workers=2, video=False, table1=False, progress=False)")
"""Seed 0 of the tiny run in a process of its own (the interrupted run): its fig6.csv is the clean run's
seed-0 rows (:func:`seed0_lines`)."""


def tiny_cfg():
    return Config.default().replace(**OVERRIDES)


def run_tiny(out, **kw):
    return reproduce(tiny_cfg(), TINY, out, backends=FAST, workers=2, progress=False,
                     **{"seeds": 2, "video": False, "table1": False, **kw})


@pytest.fixture(scope="session")
def clean(tmp_path_factory, request):
    """The clean run, made once for the session and shared by both xdist workers (conftest.made_once),
    so that the interrupted run and the Ray run, each compared with it, can run on different workers."""
    return made_once(tmp_path_factory, request, "reproduce-clean", run_tiny)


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


@pytest.mark.slow
def test_a_run_interrupted_by_sigint_and_then_by_sigkill_resumes_to_the_same_csv(clean, tmp_path):
    out = tmp_path / "run"
    done = 0
    for sig in (signal.SIGINT, signal.SIGKILL):
        proc = subprocess.Popen([sys.executable, "-c", RUN, str(out)], stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, start_new_session=True, preexec_fn=_sigint_default)
        deadline = time.time() + 120
        while time.time() < deadline and len(list((out / "results").glob("*.json"))) < done + 3:
            time.sleep(0.05)
        assert proc.poll() is None, "the run ended before it could be interrupted"
        if sig == signal.SIGKILL:
            os.killpg(proc.pid, sig)  # the whole group: no cleanup anywhere
        else:
            proc.send_signal(sig)
        proc.wait(timeout=60)
        results = list((out / "results").glob("*.json"))
        assert proc.returncode != 0 and not (out / "fig6.csv").exists()  # the signal landed mid-run ...
        assert done + 3 <= len(results) < len(seed0_lines(clean / "fig6.csv")) - 1  # after progress, before the end
        for f in results:  # whatever is on disk is whole
            json.loads(f.read_text())
        done = len(results)
    subprocess.run([sys.executable, "-c", RUN, str(out)], check=True, capture_output=True, timeout=300)
    assert (out / "fig6.csv").read_text().splitlines() == seed0_lines(clean / "fig6.csv")


@pytest.mark.slow
def test_ray_gives_the_same_results_as_the_local_pool(clean, tmp_path, ray_cluster):
    """Seed 0 alone on Ray gives the clean two-seed local run's seed-0 rows, byte for byte: the same
    results on Ray, and a seed's results independent of how many seeds run (each has its own streams)."""
    out = tmp_path / "ray"
    run_tiny(out, executor="ray", seeds=1)
    assert (out / "fig6.csv").read_text().splitlines() == seed0_lines(clean / "fig6.csv")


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

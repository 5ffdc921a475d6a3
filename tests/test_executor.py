"""The task executor: dependencies between tasks, on every executor, and bad task lists."""

import json
import os
import sys
import time
from pathlib import Path

import pytest

from watermaze_mj.infra import pool
from watermaze_mj.infra.executor import Task, run_tasks
from watermaze_mj.io import write_json


def stamp(out: str, reads: list[str], pause: float = 0.0) -> None:
    """A task: fails unless the files it reads exist; writes its finish time and what it read."""
    time.sleep(pause)
    seen = [json.loads(Path(p).read_text())["key"] for p in reads]  # FileNotFoundError if run too early
    write_json(out, {"key": Path(out).stem, "read": seen, "t": time.time()})


def chain(tmp_path, n=4):
    """a0 <- a1 <- ... (each waits for the one before, the first is slow) and a free task b."""
    tasks = []
    for i in range(n):
        out = str(tmp_path / f"a{i}.json")
        reads = [str(tmp_path / f"a{i - 1}.json")] if i else []
        tasks.append(Task(f"a{i}", f"{__name__}:stamp", out, {"out": out, "reads": reads, "pause": 0.3 if i == 0 else 0},
                          after=(f"a{i - 1}",) if i else ()))
    # listed first but waiting for the last: runs last
    out = str(tmp_path / "z.json")
    tasks.insert(0, Task("z", f"{__name__}:stamp", out, {"out": out, "reads": [str(tmp_path / f"a{n - 1}.json")]},
                         after=(f"a{n - 1}",)))
    return tasks


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_a_task_starts_only_after_the_tasks_it_waits_for(tmp_path, workers):
    """On the local pool; on Ray, tests/test_reproduce.py runs a whole reproduction, whose evaluations
    read the files of the training tasks they wait for."""
    tasks = chain(tmp_path)
    ran = run_tasks(tasks, executor="local", workers=workers, progress=False)
    assert {t.key for t in ran} == {"z", "a0", "a1", "a2", "a3"}
    t = {k: json.loads((tmp_path / f"{k}.json").read_text())["t"] for k in ("a0", "a1", "a2", "a3", "z")}
    assert t["a0"] <= t["a1"] <= t["a2"] <= t["a3"] <= t["z"]


@pytest.mark.slow
def test_a_dependency_done_earlier_is_not_waited_for(tmp_path):
    tasks = chain(tmp_path)
    run_tasks([t for t in tasks if t.key in ("a0", "a1")], workers=1, progress=False)
    ran = run_tasks(tasks, workers=2, progress=False)
    assert {t.key for t in ran} == {"z", "a2", "a3"}


def test_bad_task_lists_say_what_is_wrong(tmp_path):
    a = Task("a", f"{__name__}:stamp", str(tmp_path / "a.json"), after=("b",))
    b = Task("b", f"{__name__}:stamp", str(tmp_path / "b.json"), after=("a",))
    with pytest.raises(ValueError, match="task 'a' waits for 'c', which is not one of the tasks"):
        run_tasks([Task("a", "m:f", "x", after=("c",))], progress=False)
    with pytest.raises(ValueError, match=r"tasks wait for each other in a cycle: \['a', 'b'\]"):
        run_tasks([a, b], progress=False)
    with pytest.raises(ValueError, match=r"task keys must be unique, got \['a'\]"):
        run_tasks([a, a], progress=False)


@pytest.mark.slow
def test_a_failed_task_ends_the_running_ones_at_once(tmp_path):
    """After an error (or Ctrl-C) no worker is left running a task: otherwise the interpreter's exit
    waits for each running task to finish, minutes for a training run."""
    import multiprocessing as mp

    slow, bad = str(tmp_path / "slow.json"), str(tmp_path / "bad.json")
    tasks = [Task("slow", f"{__name__}:stamp", slow, {"out": slow, "reads": [], "pause": 60}),
             Task("bad", f"{__name__}:stamp", bad, {"out": bad, "reads": [str(tmp_path / "missing.json")]})]
    t0 = time.perf_counter()
    with pytest.raises(FileNotFoundError):
        run_tasks(tasks, executor="local", workers=2, progress=False)
    while mp.active_children() and time.perf_counter() - t0 < 30:  # a terminated worker may take a moment
        time.sleep(0.05)  # to exit on a loaded machine; the 60 s task is what must not be waited for
    assert mp.active_children() == [] and time.perf_counter() - t0 < 30
    assert not Path(slow).exists()


BLAS_PROBE = """
import json, sys
import numpy
from threadpoolctl import threadpool_info
from watermaze_mj.infra.pool import blas_threads_here
limited = blas_threads_here(int(sys.argv[1]))
import scipy.linalg, scipy.spatial  # BLAS libraries loaded afterwards read the variables it set
print(json.dumps({"limited": limited, "threads": sorted({i["num_threads"] for i in threadpool_info()
                                                         if i["user_api"] == "blas"})}))
"""


@pytest.mark.parametrize("user", [None, "2"])
def test_blas_threads_are_the_runs_cores_and_one_in_its_processes_unless_the_user_chose(user):
    """Runs side by side (a sweep, one process per seed) each with a BLAS thread per core fight over the
    cores (benchmarks/bench_blas_threads.py): the run's one thread here (its --workers 1), one in the
    processes it starts, unless OPENBLAS_NUM_THREADS (or OMP_/MKL_) is set, which then stands."""
    import subprocess

    env = {k: v for k, v in os.environ.items() if k not in pool.BLAS_THREAD_VARIABLES}
    if user is not None:
        env["OPENBLAS_NUM_THREADS"] = user
    r = subprocess.run([sys.executable, "-c", BLAS_PROBE, "1"], env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert got == ({"limited": True, "threads": [1]} if user is None else {"limited": False, "threads": [2]})


def test_a_command_sets_its_workers_blas_threads_before_it_runs_and_help_sets_none(monkeypatch, tmp_path):
    from watermaze_mj import cli
    from watermaze_mj.infra import pool as pool_module

    calls = []
    monkeypatch.setattr(cli, "blas_threads_here", lambda n: calls.append(n) or True)
    assert cli.main([]) == 2 and calls == []  # no command: the help, nothing set
    assert cli.main(["experiment", "maze", "--out", str(tmp_path)]) == 2 and calls == []  # refused by the parser
    missing = tmp_path / "missing.toml"  # a command: set before it runs (here, to fail at its config)
    for extra, want in ((["--workers", "3"], 3), ([], pool_module.default_workers())):
        assert cli.main(["reproduce", "--config", str(missing), *extra, "--out", str(tmp_path / "x")]) == 2
        assert calls.pop() == want
    assert cli.main(["demo", "--config", str(missing), "--out", str(tmp_path / "d")]) == 2 and calls == [1]

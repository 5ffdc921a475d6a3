"""Run independent tasks on a local process pool or a Ray cluster, resumably.

A :class:`Task` names a module-level function, its keyword arguments (plain
values) and the file it produces. The function writes that file itself,
atomically (:func:`atomic_write_json`, :func:`atomic_save_npz`), so a file
on disk is always whole; :func:`run_tasks` skips tasks whose file exists.
An interrupted run therefore loses at most the tasks in flight, and a rerun
resumes. Results depend only on each task's arguments (seeds included), so
every executor and every number of workers gives the same files.
"""

from __future__ import annotations

import importlib
import json
import multiprocessing as mp
import os
import signal
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np
from tqdm import tqdm

EXECUTORS = ("local", "ray")


@dataclass(frozen=True)
class Task:
    """``fn`` is ``"package.module:function"``; it is called as ``fn(**kwargs)`` and must write ``out``."""

    key: str
    fn: str
    out: str
    kwargs: dict[str, Any] = field(default_factory=dict)

    def done(self) -> bool:
        return Path(self.out).exists()


def call(fn: str, kwargs: dict[str, Any]) -> Any:
    """Import ``package.module:function`` and call it (what a worker runs)."""
    module, name = fn.split(":")
    return getattr(importlib.import_module(module), name)(**kwargs)


def _ignore_sigint() -> None:  # workers leave Ctrl-C to the parent
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_tasks(tasks: Iterable[Task], executor: str = "local", workers: int | None = None,
              ray_address: str | None = None, desc: str = "tasks", progress: bool = True) -> list[Task]:
    """Run the tasks not yet done; return the ones that ran. Raises the first task error."""
    if executor not in EXECUTORS:
        raise ValueError(f"unknown executor {executor!r}; choose from {', '.join(map(repr, EXECUTORS))}")
    tasks = list(tasks)
    todo = [t for t in tasks if not t.done()]
    if not todo:
        return []
    workers = max(1, min(workers or os.cpu_count() or 1, len(todo)))
    bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), desc=desc, unit="task", disable=not progress)
    try:
        if executor == "ray":
            _run_ray(todo, workers, ray_address, bar)
        elif workers == 1:
            for t in todo:
                call(t.fn, t.kwargs)
                bar.update()
        else:
            _run_local(todo, workers, bar)
    finally:
        bar.close()
    return todo


def _run_local(todo: list[Task], workers: int, bar) -> None:
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"), initializer=_ignore_sigint)
    try:
        pending = {pool.submit(call, t.fn, t.kwargs) for t in todo}
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                f.result()
                bar.update()
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


def _run_ray(todo: list[Task], workers: int, address: str | None, bar) -> None:
    try:
        import ray
    except ImportError:
        raise ValueError("executor 'ray' needs Ray: pip install 'watermaze-mj[ray]'") from None
    started = not ray.is_initialized()
    if started:
        kwargs = {"address": address} if address else {"num_cpus": workers}
        ray.init(include_dashboard=False, log_to_driver=False, ignore_reinit_error=True, **kwargs)
    pending: list = []
    try:
        remote = ray.remote(num_cpus=1)(call)
        pending = [remote.remote(t.fn, t.kwargs) for t in todo]
        while pending:
            finished, pending = ray.wait(pending, num_returns=1)
            ray.get(finished)
            bar.update(len(finished))
    except BaseException:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()


# --------------------------------------------------------------------------- atomic files


def atomic_write_json(path: str | Path, obj: Any) -> None:
    """Write JSON to ``path`` via a temporary file and a rename: never a partial file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(obj, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, path)


def atomic_write_text(path: str | Path, text: str) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def atomic_save_npz(path: str | Path, **arrays: np.ndarray) -> None:
    """``np.savez`` to ``path`` via a temporary file and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npz")
    np.savez(tmp, **arrays)
    os.replace(tmp, path)

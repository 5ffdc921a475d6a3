"""Run independent tasks on a local process pool or a Ray cluster, resumably.

A :class:`Task` names a module-level function, its keyword arguments (plain
values), the file it produces (and any others, ``files``) and its fingerprint:
a digest of everything that determines those files (``watermaze_mj/fingerprint.py``).
The function writes its files itself, atomically (``watermaze_mj/io.py``), each
recording ``fingerprint.of_file(task.fingerprint, path)``. :func:`run_tasks` skips
a task whose files exist and record exactly that; a file that cannot be read, or
records another fingerprint (made by another task or with other settings, or
copied over), is computed again, with one warning line naming it.
An interrupted run therefore loses at most the tasks in flight, and a rerun
resumes. Results depend only on each task's arguments (seeds included), so
every executor and every number of workers gives the same files.

A task may name others it needs (``after``: their keys): it starts once they
are done, so one call can run a whole pipeline and keep every worker busy
(an evaluation starts as soon as its navigator is trained, while other
training runs go on). Tasks start in list order among those ready.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import os
import socket
import sys
import tempfile
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator

from tqdm import tqdm

from ..config import check_choice
from ..fingerprint import of_file, recorded
from .pool import one_blas_thread_per_worker, process_pool, stop_now
from ..errors import ClusterError, InputError, warn

EXECUTORS = ("local", "ray")
PROBE_SECONDS = 5.0  # how long a --ray-address is given to accept a connection


def check_ray(address: str | None = None) -> None:
    """Before anything is computed: Ray is installed, and a cluster ``address`` (``host:port`` or
    ``ray://host:port``) accepts a TCP connection within :data:`PROBE_SECONDS`. Else one line:
    :class:`InputError` without Ray, :class:`ClusterError` (exit code 1) for a cluster that is not
    there (``ray.init`` would retry for minutes). ``auto`` and other forms are left to ``ray.init``."""
    if importlib.util.find_spec("ray") is None:
        raise InputError("executor 'ray' needs Ray: pip install 'watermaze-mj[ray]'")
    if not address:
        return
    target = address.split("://", 1)[-1].rstrip("/")
    host, sep, port = target.rpartition(":")
    if not sep or not port.isdigit():
        return
    host = host.strip("[]") or "127.0.0.1"
    try:
        socket.create_connection((host, int(port)), timeout=PROBE_SECONDS).close()
    except OSError as exc:
        reason = f"no answer within {PROBE_SECONDS:g} s" if isinstance(exc, TimeoutError) else (exc.strerror or exc)
        raise ClusterError(f"--ray-address {address[:80]!r}: no Ray cluster at {host}:{port} ({reason}); start "
                           "one (ray start --head), or leave out --ray-address for a local Ray") from None


@dataclass(frozen=True)
class Task:
    """``fn`` is ``"package.module:function"``; it is called as ``fn(**kwargs)`` and must write ``out``.
    ``after``: keys of the tasks whose files it reads (it starts once they are done)."""

    key: str
    fn: str
    out: str
    kwargs: dict[str, Any] = field(default_factory=dict)
    after: tuple[str, ...] = ()
    fingerprint: str | None = None  # None: the files are trusted if they exist
    files: tuple[str, ...] = ()  # further files the task writes (checked like ``out``)

    def problem(self) -> str | None:
        """None if the task's files are there and record its fingerprint; else what is wrong."""
        for path in (*self.files, self.out):
            if not Path(path).exists():
                return "missing"
            if self.fingerprint is not None and recorded(path) != of_file(self.fingerprint, path):
                return f"{path} was not made by this task with these settings (its fingerprint differs or is unreadable)"
        return None

    def done(self) -> bool:
        return self.problem() is None


def call(fn: str, kwargs: dict[str, Any], *_after: Any) -> Any:
    """Import ``package.module:function`` and call it (what a worker runs; ``_after``: the
    results of the tasks it waited for, unused: they are files)."""
    module, name = fn.split(":")
    return getattr(importlib.import_module(module), name)(**kwargs)


def run_tasks(tasks: Iterable[Task], executor: str = "local", workers: int | None = None,
              ray_address: str | None = None, desc: str = "tasks", progress: bool = True) -> list[Task]:
    """Run the tasks not yet done; return the ones that ran. Raises the first task error."""
    check_choice("executor", executor, EXECUTORS)
    tasks = list(tasks)
    _check_after(tasks)
    todo = []
    for t in tasks:
        problem = t.problem()
        if problem is not None:
            todo.append(t)
            if problem != "missing":
                warn(f"{problem}: computing it again")
    if not todo:
        return []
    workers = max(1, min(workers or os.cpu_count() or 1, len(todo)))
    bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), desc=desc, unit="task", disable=not progress)
    try:
        if executor == "ray":
            _run_ray(todo, workers, ray_address, bar)
        elif workers == 1:
            for t in _in_dependency_order(todo):
                call(t.fn, t.kwargs)
                bar.update()
        else:
            _run_local(todo, workers, bar)
    finally:
        bar.close()
    return todo


def _check_after(tasks: list[Task]) -> None:
    keys = [t.key for t in tasks]
    if len(set(keys)) != len(keys):
        raise InputError(f"task keys must be unique, got {sorted(k for k in set(keys) if keys.count(k) > 1)}")
    for t in tasks:
        unknown = [k for k in t.after if k not in keys]
        if unknown:
            raise InputError(f"task {t.key!r} waits for {unknown[0]!r}, which is not one of the tasks")
    _in_dependency_order(tasks)


def _in_dependency_order(tasks: list[Task]) -> list[Task]:
    """The tasks in list order, each moved after the ones it waits for (ValueError on a cycle)."""
    waiting = {t.key for t in tasks}
    out: list[Task] = []
    while len(out) < len(tasks):
        ready = [t for t in tasks if t.key in waiting and not waiting.intersection(t.after)]
        if not ready:
            raise InputError(f"tasks wait for each other in a cycle: {sorted(waiting)}")
        waiting.discard(ready[0].key)
        out.append(ready[0])
    return out


def _run_local(todo: list[Task], workers: int, bar) -> None:
    pool = process_pool(workers)
    waiting = list(todo)
    unfinished = {t.key for t in todo}  # tasks done before this call are not waited for
    pending: dict = {}

    def submit_ready() -> None:
        for t in [t for t in waiting if not unfinished.intersection(t.after)]:
            waiting.remove(t)
            pending[pool.submit(call, t.fn, t.kwargs)] = t

    try:
        submit_ready()
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                task = pending.pop(f)
                f.result()
                unfinished.discard(task.key)
                bar.update()
            submit_ready()
    except BaseException:
        stop_now(pool)
        raise
    pool.shutdown()


@contextlib.contextmanager
def connected(executor: str, address: str | None = None, workers: int | None = None) -> Iterator[None]:
    """For ``executor`` "ray": Ray connected (or started) for the block, so that a cluster that is not
    there is one line before anything is computed (``watermaze reproduce``); :func:`run_tasks` uses it."""
    if executor != "ray":
        yield
        return
    check_ray(address)  # Ray installed, before it is imported
    import ray  # optional (the [ray] extra): imported only when asked for

    started = _init_ray(ray, address, workers or os.cpu_count() or 1)
    try:
        yield
    finally:
        if started:
            ray.shutdown()


def _init_ray(ray, address: str | None, workers: int) -> bool:
    """``ray.init`` unless Ray is initialised already; whether it was started here. A cluster that does not
    connect is one :class:`ClusterError` line: Ray's client logs a warning line for each retry (its C++ core
    writes to file descriptor 2), so stderr is held aside while it connects to an ``address`` (not while it
    starts a local Ray, whose processes would inherit the file)."""
    if ray.is_initialized():
        return False
    check_ray(address)
    # one BLAS thread in each of Ray's workers: a local Ray's processes inherit this environment, and its
    # prestarted workers then take the first tasks (a runtime environment has Ray start other workers for
    # it: ~0.9 s before the first task, and one worker at first); a cluster's nodes need it sent
    blas = one_blas_thread_per_worker()
    kwargs = {"address": address, "runtime_env": {"env_vars": blas}} if address else {"num_cpus": workers}
    try:
        with _stderr_aside() if address else contextlib.nullcontext():
            ray.init(include_dashboard=False, log_to_driver=False, ignore_reinit_error=True, **kwargs)
    except ConnectionError as exc:  # no GCS at the address (it may still accept TCP), or "auto" and none running
        text = " ".join(str(exc).split())[:200]
        where = f"--ray-address {address[:80]!r}" if address else "a local Ray"
        raise ClusterError(f"{where}: {text}; start a cluster (ray start --head), or leave out --ray-address "
                           "for a local Ray") from None
    return True


@contextlib.contextmanager
def _stderr_aside() -> Iterator[None]:
    """File descriptor 2 to a temporary file for the block (what is written there is dropped)."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with tempfile.TemporaryFile() as aside:
            os.dup2(aside.fileno(), 2)
            try:
                yield
            finally:
                os.dup2(saved, 2)
    finally:
        os.close(saved)


def _run_ray(todo: list[Task], workers: int, address: str | None, bar) -> None:
    try:
        import ray  # optional (the [ray] extra): imported only when asked for
    except ImportError:
        raise InputError("executor 'ray' needs Ray: pip install 'watermaze-mj[ray]'") from None
    started = _init_ray(ray, address, workers)
    pending: list = []
    try:
        remote = ray.remote(num_cpus=1)(call)
        refs: dict = {}
        for t in _in_dependency_order(todo):  # a task's ObjectRef arguments make Ray wait for them
            refs[t.key] = remote.remote(t.fn, t.kwargs, *(refs[k] for k in t.after if k in refs))
        pending = list(refs.values())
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

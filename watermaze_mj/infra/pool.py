"""The one worker pool of the project.

Workers are ``spawn``ed (a MuJoCo renderer does not survive a fork), use one
BLAS thread each (a pool already has a process per core, and OpenBLAS
threads that spin between calls steal the other workers' cores), leave
Ctrl-C to the parent (which cancels what is pending), and die with their
parent: on Linux each worker asks the kernel for SIGKILL when its parent
dies (``PR_SET_PDEATHSIG``), so that a ``kill -9`` of the main process
leaves no worker running (and so no orphaned resource tracker either).
A worker's progress bars lock with a thread lock, not tqdm's default
multiprocessing one: a worker ended by :func:`stop_now` (SIGTERM) runs no
cleanup, and the semaphore of such a lock would be left to the resource
tracker ("leaked semaphore objects" at exit).

:func:`run_ordered` maps a function over tasks in order, either here or in
a pool whose workers each build one *context* (a maze, a camera, ...) once.
"""

from __future__ import annotations

import atexit
import ctypes
import multiprocessing as mp
import os
import signal
import sys
import threading
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Callable, Sequence

from tqdm import tqdm

BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
PR_SET_PDEATHSIG = 1  # linux/prctl.h

_CONTEXT: dict[str, Any] = {}


def one_blas_thread_per_worker() -> dict[str, str]:
    """Make processes started from now on use one BLAS thread each (unless the user set these
    variables). Returns the variables, for Ray's runtime environment."""
    for name in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(name, "1")
    return {name: os.environ[name] for name in BLAS_THREAD_VARIABLES}


def blas_threads_here(threads: int) -> bool:
    """``threads`` BLAS threads in this process (through threadpoolctl: numpy's OpenBLAS has started
    its threads by now) and one in each process it starts, unless the user chose (a variable of
    :data:`BLAS_THREAD_VARIABLES` set). Returns whether it set them. The command line calls it with the
    cores a run is given (``--workers``, default all; one for a command without it): the driver works
    while its pool is idle (the maps, Table I), the pool's processes one thread each. OpenBLAS's default
    of a thread per core in every process is what a sweep by hand (one process per seed) must not get:
    two quick runs side by side with ``--workers 1`` took 1.7-2.5 x as long with it, and a run alone
    the same (0.99 x; ``benchmarks/bench_blas_threads.py``, docs/speed.md)."""
    if any(name in os.environ for name in BLAS_THREAD_VARIABLES):
        return False
    one_blas_thread_per_worker()
    from threadpoolctl import threadpool_limits

    threadpool_limits(max(1, int(threads)), user_api="blas")
    return True


def default_workers() -> int:
    """All cores."""
    return os.cpu_count() or 1


def die_with_parent(parent: int) -> None:
    """Ask for SIGKILL when the parent process dies (Linux); exit now if it already has."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        except (OSError, AttributeError):  # no prctl: the parent's own cleanup has to do
            pass
    if os.getppid() != parent:  # the parent died before the request was made
        os._exit(1)


def _init_worker(parent: int, factory: Callable | None, args: tuple) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: it cancels pending tasks
    tqdm.set_lock(threading.RLock())  # not tqdm's default, a multiprocessing lock: its semaphore (module docstring)
    die_with_parent(parent)
    if factory is not None:
        _CONTEXT["ctx"] = factory(*args)
        close = getattr(_CONTEXT["ctx"], "close", None)
        if close is not None:
            atexit.register(close)  # e.g. an OSMesa renderer left to the garbage collector complains


def process_pool(workers: int, factory: Callable | None = None, args: tuple = ()) -> ProcessPoolExecutor:
    """A pool of ``workers`` spawned processes (module docstring); ``factory(*args)`` builds each
    worker's context, which tasks of :func:`run_ordered` receive as their first argument."""
    one_blas_thread_per_worker()
    return ProcessPoolExecutor(max_workers=max(1, workers), mp_context=mp.get_context("spawn"),
                               initializer=_init_worker, initargs=(os.getpid(), factory, args))


def stop_now(pool: ProcessPoolExecutor) -> None:
    """Cancel what is pending and end the running tasks now: without this, the interpreter's exit
    waits for each running task to finish (minutes for a training run) after a Ctrl-C. Results are
    written atomically, so a task ended mid-way leaves nothing half written."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        if p.is_alive():
            p.terminate()
    for p in processes:
        p.join(timeout=5)


def _call_with_context(fn: Callable, task: tuple) -> Any:
    return fn(_CONTEXT.get("ctx"), *task)


def run_ordered(fn: Callable, tasks: Sequence[tuple], workers: int = 1, factory: Callable | None = None,
                args: tuple = (), on_done: Callable[[int, Any], None] | None = None) -> list:
    """``[fn(ctx, *task) for task in tasks]`` in task order, ``ctx = factory(*args)`` made once per
    process (here when ``workers <= 1`` or there is one task; else in a :func:`process_pool`).

    ``fn`` and ``factory`` are module-level functions. ``on_done(k, result)`` is called as each
    task's result arrives, in order. An error or Ctrl-C cancels the tasks not yet started.
    """
    if workers <= 1 or len(tasks) <= 1:
        ctx = factory(*args) if factory is not None else None
        try:
            out = []
            for k, task in enumerate(tasks):
                out.append(fn(ctx, *task))
                if on_done is not None:
                    on_done(k, out[-1])
            return out
        finally:
            if ctx is not None and hasattr(ctx, "close"):
                ctx.close()
    pool = process_pool(min(workers, len(tasks)), factory, args)
    try:
        futures = [pool.submit(_call_with_context, fn, task) for task in tasks]
        out = []
        for k, future in enumerate(futures):
            out.append(future.result())
            if on_done is not None:
                on_done(k, out[-1])
    except BaseException:
        stop_now(pool)
        raise
    pool.shutdown()
    return out

"""A run's output folder belongs to one set of settings.

``settings.json`` in the folder records what determines every result in it
(the resolved config, the seeds, the backends, the scale or protocol settings,
the format versions). A rerun with the same settings resumes; a rerun with
other settings is refused with one line naming the first setting that differs
and the ways on: another ``--out``, or ``--restart``, which removes the run's
derived files (never anything else in the folder) and starts again. A folder
that holds derived files but no settings (made by an older version) is refused
the same way.

A run holds its folder's lock (:func:`locked`, :func:`holds_lock`) while it runs: ``.watermaze.lock``
in the folder, locked with ``flock`` and holding the process id. A second run into the same folder
(any settings) is refused with one line naming that process; the lock is released, and its file
removed, when the run ends, fails or is interrupted (Ctrl-C, SIGTERM); the kernel releases the
``flock`` of a killed process (SIGKILL), and the next run takes over the file it left, with one line
saying so.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import functools
import inspect
import json
import os
import shutil
from pathlib import Path
from typing import Callable, Iterator, Sequence

from .. import io
from ..errors import InputError, OutputError, warn
from ..fingerprint import digest, first_difference

SETTINGS_FILE = "settings.json"
LOCK_FILE = ".watermaze.lock"
FORMAT = "watermaze-mj run settings"
VERSION = 1


def claim(out: Path, settings: dict, derived: Sequence[str], restart: bool = False) -> str:
    """Make ``out`` the folder of the run of ``settings``; returns their fingerprint.

    ``derived``: glob patterns (relative to ``out``) of everything the run writes; ``restart``
    removes those first. Raises :class:`~watermaze_mj.errors.InputError` for a folder of another run.
    """
    out = Path(out)
    path = out / SETTINGS_FILE
    record = {"format": FORMAT, "version": VERSION, "settings": settings}
    if restart:
        clear(out, derived)
    elif path.exists():
        there = _read(path)
        diff = first_difference({k: there.get(k) for k in ("format", "version")}, {"format": FORMAT, "version": VERSION})
        diff = diff or first_difference(there.get("settings"), settings)
        if diff is not None:
            raise InputError(f"--out {str(out)!r} holds a run made with other settings ({diff}); "
                             "choose another --out, or add --restart to clear its results and start again")
        return digest(settings)
    elif _derived_files(out, derived):
        raise InputError(f"--out {str(out)!r} holds results without a {SETTINGS_FILE} (an older version's, or "
                         "another program's); choose another --out, or add --restart to clear them and start again")
    io.write_json(path, record)
    return digest(settings)


def clear(out: Path, derived: Sequence[str]) -> None:
    """Remove the run's derived files and its settings from ``out``."""
    for p in _derived_files(out, derived) + [out / SETTINGS_FILE]:
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        elif p.exists() or p.is_symlink():
            p.unlink()


def _derived_files(out: Path, derived: Sequence[str]) -> list[Path]:
    return sorted({p for pattern in derived for p in out.glob(pattern)})


def _read(path: Path) -> dict:
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"{str(path)!r} cannot be read ({exc}); add --restart to start the run again") from None
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        raise InputError(f"{str(path)!r} is not a run's settings file; choose another --out, or add --restart")
    return record


class FolderInUse(InputError):
    """Another run holds the folder's lock: one line naming its process."""


_HELD: dict[str, int] = {}  # folders whose lock this process holds -> how many times (nested runs)


@contextlib.contextmanager
def locked(out: Path) -> Iterator[None]:
    """Hold the lock of the run folder ``out`` (created if missing) for the ``with`` block (module
    docstring); :class:`FolderInUse` if another process holds it. Reentrant within a process."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    key = os.path.realpath(out)
    if key in _HELD:
        _HELD[key] += 1
        try:
            yield
        finally:
            _HELD[key] -= 1
        return
    fd = _acquire(out, out / LOCK_FILE)
    _HELD[key] = 1
    try:
        yield
    finally:
        del _HELD[key]
        if fd is not None:
            _release(out / LOCK_FILE, fd)


def holds_lock(fn: Callable) -> Callable:
    """Decorate a pipeline whose argument ``out`` is its run folder: it runs holding :func:`locked`."""
    signature = inspect.signature(fn)

    @functools.wraps(fn)
    def run(*args, **kwargs):
        with locked(signature.bind(*args, **kwargs).arguments["out"]):
            return fn(*args, **kwargs)

    return run


def _acquire(out: Path, path: Path) -> int | None:
    """The open, ``flock``ed lock file holding this process id (None where the file system has no
    locks: the run goes on unlocked, with a warning)."""
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError as exc:
            raise OutputError(f"cannot write {str(path)!r}: {exc.strerror or exc}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            holder = _pid_in(fd)
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
                raise FolderInUse(f"--out {str(out)!r} is in use by another run (process "
                                  f"{holder or 'unknown'}); wait for it to end, or choose another --out") from None
            warn(f"cannot lock {str(path)!r} ({exc.strerror or exc}): running without a lock on {str(out)!r}")
            return None
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # a run that ended removed the file between our open and flock: lock the new one
    left = _pid_in(fd)
    if left is not None and left != os.getpid():
        warn(f"took over the lock {str(path)!r} left by process {left}, which ended without releasing it")
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    return fd


def _release(path: Path, fd: int) -> None:
    try:
        path.unlink()  # before the unlock: a run that opened the file meanwhile sees it gone and retries
    except OSError:
        pass
    os.close(fd)


def _pid_in(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None

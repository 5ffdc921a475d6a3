"""Files: atomic writes that clean up after themselves, and npz artifacts with a JSON header.

Every file the application writes goes through :func:`atomic_write`: the bytes
go to a temporary file beside the target (``.NAME.PID.tmp``), which is renamed
over the target once complete, and removed on every failure path (an
exception, a full disk, Ctrl-C). A file on disk is therefore always whole, and
no temporary file is left behind.

An *artifact* is one ``.npz`` (never pickled) holding named arrays and a JSON
header under the key ``meta``; the header's ``format`` and ``version`` say
what the file is. :func:`read_artifact` checks both and turns every problem
(missing, not an npz, another format or version, missing arrays) into one
:class:`ArtifactError` line naming the file. The SOFM and navigator files of
``perception/`` and ``navigation/`` use the same layout through their own
small readers (those packages do not import this one; docs/ARCHITECTURE.md).
"""

from __future__ import annotations

import csv
import errno
import json
import os
import zipfile
from io import StringIO
from pathlib import Path
from typing import IO, Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from .errors import InputError, OutputError

HEADER_KEY = "meta"


class ArtifactError(InputError):
    """A file that cannot be used: one line saying which file and why."""


def atomic_write(path: str | Path, write: Callable[[IO[bytes]], None]) -> Path:
    """Call ``write(handle)`` on a temporary file beside ``path``, then rename it to ``path``.

    The folder is created if needed. On any failure the temporary file is removed; ``path`` is
    either untouched or whole. An OS error (full or read-only disk, no permission, a folder in the
    way) becomes one :class:`~watermaze_mj.errors.OutputError` line naming ``path``.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        if path.is_dir():
            raise IsADirectoryError(errno.EISDIR, "it is a folder", str(path))
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as handle:
            write(handle)
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            tmp.unlink()
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise OutputError(f"cannot write {str(path)!r}: {exc.strerror or exc}") from exc
        raise
    return path


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) atomically."""
    return atomic_write(path, lambda fh: fh.write(text.encode()))


def write_json(path: str | Path, obj: Any) -> Path:
    """Write ``obj`` as indented, key-sorted JSON atomically."""
    return write_text(path, json.dumps(obj, indent=1, sort_keys=True) + "\n")


def write_csv(path: str | Path, header: Sequence[str], rows: Iterable[Sequence]) -> Path:
    """Write a CSV (the ``csv`` module's default dialect) atomically."""
    buffer = StringIO(newline="")
    writer = csv.writer(buffer)
    writer.writerow(header)
    writer.writerows(rows)
    return write_text(path, buffer.getvalue())


def save_npz(path: str | Path, arrays: Mapping[str, np.ndarray], header: Mapping[str, Any] | None = None,
             compressed: bool = False) -> Path:
    """Write ``arrays`` (and ``header`` as JSON under ``meta``) to one ``.npz`` atomically."""
    payload = dict(arrays)
    if header is not None:
        payload[HEADER_KEY] = np.array(json.dumps(dict(header), sort_keys=True))
    save = np.savez_compressed if compressed else np.savez
    return atomic_write(path, lambda fh: save(fh, **payload))


def write_artifact(path: str | Path, fmt: str, version: int, header: Mapping[str, Any],
                   arrays: Mapping[str, np.ndarray], compressed: bool = True) -> Path:
    """An artifact: ``arrays`` plus the header ``{"format": fmt, "version": version, **header}``."""
    return save_npz(path, arrays, {"format": fmt, "version": version, **header}, compressed=compressed)


def read_artifact(path: str | Path, fmt: str, version: int, names: tuple[str, ...],
                  what: str = "file") -> tuple[dict, dict[str, np.ndarray]]:
    """(header without format/version, {name: array}) of an artifact written by :func:`write_artifact`.

    ``names``: the arrays it must hold. ``what`` names the kind in messages ("transitions file").
    """
    name = str(path)
    if Path(path).is_dir():
        raise ArtifactError(f"{what} {name!r} is a folder, not a file")
    try:
        with np.load(path, allow_pickle=False) as z:
            files = set(z.files)
            raw = z[HEADER_KEY] if HEADER_KEY in files else None
            missing = [k for k in names if k not in files]
            arrays = {k: z[k] for k in names if k in files}
    except FileNotFoundError:
        raise ArtifactError(f"{what} {name!r} does not exist") from None
    except PermissionError:
        raise ArtifactError(f"{what} {name!r} cannot be read: permission denied") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:  # truncated, not an npz
        raise ArtifactError(f"{what} {name!r} cannot be read ({type(exc).__name__}: {exc})") from None
    if raw is None:
        raise ArtifactError(f"{name!r} is not a {what}: it has no {HEADER_KEY!r} header")
    try:
        header = json.loads(str(raw))
    except json.JSONDecodeError as exc:
        raise ArtifactError(f"{what} {name!r} has a corrupt header ({exc})") from None
    if not isinstance(header, dict) or header.get("format") != fmt or header.get("version") != version:
        got_fmt, got_ver = (header.get("format"), header.get("version")) if isinstance(header, dict) else (None, None)
        raise ArtifactError(f"{what} {name!r} is format {got_fmt!r} version {got_ver!r}; "
                            f"expected {fmt!r} version {version}")
    if missing:
        raise ArtifactError(f"{what} {name!r} lacks the array {missing[0]!r}: a damaged or foreign file")
    return {k: v for k, v in header.items() if k not in ("format", "version")}, arrays


def save_figure(fig: Any, path: str | Path, **savefig: Any) -> Path:
    """Write a matplotlib ``fig`` atomically (:func:`atomic_write`); the format comes from ``path``'s
    suffix (``.png``, ``.pdf``, ``.svg``), ``savefig``: more keywords of ``Figure.savefig`` (``dpi``)."""
    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    return atomic_write(path, lambda fh: fig.savefig(fh, format=fmt, **savefig))

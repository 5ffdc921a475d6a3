"""Files: atomic writes that clean up after themselves, and npz artifacts with a JSON header.

Every file the application writes goes through :func:`atomic_write`: the bytes
go to a temporary file beside the target (``.NAME.PID.tmp``), which is renamed
over the target once complete, and removed on every failure path (an
exception, a full disk, Ctrl-C). A file on disk is therefore always whole, and
no temporary file is left behind.

An *artifact* is one ``.npz`` (never pickled) holding named arrays and a JSON
header under the key ``meta``; the header's ``format`` and ``version`` say
what the file is. :func:`read_artifact` checks both, and the arrays' shapes,
dtypes and values that an :class:`Array` asks for, and turns every problem
(missing, not an npz, another format or version, missing or misshapen arrays)
into one :class:`ArtifactError` line naming the file.

The one writer and reader live in the leaf ``watermaze_common/artifacts.py``, so
that the SOFM files of ``perception/`` and the navigator files of ``navigation/``
(which may not import this package; docs/ARCHITECTURE.md) are written and read by
the same code; this module gives them the application's error classes.
"""

from __future__ import annotations

import csv
import json
from io import StringIO
from pathlib import Path
from typing import IO, Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from watermaze_common import artifacts
from watermaze_common.artifacts import HEADER_KEY, Array  # noqa: F401  (re-exported: the layout, the array specs)

from .errors import InputError, OutputError


class ArtifactError(InputError):
    """A file that cannot be used: one line saying which file and why."""


def atomic_write(path: str | Path, write: Callable[[IO[bytes]], None]) -> Path:
    """Call ``write(handle)`` on a temporary file beside ``path``, then rename it to ``path``
    (``watermaze_common.artifacts.atomic_write``); an OS error is one :class:`OutputError` line."""
    return artifacts.atomic_write(path, write, OutputError)


def write_artifact(path: str | Path, fmt: str, version: int, header: Mapping[str, Any],
                   arrays: Mapping[str, np.ndarray], compressed: bool = True) -> Path:
    """An artifact: ``arrays`` plus the header ``{"format": fmt, "version": version, **header}``."""
    return artifacts.write_artifact(path, fmt, version, header, arrays, compressed, OutputError)


def read_artifact(path: str | Path, fmt: str, version: int, arrays: Mapping[str, Array] | tuple[str, ...] = (),
                  what: str = "file") -> tuple[dict, dict[str, np.ndarray]]:
    """(header without format/version, {name: array}) of an artifact written by :func:`write_artifact`.

    ``arrays``: the arrays it must hold (names, or names and :class:`Array` specs). ``what`` names
    the kind in messages ("transitions file").
    """
    return artifacts.read_artifact(path, fmt, version, arrays, what, ArtifactError)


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


def save_figure(fig: Any, path: str | Path, **savefig: Any) -> Path:
    """Write a matplotlib ``fig`` atomically (:func:`atomic_write`); the format comes from ``path``'s
    suffix (``.png``, ``.pdf``, ``.svg``), ``savefig``: more keywords of ``Figure.savefig`` (``dpi``)."""
    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    return atomic_write(path, lambda fh: fig.savefig(fh, format=fmt, **savefig))

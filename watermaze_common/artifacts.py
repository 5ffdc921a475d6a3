"""Files: atomic writes that clean up after themselves, and the one npz + JSON header artifact.

Atomic writes
    :func:`atomic_write` writes the bytes to a temporary file beside the target
    (``.NAME.PID.tmp``), renames it over the target once complete, and removes it on
    every failure path (an exception, a full disk, Ctrl-C). A file on disk is therefore
    always whole, and no temporary file is left behind. An OS error becomes one line
    ``cannot write 'PATH': REASON`` of the caller's error class.

Artifacts
    An *artifact* is one ``.npz`` (never pickled) holding named arrays and one JSON
    header under the key ``meta`` (:data:`HEADER_KEY`): a 0-d unicode array holding a
    JSON object whose ``format`` and ``version`` say what the file is. Navigators
    (policies included), SOFMs, samples and transitions are all written by
    :func:`write_artifact` and read by :func:`read_artifact`. Navigator files written
    before this layout kept their header under ``header`` (:data:`LEGACY_HEADER_KEYS`);
    they are read as they are.

    :func:`read_artifact` does every check of a file in one place: that it exists, is a
    file, can be read, is an npz, has a well-formed header of the expected format and
    version within the bounds of :mod:`watermaze_common.limits` (its size read from the
    archive's directory before it is loaded, its depth before it is parsed), and holds the
    arrays named, each of the shape, dtype and range its
    :class:`Array` says (shapes may name the header's integers: ``("n", 3)``). Every
    problem is one line of the caller's error class naming the file.

A leaf: the standard library and numpy only (docs/ARCHITECTURE.md).
"""

from __future__ import annotations

import errno
import json
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, Callable, Mapping

import numpy as np

from watermaze_common import limits

HEADER_KEY = "meta"
"""The npz entry that holds the JSON header."""

LEGACY_HEADER_KEYS = ("header",)
"""Where files of the older navigator layout keep their header; read, never written."""


class ArtifactError(ValueError):
    """A file that cannot be used (one line naming it); callers pass their own subclass of ValueError."""


# --------------------------------------------------------------------------- writing


def atomic_write(path: str | os.PathLike, write: Callable[[IO[bytes]], None],
                 error: type[Exception] = ArtifactError) -> Path:
    """Call ``write(handle)`` on a temporary file beside ``path``, then rename it to ``path``.

    The folder is created if needed. On any failure the temporary file is removed; ``path`` is
    either untouched or whole. An OS error (full or read-only disk, no permission, a folder in the
    way) becomes one ``error`` line naming ``path``.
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
            raise error(f"cannot write {str(path)!r}: {exc.strerror or exc}") from exc
        raise
    return path


def write_artifact(path: str | os.PathLike, fmt: str, version: int, header: Mapping[str, Any],
                   arrays: Mapping[str, np.ndarray], compressed: bool = True,
                   error: type[Exception] = ArtifactError) -> Path:
    """Write ``arrays`` and the header ``{"format": fmt, "version": version, **header}`` (JSON,
    keys sorted) to one ``.npz`` atomically; ``compressed``: ``np.savez_compressed`` or ``np.savez``.

    The arrays are stored as given (their content and dtype unchanged), the header last.
    ``path`` is used exactly as given (no suffix is added; ``.npz`` is customary).
    """
    taken = {HEADER_KEY, *LEGACY_HEADER_KEYS} & set(arrays)
    if taken:
        raise ValueError(f"an artifact's array may not be called {sorted(taken)[0]!r} (the header's key)")
    text = json.dumps({"format": fmt, "version": version, **header}, sort_keys=True)
    payload = {**arrays, HEADER_KEY: np.array(text)}
    save = np.savez_compressed if compressed else np.savez
    return atomic_write(path, lambda fh: save(fh, **payload), error)


# --------------------------------------------------------------------------- reading


@dataclass(frozen=True)
class Array:
    """What one array of an artifact must be.

    ``shape``: one entry a dimension, an int, None (any), or a name (``"n"``) that stands for
    the header's integer of that name, or, where the header has none, for what the first array
    naming it shows; ``dtype``: a numpy type that the array's dtype must be a case of
    (``np.float64``, or ``np.floating`` / ``np.integer`` for any width); ``finite``: no NaN or
    inf; ``nonnegative``: no value below 0.
    """

    shape: tuple[int | str | None, ...] | None = None
    dtype: type | None = None
    finite: bool = False
    nonnegative: bool = False


_KINDS = {np.floating: "floats", np.integer: "integers", np.number: "numbers", np.bool_: "booleans"}


def _dims(dims: tuple) -> str:
    """``(n, 3)``, ``(5,)``, ``(any, 3)``: a shape as the messages show it."""
    return "(" + ", ".join("any" if d is None else str(d) for d in dims) + ("," if len(dims) == 1 else "") + ")"


def _one_line(exc: BaseException) -> str:
    """An exception as one line of text."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return f"{type(exc).__name__}: {text}"


def _open(name: str, what: str, error: type[Exception], keys: Callable[[list[str]], list[str]]) -> dict:
    """The entries ``keys(files)`` of the npz ``name``, as arrays; one ``error`` line if it cannot be read."""
    if os.path.isdir(name):
        raise error(f"{what} {name!r} is a folder, not a file")
    problem = None
    try:
        with open(name, "rb") as fh:  # ours to close, whatever np.load raises
            loaded = np.load(fh, allow_pickle=False)
            if not isinstance(loaded, np.lib.npyio.NpzFile):
                loaded = None  # a plain .npy
            else:
                with loaded:
                    files = list(loaded.files)
                    problem = _header_size_problem(name, what, loaded, _header_key(files))
                    data = {} if problem else {k: loaded[k] for k in keys(files)}
    except FileNotFoundError:
        raise error(f"{what} {name!r} does not exist") from None
    except PermissionError:
        raise error(f"{what} {name!r} cannot be read: permission denied") from None
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        raise error(f"{what} {name!r} cannot be read: truncated or corrupt, or not a {what} at all "
                    f"({_one_line(exc)})") from None
    if loaded is None:
        raise error(f"{name!r} is not a {what}: not an .npz archive")
    if problem:
        raise error(problem)
    return data


def _header_key(files: list[str]) -> str | None:
    return next((k for k in (HEADER_KEY, *LEGACY_HEADER_KEYS) if k in files), None)


_NPY_OVERHEAD = 4096
"""More than the bytes of an .npy file's own header (its magic, dtype and shape): what a header entry may
hold beyond its characters."""


def _header_size_problem(name: str, what: str, loaded: np.lib.npyio.NpzFile, key: str | None) -> str | None:
    """Why the header entry ``key`` of the open npz ``loaded`` is too large to load (None: it is not):
    over ``limits.MAX_HEADER_CHARS`` characters (4 bytes each), read from the archive's directory before
    the entry is loaded. That is the size the zip member gives when read (``zipfile`` never gives more),
    not what it takes on disk (a string of 50 M equal characters compresses to 200 kB)."""
    if key is None:
        return None
    member = key if key in loaded.zip.namelist() else f"{key}.npy"
    size = loaded.zip.getinfo(member).file_size
    if size <= 4 * limits.MAX_HEADER_CHARS + _NPY_OVERHEAD:
        return None
    return (f"{what} {name!r} has a header of {size:,} bytes (about {size // 4:,} characters); at most "
            f"{limits.MAX_HEADER_CHARS:,} characters are allowed: a damaged or foreign file")


def _parse_header(name: str, what: str, raw: np.ndarray | None, error: type[Exception]) -> dict:
    """The JSON object of a header entry, checked."""
    if raw is None:
        raise error(f"{name!r} is not a {what}: it has no {HEADER_KEY!r} header")
    if raw.shape != () or raw.dtype.kind != "U":
        raise error(f"{what} {name!r} has a malformed header: not a 0-d unicode array holding JSON")
    try:
        header = limits.parse_json(str(raw), f"{what} {name!r}: its header", error)
    except json.JSONDecodeError as exc:
        raise error(f"{what} {name!r} has a corrupt header ({exc})") from None
    if not isinstance(header, dict):
        raise error(f"{what} {name!r} has a malformed header: JSON {type(header).__name__}, not an object")
    return header


def read_header(path: str | os.PathLike, what: str = "file", error: type[Exception] = ArtifactError) -> dict:
    """The whole JSON header of an artifact (``format`` and ``version`` included), of any format;
    only the header is read from the file."""
    name = os.fspath(path)
    data = _open(name, what, error, lambda files: [k for k in [_header_key(files)] if k])
    return _parse_header(name, what, next(iter(data.values()), None), error)


def read_artifact(path: str | os.PathLike, fmt: str, version: int, arrays: Mapping[str, Array] | tuple = (),
                  what: str = "file", error: type[Exception] = ArtifactError) -> tuple[dict, dict[str, np.ndarray]]:
    """(header without ``format`` and ``version``, {name: array} of every array in the file) of an
    artifact of format ``fmt`` version ``version``.

    ``arrays``: the arrays it must hold, by name (a tuple) or with what each must be (a mapping
    to :class:`Array`). ``what`` names the kind in messages (``"transitions file"``). Any problem
    is one ``error`` line naming the file (module docstring).
    """
    name = os.fspath(path)
    data = _open(name, what, error, lambda files: files)
    key = _header_key(list(data))
    header = _parse_header(name, what, data.pop(key) if key else None, error)
    got_fmt, got_version = header.get("format"), header.get("version")
    if got_fmt != fmt:
        raise error(f"{name!r} is not a {what}: its format is {got_fmt!r}, expected {fmt!r}")
    if got_version != version:
        raise error(f"{what} {name!r} is format {fmt!r} version {got_version!r}; expected {fmt!r} version "
                    f"{version} (the version this code reads)")
    header = {k: v for k, v in header.items() if k not in ("format", "version")}
    specs = arrays if isinstance(arrays, Mapping) else dict.fromkeys(arrays, Array())
    sizes = {k: v for k, v in header.items() if isinstance(v, int) and not isinstance(v, bool)}
    for key, spec in specs.items():
        check_array(name, data, key, spec, what, error, sizes)
    return header, data


def check_array(name: str, arrays: Mapping[str, np.ndarray], key: str, spec: Array, what: str = "file",
                error: type[Exception] = ArtifactError, sizes: dict[str, int] | None = None) -> np.ndarray:
    """``arrays[key]`` of the file ``name``, checked against ``spec``; ``sizes``: the values of the
    named dimensions so far (filled in by the first array that shows one the header lacks)."""
    if key not in arrays:
        raise error(f"{what} {name!r} lacks the array {key!r}: a damaged or foreign file")
    a = arrays[key]
    if spec.shape is not None:
        sizes = {} if sizes is None else sizes
        for dim, size in zip(spec.shape, a.shape):
            if isinstance(dim, str):
                sizes.setdefault(dim, size)
        want = tuple(sizes[d] if isinstance(d, str) else d for d in spec.shape)
        if len(want) != a.ndim or any(w is not None and w != s for w, s in zip(want, a.shape)):
            shown = _dims(want)
            if any(isinstance(d, str) for d in spec.shape):
                shown = f"{_dims(spec.shape)} = {shown}"
            raise error(f"{what} {name!r}: array {key!r} has shape {a.shape}, expected {shown}")
    if spec.dtype is not None and not np.issubdtype(a.dtype, spec.dtype):
        wanted = _KINDS.get(spec.dtype) or np.dtype(spec.dtype).name
        raise error(f"{what} {name!r}: array {key!r} is {a.dtype}, expected {wanted}")
    if spec.finite and a.dtype.kind in "fc" and not np.isfinite(a).all():
        raise error(f"{what} {name!r}: array {key!r} holds NaN or inf")
    if spec.nonnegative and a.dtype.kind in "iuf" and (a < 0).any():
        raise error(f"{what} {name!r}: array {key!r} holds negative values")
    return a

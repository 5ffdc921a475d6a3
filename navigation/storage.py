"""Saving and loading navigators: one ``.npz`` file (``allow_pickle=False``) per navigator.

The file holds the learned arrays plus an entry ``header``: a JSON text with
``format`` (always ``"watermaze-mj navigator"``), ``version`` (``FORMAT_VERSION``),
``kind`` (``"graph"``, ``"td"``, ``"random"``, ``"oracle"``) and the navigator's settings
(``n_nodes`` and the rest).  Nothing is pickled.  A file is written to a temporary name
beside it and renamed when complete (removed on any failure), so it is always whole.

A leaf module: it imports nothing of the package (``navigation.load_navigator``
dispatches on the kind through the registry in ``navigation/__init__.py``).
"""

from __future__ import annotations

import json
import os
import zipfile

import numpy as np
from navigation.errors import NavigatorError

FORMAT_NAME = "watermaze-mj navigator"
FORMAT_VERSION = 1


def write_navigator(path: str | os.PathLike, kind: str, meta: dict, arrays: dict) -> None:
    """Write ``arrays`` and a JSON header (``kind``, format version, ``meta``) to ``path``.

    ``path`` is used exactly as given (no suffix is added; ``.npz`` is customary).
    """
    header = {"format": FORMAT_NAME, "version": FORMAT_VERSION, "kind": kind, **meta}
    name = os.fspath(path)
    tmp = os.path.join(os.path.dirname(name) or ".", f".{os.path.basename(name)}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as handle:
            np.savez_compressed(handle, header=np.array(json.dumps(header, sort_keys=True)), **arrays)
        os.replace(tmp, name)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise NavigatorError(f"cannot write {name!r}: {exc.strerror or exc}") from exc
        raise


def read_navigator(path: str | os.PathLike) -> tuple[dict, dict[str, np.ndarray]]:
    """The header and the arrays of a navigator file; one-line ValueError if it is not one."""
    name = os.fspath(path)
    if not os.path.isfile(name):
        raise NavigatorError(f"navigator file {name!r} does not exist")
    try:
        with np.load(name, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise NavigatorError(f"{name!r} is not a navigator file (npz): {exc}") from None
    header = _parse_header(name, arrays.pop("header", None))
    return header, arrays


def _parse_header(name: str, raw: np.ndarray | None) -> dict:
    """Decode and check the JSON header of ``name``."""
    if raw is None:
        raise NavigatorError(f"{name!r} is not a navigator file: it has no 'header' entry")
    try:
        header = json.loads(str(raw))
    except json.JSONDecodeError as exc:
        raise NavigatorError(f"{name!r} has a corrupt header: {exc}") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT_NAME:
        raise NavigatorError(f"{name!r} is not a navigator file (format {FORMAT_NAME!r} expected)")
    if header.get("version") != FORMAT_VERSION:
        raise NavigatorError(
            f"{name!r} has navigator format version {header.get('version')!r}; "
            f"this code reads version {FORMAT_VERSION}"
        )
    return header


def check_kind(name: str, header: dict, kind: str) -> None:
    """The file holds a navigator of ``kind``."""
    if header.get("kind") != kind:
        raise NavigatorError(
            f"{name!r} holds a {header.get('kind')!r} navigator, not a {kind!r} one; "
            "use navigation.load_navigator to load any kind"
        )


def check_nodes(name: str, header: dict, expect_nodes: int | None) -> None:
    """The file was made for ``expect_nodes`` SOFM nodes (when given)."""
    got = header.get("n_nodes")
    if expect_nodes is not None and got != expect_nodes:
        raise NavigatorError(
            f"{name!r} was made for {got} SOFM nodes, but {expect_nodes} are expected; "
            "train it again for this SOFM"
        )


def check_array(name: str, arrays: dict, key: str, shape: tuple[int, ...]) -> np.ndarray:
    """``arrays[key]`` exists and has ``shape``."""
    if key not in arrays:
        raise NavigatorError(f"{name!r} is missing the array {key!r}")
    array = arrays[key]
    if array.shape != shape:
        raise NavigatorError(f"{name!r}: array {key!r} has shape {array.shape}, expected {shape}")
    return array

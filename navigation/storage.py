"""Saving and loading navigators: one artifact (``watermaze_common/artifacts.py``) per navigator.

The file holds the learned arrays plus the JSON header under ``meta``: ``format``
(always ``"watermaze-mj navigator"``), ``version`` (``FORMAT_VERSION``), ``kind``
(``"graph"``, ``"td"``, ``"random"``, ...) and the navigator's settings (``n_nodes`` and
the rest). Nothing is pickled; the file is written atomically. Files written before the
one artifact layout hold the header under ``header``; they load as they are.

A leaf of ``navigation``: it imports only the artifact leaf and the error class
(``navigation.load_navigator`` dispatches on the kind through the registry in
``navigation/__init__.py``).
"""

from __future__ import annotations

import os

import numpy as np
from navigation.errors import NavigatorError
from watermaze_common import artifacts
from watermaze_common.artifacts import Array

FORMAT_NAME = "watermaze-mj navigator"
FORMAT_VERSION = 1
WHAT = "navigator file"


def write_navigator(path: str | os.PathLike, kind: str, meta: dict, arrays: dict) -> None:
    """Write ``arrays`` and the header (``kind``, format version, ``meta``) to ``path`` atomically.

    ``path`` is used exactly as given (no suffix is added; ``.npz`` is customary).
    """
    artifacts.write_artifact(path, FORMAT_NAME, FORMAT_VERSION, {"kind": kind, **meta}, arrays,
                             compressed=True, error=NavigatorError)


def read_navigator(path: str | os.PathLike, kind: str | None = None,
                   expect_nodes: int | None = None) -> tuple[dict, dict[str, np.ndarray]]:
    """The header (``kind`` and settings) and the arrays of a navigator file; a one-line
    :class:`NavigatorError` if it is not one, holds another ``kind`` (when given) or was made
    for another number of SOFM nodes than ``expect_nodes`` (when given)."""
    name = os.fspath(path)
    header, arrays = artifacts.read_artifact(name, FORMAT_NAME, FORMAT_VERSION, what=WHAT, error=NavigatorError)
    if kind is not None and header.get("kind") != kind:
        raise NavigatorError(
            f"{name!r} holds a {header.get('kind')!r} navigator, not a {kind!r} one; "
            "use navigation.load_navigator to load any kind"
        )
    check_nodes(name, header, expect_nodes)
    return header, arrays


def check_nodes(name: str, header: dict, expect_nodes: int | None) -> None:
    """The file was made for ``expect_nodes`` SOFM nodes (when given)."""
    got = header.get("n_nodes")
    if expect_nodes is not None and got != expect_nodes:
        raise NavigatorError(
            f"{name!r} was made for {got} SOFM nodes, but {expect_nodes} are expected; "
            "train it again for this SOFM"
        )


def check_array(name: str, arrays: dict, key: str, spec: Array) -> np.ndarray:
    """``arrays[key]`` exists and is as ``spec`` says (shape, dtype, values)."""
    return artifacts.check_array(name, arrays, key, spec, WHAT, NavigatorError)

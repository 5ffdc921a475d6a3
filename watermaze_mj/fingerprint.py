"""Fingerprints: what determined a result, so that a result is reused only where all of it matches.

A *fingerprint* is a short digest of plain data (canonical JSON): a run's settings,
or a task's identity within a run. A file records the fingerprint of the task
that wrote it *and its own name* (:func:`of_file`), so that a file copied or
renamed over another is caught, as is one made with other settings.
:func:`recorded` reads the fingerprint a file carries: the ``fingerprint`` field
of a JSON object, or of the JSON header of an npz artifact (read by
``watermaze_common.artifacts.read_header``: ``meta``, or ``header`` in older navigator
files; at the top level or under ``provenance``).

:func:`first_difference` names the first setting in which two settings differ,
for the one-line refusals (``sim = 'kinematic' there, 'physics' here``).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from watermaze_common import artifacts

from .config import Config, to_dict

WORLD_SECTIONS = ("room", "panels", "platform", "cameras", "rangefinder", "motion", "start", "episode", "reward")
"""The config sections that make the world a navigator is trained in (the rest set up the learners)."""


def digest(obj: Any) -> str:
    """16 hex digits of the SHA-256 of ``obj``: of an array's bytes (C order, as its dtype stores
    them: a SOFM's prototypes), of ``bytes`` as they are, of anything else as canonical JSON
    (keys sorted, no spaces). The one digest of the project: fingerprints, the resume key of a
    samples run, the identity of a map in the files made with it."""
    if isinstance(obj, np.ndarray):
        data = np.ascontiguousarray(obj).tobytes()
    elif isinstance(obj, bytes):
        data = obj
    else:
        data = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str).encode()
    return hashlib.sha256(data).hexdigest()[:16]


def of_file(fingerprint: str, path: str | Path) -> str:
    """What the file ``path`` written by a task of ``fingerprint`` records: it depends on its name too."""
    return digest([fingerprint, Path(path).name])


def world(cfg: Config) -> dict:
    """The world sections of ``cfg`` (:data:`WORLD_SECTIONS`) as plain data."""
    d = to_dict(cfg)
    return {k: d[k] for k in WORLD_SECTIONS}


def first_difference(there: Any, here: Any, path: str = "") -> str | None:
    """``"key.sub = X there, Y here"`` for the first (in sorted key order) setting that differs;
    None when equal. Lists are compared whole."""
    if isinstance(there, Mapping) and isinstance(here, Mapping):
        for key in sorted(set(there) | set(here), key=str):
            where = f"{path}.{key}" if path else str(key)
            if key not in there:
                return f"{where} is not set there, {here[key]!r} here"
            if key not in here:
                return f"{where} = {there[key]!r} there, not set here"
            diff = first_difference(there[key], here[key], where)
            if diff is not None:
                return diff
        return None
    return None if there == here else f"{path or 'the value'} = {there!r} there, {here!r} here"


def recorded(path: str | Path) -> str | None:
    """The fingerprint a file records (module docstring); None if it records none or cannot be read."""
    path = Path(path)
    try:
        if path.suffix == ".json":
            obj = json.loads(path.read_text())
            return obj.get("fingerprint") if isinstance(obj, dict) else None
        header = artifacts.read_header(path)
    except (OSError, ValueError, UnicodeDecodeError):  # not there, not JSON, not an artifact
        return None
    prov = header.get("provenance")
    return header.get("fingerprint") or (prov.get("fingerprint") if isinstance(prov, dict) else None)

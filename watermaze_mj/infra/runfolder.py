"""A run's output folder belongs to one set of settings.

``settings.json`` in the folder records what determines every result in it
(the resolved config, the seeds, the backends, the scale or protocol settings,
the format versions). A rerun with the same settings resumes; a rerun with
other settings is refused with one line naming the first setting that differs
and the ways on: another ``--out``, or ``--restart``, which removes the run's
derived files (never anything else in the folder) and starts again. A folder
that holds derived files but no settings (made by an older version) is refused
the same way.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Sequence

from .. import io
from ..errors import InputError
from ..fingerprint import digest, first_difference

SETTINGS_FILE = "settings.json"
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

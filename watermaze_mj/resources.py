"""Memory estimates checked before work starts: a job that cannot fit is refused with its estimate,
instead of running into a MemoryError (or the swap) after minutes of work.

The per-item figures are measured upper bounds of what the application keeps per item (a pose
with its 54-vector while sampling, a transition while collecting, an episode's record), with the
work arrays around them.
"""

from __future__ import annotations

import os

from .errors import InputError

BYTES_PER_POSE = 600  # a pose (24 B) and its vector (216 B), with the sampler's and Table I's work arrays
BYTES_PER_TRANSITION = 600  # the arrays of Transitions and the episode records they are cut from
BYTES_PER_EPISODE = 30_000  # an episode's record, 50 moves at most, as Python objects and arrays
LIMIT = 0.75
"""Refuse a job that needs more than this share of the available memory."""


def available_bytes() -> int:
    """Memory available to new work (``MemAvailable`` of /proc/meminfo; else free physical pages)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 1 << 62  # unknown: do not refuse


def _size(n: float) -> str:
    for unit in ("B", "KB", "MB", "GB", "TB", "PB"):
        if n < 1000 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1000
    return f"{n:.3g} PB"


def check_memory(what: str, needed: float) -> None:
    """Refuse (one line, with the estimate) ``what`` if it needs more than 75 % of the available memory."""
    available = available_bytes()
    if needed > LIMIT * available:
        raise InputError(f"{what} needs about {_size(needed)} of memory, more than {LIMIT:.0%} of the "
                         f"{_size(available)} available; ask for less")

"""The one check of a named option: its error lists the valid names (docs/ARCHITECTURE.md); and
:func:`shown`, the one way an error quotes a value (at most :data:`QUOTE_CHARS` characters of it)."""

from __future__ import annotations

import reprlib
from typing import Any, Iterable, TypeVar

T = TypeVar("T")

QUOTE_CHARS = 80
"""The most characters of a value that an error message quotes (:func:`shown`)."""


class _Short(reprlib.Repr):
    """:mod:`reprlib` with few items, three levels, and a huge integer described (``repr`` refuses
    one of over 4300 digits)."""

    def __init__(self) -> None:
        super().__init__()
        self.maxlevel, self.maxstring, self.maxother = 3, QUOTE_CHARS, QUOTE_CHARS
        self.maxlist = self.maxtuple = self.maxdict = self.maxset = self.maxfrozenset = 8

    def repr_int(self, x: int, level: int) -> str:
        if x.bit_length() > 4 * self.maxother:
            return f"<an integer of {x.bit_length():,} bits>"
        return super().repr_int(x, level)


_REPR = _Short()


def shown(value: Any, limit: int = QUOTE_CHARS) -> str:
    """``repr(value)`` as an error quotes it: whole when short, else its first ``limit`` characters
    and ``...`` (a string also says how long it is: ``'xxxx'... (10,000,000 characters)``).

    Containers are shown by :mod:`reprlib` (a few items, three levels), so that neither a huge nor a
    deeply nested value is ever written out in full, or recursed through.
    """
    if isinstance(value, str):
        if len(value) <= limit:
            return repr(value)
        return f"{value[:limit]!r}... ({len(value):,} characters)"
    text = repr(value) if isinstance(value, (float, bool, type(None))) else _REPR.repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def check_choice(name: str, value: T, choices: Iterable[Any], error: type[Exception] = ValueError) -> T:
    """``value`` if it is one of ``choices`` (a tuple, or the keys of a mapping), else one line
    ``unknown camera 'fast'; choose from 'rendered', 'analytic'`` raised as ``error``.

    The choices are listed in their own order, each as ``repr`` gives it (``choose from 4, 8``); the
    value as :func:`shown` quotes it. ``error`` is the caller's class of bad input (``InputError``,
    ``NavigatorError``, ``PerceptionError``), so that the command line reports it in one line.
    """
    choices = tuple(choices)
    try:
        known = value in choices
    except (TypeError, ValueError):  # a value that compares to none of them (an array, say)
        known = False
    if not known:
        raise error(f"unknown {name} {shown(value)}; choose from {listed(choices)}")
    return value


def listed(choices: Iterable[Any]) -> str:
    """``'a', 'b'``: the choices as the errors list them (for errors worded otherwise: a config key)."""
    return ", ".join(map(repr, choices))

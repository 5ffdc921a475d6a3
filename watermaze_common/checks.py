"""The one check of a named option: its error lists the valid names (docs/ARCHITECTURE.md)."""

from __future__ import annotations

from typing import Any, Iterable, TypeVar

T = TypeVar("T")


def check_choice(name: str, value: T, choices: Iterable[Any], error: type[Exception] = ValueError) -> T:
    """``value`` if it is one of ``choices`` (a tuple, or the keys of a mapping), else one line
    ``unknown camera 'fast'; choose from 'rendered', 'analytic'`` raised as ``error``.

    The choices are listed in their own order, each as ``repr`` gives it (``choose from 4, 8``).
    ``error`` is the caller's class of bad input (``InputError``, ``NavigatorError``,
    ``PerceptionError``), so that the command line reports it in one line.
    """
    choices = tuple(choices)
    try:
        known = value in choices
    except (TypeError, ValueError):  # a value that compares to none of them (an array, say)
        known = False
    if not known:
        raise error(f"unknown {name} {value!r}; choose from {listed(choices)}")
    return value


def listed(choices: Iterable[Any]) -> str:
    """``'a', 'b'``: the choices as the errors list them (for errors worded otherwise: a config key)."""
    return ", ".join(map(repr, choices))

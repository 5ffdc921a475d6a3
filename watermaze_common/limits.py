"""Bounded input: the largest and the most deeply nested TOML and JSON text that is parsed.

A hostile or damaged file must not cost a traceback or a gigabyte: ``tomllib`` and ``json``
recurse once per level of nesting (1000 levels are a ``RecursionError``), and a header of a
few hundred kilobytes on disk can hold a string of millions of characters. So a text is
measured before it is parsed, without recursion, and refused in one line of the caller's
error class when it is over a bound:

- :data:`MAX_TOML_BYTES` and :data:`MAX_TOML_DEPTH`: a config file (``--config``), and one
  ``--set`` value (``watermaze_mj/config.py``, ``watermaze_mj/commands/__init__.py``);
- :data:`MAX_HEADER_CHARS` and :data:`MAX_HEADER_DEPTH`: the JSON header of an artifact
  (``watermaze_common/artifacts.py``, which also reads the header's size from the npz before
  loading it).

The depth is that of the brackets outside strings and comments (:func:`bracket_depth`), and for
TOML also that of the parsed tables (:func:`nesting_depth`: dotted keys nest without brackets).
The bounds lie far above what the project writes (the default config nests 3 deep in 8 kB,
the largest header 6 deep in 2.5 k characters).

A leaf: the standard library only.
"""

from __future__ import annotations

import json
import re
import tomllib
from itertools import accumulate
from typing import Any, Callable

MAX_TOML_BYTES = 1 << 20
"""The largest config file (and ``--set`` value) read: 1 MiB."""
MAX_TOML_DEPTH = 16
"""The deepest nesting of tables and arrays in a TOML text (the default config: 3)."""
MAX_HEADER_CHARS = 1_000_000
"""The longest JSON header of an artifact, in characters (the project's: at most about 2,500)."""
MAX_HEADER_DEPTH = 32
"""The deepest nesting of objects and arrays in an artifact's header (the project's: at most 6)."""

_JSON_STRINGS = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"', re.DOTALL)
_TOML_SKIPPED = re.compile(
    r'"""(?:[^\\]|\\.)*?"""'  # multi-line basic string
    r"|'''[\s\S]*?'''"  # multi-line literal string
    r'|"[^"\\\n]*(?:\\.[^"\\\n]*)*"'  # basic string
    r"|'[^'\n]*'"  # literal string
    r"|#[^\n]*",  # comment
    re.DOTALL)
_NOT_BRACKETS = re.compile(r"[^\[\]{}]+")


def bracket_depth(text: str) -> int:
    """The deepest nesting of ``[`` and ``{`` in ``text`` (strings and comments already taken out):
    one pass, no recursion."""
    only = _NOT_BRACKETS.sub("", text)
    return max(accumulate(1 if c in "[{" else -1 for c in only), default=0)


def nesting_depth(value: Any) -> int:
    """How many dicts and lists deep ``value`` is (a scalar 0, ``[]`` 1, ``{"a": [1]}`` 2), walked
    without recursion."""
    deepest, todo = 0, [(value, 1)]
    while todo:
        item, depth = todo.pop()
        if isinstance(item, dict):
            inner = item.values()
        elif isinstance(item, (list, tuple)):
            inner = item
        else:
            continue
        deepest = max(deepest, depth)
        todo.extend((v, depth + 1) for v in inner)
    return deepest


def _too_deep(what: str, depth: int, limit: int, items: str) -> str:
    return f"{what} nests {items} {depth if depth else 'too'} deep; at most {limit} levels are allowed"


def _parse_bounded(text: str, what: str, error: type[Exception], loads: Callable[[str], Any], skipped: re.Pattern,
                   max_chars: int, chars_words: str, max_depth: int, items: str) -> Any:
    """``loads(text)`` once ``text`` is at most ``max_chars`` long and its brackets outside ``skipped``
    (strings, comments) nest at most ``max_depth`` deep; else one ``error`` line naming ``what``. A
    ``RecursionError`` of ``loads`` (brackets the scan did not see, in a malformed string) is as deep."""
    if len(text) > max_chars:
        raise error(f"{what} is {len(text):,} characters long; at most {max_chars:,}{chars_words} are allowed")
    depth = bracket_depth(skipped.sub("", text))
    if depth > max_depth:
        raise error(_too_deep(what, depth, max_depth, items))
    try:
        return loads(text)
    except RecursionError:
        raise error(_too_deep(what, 0, max_depth, items)) from None


def parse_toml(text: str, what: str, error: type[Exception]) -> dict[str, Any]:
    """``tomllib.loads(text)``, or one ``error`` line naming ``what`` (``config file 'x.toml'``) if
    ``text`` is longer than :data:`MAX_TOML_BYTES` characters or nests deeper than
    :data:`MAX_TOML_DEPTH`. Text that is not TOML raises ``ValueError`` (``TOMLDecodeError``, or an
    integer of over 4300 digits) for the caller to word."""
    items = "tables and arrays"
    data = _parse_bounded(text, what, error, tomllib.loads, _TOML_SKIPPED, MAX_TOML_BYTES, " (1 MiB)",
                          MAX_TOML_DEPTH, items)
    depth = nesting_depth(data) - 1  # the document's own table is not a level
    if depth > MAX_TOML_DEPTH:  # dotted keys (a.b.c = 1, [a.b.c]) nest without brackets
        raise error(_too_deep(what, depth, MAX_TOML_DEPTH, items))
    return data


def parse_json(text: str, what: str, error: type[Exception]) -> Any:
    """``json.loads(text)``, or one ``error`` line naming ``what`` if ``text`` is longer than
    :data:`MAX_HEADER_CHARS` or nests deeper than :data:`MAX_HEADER_DEPTH`. Text that is not JSON
    raises ``json.JSONDecodeError`` for the caller to word."""
    return _parse_bounded(text, what, error, json.loads, _JSON_STRINGS, MAX_HEADER_CHARS, "", MAX_HEADER_DEPTH,
                          "objects and arrays")

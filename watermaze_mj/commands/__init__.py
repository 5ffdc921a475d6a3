"""The command registry and the argument types shared by all ``watermaze`` commands.

A command module in this package defines ``@command(name, help, configure)``
functions taking the parsed ``args``; :mod:`watermaze_mj.cli` imports every
module here. Bad input raises :class:`UsageError` (one line, exit code 2).
"""

from __future__ import annotations

import argparse
import math
import re
import tomllib
from pathlib import Path
from typing import Callable

from ..config import Config, load_config
from ..errors import InputError
from ..maze import CAMERAS, SIMS, Backends


class UsageError(InputError):
    """Bad input from the command line: printed as one line, exit code 2."""


COMMANDS: dict[str, tuple[str, Callable]] = {}


def command(name: str, help: str, configure: Callable[[argparse.ArgumentParser], None] | None = None):
    """Register ``fn(args)`` as a sub-command; ``configure(parser)`` adds its own arguments."""

    def wrap(fn):
        fn.configure = configure or (lambda p: None)
        COMMANDS[name] = (help, fn)
        return fn

    return wrap


def common_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=Path, default=None, metavar="FILE.toml", help="a TOML file overriding the defaults")
    p.add_argument("--set", dest="sets", action="append", type=setting, default=[], metavar="SECTION.KEY=VALUE",
                   help="override one config key (repeatable; after --config): a TOML value, e.g. "
                        "--set graph.normalisation=state-action --set td.lam=0 --set 'panels.north.widths=[0.6, 1]'")
    p.add_argument("--seed", type=nonneg_int, default=0, metavar="N", help="the random seed (default 0)")


def nonneg_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {value}")
    return value


def pos_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def input_file(flag: str, path: Path) -> Path:
    """``path`` given to ``--flag`` is a readable file, or one line saying what it is instead."""
    if path.is_dir():
        raise UsageError(f"--{flag} {str(path)!r} is a folder, not a file")
    if not path.exists():
        raise UsageError(f"--{flag} {str(path)!r} does not exist")
    try:
        with open(path, "rb"):
            pass
    except OSError as exc:
        raise UsageError(f"--{flag} {str(path)!r} cannot be read: {exc.strerror or exc}") from None
    return path


def positive(text: str) -> float:
    """argparse type: a finite number > 0."""
    value = finite(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def out_dir(path: Path) -> Path:
    """Create ``path`` (a folder) or raise UsageError saying why it cannot be written."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise UsageError(f"--out {str(path)!r} is not a writable folder: {exc.strerror or exc}") from None
    return path


def setting(text: str) -> tuple[str, object]:
    """argparse type: ``SECTION.KEY=VALUE`` -> (dotted key, value). The value is read as TOML (a number,
    ``true``, a quoted string, a list); a bare word that is not TOML is taken as a string."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)+", key):
        raise argparse.ArgumentTypeError(f"expected SECTION.KEY=VALUE (e.g. td.lam=0), got {text!r}")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return key, value


def load_cfg(args) -> Config:
    """The config of ``--config`` (or the defaults) with every ``--set`` applied, validated as a TOML file is."""
    overrides: dict = {}
    for key, value in getattr(args, "sets", []):
        *path, last = key.split(".")
        node = overrides
        for part in path:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise UsageError(f"--set {key}: {part!r} is set as a value and as a table")
        node[last] = value
    return load_config(args.config, overrides or None)


SIM_HELP = "physics (MuJoCo wheels, the default) or kinematic (the same moves computed exactly, fast)"
CAMERA_HELP = "rendered (MuJoCo + OpenCV, the default) or analytic (projected panels, fast; chosen explicitly)"


def backend_arguments(p: argparse.ArgumentParser, sim: bool = True, camera: bool = True) -> None:
    """``--sim`` and ``--camera``: the backends, chosen here, at the edge, and passed down as one object."""
    if sim:
        p.add_argument("--sim", choices=SIMS, default=SIMS[0], help=SIM_HELP)
    if camera:
        p.add_argument("--camera", choices=CAMERAS, default=CAMERAS[0], help=CAMERA_HELP)


def backends_of(args) -> Backends:
    """The :class:`~watermaze_mj.maze.Backends` of ``--sim`` and ``--camera``."""
    return Backends(getattr(args, "sim", SIMS[0]), getattr(args, "camera", None) or CAMERAS[0])


def out_file(path: Path, suffix: str) -> Path:
    """Check that ``path`` ends in ``suffix`` and that its folder can be written (created if missing)."""
    if path.suffix != suffix:
        raise UsageError(f"--out {str(path)!r} must end in {suffix}")
    if path.is_dir():
        raise UsageError(f"--out {str(path)!r} is a folder; give a file name ending in {suffix}")
    out_dir(path.parent if str(path.parent) else Path("."))
    return path

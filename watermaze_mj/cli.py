"""The ``watermaze`` command. ``watermaze --help`` lists the commands.

Every command takes ``--config FILE.toml`` and ``--seed N``. Exit codes:

- 0: done;
- 2: bad input: an argument, a config key, a file that cannot be used or a path
  that cannot be read or written (``InputError``, ``NavigatorError``,
  ``PerceptionError``, and ``OSError`` on a named file): one line on stderr
  saying what and why, nothing already computed lost;
- 1: the environment failed (no usable OpenGL, an unstable simulation): one line;
  or a bug: any other exception, with its traceback;
- 130: interrupted (Ctrl-C); what was written so far is kept and a rerun resumes.

The commands themselves live in :mod:`watermaze_mj.commands`, one module per group.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from typing import Sequence

from navigation import NavigatorError
from perception import PerceptionError

from . import commands
from ._gl import GLError
from .commands import COMMANDS, UsageError, common_arguments
from .errors import InputError
from .robot import SimulationError

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not usage + error
        raise UsageError(f"{self.prog}: {message}")


def _load_commands() -> None:
    for info in pkgutil.iter_modules(commands.__path__):
        importlib.import_module(f"{commands.__name__}.{info.name}")


class _Version(argparse.Action):
    """``--version``: the installed distribution's version (pyproject.toml takes it from
    ``watermaze_mj.__version__``), read only when asked: importing importlib.metadata costs tens of ms."""

    def __init__(self, option_strings, dest, **_):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS,
                         help="print the version (watermaze-mj X.Y.Z) and exit")

    def __call__(self, parser, namespace, values, option_string=None):
        from importlib import metadata  # here, not at the top: only --version pays for it
        print(f"watermaze-mj {metadata.version('watermaze-mj')}")
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    _load_commands()
    parser = _Parser(prog="watermaze", description="watermaze-mj: the robot Morris water maze of Busch et al. (ICRA 2007) in MuJoCo")
    parser.add_argument("--version", action=_Version)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (help_, fn) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        common_arguments(p)
        fn.configure(p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return EXIT_USAGE
        COMMANDS[args.command][1](args)
    except (InputError, NavigatorError, PerceptionError) as exc:
        _say(exc)
        return EXIT_USAGE
    except OSError as exc:
        if exc.filename is None:  # not about a file the user named: a bug or the system's, with its traceback
            raise
        _say(f"{exc.filename!r}: {exc.strerror or exc}")
        return EXIT_USAGE
    except (GLError, SimulationError) as exc:
        _say(exc)
        return 1
    except KeyboardInterrupt:
        print("watermaze: interrupted; results written so far are kept", file=sys.stderr)
        return 130
    return 0


def _say(message) -> None:
    text = str(message).splitlines()[0] if str(message) else type(message).__name__
    print(text if text.startswith("watermaze") else f"watermaze: error: {text}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())

"""The ``watermaze`` command. ``watermaze --help`` lists the commands.

Every command takes ``--config FILE.toml`` and ``--seed N``. Bad input is one
line on stderr and exit code 2, never a traceback. The commands themselves
live in :mod:`watermaze_mj.commands`, one module per group.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from typing import Sequence

from . import commands
from ._gl import GLError
from .commands import COMMANDS, UsageError, common_arguments
from .config import ConfigError

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not usage + error
        raise UsageError(f"{self.prog}: {message}")


def _load_commands() -> None:
    for info in pkgutil.iter_modules(commands.__path__):
        importlib.import_module(f"{commands.__name__}.{info.name}")


def build_parser() -> argparse.ArgumentParser:
    _load_commands()
    parser = _Parser(prog="watermaze", description="watermaze-mj: the robot Morris water maze of Busch et al. (ICRA 2007) in MuJoCo")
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
    except (UsageError, ConfigError, ValueError) as exc:
        print(f"watermaze: error: {exc}" if not str(exc).startswith("watermaze") else f"{exc}", file=sys.stderr)
        return EXIT_USAGE
    except GLError as exc:
        print(f"watermaze: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("watermaze: interrupted; results written so far are kept", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())

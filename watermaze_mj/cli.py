"""The ``watermaze`` command. ``watermaze --help`` lists the commands.

Every command takes ``--config FILE.toml`` and ``--seed N``. Exit codes:

- 0: done;
- 2: bad input: an argument, a config key, a file that cannot be used or a path
  that cannot be read or written (``InputError``, ``NavigatorError``,
  ``PerceptionError``, and ``OSError`` on a named file): one line on stderr
  saying what and why, nothing already computed lost;
- 1: the environment failed (no usable OpenGL, an unstable simulation, a Ray cluster that does not
  answer): one line;
  or a bug: any other exception, with its traceback;
- 130: interrupted (Ctrl-C); what was written so far is kept and a rerun resumes;
- 143: terminated (SIGTERM, e.g. ``kill PID`` or a scheduler's stop), handled as Ctrl-C is: one line,
  the workers ended, what was written so far is kept and a rerun resumes.

The commands themselves live in :mod:`watermaze_mj.commands`, one module per group, listed
in its registry (``COMMANDS``) by name: a command's module, and what it imports (the simulator,
torch), is imported when that command is parsed, so ``watermaze --help`` and ``--version``
import neither (``tests/test_imports.py``). The errors caught below come from leaf modules.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
from typing import Callable, Sequence

from navigation.errors import NavigatorError
from perception.errors import PerceptionError
from watermaze_common.checks import QUOTE_CHARS, listed, shown

from ._gl import GLError
from .commands import COMMANDS, UsageError, common_arguments
from .errors import ClusterError, InputError, SimulationError
from .infra.pool import blas_threads_here, default_workers

EXIT_USAGE = 2
EXIT_TERMINATED = 128 + signal.SIGTERM


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread like Ctrl-C's KeyboardInterrupt, so that the same cleanup runs
    (pending tasks cancelled, running workers ended, temporary files removed, the run folder's lock
    released; ``infra/pool.py``, ``infra/runfolder.py``)."""


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """While a command runs, SIGTERM raises :class:`Terminated`; yields a list that holds the signal once
    received (a worker ended by the same signal may make the pool fail first: that is a termination too)."""
    got: list[int] = []

    def handler(signum, frame):
        if not got:
            got.append(signum)
            raise Terminated()

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave SIGTERM as it is
        yield got
        return
    try:
        yield got
    finally:
        signal.signal(signal.SIGTERM, previous)


class _Parser(argparse.ArgumentParser):
    """One line on bad input; a command's parser gets its arguments (``configure``) when it is
    first used, to parse or to print its help."""

    def __init__(self, *args, configure: Callable[[argparse.ArgumentParser], None] | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self._configure = configure

    def _configured(self) -> None:
        if self._configure is not None:
            configure, self._configure = self._configure, None
            common_arguments(self)
            configure(self)

    def parse_known_args(self, args=None, namespace=None):
        self._configured()
        return super().parse_known_args(args, namespace)

    def format_usage(self) -> str:
        self._configured()
        return super().format_usage()

    def format_help(self) -> str:
        self._configured()
        return super().format_help()

    def error(self, message: str) -> None:  # one line, not usage + error
        raise UsageError(f"{self.prog}: {message}")

    def parse_args(self, args=None, namespace=None):  # argparse's, quoting at most ~80 characters of the rest
        parsed, rest = self.parse_known_args(args, namespace)
        if rest:
            words = " ".join(rest)
            self.error(f"unrecognized arguments: {words if len(words) <= QUOTE_CHARS else shown(words)}")
        return parsed

    def _check_value(self, action, value):  # argparse's check, quoting at most ~80 characters of the value
        if action.choices is not None and value not in action.choices:
            raise argparse.ArgumentError(action, f"invalid choice: {shown(value)} "
                                                 f"(choose from {listed(action.choices)})")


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
    """The ``watermaze`` parser: every command of ``COMMANDS``, each given its arguments when parsed."""
    parser = _Parser(prog="watermaze", description="watermaze-mj: the robot Morris water maze of Busch et al. (ICRA 2007) in MuJoCo")
    parser.add_argument("--version", action=_Version)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (help_, fn) in COMMANDS.items():
        sub.add_parser(name, help=help_, description=help_, configure=fn.configure)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    with _sigterm_as_interrupt() as got:
        try:
            return _main(argv)
        except BaseException:
            if got:  # a worker ended by the same SIGTERM broke the pool before the handler ran
                return _terminated()
            raise


def _terminated() -> int:
    print("watermaze: terminated (SIGTERM); results written so far are kept and a rerun resumes", file=sys.stderr)
    return EXIT_TERMINATED


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return EXIT_USAGE
        # the run's cores, and runs side by side do not fight over them (infra/pool.py)
        workers = getattr(args, "workers", 1)
        blas_threads_here(default_workers() if workers is None else workers)
        COMMANDS[args.command][1](args)
    except (InputError, NavigatorError, PerceptionError) as exc:
        _say(exc)
        return EXIT_USAGE
    except OSError as exc:
        if exc.filename is None:  # not about a file the user named: a bug or the system's, with its traceback
            raise
        _say(f"{exc.filename!r}: {exc.strerror or exc}")
        return EXIT_USAGE
    except (GLError, SimulationError, ClusterError) as exc:
        _say(exc)
        return 1
    except Terminated:
        return _terminated()
    except KeyboardInterrupt:
        print("watermaze: interrupted; results written so far are kept", file=sys.stderr)
        return 130
    return 0


MAX_LINE = 1000
"""The longest error line printed: every message quotes at most ~80 characters of a value
(``watermaze_common.checks.shown``); this bounds one that does not (argparse's own)."""


def _say(message) -> None:
    text = str(message).splitlines()[0] if str(message) else type(message).__name__
    if len(text) > MAX_LINE:
        text = f"{text[:MAX_LINE]}... ({len(text):,} characters)"
    print(text if text.startswith("watermaze") else f"watermaze: error: {text}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())

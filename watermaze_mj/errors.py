"""The errors that mean bad input: a setting, an argument, a file that cannot be used.

Each is one line that names what is wrong and what is allowed. The command line
prints it and exits with code 2 (``watermaze_mj/cli.py``); any other exception
is a bug, and keeps its traceback. ``perception`` and ``navigation`` have their
own (``PerceptionError``, ``NavigatorError``), since they import nothing of this
package; the command line treats them alike. :class:`SimulationError` (exit code 1) is
not bad input: it lives here so that the command line catches it without importing the
simulator.
"""

import sys


class InputError(ValueError):
    """Bad input to the application: one line, naming the value and what is allowed."""


class OutputError(InputError):
    """A file that cannot be written (a full or read-only disk, a folder in the way, no permission,
    a closed pipe): one line naming the file. Nothing is left half-written."""


class SimulationError(RuntimeError):
    """MuJoCo reported an instability (a warning counter went up); raised by ``watermaze_mj.robot``."""


class ClusterError(RuntimeError):
    """A Ray cluster that cannot be reached (``--ray-address``): one line, exit code 1 (the environment
    failed, not the input)."""


def warn(message: str) -> None:
    """One warning line on stderr (a file remade, a stray file ignored); the run goes on."""
    print(f"watermaze: warning: {message}", file=sys.stderr)

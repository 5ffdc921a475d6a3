"""The command registry and the argument types shared by all ``watermaze`` commands.

:data:`COMMANDS` lists every command: its one-line help and its code, named as
``"module:function"`` strings (the module relative to this package), imported only when the
command is chosen (:class:`Command`). So ``watermaze --help`` imports no command module, and
none of what they import (the simulator, the compiled kernels, torch); :mod:`watermaze_mj.cli`
builds a command's arguments, ``configure(parser)``, when it parses that command. A command
is its module's ``cmd_*(args)`` function and ``_configure*(parser)`` function plus one
:func:`command` line below. This module imports the standard library and the light layer-1
modules only (``tests/test_imports.py``). Bad input raises :class:`UsageError` (one line,
exit code 2).
"""

from __future__ import annotations

import argparse
import importlib
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from watermaze_common import limits
from watermaze_common.checks import shown

from ..errors import InputError

if TYPE_CHECKING:
    from ..config import Config
    from ..maze import Backends


class UsageError(InputError):
    """Bad input from the command line: printed as one line, exit code 2."""


def resolve(ref: str) -> Callable:
    """The function ``"module:function"`` names (the module relative to this package), imported now."""
    module, _, name = ref.partition(":")
    return getattr(importlib.import_module(module, __name__), name)


@dataclass(frozen=True)
class Command:
    """A command's code by name: ``run`` (``"module:function"``, taking the parsed ``args``) and
    ``arguments`` (``"module:function"``, adding its own arguments to its parser), imported when
    called. Called as the function it names, ``COMMANDS[name][1](args)``."""

    run: str
    arguments: str | None = None

    def __call__(self, args) -> None:
        return resolve(self.run)(args)

    def configure(self, parser: argparse.ArgumentParser) -> None:
        if self.arguments is not None:
            resolve(self.arguments)(parser)


COMMANDS: dict[str, tuple[str, Callable]] = {}
"""name -> (one-line help, the function run with the parsed ``args``, whose ``configure(parser)``
adds its arguments), in the order ``watermaze --help`` lists them."""


def command(name: str, help: str, run: str, arguments: str | None = None) -> None:
    """Register the command ``name``: ``run`` and ``arguments`` as :class:`Command` names them."""
    COMMANDS[name] = (help, Command(run, arguments))


command("experiment", "studies beyond the paper: reversal, probe trials, delayed matching-to-place, and the "
                      "sensitivity of graph vs TD to the paper's readings", ".experiment:cmd_experiment",
        ".experiment:_configure")
command("export", "a trajectory CSV as per-episode tracks for Pathfinder or Rtrack, with a sidecar of the pool "
                  "and goal in the tool's units", ".export:cmd_export", ".export:_configure")
command("collect", "record transitions of random-action walks for the graph navigator (npz, CSV)",
        ".navigation:cmd_collect", ".navigation:_configure_collect")
command("train-td", "train the TD navigator on its own episodes (npz per checkpoint, CSV)",
        ".navigation:cmd_train_td", ".navigation:_configure_train_td")
command("train-rl", "train a deep-RL agent (Stable-Baselines3: ppo, dqn, ppo-node; the [rl] extra); a numpy "
                    "policy per checkpoint", ".navigation:cmd_train_rl", ".navigation:_configure_train_rl")
command("evaluate", "test a navigator (learning off) from uniformly random starts (CSV, JSON)",
        ".navigation:cmd_evaluate", ".navigation:_configure_evaluate")
command("reproduce", "the main job: Fig. 6, Table I, the figures, a trial video and report.md (resumable)",
        ".reproduce:cmd_reproduce", ".reproduce:_configure_reproduce")
command("video", "a video of test episodes: top-down map, trajectory, the three cameras, one frame per move",
        ".reproduce:cmd_video", ".reproduce:_configure_video")
command("render", "render the three camera images and a top-down view at a pose (PNG)", ".sim:cmd_render",
        ".sim:_configure_render")
command("demo", "render the cameras at a pose and run a few random-policy episodes (images and a CSV)",
        ".sim:cmd_demo", ".sim:_configure_demo")
command("sample", "random poses and their 54-vectors, in parallel over all cores (npz)", ".sim:cmd_sample",
        ".sim:_configure_sample")
command("train-sofm", "train a SOFM on random-pose vectors (or a samples file) and save it (npz)",
        ".sofm:cmd_train_sofm", ".sofm:_configure_train")
command("table1", "the paper's Table I (node coverage vs SOFM size) and Figs. 3, 4, 7 and the U-matrix",
        ".sofm:cmd_table1", ".sofm:_configure_table1")


def common_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=Path, default=None, metavar="FILE.toml", help="a TOML file overriding the defaults")
    p.add_argument("--set", dest="sets", action="append", type=setting, default=[], metavar="SECTION.KEY=VALUE",
                   help="override one config key (repeatable; after --config): a TOML value, e.g. "
                        "--set graph.normalisation=state-action --set td.lam=0 --set 'panels.north.widths=[0.6, 1]'")
    p.add_argument("--seed", type=nonneg_int, default=0, metavar="N", help="the random seed (default 0)")


def _int_from(low: int, words: str):
    """An argparse type: an integer >= ``low``, else ``expected WORDS, got VALUE``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {words}, got {shown(text)}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"expected {words}, got {value}")
        return value

    return parse


nonneg_int = _int_from(0, "a non-negative integer")
pos_int = _int_from(1, "a positive integer")


def finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {shown(text)}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {shown(text)}")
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
        raise argparse.ArgumentTypeError(f"expected a positive number, got {shown(text)}")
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
        raise argparse.ArgumentTypeError(f"expected SECTION.KEY=VALUE (e.g. td.lam=0), got {shown(text)}")
    try:  # bounded as a config file is (watermaze_common/limits.py): no RecursionError, no huge value
        value = limits.parse_toml(f"v = {raw.strip()}", f"the value of {shown(key)}", argparse.ArgumentTypeError)["v"]
    except ValueError:  # not TOML (or an integer too long to convert): a string
        value = raw.strip()
    return key, value


def load_cfg(args) -> Config:
    """The config of ``--config`` (or the defaults) with every ``--set`` applied, validated as a TOML file is."""
    from ..config import load_config  # here, not at the top: `watermaze --help` reads no config (module docstring)

    overrides: dict = {}
    for key, value in getattr(args, "sets", []):
        *path, last = key.split(".")
        node = overrides
        for part in path:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise UsageError(f"--set {shown(key)}: {shown(part)} is set as a value and as a table")
        node[last] = value
    return load_config(args.config, overrides or None)


SIM_HELP = "physics (MuJoCo wheels, the default) or kinematic (the same moves computed exactly, fast)"
CAMERA_HELP = "rendered (MuJoCo + OpenCV, the default) or analytic (projected panels, fast; chosen explicitly)"


def _maze():
    """:mod:`watermaze_mj.maze`, imported when a command that runs the robot builds its arguments or
    runs, never by ``watermaze --help`` (module docstring)."""
    from .. import maze  # here, not at the top: the simulator is imported by the commands that use it

    return maze


def backend_arguments(p: argparse.ArgumentParser, sim: bool = True, camera: bool = True) -> None:
    """``--sim`` and ``--camera``: the backends, chosen here, at the edge, and passed down as one object."""
    sims, cameras = _maze().SIMS, _maze().CAMERAS
    if sim:
        p.add_argument("--sim", choices=sims, default=sims[0], help=SIM_HELP)
    if camera:
        p.add_argument("--camera", choices=cameras, default=cameras[0], help=CAMERA_HELP)


def backends_of(args) -> Backends:
    """The :class:`~watermaze_mj.maze.Backends` of ``--sim`` and ``--camera``."""
    maze = _maze()
    return maze.Backends(getattr(args, "sim", maze.SIMS[0]), getattr(args, "camera", None) or maze.CAMERAS[0])


def out_file(path: Path, suffix: str) -> Path:
    """Check that ``path`` ends in ``suffix`` and that its folder can be written (created if missing)."""
    if path.suffix != suffix:
        raise UsageError(f"--out {str(path)!r} must end in {suffix}")
    if path.is_dir():
        raise UsageError(f"--out {str(path)!r} is a folder; give a file name ending in {suffix}")
    out_dir(path.parent if str(path.parent) else Path("."))
    return path

"""The ``watermaze`` command. ``watermaze --help`` lists the commands.

Every command takes ``--config FILE.toml`` and ``--seed N``. Bad input is one
line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Callable, Sequence

EXIT_USAGE = 2


class UsageError(Exception):
    """Bad input from the command line: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not usage + error
        raise UsageError(f"{self.prog}: {message}")


COMMANDS: dict[str, tuple[str, Callable]] = {}


def command(name: str, help: str, configure: Callable[[argparse.ArgumentParser], None] | None = None):
    """Register ``fn(args)`` as a sub-command; ``configure(parser)`` adds its own arguments."""

    def wrap(fn):
        fn.configure = configure or (lambda p: None)
        COMMANDS[name] = (help, fn)
        return fn

    return wrap


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=Path, default=None, metavar="FILE.toml", help="a TOML file overriding the defaults")
    p.add_argument("--seed", type=_nonneg_int, default=0, metavar="N", help="the random seed (default 0)")


def _nonneg_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {value}")
    return value


def _pos_int(text: str) -> int:
    value = _nonneg_int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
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


def load_cfg(args):
    from .config import Config, load_config

    return load_config(args.config) if args.config else Config.default()


# --------------------------------------------------------------------------- commands


def _configure_render(p: argparse.ArgumentParser) -> None:
    p.add_argument("--pose", nargs=3, type=_finite, required=True, metavar=("X", "Y", "HEADING"),
                   help="x and y in metres, heading in degrees (0 = east, counter-clockwise)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR")


@command("render", "render the three camera images and a top-down view at a pose (PNG)", _configure_render)
def cmd_render(args) -> None:
    from .reports.images import write_pose_images

    cfg = load_cfg(args)
    x, y, heading = args.pose
    paths = write_pose_images(cfg, (x, y, math.radians(heading)), out_dir(args.out))
    for path in paths:
        print(path)



def _configure_demo(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("out"), metavar="DIR")
    p.add_argument("--episodes", type=_pos_int, default=5, metavar="N", help="random-policy episodes (default 5)")


@command("demo", "render the cameras at a pose and run a few random-policy episodes (images and a CSV)",
         _configure_demo)
def cmd_demo(args) -> None:
    from .experiments.demo import run_demo

    run_demo(load_cfg(args), out_dir(args.out), episodes=args.episodes, seed=args.seed)



def out_file(path: Path, suffix: str) -> Path:
    """Check that ``path`` ends in ``suffix`` and that its folder can be written (created if missing)."""
    if path.suffix != suffix:
        raise UsageError(f"--out {str(path)!r} must end in {suffix}")
    out_dir(path.parent if str(path.parent) else Path("."))
    return path


def _configure_sample(p: argparse.ArgumentParser) -> None:
    p.add_argument("--n", type=_pos_int, required=True, metavar="N", help="number of random poses")
    p.add_argument("--out", type=Path, required=True, metavar="FILE.npz")
    p.add_argument("--camera", choices=("rendered", "analytic"), default="rendered",
                   help="rendered (MuJoCo + OpenCV, the default) or analytic (projected panels, fast)")
    p.add_argument("--workers", type=_pos_int, default=None, metavar="K", help="processes (default: all cores)")


@command("sample", "random poses and their 54-vectors, in parallel over all cores (npz)", _configure_sample)
def cmd_sample(args) -> None:
    import time

    from .experiments.sampling import sample

    cfg = load_cfg(args)
    out = out_file(args.out, ".npz")
    t0 = time.perf_counter()
    sample(cfg, args.n, out, seed=args.seed, camera=args.camera, workers=args.workers)
    print(f"wrote {out}: {args.n} poses, {args.camera} vectors, {time.perf_counter() - t0:.1f} s")


# --------------------------------------------------------------------------- entry point


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="watermaze", description="watermaze-mj: the robot Morris water maze of Busch et al. (ICRA 2007) in MuJoCo")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (help_, fn) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        _common(p)
        fn.configure(p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    from ._gl import GLError
    from .config import ConfigError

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

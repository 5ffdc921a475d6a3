"""Navigator commands: collect transitions, train TD, train a deep-RL agent, evaluate a navigator.

Each takes ``--sim physics|kinematic`` (default physics) and ``--camera
rendered|analytic`` (default rendered), ``--som FILE.npz`` (a saved SOFM; when
absent a ``[sofm]`` map is trained from ``--seed`` and saved as ``DIR/som.npz``; an existing
``DIR/som.npz`` is reused only where it is that map, else refused) and ``--out DIR``, into which no
file of the user's is written over (docs/cli.md); each checks its arguments and calls its pipeline
(``pipelines/navigation.py``), which shows a progress bar and writes the
artifacts and a tidy CSV of episodes (one row per pose). See docs/experiments.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import methods as registry
from ..errors import InputError
from ..pipelines.navigation import (RL_ALGOS, Run, check_headers, check_rl_extra, observes_node, run_collect,
                                    run_evaluate, run_train_rl, run_train_td)
from ..resources import BYTES_PER_EPISODE, BYTES_PER_TRANSITION, check_memory
from . import (UsageError, backend_arguments, backends_of, input_file, load_cfg, nonneg_int, out_dir,
               pos_int)


def run_arguments(p: argparse.ArgumentParser) -> None:
    """``--out``, ``--som``, the backends and ``--workers``: what every navigator command takes (:class:`Run`)."""
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the outputs (created)")
    p.add_argument("--som", type=Path, default=None, metavar="FILE.npz",
                   help="a saved SOFM (default: train a [sofm] map from --seed and save DIR/som.npz; an existing "
                        "DIR/som.npz is reused where it records that map, else refused)")
    backend_arguments(p)
    p.add_argument("--workers", type=pos_int, default=None, metavar="K", help="processes (default: all cores)")


def _inputs(args) -> None:
    """``--som``, ``--transitions`` and ``--load``, where given as files, exist and can be read."""
    for flag in ("som", "transitions", "load"):
        path = getattr(args, flag, None)
        if isinstance(path, Path):  # (collect's --transitions is a count)
            input_file(flag, path)


def _start(args) -> Path:
    """The output folder, once the input files are known to exist (named before anything is computed)."""
    _inputs(args)
    return out_dir(args.out)


def run_of(args, out: Path) -> Run:
    """The :class:`Run` of the parsed arguments: ``out``, ``--seed``, the backends, ``--som``, ``--workers``."""
    return Run(out, args.seed, backends_of(args), args.som, args.workers)


# --------------------------------------------------------------------------- collect


def _configure_collect(p: argparse.ArgumentParser) -> None:
    p.add_argument("--transitions", type=pos_int, required=True, metavar="N", help="transitions to record")
    run_arguments(p)


def cmd_collect(args) -> None:
    check_memory(f"collect --transitions {args.transitions}", args.transitions * BYTES_PER_TRANSITION)
    cfg, out = load_cfg(args), _start(args)
    run_collect(cfg, run_of(args, out), args.transitions)


# --------------------------------------------------------------------------- train-td


def _checkpoint_list(text: str) -> list[int]:
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated non-negative integers, got {text!r}") from None
    if not values or min(values) < 0:
        raise argparse.ArgumentTypeError(f"expected comma-separated non-negative integers, got {text!r}")
    return values


def _configure_train_td(p: argparse.ArgumentParser) -> None:
    p.add_argument("--moves", type=pos_int, required=True, metavar="N", help="training moves")
    p.add_argument("--checkpoints", type=_checkpoint_list, default=[], metavar="N,N,...",
                   help="also save the navigator after these many moves (each <= --moves)")
    run_arguments(p)


def cmd_train_td(args) -> None:
    check_memory(f"train-td --moves {args.moves}", args.moves * BYTES_PER_TRANSITION)
    cfg, out = load_cfg(args), _start(args)
    if any(c > args.moves for c in args.checkpoints):
        raise UsageError(f"--checkpoints must be <= --moves ({args.moves}), got {max(args.checkpoints)}")
    run_train_td(cfg, run_of(args, out), args.moves, args.checkpoints)


# --------------------------------------------------------------------------- train-rl


def _configure_train_rl(p: argparse.ArgumentParser) -> None:
    p.add_argument("--algo", choices=RL_ALGOS, required=True,
                   help="ppo or dqn (Stable-Baselines3 on the normalised 54-vector), ppo-node (PPO on the SOFM node)")
    p.add_argument("--steps", type=pos_int, required=True, metavar="N", help="training environment steps")
    p.add_argument("--checkpoints", type=_checkpoint_list, default=[], metavar="N,N,...",
                   help="also save the policy that took these steps (each <= --steps)")
    run_arguments(p)


def cmd_train_rl(args) -> None:
    check_rl_extra()
    cfg, out = load_cfg(args), _start(args)
    if any(c > args.steps for c in args.checkpoints):
        raise UsageError(f"--checkpoints must be <= --steps ({args.steps}), got {max(args.checkpoints)}")
    if not observes_node(args.algo) and args.som is not None:
        raise UsageError(f"--algo {args.algo} observes the panel heights, not the SOFM: it takes no --som")
    run_train_rl(cfg, run_of(args, out), args.algo, args.steps, args.checkpoints)


# --------------------------------------------------------------------------- evaluate


def _configure_evaluate(p: argparse.ArgumentParser) -> None:
    p.add_argument("--navigator", type=navigator_arg, required=True, metavar="METHOD", help=navigator_help())
    p.add_argument("--episodes", type=pos_int, default=None, metavar="N",
                   help="test episodes (default [evaluation] episodes: 1000)")
    p.add_argument("--transitions", type=Path, default=None, metavar="FILE.npz",
                   help="graph, mdp, hybrid (a method learning from transitions): the file of `watermaze collect`")
    p.add_argument("--size", type=nonneg_int, default=None, metavar="N",
                   help="with --transitions: use the first N transitions of the file (default all)")
    p.add_argument("--load", type=Path, default=None, metavar="FILE.npz",
                   help="td, hybrid (its TD part), ppo, dqn, ppo-node (or graph): a saved navigator, e.g. "
                        "td-100000.npz of `watermaze train-td`, ppo-100000.npz of `watermaze train-rl`")
    run_arguments(p)


def navigator_arg(text: str) -> str:
    """argparse type: a registered method (watermaze_mj/methods.py) or ``module:Class``."""
    try:
        return registry.get(text.strip()).name if ":" not in text else registry.get(text.strip()).entry_point
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def navigator_help() -> str:
    return ("a registered method: " + ", ".join(registry.names(plugins=False)) + registry.plugin_note()
            + "; or a navigator class of your own as module:Class (docs/extending.md)")


_FILES = {"transitions": "--transitions FILE.npz (from `watermaze collect`)",
          "td": "--load FILE.npz (a TD checkpoint from `watermaze train-td`)",
          "sb3": "--load FILE.npz (from `watermaze train-rl`)",
          "own": "--load FILE.npz (a navigator it saved)"}


def check_files(args) -> registry.Method:
    """``--navigator``'s method, once its files are known to be the ones it is built from (its record's
    ``needs``: --transitions for random-walk transitions, --load for a checkpoint) and their headers to
    be sound (``pipelines.navigation.check_headers``): checked before a folder is made or a map trained."""
    _inputs(args)
    m = _needs(args)
    check_headers(args.som, args.transitions, args.load)
    return m


def _needs(args) -> registry.Method:
    m = registry.get(args.navigator)
    if m.name == "graph" and args.load is not None:  # a saved graph navigator instead of its transitions
        if args.transitions is not None:
            raise UsageError("--navigator graph takes --transitions FILE.npz or --load FILE.npz, not both")
        if args.size is not None:
            raise UsageError("--size goes with --navigator graph --transitions FILE.npz")
        return m
    given = {"transitions": args.transitions is not None, "load": args.load is not None}
    wanted = {"transitions": "transitions" in m.needs, "load": bool(set(m.needs) & {"td", "sb3", "own"})}
    for flag in ("transitions", "load"):
        if given[flag] and not wanted[flag]:
            takes = " and ".join(_FILES[n] for n in m.needs) or "no files"
            raise UsageError(f"--navigator {m.name} takes {takes}, not --{flag}")
    missing = [_FILES[n] for n in m.needs if not given["transitions" if n == "transitions" else "load"]]
    if missing:
        raise UsageError(f"--navigator {m.name} needs {' and '.join(missing)}")
    if args.size is not None and not wanted["transitions"]:
        raise UsageError(f"--size goes with --transitions FILE.npz (a navigator learning from transitions), "
                         f"not --navigator {m.name}")
    return m


def cmd_evaluate(args) -> None:
    if args.episodes is not None:
        check_memory(f"evaluate --episodes {args.episodes}", args.episodes * BYTES_PER_EPISODE)
    cfg = load_cfg(args)
    method = check_files(args)
    run_evaluate(cfg, run_of(args, _start(args)), method, args.episodes, args.transitions, args.size, args.load)

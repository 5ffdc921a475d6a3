"""The main job (`watermaze reproduce`) and trial videos (`watermaze video`)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from .. import methods as registry
from ..errors import InputError
from ..infra.executor import check_ray, connected
from ..pipelines.navigation import run_video
from ..pipelines.reproduce import SEEDS, method_refs, reproduce
from ..resources import BYTES_PER_EPISODE, check_memory
from . import (UsageError, backend_arguments, backends_of, load_cfg, nonneg_int, out_dir,
               pos_int, positive)
from .navigation import check_files, navigator_arg, navigator_help, run_arguments, run_of


def methods_arg(text: str) -> tuple[str, ...]:
    """argparse type: ``graph,td,mypkg.nav:MyNavigator`` -> the methods (watermaze_mj/methods.py), each once."""
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    try:
        return method_refs(names)
    except InputError as exc:
        raise argparse.ArgumentTypeError(f"{exc} (got {text!r})") from None


def _configure_reproduce(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scale", choices=("quick", "paper"), default="quick",
                   help="quick: sizes up to 10,000 and 40 test episodes, minutes; paper: up to 100,000 and 1000")
    p.add_argument("--out", type=Path, default=Path("out"), metavar="DIR",
                   help="results folder; rerunning with the same folder resumes")
    p.add_argument("--seeds", type=pos_int, default=None, metavar="K",
                   help="seeds --seed .. --seed + K - 1 (default: " + ", ".join(f"{k} {v}" for k, v in SEEDS.items())
                        + ")")
    backend_arguments(p)
    p.add_argument("--executor", choices=("local", "ray"), default="local",
                   help="local process pool (default) or a Ray cluster")
    p.add_argument("--ray-address", default=None, metavar="ADDR",
                   help="with --executor ray: the cluster, host:port or ray://host:port (default: a local Ray); "
                        "one that does not answer within 5 s is an error (exit 1)")
    p.add_argument("--workers", type=pos_int, default=None, metavar="K", help="processes (default: all cores)")
    p.add_argument("--no-video", action="store_true", help="skip trial.mp4")
    p.add_argument("--no-table1", action="store_true", help="skip Table I and Figs. 3, 4, 7")
    p.add_argument("--methods", type=methods_arg, default=None, metavar="LIST",
                   help="the learners of Fig. 6, comma-separated: " + ", ".join(registry.names(learners=True, plugins=False))
                        + registry.plugin_note() + ", or a navigator class as module:Class (docs/extending.md); default "
                        f"{','.join(registry.default_methods(plugins=False))}; the deep-RL ones need the [rl] "
                        "extra; the random policy and the oracle always run")
    p.add_argument("--restart", action="store_true",
                   help="clear the results of --out (made with other settings) and start again; cache/ is kept")


def cmd_reproduce(args) -> None:
    if args.ray_address is not None and args.executor != "ray":
        raise UsageError(f"--ray-address goes with --executor ray, not --executor {args.executor}")
    if args.executor == "ray":
        check_ray(args.ray_address)  # before anything is read or computed: one line, within seconds
    cfg = load_cfg(args)
    t0 = time.perf_counter()
    with connected(args.executor, args.ray_address, args.workers):  # a cluster that is not there: one line now
        out = out_dir(args.out)
        summary = reproduce(cfg, args.scale, out, seeds=args.seeds, seed=args.seed, backends=backends_of(args),
                            executor=args.executor, ray_address=args.ray_address, workers=args.workers,
                            video=not args.no_video, table1=not args.no_table1, restart=args.restart,
                            methods=args.methods)
    print(f"wrote {out}: fig6.csv, fig6.png, report.md, run.json"
          + ("" if args.no_table1 else ", table1.csv, fig3.png, fig4.png, fig7.png, umatrix.png")
          + ("" if args.no_video else ", trial.mp4") + f"; {time.perf_counter() - t0:.0f} s")
    for claim in summary["claims"]:
        print(f"  {claim['held']:>20s}: {claim['text']}")


def _configure_video(p: argparse.ArgumentParser) -> None:
    p.add_argument("--navigator", type=navigator_arg, required=True, metavar="METHOD", help=navigator_help())
    p.add_argument("--episodes", type=pos_int, default=3, metavar="N", help="episodes to film (default 3)")
    p.add_argument("--transitions", type=Path, default=None, metavar="FILE.npz",
                   help="graph: the transitions file of `watermaze collect`")
    p.add_argument("--size", type=nonneg_int, default=None, metavar="N", help="graph: the first N transitions")
    p.add_argument("--load", type=Path, default=None, metavar="FILE.npz", help="td (or graph): a saved navigator")
    p.add_argument("--fps", type=positive, default=4.0, metavar="F",
                   help="frames per second, a finite number > 0 (one frame per pose; default 4)")
    run_arguments(p)
    for action in p._actions:  # --out here is the video file, not a folder
        if action.dest == "out":
            action.metavar, action.help = "FILE.mp4|FILE.gif", "the video file (.mp4 or .gif)"


def cmd_video(args) -> None:
    check_memory(f"video --episodes {args.episodes}", args.episodes * BYTES_PER_EPISODE)
    if args.out.suffix not in (".mp4", ".gif"):
        raise UsageError(f"--out {str(args.out)!r} must end in .mp4 or .gif")
    cfg = load_cfg(args)
    method = check_files(args)
    folder = out_dir(args.out.parent if str(args.out.parent) else Path("."))
    run_video(cfg, run_of(args, folder), method, args.episodes, args.out, args.fps, args.transitions,
              args.size, args.load)

"""Simulator commands: render a pose, the demo, perception datasets."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ..errors import InputError
from ..pipelines.demo import render_pose, run_demo
from ..pipelines.sampling import run_sample
from ..resources import BYTES_PER_EPISODE, BYTES_PER_POSE, check_memory
from . import UsageError, backend_arguments, finite, load_cfg, out_dir, out_file, pos_int


def _configure_render(p: argparse.ArgumentParser) -> None:
    p.add_argument("--pose", nargs=3, type=finite, required=True, metavar=("X", "Y", "HEADING"),
                   help="x and y in metres, heading in degrees (0 = east, counter-clockwise)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR")


def cmd_render(args) -> None:
    """The images are made before --out is created: a pose outside the room leaves nothing behind."""
    cfg = load_cfg(args)
    x, y, heading = args.pose
    try:
        paths = render_pose(cfg, (x, y, math.radians(heading)), lambda: out_dir(args.out))
    except InputError as exc:
        if not hasattr(exc, "allowed"):  # the maze's pose outside the room says the heading in radians
            raise
        raise UsageError(f"--pose {x:g} {y:g} {heading:g} (x m, y m, heading degrees) is outside the room: "
                         f"{exc.allowed}") from None
    for path in paths:
        print(path)



DEMO_OUT = Path("demo-out")
"""The demo's default folder: not ``out/``, the folder of ``make run`` (``reproduce --out out``)."""


def _configure_demo(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=DEMO_OUT, metavar="DIR",
                   help=f"folder for the PNGs and episodes.csv (created; default {DEMO_OUT}/, not the out/ "
                        "of `make run`)")
    p.add_argument("--episodes", type=pos_int, default=5, metavar="N", help="random-policy episodes (default 5)")


def cmd_demo(args) -> None:
    check_memory(f"demo --episodes {args.episodes}", args.episodes * BYTES_PER_EPISODE)
    run_demo(load_cfg(args), out_dir(args.out), episodes=args.episodes, seed=args.seed)



def _configure_sample(p: argparse.ArgumentParser) -> None:
    p.add_argument("--n", type=pos_int, required=True, metavar="N", help="number of random poses")
    p.add_argument("--out", type=Path, required=True, metavar="FILE.npz")
    backend_arguments(p, sim=False)
    p.add_argument("--workers", type=pos_int, default=None, metavar="K", help="processes (default: all cores)")


def cmd_sample(args) -> None:
    cfg = load_cfg(args)
    out = out_file(args.out, ".npz")
    check_memory(f"sample --n {args.n}", args.n * BYTES_PER_POSE)
    run_sample(cfg, args.n, out, args.seed, args.camera, args.workers)

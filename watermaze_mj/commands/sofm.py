"""SOFM commands: train a map (``train-sofm``) and the paper's Table I with Figs. 3, 4, 7 (``table1``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..config import parse_size, parse_sizes
from ..maze import CAMERAS as CAMERA_CHOICES
from ..pipelines.sofm import run_train_sofm
from ..pipelines.table1 import FIGURE_MAPS, RECORD, Table1Settings, make_table1
from ..resources import BYTES_PER_POSE, check_memory
from . import CAMERA_HELP, UsageError, input_file, load_cfg, nonneg_int, out_dir, out_file, pos_int

PAPER_SIZES_TEXT = "4x4,8x8,12x12,14x14,16x16,20x20"


def size_arg(text: str) -> tuple[int, int]:
    """argparse type: ``ROWSxCOLS`` -> (rows, cols)."""
    try:
        return parse_size(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def sizes_arg(text: str) -> list[tuple[int, int]]:
    """argparse type: ``ROWSxCOLS,ROWSxCOLS,...`` -> [(rows, cols), ...]."""
    try:
        return parse_sizes(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _folder(path: Path, option: str) -> Path:
    """``out_dir`` for a folder given by ``option`` (the error names that option)."""
    try:
        return out_dir(path)
    except UsageError as exc:
        raise UsageError(str(exc).replace("--out", option, 1)) from None


# --------------------------------------------------------------------------- train-sofm


def _configure_train(p: argparse.ArgumentParser) -> None:
    p.add_argument("--size", type=size_arg, default=None, metavar="ROWSxCOLS",
                   help="map size (default: the config's [sofm] rows x cols, 20x20)")
    p.add_argument("--samples", type=pos_int, default=None, metavar="N",
                   help="training vectors (default: the config's [sofm] train_samples, 10000; "
                        "with --data, all of the file's)")
    p.add_argument("--out", type=Path, required=True, metavar="FILE.npz")
    p.add_argument("--camera", choices=CAMERA_CHOICES, default=None, help=CAMERA_HELP)
    p.add_argument("--data", type=Path, default=None, metavar="FILE.npz",
                   help="train on the vectors of a `watermaze sample` file instead of sampling")
    p.add_argument("--workers", type=pos_int, default=None, metavar="K",
                   help="rendering processes (default: all cores)")


def cmd_train_sofm(args) -> None:
    if args.samples is not None:
        check_memory(f"train-sofm --samples {args.samples}", args.samples * BYTES_PER_POSE)
    cfg = load_cfg(args)
    out = out_file(args.out, ".npz")
    if args.data is not None:
        input_file("data", args.data)
    run_train_sofm(cfg, out, args.seed, args.size, args.samples, args.camera, args.data, args.workers)


# --------------------------------------------------------------------------- table1


def _configure_table1(p: argparse.ArgumentParser) -> None:
    p.add_argument("--vectors", type=pos_int, default=300_000, metavar="N",
                   help="random poses whose vectors are mapped to nodes (default 300000, the paper)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help=f"folder of table1.csv, table1.md, the figures and {RECORD} (what made them: a rerun with "
                        "the same inputs reuses the table)")
    p.add_argument("--camera", choices=CAMERA_CHOICES, default="rendered", help=CAMERA_HELP)
    p.add_argument("--sizes", type=sizes_arg, default=PAPER_SIZES_TEXT, metavar="ROWSxCOLS,...",
                   help=f"map sizes, in order (default {PAPER_SIZES_TEXT}, the paper)")
    p.add_argument("--train", type=pos_int, default=10_000, metavar="N",
                   help="training vectors per map, a seeded subset of --vectors (default 10000, the paper)")
    p.add_argument("--cache", type=Path, default=None, metavar="DIR",
                   help="folder of the cached vectors, vectors-<camera>-<n>-<seed>.npz (default: --out)")
    p.add_argument("--workers", type=pos_int, default=None, metavar="K",
                   help="rendering processes (default: all cores)")
    p.add_argument("--fig3-camera", choices=("left", "forward", "right"), default="forward",
                   help="the camera segment of Fig. 3 (default forward)")
    p.add_argument("--fig4-node", type=nonneg_int, default=None, metavar="ID",
                   help="node of the 20x20 map in Fig. 4 (0..399, row-major; default: the one with the most vectors)")
    p.add_argument("--fig7-node", type=nonneg_int, default=None, metavar="ID",
                   help="node of the 8x8 map in Fig. 7 (0..63, row-major; default: the one with the most vectors)")
    p.add_argument("--max-arrows", type=pos_int, default=2000, metavar="N",
                   help="at most this many arrows in Figs. 4 and 7 (a seeded subset; default 2000)")


def cmd_table1(args) -> None:
    check_memory(f"table1 --vectors {args.vectors}", args.vectors * BYTES_PER_POSE)
    _check_table1_args(args)
    cfg = load_cfg(args)
    out = out_dir(args.out)
    cache = _folder(args.cache, "--cache") if args.cache is not None else out
    st = Table1Settings(vectors=args.vectors, sizes=tuple(args.sizes), train=args.train, seed=args.seed,
                        camera=args.camera, fig3_camera=args.fig3_camera, fig4_node=args.fig4_node,
                        fig7_node=args.fig7_node, max_arrows=args.max_arrows)
    table = make_table1(cfg, st, out, cache, args.workers)
    print(table.markdown)
    for key in ("sigma_x", "sigma_y", "area_m2"):
        print(f"{key} falls as the map grows: {'yes' if table.falls(key) else 'NO'}")
    if table.reused:
        print(f"reused the Table I in {out}: its inputs match {out / RECORD} (delete that file to compute it again)")
        return
    print("times: " + ", ".join(f"{name} {t:.1f} s" for name, t in table.seconds.items()))
    print(f"vectors: {table.vectors_file}")
    for p in (*table.files, out / RECORD):
        print(f"wrote {p}")


def _check_table1_args(args) -> None:
    """The argument checks that need no work done first (so nothing is computed in vain)."""
    if args.train > args.vectors:
        raise UsageError(f"--train {args.train} exceeds --vectors {args.vectors}; the maps train on a subset "
                         "of the vectors: choose --train <= --vectors")
    (sr, sc), (lr, lc) = FIGURE_MAPS
    for option, value, n in (("--fig4-node", args.fig4_node, lr * lc), ("--fig7-node", args.fig7_node, sr * sc)):
        if value is not None and value >= n:
            raise UsageError(f"argument {option}: expected a node id in 0..{n - 1}, got {value}")

"""Studies beyond the paper: `watermaze experiment reversal|probe|dmp|acquisition|sensitivity`."""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

from ..config import ConfigError, Grid, ProtocolSettings
from ..maze import CAMERAS, FAST, SIMS, Backends
from ..pipelines.protocols import PROTOCOLS, check_naive_methods, run_protocol, starts_naive
from ..pipelines.sensitivity import run_sensitivity
from .reproduce import methods_arg
from . import CAMERA_HELP, SIM_HELP, UsageError, finite, load_cfg, nonneg_int, out_dir, pos_int

STUDIES = (*PROTOCOLS, "sensitivity")


def sizes_arg(text: str) -> tuple[int, ...]:
    """argparse type: ``0,1000,10000`` -> sorted distinct training sizes, the largest > 0."""
    try:
        sizes = sorted({int(t) for t in text.split(",") if t.strip()})
    except ValueError:
        sizes = []
    if not sizes or sizes[0] < 0 or sizes[-1] < 1:
        raise argparse.ArgumentTypeError(f"expected comma-separated non-negative integers, the largest > 0, got {text!r}")
    return tuple(sizes)


def _configure(p: argparse.ArgumentParser) -> None:
    d = ProtocolSettings()
    p.add_argument("name", choices=STUDIES, metavar="NAME",
                   help="reversal, probe, dmp or acquisition (protocols; acquisition: naive robots learning from "
                        "their own trials), or sensitivity (which readings of the paper decide graph vs TD)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="results folder; a rerun resumes")
    p.add_argument("--seeds", type=pos_int, default=None, metavar="K",
                   help="seeds --seed .. --seed + K - 1 (default 5; sensitivity 10)")
    p.add_argument("--sim", choices=SIMS, default=None,
                   help=SIM_HELP.replace(", the default)", ")") + "; default physics, sensitivity kinematic")
    p.add_argument("--camera", choices=CAMERAS, default=None,
                   help=CAMERA_HELP.replace(", the default)", ")").replace("; chosen explicitly", "")
                   + "; default rendered, sensitivity analytic")
    # the protocols' flags and --sizes / --episodes override [protocol] and [sensitivity] of the config
    p.add_argument("--train", type=nonneg_int, default=None, metavar="N",
                   help=f"graph transitions and TD training moves before the protocol (default protocol.train, "
                        f"{d.train:,})")
    p.add_argument("--baseline", type=pos_int, default=None, metavar="E", help="reversal: episodes before the move")
    p.add_argument("--after", type=pos_int, default=None, metavar="E", help="reversal: episodes after the move")
    p.add_argument("--window", type=pos_int, default=None, metavar="E", help="reversal: re-acquisition window")
    p.add_argument("--criterion", type=finite, default=None, metavar="X",
                   help=f"reversal: re-acquired within X times the pre-move mean (default {d.criterion})")
    p.add_argument("--probe-moves", type=pos_int, default=None, metavar="M", help="probe, and acquisition's probe trials: moves per trial")
    p.add_argument("--days", type=pos_int, default=None, metavar="D",
                   help="dmp: days (a new platform each); acquisition: days (default 8)")
    p.add_argument("--trials", type=pos_int, default=None, metavar="T",
                   help="dmp, acquisition: trials per day (>= 2; default 4)")
    p.add_argument("--reversal-days", type=nonneg_int, default=None, metavar="R",
                   help=f"acquisition: days after its probe trials with the platform in the opposite quadrant "
                        f"(default {d.reversal_days})")
    p.add_argument("--methods", type=methods_arg, default=None, metavar="LIST",
                   help="registered methods (or module:Class, docs/extending.md) to run beside the protocol's own "
                        "navigators, each after --train samples; sensitivity: beside the readings, at every size")
    g = Grid()
    p.add_argument("--sizes", type=sizes_arg, default=None, metavar="LIST",
                   help="sensitivity: training sizes (default sensitivity.sizes, the paper's: "
                        + ",".join(map(str, g.sizes)) + ")")
    p.add_argument("--episodes", type=pos_int, default=None, metavar="E",
                   help=f"sensitivity: test episodes per point (default sensitivity.episodes, {g.episodes})")
    p.add_argument("--workers", type=pos_int, default=None, metavar="K", help="processes (default: all cores)")
    p.add_argument("--restart", action="store_true", help="clear the results of --out (made with other settings) "
                                                          "and start again")


def _backends(args, default: Backends) -> Backends:
    return Backends(args.sim or default.sim, args.camera or default.camera)


def cmd_experiment(args) -> None:
    if args.name == "sensitivity":
        return _sensitivity(args)
    for flag in ("sizes", "episodes"):
        if getattr(args, flag) is not None:
            raise UsageError(f"--{flag} is a setting of `experiment sensitivity`, not of {args.name}")
    cfg = load_cfg(args)
    flags = {f: getattr(args, f) for f in (*PROTOCOL_FLAGS, "methods") if getattr(args, f) is not None}
    try:
        st = dataclasses.replace(cfg.protocol, **flags)
    except ConfigError as exc:
        name = exc.key.split(".")[-1]
        if name not in flags:
            raise
        raise UsageError(f"--{name.replace('_', '-')} {exc.problem}") from None
    if starts_naive(args.name, st):
        check_naive_methods(st.methods)  # before the folder is made
    out = out_dir(args.out)
    t0 = time.perf_counter()
    run_protocol(cfg, args.name, out, seeds=args.seeds or 5, seed=args.seed, backends=_backends(args, Backends()),
                 settings=st, workers=args.workers, restart=args.restart)
    print(f"wrote {out}: report.md, {args.name}.png, {args.name}.csv, run.json; {time.perf_counter() - t0:.0f} s")
    print((out / "report.md").read_text())


PROTOCOL_FLAGS = ("train", "baseline", "after", "window", "criterion", "probe_moves", "days", "trials", "reversal_days")


def _sensitivity(args) -> None:
    for flag in PROTOCOL_FLAGS:
        if getattr(args, flag) is not None:
            raise UsageError(f"--{flag.replace('_', '-')} is a setting of the protocols (reversal, probe, dmp, acquisition), "
                             "not of sensitivity")
    cfg = load_cfg(args)
    flags = {f: getattr(args, f) for f in ("sizes", "episodes", "methods") if getattr(args, f) is not None}
    grid = dataclasses.replace(cfg.sensitivity, **flags)
    out = out_dir(args.out)
    t0 = time.perf_counter()
    summary = run_sensitivity(cfg, out, seeds=args.seeds or 10, seed=args.seed, backends=_backends(args, FAST),
                              grid=grid, workers=args.workers, restart=args.restart)
    print(f"wrote {out}: report.md, claims.csv, fig6.csv, sensitivity.png, run.json; {time.perf_counter() - t0:.0f} s")
    for t in summary["readings"]:
        verdicts = ", ".join(c["held"] for c in t["claims"])
        print(f"  graph {t['graph']}, TD lambda {t['lambda']:g} {t['test_policy']}: {verdicts}")

"""Protocols beyond the paper: `watermaze experiment reversal|probe|dmp`."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ..pipelines.protocols import PROTOCOLS, ProtocolSettings, run_protocol
from . import UsageError, backend_arguments, backends_of, command, finite, load_cfg, nonneg_int, out_dir, pos_int


def _configure(p: argparse.ArgumentParser) -> None:
    d = ProtocolSettings()
    p.add_argument("name", choices=PROTOCOLS, metavar="NAME", help="reversal, probe or dmp")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="results folder; a rerun resumes")
    p.add_argument("--seeds", type=pos_int, default=5, metavar="K", help="seeds --seed .. --seed + K - 1 (default 5)")
    backend_arguments(p)
    p.add_argument("--train", type=nonneg_int, default=d.train, metavar="N",
                   help=f"graph transitions and TD training moves before the protocol (default {d.train:,})")
    p.add_argument("--baseline", type=pos_int, default=d.baseline, metavar="E", help="reversal: episodes before the move")
    p.add_argument("--after", type=pos_int, default=d.after, metavar="E", help="reversal: episodes after the move")
    p.add_argument("--window", type=pos_int, default=d.window, metavar="E", help="reversal: re-acquisition window")
    p.add_argument("--criterion", type=finite, default=d.criterion, metavar="X",
                   help="reversal: re-acquired within X times the pre-move mean (default 1.2)")
    p.add_argument("--probe-moves", type=pos_int, default=d.probe_moves, metavar="M", help="probe: moves per trial")
    p.add_argument("--days", type=pos_int, default=d.days, metavar="D", help="dmp: days (a new platform each)")
    p.add_argument("--trials", type=pos_int, default=d.trials, metavar="T", help="dmp: trials per day (>= 2)")
    p.add_argument("--workers", type=pos_int, default=None, metavar="K", help="processes (default: all cores)")
    p.add_argument("--restart", action="store_true", help="clear the results of --out (made with other settings) "
                                                          "and start again")


@command("experiment", "protocols beyond the paper: reversal, probe trials, delayed matching-to-place", _configure)
def cmd_experiment(args) -> None:
    try:
        st = ProtocolSettings(train=args.train, baseline=args.baseline, after=args.after, window=args.window,
                              criterion=args.criterion, probe_moves=args.probe_moves, days=args.days,
                              trials=args.trials)
    except ValueError as exc:
        raise UsageError(f"--{str(exc).split()[0].replace('_', '-')}: {exc}") from None
    cfg, out = load_cfg(args), out_dir(args.out)
    t0 = time.perf_counter()
    run_protocol(cfg, args.name, out, seeds=args.seeds, seed=args.seed, backends=backends_of(args), settings=st,
                 workers=args.workers, restart=args.restart)
    print(f"wrote {out}: report.md, {args.name}.png, {args.name}.csv, run.json; {time.perf_counter() - t0:.0f} s")
    print((out / "report.md").read_text())

"""``watermaze export``: a trajectory CSV -> per-episode files for Pathfinder or Rtrack (docs/export.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..pipelines.export import ARENAS, FORMATS, FRAME_RATE, read_tracks, write_tracks
from . import UsageError, input_file, load_cfg, out_dir


def _configure(p: argparse.ArgumentParser) -> None:
    p.description += f" ({FRAME_RATE:g} Hz)"  # here: `watermaze --help`'s line is written without this module
    p.add_argument("--format", choices=FORMATS, required=True,
                   help="pathfinder (jsl-pathfinder 1.5.0, ezTrack layout) or rtrack (Rtrack's raw.csv, cm)")
    p.add_argument("--episodes", type=Path, required=True, metavar="FILE.csv",
                   help="a trajectory CSV (episodes.csv, episodes-KIND.csv, training.csv, walks.csv, trajectories.csv)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="folder for the tracks and the sidecar (created); a former export there is replaced "
                        "as a whole, only once the new one is complete")
    p.add_argument("--arena", choices=ARENAS, default=None,
                   help="rtrack only: Rtrack's circular arena, the circle through the room's corners (holds every "
                        "point; the default) or the circle with the room's area (docs/export.md)")


def cmd_export(args) -> None:
    if args.arena is not None and args.format != "rtrack":
        raise UsageError(f"--arena {args.arena} is for --format rtrack; Pathfinder's pool is the circle with "
                         "the room's area")
    cfg = load_cfg(args)
    path = input_file("episodes", args.episodes)
    episodes, ids = read_tracks(cfg, path)
    write_tracks(episodes, cfg, args.format, out_dir(args.out), path, ids, args.arena)

"""``watermaze export``: a trajectory CSV -> per-episode files for Pathfinder or Rtrack (docs/export.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError, OutputError
from ..analysis.episodes import EPISODE_COLUMNS, episodes_from_csv
from ..analysis.export import FORMATS, export
from ..analysis.pathfinder import FRAME_RATE
from . import UsageError, input_file, load_cfg, out_dir


def _configure(p: argparse.ArgumentParser) -> None:
    p.description += f" ({FRAME_RATE:g} Hz)"  # here: `watermaze --help`'s line is written without this module
    p.add_argument("--format", choices=FORMATS, required=True,
                   help="pathfinder (jsl-pathfinder 1.5.0, ezTrack layout) or rtrack (Rtrack's raw.csv)")
    p.add_argument("--episodes", type=Path, required=True, metavar="FILE.csv",
                   help="a trajectory CSV (episodes.csv, episodes-KIND.csv, training.csv, walks.csv, trajectories.csv)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="folder for the tracks and the sidecar (created)")


def cmd_export(args) -> None:
    cfg = load_cfg(args)
    path = input_file("episodes", args.episodes)
    try:
        episodes = episodes_from_csv(path, cfg.episode.max_moves)
    except (InputError, UnicodeDecodeError, IndexError) as exc:
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        for prefix in (f"{str(path)!r} is not a trajectory CSV: ", f"{str(path)!r} "):
            why = why[len(prefix):] if why.startswith(prefix) else why
        raise UsageError(f"--episodes {str(path)!r} is not a trajectory CSV: {why}; it needs the columns "
                         f"{', '.join(EPISODE_COLUMNS)}") from None
    if not episodes:
        raise UsageError(f"--episodes {str(path)!r} holds no episodes (a header and no rows)")
    out = out_dir(args.out)
    try:
        sidecar = export(episodes, cfg, args.format, out, source=str(path))
    except OutputError:
        raise
    except InputError as exc:  # a pose that is not a number, time running backwards
        raise UsageError(f"--episodes {str(path)!r}: {str(exc).splitlines()[0]}") from None
    print(f"wrote {len(episodes)} tracks to {out / 'tracks'} and {out / (args.format + '.json')}: pool diameter "
          f"{sidecar['pool_diameter']:g}, goal ({sidecar['goal'][0]:.2f}, {sidecar['goal'][1]:.2f}) diameter "
          f"{sidecar['goal_diameter']:.2f}, {sidecar['units_per_m']:.3f} units per m, {FRAME_RATE:g} Hz")

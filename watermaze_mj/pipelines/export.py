"""``watermaze export``: a trajectory CSV read back into episodes, then written as per-episode tracks
for Pathfinder or Rtrack with a sidecar of the pool and goal (``analysis/export.py``; docs/export.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.episodes import EPISODE_COLUMNS, Episode, episodes_from_columns, read_episodes_csv
from ..analysis.export import ARENAS, FORMATS, check_rows, export
from ..analysis.pathfinder import FRAME_RATE
from ..config import Config
from ..errors import InputError, OutputError, warn

__all__ = ["ARENAS", "FORMATS", "FRAME_RATE", "read_tracks", "write_tracks"]
"""``FORMATS``, ``ARENAS`` and ``FRAME_RATE`` (the tools' layouts, Rtrack's arenas, the tracks' rate) are what
``watermaze export`` offers."""


def read_tracks(cfg: Config, path: Path) -> tuple[list[Episode], list[int]]:
    """The episodes of the trajectory CSV ``path`` (``--episodes``) and their ``episode`` values, or one line
    saying why it is not one: a missing column or a bad value, a repeated (episode, step), a pose that is not
    finite or lies outside the room, a move time out of bounds (``analysis/export.py``, ``check_rows``)."""
    try:
        columns = read_episodes_csv(path)
    except (InputError, UnicodeDecodeError, IndexError) as exc:
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        for prefix in (f"{str(path)!r} is not a trajectory CSV: ", f"{str(path)!r} "):
            why = why[len(prefix):] if why.startswith(prefix) else why
        raise InputError(f"--episodes {str(path)!r} is not a trajectory CSV: {why}; it needs the columns "
                         f"{', '.join(EPISODE_COLUMNS)}") from None
    if not len(columns["episode"]):
        raise InputError(f"--episodes {str(path)!r} holds no episodes (a header and no rows)")
    try:
        check_rows(columns, cfg)
    except InputError as exc:
        raise InputError(f"--episodes {str(path)!r}: {exc}") from None
    return (episodes_from_columns(columns, cfg.episode.max_moves),
            [int(e) for e in np.unique(columns["episode"])])


def write_tracks(episodes: list[Episode], cfg: Config, fmt: str, out: Path, path: Path,
                 episode_ids: list[int] | None = None, arena: str | None = None) -> None:
    """``episodes`` (read from ``path``; ``episode_ids`` their ``episode`` values) as ``fmt`` tracks in
    ``out / tracks`` and the sidecar ``out / FORMAT.json`` (``arena``: Rtrack's, ``analysis.export.ARENAS``),
    and a line naming the pool, the goal and the units."""
    try:
        sidecar = export(episodes, cfg, fmt, out, source=str(path), episode_ids=episode_ids, arena=arena)
    except OutputError:
        raise
    except InputError as exc:  # a pose that is not a number, time running backwards
        raise InputError(f"--episodes {str(path)!r}: {str(exc).splitlines()[0]}") from None
    units = "cm" if sidecar.get("units") == "cm" else "units"
    print(f"wrote {len(episodes)} tracks to {out / 'tracks'} and {out / (fmt + '.json')}: pool diameter "
          f"{sidecar['pool_diameter']:g}, goal ({sidecar['goal'][0]:.2f}, {sidecar['goal'][1]:.2f}) diameter "
          f"{sidecar['goal_diameter']:.2f}, {sidecar['units_per_m']:.3f} {units} per m, {FRAME_RATE:g} Hz")
    if sidecar.get("points_outside_arena"):
        warn(f"{sidecar['points_outside_arena']} of the {sidecar['points']} points lie outside the "
             f"{sidecar['arena_choice']} arena (radius {sidecar['arena_radius_cm']:.2f} cm): Rtrack removes them")

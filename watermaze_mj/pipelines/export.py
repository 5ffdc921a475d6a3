"""``watermaze export``: a trajectory CSV read back into episodes, then written as per-episode tracks
for Pathfinder or Rtrack with a sidecar of the pool and goal (``analysis/export.py``; docs/export.md)."""

from __future__ import annotations

from pathlib import Path

from ..analysis.episodes import EPISODE_COLUMNS, Episode, episodes_from_csv
from ..analysis.export import FORMATS, export
from ..analysis.pathfinder import FRAME_RATE
from ..config import Config
from ..errors import InputError, OutputError

__all__ = ["FORMATS", "FRAME_RATE", "read_tracks", "write_tracks"]
"""``FORMATS`` and ``FRAME_RATE`` (the tools' layouts, the tracks' rate) are what ``watermaze export`` offers."""


def read_tracks(cfg: Config, path: Path) -> list[Episode]:
    """The episodes of the trajectory CSV ``path`` (``--episodes``), or one line saying why it is not one."""
    try:
        episodes = episodes_from_csv(path, cfg.episode.max_moves)
    except (InputError, UnicodeDecodeError, IndexError) as exc:
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        for prefix in (f"{str(path)!r} is not a trajectory CSV: ", f"{str(path)!r} "):
            why = why[len(prefix):] if why.startswith(prefix) else why
        raise InputError(f"--episodes {str(path)!r} is not a trajectory CSV: {why}; it needs the columns "
                         f"{', '.join(EPISODE_COLUMNS)}") from None
    if not episodes:
        raise InputError(f"--episodes {str(path)!r} holds no episodes (a header and no rows)")
    return episodes


def write_tracks(episodes: list[Episode], cfg: Config, fmt: str, out: Path, path: Path) -> None:
    """``episodes`` (read from ``path``) as ``fmt`` tracks in ``out / tracks`` and the sidecar
    ``out / FORMAT.json``, and a line naming the pool, the goal and the units."""
    try:
        sidecar = export(episodes, cfg, fmt, out, source=str(path))
    except OutputError:
        raise
    except InputError as exc:  # a pose that is not a number, time running backwards
        raise InputError(f"--episodes {str(path)!r}: {str(exc).splitlines()[0]}") from None
    print(f"wrote {len(episodes)} tracks to {out / 'tracks'} and {out / (fmt + '.json')}: pool diameter "
          f"{sidecar['pool_diameter']:g}, goal ({sidecar['goal'][0]:.2f}, {sidecar['goal'][1]:.2f}) diameter "
          f"{sidecar['goal_diameter']:.2f}, {sidecar['units_per_m']:.3f} units per m, {FRAME_RATE:g} Hz")

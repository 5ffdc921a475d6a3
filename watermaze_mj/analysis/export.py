"""Trajectory CSVs -> per-trial files for the lab tools Pathfinder (jsl-pathfinder 1.5.0) and Rtrack.

Neither tool reads our trajectory CSV: both want one trial per file, a
circular pool in their own units and, for Pathfinder, the pool, goal and goal
diameter entered by hand. :func:`export` writes, under ``out``:

- ``tracks/episode-NNNN.csv``, one per episode: the episode's track
  (:func:`~watermaze_mj.analysis.metrics.track_of`: per move a turn in
  place, then a straight drive) resampled at :data:`~.pathfinder.FRAME_RATE`
  (10 Hz) along the path, the room's centre at the origin and scaled so that
  the circle with the room's area becomes Pathfinder's default pool (diameter
  300, :func:`~.pathfinder.to_pool`); x east, y north. Pathfinder: ezTrack's
  layout (``File, FPS, Frame, X, Y``; time = Frame / FPS). Rtrack: its
  ``raw.csv`` format (``Time, X, Y``, seconds);
- ``pathfinder.json`` or ``rtrack.json``: the sidecar, with the pool diameter
  and centre, the goal and its diameter in those units (and, for Pathfinder,
  the values to type into its main window), the scale, the frame rate and
  the source file;
- Rtrack only: ``arena.txt`` (its arena description) and ``experiment.csv``
  (its experiment description sheet, one row per track), for
  ``Rtrack::read_experiment("experiment.csv", data.dir = DIR)``.

The tracks lie in their own folder because Pathfinder reads every ``*.csv``
of the folder it is given. docs/export.md describes the layouts.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np

from .. import io
from ..config import Config, check_choice
from .episodes import Episode
from .metrics import Arena, track_of
from .pathfinder import FRAME_RATE, PATHFINDER_VERSION, POOL_DIAMETER, fixed_rate, pool_geometry, room_scale, to_pool

FORMATS = ("pathfinder", "rtrack")
TRACKS = "tracks"


def tool_track(episode: Episode, cfg: Config, rate: float = FRAME_RATE,
               pool_diameter: float = POOL_DIAMETER) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t s, X, Y) of an episode as exported: its track at ``rate`` frames per second, in pool units."""
    arena = Arena.of(cfg)
    tr = track_of(episode, arena, cfg.motion.turns)
    t, x, y = fixed_rate(tr.t, tr.x, tr.y, rate)
    X, Y = to_pool(x, y, arena.width, arena.depth, pool_diameter)
    return t, X, Y


def track_name(index: int) -> str:
    return f"episode-{index:04d}.csv"


def export(episodes: Sequence[Episode], cfg: Config, fmt: str, out: Path, source: str | None = None,
           rate: float = FRAME_RATE, pool_diameter: float = POOL_DIAMETER) -> dict:
    """Write the files of the module docstring for ``fmt`` (one of :data:`FORMATS`); return the sidecar."""
    check_choice("export format", fmt, FORMATS)
    out = Path(out)
    arena = Arena.of(cfg)
    geo = pool_geometry(arena.width, arena.depth, arena.goal, pool_diameter)
    durations = []
    for stale in sorted((out / TRACKS).glob("episode-*.csv")):  # a former export's extra tracks would be read too
        if stale.name[8:-4].isdigit() and int(stale.name[8:-4]) >= len(episodes):
            stale.unlink()
    for i, ep in enumerate(episodes):
        t, X, Y = tool_track(ep, cfg, rate, pool_diameter)
        durations.append(float(t[-1]))
        frames = np.arange(len(t))
        name = track_name(i)
        if fmt == "pathfinder":
            rows = ([name, repr(float(rate)), int(k), repr(float(a)), repr(float(b))] for k, a, b in zip(frames, X, Y))
            io.write_csv(out / TRACKS / name, ("File", "FPS", "Frame", "X", "Y"), rows)
        else:
            rows = ([repr(float(k / rate)), repr(float(a)), repr(float(b))] for k, a, b in zip(frames, X, Y))
            io.write_csv(out / TRACKS / name, ("Time", "X", "Y"), rows)
    gx, gy = geo.goal
    sidecar = {
        "format": fmt, "source": source, "episodes": len(episodes), "tracks": f"{TRACKS}/{track_name(0)}, ...",
        "frame_rate_hz": rate, "units_per_m": room_scale(arena.width, arena.depth, pool_diameter),
        "room": {"width_m": arena.width, "depth_m": arena.depth, "centre_m": list(arena.centre),
                 "equal_area_radius_m": arena.radius},
        "pool_diameter": pool_diameter, "pool_centre": [0.0, 0.0], "goal": [gx, gy], "goal_diameter": geo.goal_diameter,
        "axes": "x east, y north, origin at the room's centre",
    }
    if fmt == "pathfinder":
        sidecar.update({
            "tool": f"jsl-pathfinder {PATHFINDER_VERSION}", "layout": "ezTrack (File, FPS, Frame, X, Y)",
            "enter": {"Software": "ezTrack", "Goal Position (x,y)": f"{gx:.2f},{gy:.2f}",
                      "Goal Diameter (cm)": f"{geo.goal_diameter:.2f}", "Maze Diameter (cm)": f"{pool_diameter:g}",
                      "Maze Centre (x,y)": "0,0", "Angular Corridor Width (degrees)": f"{geo.corridor_width:g}",
                      "Chaining Annulus Width (cm)": f"{geo.chaining_radius:g}",
                      "Thigmotaxis Zone Size (cm)": f"{geo.thigmotaxis_zone:g}",
                      "File > Open Directory": TRACKS},
        })
    else:
        trial_length = math.ceil(max(durations, default=0.0))
        sidecar.update({"tool": "Rtrack", "layout": "raw.csv (Time, X, Y)", "arena": "arena.txt",
                        "experiment": "experiment.csv", "trial_length_s": trial_length})
        io.write_text(out / "arena.txt", "\n".join([
            "type = mwm", "time.units = s", f"trial.length = {trial_length}",
            f"arena.bounds = circle 0 0 {pool_diameter / 2!r}",
            f"goal = circle {gx!r} {gy!r} {geo.goal_diameter / 2!r}", ""]))
        io.write_csv(out / "experiment.csv",
                     ("_TrackID", "_TargetID", "_Day", "_Trial", "_Arena", "_TrackFile", "_TrackFileFormat"),
                     ([f"episode-{i:04d}", "robot", 1, i + 1, "arena.txt", f"{TRACKS}/{track_name(i)}", "raw.csv"]
                      for i in range(len(episodes))))
    io.write_json(out / f"{fmt}.json", sidecar)
    return sidecar

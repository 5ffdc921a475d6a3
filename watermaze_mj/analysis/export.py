"""Trajectory CSVs -> per-trial files for the lab tools Pathfinder (jsl-pathfinder 1.5.0) and Rtrack.

Neither tool reads our trajectory CSV: both want one trial per file, a
circular pool in their own units and, for Pathfinder, the pool, goal and goal
diameter entered by hand. :func:`export` writes, under ``out``:

- ``tracks/episode-NNNN.csv``, one per episode (NNNN its place in the
  export, from 0; the sidecar's ``episode_of_track`` maps it back to the
  source's ``episode`` value): the episode's track
  (:func:`~watermaze_mj.analysis.metrics.track_of`: per move a turn in
  place, then a straight drive) resampled at :data:`~.pathfinder.FRAME_RATE`
  (10 Hz) along the path, the room's centre at the origin; x east, y north.
  Pathfinder: ezTrack's layout (``File, FPS, Frame, X, Y``; time = Frame /
  FPS), scaled so that the circle with the room's area becomes Pathfinder's
  default pool (diameter 300, :func:`~.pathfinder.to_pool`). Rtrack: its
  ``raw.csv`` format (``Time, X, Y``, seconds), in centimetres;
- ``pathfinder.json`` or ``rtrack.json``: the sidecar, with the pool diameter
  and centre, the goal and its diameter in those units (and, for Pathfinder,
  the values to type into its main window), the scale, the frame rate, the
  source file and the map from tracks to episodes;
- Rtrack only: ``arena.txt`` (its arena description: by default the circle
  through the room's corners, :data:`ARENAS`) and ``experiment.csv`` (its
  experiment description sheet, one row per track), for
  ``Rtrack::read_experiment("experiment.csv", data.dir = DIR)``.

The tracks lie in their own folder because Pathfinder reads every ``*.csv``
of the folder it is given. Every pose is checked first (:func:`check_episodes`:
finite, inside the room within :data:`POSE_TOLERANCE`, moves no longer than
:func:`longest_move`), and the files are written into a temporary folder in
``out`` and renamed into place only when all are whole, replacing a former
export's files as a whole (:func:`export`). docs/export.md describes the
layouts and the choice of Rtrack's arena.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .. import io
from ..config import Config, check_choice
from ..errors import InputError, OutputError
from .episodes import Episode
from .metrics import Arena, track_of
from .pathfinder import FRAME_RATE, PATHFINDER_VERSION, POOL_DIAMETER, fixed_rate, pool_geometry, room_scale, to_pool

FORMATS = ("pathfinder", "rtrack")
TRACKS = "tracks"
EXPORT_FILES = {"pathfinder": ("pathfinder.json",), "rtrack": ("rtrack.json", "arena.txt", "experiment.csv")}
"""The files of an export beside ``tracks/``, per format (the sidecar first)."""
ARENAS = ("circumscribed", "equal-area")
"""Rtrack's circular arena for the rectangular room: the circle through the room's corners (widened by twice
:data:`POSE_TOLERANCE`, rounded up to a whole cm: it holds every accepted point; the default), or the circle
with the room's area (Pathfinder's pool: the corners stick out, and Rtrack removes the points there)."""
POSE_TOLERANCE = 0.01
"""m: a pose may lie this far outside the room (the robot's centre never comes within 0.3 m of a wall)."""
RTRACK_UNITS_PER_M = 100.0  # Rtrack asks for real units: centimetres
_TRACK_NAME = re.compile(r"episode-\d{4,}\.csv")


def longest_move(cfg: Config) -> float:
    """The longest ``move_time`` (s) an export accepts: twice the longest a move can take (the simulator stops
    a move after ``motion.max_move_time``; a kinematic move is at most a full turn and a step's drive). It
    bounds the frames a track can have: at most this times the frame rate per move."""
    m = cfg.motion
    return 2.0 * max(m.max_move_time, 2 * math.pi / m.turn_rate + m.step / m.drive_speed)


def _first_bad(values, low: float | None = None, high: float | None = None) -> int | None:
    v = np.asarray(values, float)
    ok = np.isfinite(v)
    if low is not None:
        ok &= v >= low
    if high is not None:
        ok &= v <= high
    bad = np.flatnonzero(~ok)
    return int(bad[0]) if len(bad) else None


def check_values(x, y, heading, move_time, cfg: Config, where: Callable[[str, int], str]) -> None:
    """Poses (x, y m, heading rad) finite and inside the room within :data:`POSE_TOLERANCE`, move times finite,
    >= 0 and at most :func:`longest_move`; else one InputError line: ``where(kind, index)`` (kind "pose" or
    "move") names the place, then the column, the value and what is allowed."""
    w, d, tol, longest = cfg.room.width, cfg.room.depth, POSE_TOLERANCE, longest_move(cfg)
    for kind, col, values, low, high, allowed in (
            ("pose", "x", x, -tol, w + tol, f"a finite number inside the room (0 to {w:g} m, within {tol:g} m)"),
            ("pose", "y", y, -tol, d + tol, f"a finite number inside the room (0 to {d:g} m, within {tol:g} m)"),
            ("pose", "heading", heading, None, None, "a finite number (rad)"),
            ("move", "move_time", move_time, 0.0, longest,
             f"a finite number of seconds from 0 to {longest:g} (twice the longest move "
             f"the config allows: motion.max_move_time {cfg.motion.max_move_time:g} s)")):
        j = _first_bad(values, low, high)
        if j is not None:
            value = float(np.asarray(values, float)[j])
            raise InputError(f"{where(kind, j)}: {col} = {value!r}; it must be {allowed}")


def check_episodes(episodes: Sequence[Episode], cfg: Config, episode_ids: Sequence[int] | None = None) -> None:
    """:func:`check_values` for each episode (named by ``episode_ids``, default its index), before anything is
    written."""
    for i, ep in enumerate(episodes):
        eid = episode_ids[i] if episode_ids is not None else i
        p = np.asarray(ep.poses, float).reshape(-1, 3)
        check_values(p[:, 0], p[:, 1], p[:, 2], np.asarray(ep.sim_time, float), cfg,
                     lambda kind, j: f"episode {eid} {kind} {j}")


def check_rows(columns: dict[str, np.ndarray], cfg: Config) -> None:
    """The rows of a trajectory CSV (``read_episodes_csv``): every (episode, step) once, and
    :func:`check_values` on every row, named by its line (the header is line 1)."""
    e, s = columns["episode"], columns["step"]
    order = np.lexsort((s, e))
    dup = np.flatnonzero((np.diff(e[order]) == 0) & (np.diff(s[order]) == 0))
    if len(dup):
        a, b = sorted((int(order[dup[0]]), int(order[dup[0] + 1])))
        raise InputError(f"lines {a + 2} and {b + 2} are both episode {int(e[a])} step {int(s[a])}; "
                         "each (episode, step) must appear once")
    check_values(columns["x"], columns["y"], columns["heading"], columns["move_time"], cfg,
                 lambda kind, j: f"line {j + 2} (episode {int(e[j])}, step {int(s[j])})")


def _room_track(episode: Episode, cfg: Config, rate: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t s, x m, y m): the track at ``rate`` frames per second, in the room's coordinates."""
    tr = track_of(episode, Arena.of(cfg), cfg.motion.turns)
    return fixed_rate(tr.t, tr.x, tr.y, rate)


def tool_track(episode: Episode, cfg: Config, rate: float = FRAME_RATE,
               pool_diameter: float = POOL_DIAMETER) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t s, X, Y) of an episode as exported for Pathfinder: its track at ``rate`` frames per second, in pool
    units."""
    t, x, y = _room_track(episode, cfg, rate)
    X, Y = to_pool(x, y, cfg.room.width, cfg.room.depth, pool_diameter)
    return t, X, Y


def rtrack_track(episode: Episode, cfg: Config, rate: float = FRAME_RATE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t s, X cm, Y cm) of an episode as exported for Rtrack: the room's centre at the origin."""
    t, x, y = _room_track(episode, cfg, rate)
    return (t, (x - cfg.room.width / 2) * RTRACK_UNITS_PER_M, (y - cfg.room.depth / 2) * RTRACK_UNITS_PER_M)


def rtrack_arena_radius(width: float, depth: float, arena: str = "circumscribed") -> float:
    """The radius (cm) of Rtrack's arena for a ``width`` x ``depth`` m room (:data:`ARENAS`): 643 cm
    (circumscribed) or 504.63 cm (equal-area) for 10 x 8 m."""
    check_choice("Rtrack arena", arena, ARENAS)
    if arena == "equal-area":
        return RTRACK_UNITS_PER_M * math.sqrt(width * depth / math.pi)
    return float(math.ceil(RTRACK_UNITS_PER_M * (math.hypot(width / 2, depth / 2) + 2 * POSE_TOLERANCE)))


def track_id(index: int) -> str:
    """The id of the export's track ``index`` (``episode-0003``): its file's stem, the sidecar's key and
    Rtrack's ``_TrackID``."""
    return f"episode-{index:04d}"


def track_name(index: int) -> str:
    return f"{track_id(index)}.csv"


def _own_sidecar(out: Path, fmt: str) -> bool:
    """``out / FORMAT.json`` is an export's sidecar of ``fmt``."""
    try:
        side = json.loads((out / EXPORT_FILES[fmt][0]).read_text())
    except (OSError, ValueError):
        return False
    return isinstance(side, dict) and side.get("format") == fmt and "tracks" in side


def _former_export(out: Path, fmt: str) -> list[str]:
    """The entries of ``out`` a ``fmt`` export replaces (a former export's ``tracks/`` and files, of either
    format); an OutputError line if one it would write is in the way and no export made it."""
    old = []
    tracks = out / TRACKS
    if tracks.is_symlink() or tracks.exists():
        if tracks.is_symlink() or not tracks.is_dir():
            raise OutputError(f"cannot export into {str(out)!r}: {TRACKS!r} there is not a folder of tracks")
        for entry in sorted(tracks.iterdir()):
            if not _TRACK_NAME.fullmatch(entry.name) or not entry.is_file():
                raise OutputError(f"cannot export into {str(out)!r}: {str(TRACKS + '/' + entry.name)!r} was not "
                                  "written by an export (tracks/ is the export's own folder: Pathfinder reads every "
                                  "CSV in it); move it away or choose another --out")
        old.append(TRACKS)
    for other, names in EXPORT_FILES.items():
        ours = _own_sidecar(out, other)
        for name in names:
            if not (out / name).exists():
                continue
            if ours:
                old.append(name)
            elif other == fmt:
                raise OutputError(f"cannot export into {str(out)!r}: it holds {name!r}, which no export made "
                                  f"(no {other} export's {names[0]} beside it); move it away or choose another --out")
    return old


def _swap_in(stage: Path, out: Path, new: Sequence[str], old: Sequence[str]) -> None:
    """Rename the former export's ``old`` entries aside and the ``new`` ones from ``stage`` into ``out``; on a
    failure undo every rename done (the former export stays) and raise one OutputError line."""
    trash = out / f".export-old.{os.getpid()}.tmp"
    moved_old: list[str] = []
    moved_new: list[str] = []
    try:
        if old:
            trash.mkdir()
        for name in old:
            os.rename(out / name, trash / name)
            moved_old.append(name)
        for name in new:
            os.rename(stage / name, out / name)
            moved_new.append(name)
    except BaseException as exc:
        for src, dst, names in ((out, stage, moved_new), (trash, out, moved_old)):
            for name in reversed(names):
                try:
                    os.rename(src / name, dst / name)
                except OSError:
                    pass
        shutil.rmtree(trash, ignore_errors=True)
        if isinstance(exc, OSError):
            raise OutputError(f"cannot write the export into {str(out)!r}: {exc.strerror or exc}") from exc
        raise
    shutil.rmtree(trash, ignore_errors=True)


def export(episodes: Sequence[Episode], cfg: Config, fmt: str, out: Path, source: str | None = None,
           rate: float = FRAME_RATE, pool_diameter: float = POOL_DIAMETER,
           episode_ids: Sequence[int] | None = None, arena: str | None = None) -> dict:
    """Write the files of the module docstring for ``fmt`` (one of :data:`FORMATS`); return the sidecar.

    ``episode_ids``: each episode's ``episode`` value in the source (default its index), for the sidecar's
    ``episode_of_track``. ``pool_diameter``: Pathfinder's pool (units). ``arena``: Rtrack's arena, one of
    :data:`ARENAS` (default ``circumscribed``). Nothing is written when a pose or move time is bad
    (:func:`check_episodes`) or when a file in the way was not made by an export; the files are written into
    a temporary folder in ``out`` and renamed into place once all are whole, replacing the former export's
    ``tracks/`` and files (of either format) as a whole: a failure leaves the former export as it was."""
    check_choice("export format", fmt, FORMATS)
    if fmt == "pathfinder" and arena is not None:
        raise InputError(f"the arena {arena!r} is for the rtrack format; Pathfinder's pool is the circle with "
                         f"the room's area ({pool_diameter:g} units)")
    arena = "circumscribed" if arena is None else check_choice("Rtrack arena", arena, ARENAS)
    if episode_ids is not None and len(episode_ids) != len(episodes):
        raise InputError(f"{len(episode_ids)} episode ids for {len(episodes)} episodes")
    ids = [int(e) for e in episode_ids] if episode_ids is not None else list(range(len(episodes)))
    check_episodes(episodes, cfg, ids)
    out = Path(out)
    made_out = not out.exists()
    old = _former_export(out, fmt) if not made_out else []
    stage = out / f".export-{fmt}.{os.getpid()}.tmp"
    try:
        out.mkdir(parents=True, exist_ok=True)
        shutil.rmtree(stage, ignore_errors=True)  # a former run of this process id, killed
        (stage / TRACKS).mkdir(parents=True)
    except OSError as exc:
        raise OutputError(f"cannot write the export into {str(out)!r}: {exc.strerror or exc}") from exc
    try:
        sidecar = _write(episodes, cfg, fmt, stage, source, rate, pool_diameter, ids, arena)
        _swap_in(stage, out, [TRACKS, *EXPORT_FILES[fmt]], old)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        if made_out:
            try:
                out.rmdir()
            except OSError:
                pass
        raise
    shutil.rmtree(stage, ignore_errors=True)
    return sidecar


def _write(episodes: Sequence[Episode], cfg: Config, fmt: str, out: Path, source: str | None, rate: float,
           pool_diameter: float, ids: list[int], arena_choice: str) -> dict:
    """The files of ``fmt`` in ``out`` (the temporary folder); the sidecar."""
    arena = Arena.of(cfg)
    durations = []
    radius = rtrack_arena_radius(arena.width, arena.depth, arena_choice) if fmt == "rtrack" else None
    points = outside = 0
    for i, ep in enumerate(episodes):
        name = track_name(i)
        if fmt == "pathfinder":
            t, X, Y = tool_track(ep, cfg, rate, pool_diameter)
            frames = np.arange(len(t))
            rows = ([name, repr(float(rate)), int(k), repr(float(a)), repr(float(b))] for k, a, b in zip(frames, X, Y))
            io.write_csv(out / TRACKS / name, ("File", "FPS", "Frame", "X", "Y"), rows)
        else:
            t, X, Y = rtrack_track(ep, cfg, rate)
            frames = np.arange(len(t))
            points += len(t)
            outside += int(np.count_nonzero(np.hypot(X, Y) > radius))
            rows = ([repr(float(k / rate)), repr(float(a)), repr(float(b))] for k, a, b in zip(frames, X, Y))
            io.write_csv(out / TRACKS / name, ("Time", "X", "Y"), rows)
        durations.append(float(t[-1]))
    room = {"width_m": arena.width, "depth_m": arena.depth, "centre_m": list(arena.centre),
            "equal_area_radius_m": arena.radius}
    common = {"format": fmt, "source": source, "episodes": len(episodes), "tracks": f"{TRACKS}/{track_name(0)}, ...",
              "episode_of_track": {track_id(i): e for i, e in enumerate(ids)},
              "frame_rate_hz": rate, "axes": "x east, y north, origin at the room's centre"}
    if fmt == "pathfinder":
        geo = pool_geometry(arena.width, arena.depth, arena.goal, pool_diameter)
        gx, gy = geo.goal
        sidecar = {
            **common, "units_per_m": room_scale(arena.width, arena.depth, pool_diameter), "room": room,
            "pool_diameter": pool_diameter, "pool_centre": [0.0, 0.0], "goal": [gx, gy],
            "goal_diameter": geo.goal_diameter,
            "tool": f"jsl-pathfinder {PATHFINDER_VERSION}", "layout": "ezTrack (File, FPS, Frame, X, Y)",
            "enter": {"Software": "ezTrack", "Goal Position (x,y)": f"{gx:.2f},{gy:.2f}",
                      "Goal Diameter (cm)": f"{geo.goal_diameter:.2f}", "Maze Diameter (cm)": f"{pool_diameter:g}",
                      "Maze Centre (x,y)": "0,0", "Angular Corridor Width (degrees)": f"{geo.corridor_width:g}",
                      "Chaining Annulus Width (cm)": f"{geo.chaining_radius:g}",
                      "Thigmotaxis Zone Size (cm)": f"{geo.thigmotaxis_zone:g}",
                      "File > Open Directory": TRACKS},
        }
    else:
        u = RTRACK_UNITS_PER_M
        gx, gy, gr = ((arena.goal[0] - arena.width / 2) * u, (arena.goal[1] - arena.depth / 2) * u, arena.goal[2] * u)
        gx, gy, gr = round(gx, 6), round(gy, 6), round(gr, 6)  # no 250.00000000000003
        trial_length = math.ceil(max(durations, default=0.0))
        room["circumscribed_radius_m"] = math.hypot(arena.width, arena.depth) / 2
        sidecar = {
            **common, "units": "cm", "units_per_m": u, "room": room,
            "arena_choice": arena_choice, "arena_radius_cm": radius, "pool_diameter": 2 * radius,
            "pool_centre": [0.0, 0.0], "goal": [gx, gy], "goal_diameter": 2 * gr,
            "points": points, "points_outside_arena": outside,
            "tool": "Rtrack", "layout": "raw.csv (Time, X, Y)", "arena": "arena.txt",
            "experiment": "experiment.csv", "trial_length_s": trial_length}
        io.write_text(out / "arena.txt", "\n".join([
            "type = mwm", "time.units = s", f"trial.length = {trial_length}",
            f"arena.bounds = circle 0 0 {radius!r}", f"goal = circle {gx!r} {gy!r} {gr!r}", ""]))
        io.write_csv(out / "experiment.csv",
                     ("_TrackID", "_TargetID", "_Day", "_Trial", "_Arena", "_TrackFile", "_TrackFileFormat"),
                     ([track_id(i), "robot", 1, i + 1, "arena.txt", f"{TRACKS}/{track_name(i)}", "raw.csv"]
                      for i in range(len(episodes))))
    io.write_json(out / EXPORT_FILES[fmt][0], sidecar)
    return sidecar

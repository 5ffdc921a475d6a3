"""Table I (node coverage against SOFM size) with Figs. 3, 4, 7 and the U-matrix: the one pipeline
behind ``watermaze table1`` and the table1 stage of ``watermaze reproduce``.

Steps: the vectors of ``vectors`` random poses (cached as a samples file in the cache folder,
``experiments/coverage.py``); one map per size, all trained on one seeded subset of ``train`` of them
(``experiments/maps.py``); the coverage statistics of each map and the self-transitions of a random
walk (``analysis/coverage.py``); ``table1.csv`` and ``table1.md`` (``reports/table1.py``); the
figures of the :data:`FIGURE_MAPS` (trained like the others if not among the sizes;
``reports/sofm_figures.py``); last ``table1.json``, the record of :func:`inputs` and the rows.

A rerun whose :func:`inputs` match ``table1.json`` (and whose files are all there) reuses the table
instead of computing it again; one whose inputs differ computes it again, with a warning naming the
first difference.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from perception.sofm import FORMAT_VERSION as SOFM_VERSION

from .. import io
from ..config import Config, to_dict
from ..errors import warn
from ..analysis.coverage import falls_with_size, table1_rows
from ..experiments.coverage import WALK_MOVES, cached_samples, walk_vectors
from ..experiments.maps import train_maps
from ..experiments.sampling import FORMAT_VERSION as SAMPLES_VERSION
from ..fingerprint import digest, first_difference, world
from ..reports.sofm_figures import table1_figures
from ..reports.report import provenance, tree_state
from ..reports.table1 import table1_markdown, write_table1

RECORD = "table1.json"
FORMAT, VERSION = "watermaze-mj table1", 1
FIGURE_MAPS = ((8, 8), (20, 20))
"""The map of Figs. 3 and 7, and that of Fig. 4 and the U-matrix (the paper's)."""
FILES = ("table1.csv", "table1.md", "fig3.png", "fig4.png", "fig7.png", "umatrix.png")
"""What the pipeline writes into its folder besides :data:`RECORD` (and the cached vectors)."""


@dataclass(frozen=True)
class Table1Settings:
    """What Table I is made of, besides the config."""

    vectors: int  # random poses whose vectors are mapped to nodes
    sizes: tuple[tuple[int, int], ...]  # the maps, (rows, cols), in the table's order
    train: int  # training vectors per map, a seeded subset of the vectors
    seed: int  # the maps' seed (their subset, their initial weights, the random walk)
    camera: str  # "rendered" or "analytic"
    poses_seed: int | None = None  # the poses' seed (default: ``seed``)
    fig3_camera: str = "forward"
    fig4_node: int | None = None  # default: the busiest node
    fig7_node: int | None = None
    max_arrows: int = 2000
    walk_moves: int = WALK_MOVES  # the random walk behind the self-transition column

    @property
    def pose_seed(self) -> int:
        return self.seed if self.poses_seed is None else self.poses_seed


@dataclass
class Table1:
    """A Table I: its rows, the files it wrote, and whether it was reused."""

    rows: list[dict]
    files: tuple[Path, ...]
    reused: bool
    vectors_file: Path | None = None  # the cached samples file (None when reused)
    seconds: dict[str, float] = field(default_factory=dict)  # vectors, training, coverage, figures

    @property
    def markdown(self) -> str:
        """The table as ``table1.md`` holds it."""
        return table1_markdown(self.rows)

    def falls(self, key: str) -> bool:
        """Whether ``key`` strictly falls from each map to the next larger one (the paper's claim)."""
        return falls_with_size(self.rows, key)


def inputs(cfg: Config, st: Table1Settings) -> dict:
    """Everything that makes a Table I: the config sections it reads (the world: poses, vectors, the
    walk; ``sofm`` does not enter, ``train`` says how many vectors each map trains on), the settings,
    the walk's length and how it is recorded (``graph.record``, where it is not the default), and the
    formats of the files it reads and of the code that makes them."""
    recording = {"record": cfg.graph.record} if "record" in to_dict(cfg)["graph"] else {}
    return json.loads(json.dumps({
        "config": world(cfg), "settings": {**_settings(st), "poses_seed": st.pose_seed},
        "walk_moves": st.walk_moves, **recording,
        "formats": {"table1": VERSION, "samples": SAMPLES_VERSION, "sofm": SOFM_VERSION}}))


def _settings(st: Table1Settings) -> dict:
    """The settings as :func:`inputs` records them: the walk's length apart, as ``walk_moves`` (where it
    was recorded before it was a setting, so that the records made then still match)."""
    return {k: v for k, v in dataclasses.asdict(st).items() if k != "walk_moves"}


def make_table1(cfg: Config, st: Table1Settings, out: Path, cache: Path | None = None, workers: int | None = None,
                progress: bool = True, stale: str = "refuse", reuse: bool = True) -> Table1:
    """Table I of ``st`` into ``out`` (vectors cached in ``cache``, default ``out``; ``stale``: what a
    cached file of other settings gets, ``coverage.cached_samples``). ``reuse``: return the table of
    ``out / table1.json`` when its :func:`inputs` match."""
    out = Path(out)
    want = inputs(cfg, st)
    tree = tree_state(out)
    if reuse:
        kept = _reusable(out, want)
        if kept is not None:
            return kept
    clock = [time.perf_counter()]
    poses, vectors, path = cached_samples(cfg, st.vectors, st.pose_seed, st.camera, Path(cache or out), workers,
                                          progress=progress, stale=stale)
    clock.append(time.perf_counter())
    maps = train_maps(vectors, st.sizes, st.train, st.seed, progress=progress)
    clock.append(time.perf_counter())
    walk = walk_vectors(cfg, st.camera, st.seed, st.walk_moves, workers=workers)
    rows = table1_rows(maps, poses, vectors, progress=progress, walk=walk)
    written = write_table1(rows, out)
    clock.append(time.perf_counter())
    missing = [s for s in FIGURE_MAPS if s not in maps]
    maps = {**maps, **train_maps(vectors, missing, st.train, st.seed)}
    small, large = (maps[s] for s in FIGURE_MAPS)
    written += table1_figures(cfg, small, large, poses, vectors, out, st.fig3_camera, st.fig4_node, st.fig7_node,
                              st.max_arrows, st.seed)
    clock.append(time.perf_counter())
    io.write_json(out / RECORD, {"format": FORMAT, "version": VERSION, "fingerprint": digest(want), "inputs": want,
                                 "rows": rows, **provenance(tree, out)})
    seconds = {k: b - a for k, a, b in zip(("vectors", "training", "coverage", "figures"), clock, clock[1:])}
    return Table1(rows, tuple(written), False, path, seconds)


def _reusable(out: Path, want: dict) -> Table1 | None:
    """The table recorded in ``out`` if it was made of ``want`` and its files are all there; else None
    (with a warning when there was a table, made of other inputs or incomplete)."""
    path = out / RECORD
    if not path.exists():
        if any((out / f).exists() for f in FILES[:2]):
            warn(f"{out / FILES[0]} has no {RECORD} saying what made it: computing Table I again")
        return None
    try:
        record = json.loads(path.read_text())
        ok = record.get("format") == FORMAT and record.get("version") == VERSION
        diff = first_difference(record.get("inputs"), want) if ok else f"{RECORD} of another format or version"
    except (OSError, ValueError, AttributeError) as exc:
        warn(f"{path} cannot be read ({exc}): computing Table I again")
        return None
    if diff is None and record.get("fingerprint") != digest(want):
        diff = "its fingerprint"
    if diff is not None:
        warn(f"Table I in {out} was made with other inputs ({diff}): computing it again")
        return None
    lost = [f for f in FILES if not (out / f).exists()]
    if lost:
        warn(f"Table I in {out} lacks {lost[0]}: computing it again")
        return None
    return Table1(record["rows"], tuple(out / f for f in FILES), True)

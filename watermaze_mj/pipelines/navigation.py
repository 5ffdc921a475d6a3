"""One navigator's work: collect transitions, train TD, train a deep-RL agent, evaluate a navigator, film
its test episodes. The pipelines behind ``watermaze collect``, ``train-td``, ``train-rl``, ``evaluate`` and
``video`` (``commands/navigation.py``, ``commands/reproduce.py``), which check the arguments first.

Each takes a :class:`Run` (the output folder, the seed, the backends, the SOFM file and the workers), gets
its SOFM (:func:`som_for`: the given file, or a new ``[sofm]`` map saved as ``som.npz`` in the folder),
computes with ``experiments/``, writes its artifacts and a tidy CSV of episodes (one row per pose) and
prints a line per file it wrote. See docs/experiments.md.

Nothing the user made is replaced (docs/cli.md, "Files a command replaces"): before anything is computed,
a pipeline refuses with one line a file it would write that exists and is not an output of the same
command in the same folder, that is, one its JSON record there (written last: ``command`` and ``files``)
names; the video file is never replaced. An existing ``som.npz`` is reused where it records exactly the
map that would be trained (the same vector sections, camera, seed and sample count: the same map), else
refused.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

from navigation import GraphNavigator, load_navigator
from watermaze_common import artifacts

from .. import io
from .. import methods as registry
from ..analysis.episodes import summarise, write_episodes_csv
from ..config import Config, to_dict
from ..errors import InputError
from ..experiments.maps import check_sofm_file, load_sofm, sofm_provenance, train_sofm
from ..experiments.navigators import Sources, navigator
from ..experiments.rl import OBSERVATION, RL_ALGOS, policy_provenance, require_sb3, train_rl
from ..experiments.training import (check_navigator_file, collect_transitions, evaluate, graph_of,
                                    navigator_provenance, save_transitions, train_td)
from ..infra.pool import default_workers
from ..maze import Backends
from .video import record_trials

__all__ = ["RL_ALGOS", "Run", "check_rl_extra", "navigator_for", "observes_node", "run_collect", "run_evaluate",
           "run_train_rl", "run_train_td", "run_video", "som_for"]
"""``RL_ALGOS``, the deep-RL agents ``train_rl`` trains, is the choice list of ``train-rl --algo``."""


@dataclass(frozen=True)
class Run:
    """What every navigator pipeline shares: ``out`` (the folder of its files), ``seed``, ``backends``,
    ``som`` (a saved SOFM; None: train a ``[sofm]`` map from ``seed`` and save ``out / som.npz``) and
    ``workers`` (None: all cores)."""

    out: Path
    seed: int
    backends: Backends
    som: Path | None = None
    workers: int | None = None

    def info(self, cfg: Config, seconds: float) -> dict:
        """What a run's JSON records besides its results."""
        return {"seed": self.seed, "sim": self.backends.sim, "camera": self.backends.camera,
                "wall_s": round(seconds, 3), "som": str(self.som) if self.som else "som.npz", "config": to_dict(cfg)}


def check_rl_extra() -> None:
    """A one-line error where the ``[rl]`` extra (Stable-Baselines3, torch) is missing: called by
    ``train-rl`` before it makes anything."""
    require_sb3()


def observes_node(algo: str) -> bool:
    """Whether the deep-RL agent ``algo`` observes the SOFM node (and so needs a SOFM)."""
    return OBSERVATION[algo] == "node"


def som_for(cfg: Config, run: Run, needed: bool = True):
    """The SOFM of ``run.som``, or a new ``[sofm]`` map saved in ``run.out``; None where it is not
    ``needed`` (a navigator that reads no node) and no SOFM file is given."""
    if run.som is None and not needed:
        return None
    if run.som is not None:
        som = load_sofm(run.som)
        check_sofm_file(str(run.som), som, cfg)
        return som
    camera, path = run.backends.camera, run.out / "som.npz"
    made = sofm_provenance(cfg, camera, seed=run.seed, samples=cfg.sofm.train_samples)
    if path.exists() or path.is_symlink():
        som = _same_map(path, made, cfg)
        if som is None:
            raise InputError(f"{str(path)!r} exists and is not the map this command would train (it records other "
                             f"settings, or none); pass --som {str(path)!r} to use it, or choose another --out")
        print(f"reused {path}: the {som.rows}x{som.cols} SOFM of these settings, camera and seed, made earlier")
        return som
    som = train_sofm(cfg, run.seed, camera, workers=run.workers, progress=True)
    som.save(path, provenance=made)
    print(f"wrote {path}: a {som.rows}x{som.cols} SOFM from {cfg.sofm.train_samples} "
          f"{camera} vectors (seed {run.seed})")
    return som


def _same_map(path: Path, made: dict, cfg: Config):
    """The map at ``path`` if it records exactly the provenance ``made`` and has ``cfg``'s size (so it is
    the map that training would give again), else None."""
    try:
        som = load_sofm(path)
    except (InputError, ValueError):
        return None
    same = som.provenance == json.loads(json.dumps(made)) and (som.rows, som.cols) == (cfg.sofm.rows, cfg.sofm.cols)
    return som if same else None


def check_outputs(out: Path, command: str, record: str, names: list[str]) -> None:
    """Refuse (one line) where a file ``out / name`` that ``command`` would write exists and is not its own:
    named by its ``record`` (a JSON file in ``out`` written by ``command``, with ``files``)."""
    recorded = _recorded_files(out / record, command)
    ours = {record, *recorded} if recorded else set()
    for name in [*names, record]:
        path = out / name
        if (path.exists() or path.is_symlink()) and name not in ours:
            raise InputError(f"{str(path)!r} exists and is not an output of `watermaze {command}` in this folder "
                             f"(no {record} of it names the file); move it away, or choose another --out")


def _recorded_files(path: Path, command: str) -> list[str]:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return []
    if not isinstance(data, dict) or data.get("command") != command or not isinstance(data.get("files"), list):
        return []
    return [f for f in data["files"] if isinstance(f, str)]


def navigator_for(cfg: Config, som, method: registry.Method, seed: int, transitions: Path | None = None,
                  size: int | None = None, load: Path | None = None):
    """(navigator, training size or None) of ``method``, built from its files (checked by the command:
    ``transitions`` of `watermaze collect`, of which the first ``size``; ``load``, a saved navigator)."""
    if method.name == "graph" and load is not None:
        nav = GraphNavigator.load(load, expect_nodes=som.n_nodes)
        check_navigator_file(str(load), nav, som, cfg)
        return nav, nav.n_transitions
    sources = Sources(transitions, lambda n: load, lambda name, n: load, cfg)
    if "transitions" in method.needs:
        size = len(sources.transitions(som)) if size is None else size
    else:
        size = None
    nav = navigator(method, cfg, som, seed, size, sources)
    if load is not None:
        check_navigator_file(str(load), load_navigator(load) if method.name == "hybrid" else nav, som, cfg)
    if "sb3" in method.needs:
        size = (nav.provenance or {}).get("rl", {}).get("steps")
    return nav, size


def check_headers(som: Path | None, transitions: Path | None, load: Path | None) -> None:
    """The headers of the input files read (bounded and checked: watermaze_common/artifacts.py) before
    anything is computed or written: a damaged or hostile ``--som``, ``--transitions`` or ``--load`` file
    is refused in one line before a folder is made or a map trained for it."""
    for path, what in ((som, "SOFM file"), (transitions, "transitions file"), (load, "navigator file")):
        if path is not None:
            artifacts.read_header(path, what, InputError)


def _workers(run: Run) -> int:
    return run.workers or default_workers()


def _write_record(path: Path, command: str, files: list[str], data: dict) -> None:
    """A command's JSON record, written last: ``data`` plus ``command`` and ``files``, the outputs it wrote
    (what a rerun of the command into this folder may replace: :func:`check_outputs`)."""
    io.write_json(path, {**data, "command": command, "files": sorted(files)})
    print(f"wrote {path}")


def run_collect(cfg: Config, run: Run, transitions: int) -> None:
    """``transitions`` random-walk transitions: ``transitions.npz``, the graph navigator of them all
    (``graph.npz``), the walks (``walks.csv``) and ``collect.json``."""
    out = run.out
    files = ["transitions.npz", "graph.npz", "walks.csv"]
    check_outputs(out, "collect", "collect.json", files)
    som = som_for(cfg, run)
    t0 = time.perf_counter()
    tr = collect_transitions(cfg, som, transitions, run.seed, run.backends, _workers(run), progress=True)
    seconds = time.perf_counter() - t0
    save_transitions(out / "transitions.npz", tr)
    print(f"wrote {out / 'transitions.npz'}: {len(tr)} transitions in {seconds:.1f} s")
    graph = graph_of(cfg, tr)
    graph.save(out / "graph.npz", provenance=navigator_provenance(cfg, som, run.backends))
    print(f"wrote {out / 'graph.npz'}: the graph navigator of all {len(tr)} transitions")
    write_episodes_csv(out / "walks.csv", tr.segments())
    print(f"wrote {out / 'walks.csv'}")
    _write_record(out / "collect.json", "collect", files, {
        "transitions": len(tr), "platform_hits": int(tr.on_platform.sum()),
        "self_transitions": float((tr.nodes == tr.next_nodes).mean()), "avoided": float(tr.avoided.mean()),
        "reachable_fraction": graph.reachable_fraction(), **run.info(cfg, seconds)})


def run_train_td(cfg: Config, run: Run, moves: int, checkpoints: list[int]) -> None:
    """TD on its own episodes for ``moves`` moves: ``td-N.npz`` after each of ``checkpoints`` and at the
    end, the training episodes (``training.csv``) and ``train-td.json``."""
    out = run.out
    check_outputs(out, "train-td", "train-td.json", [f"td-{n}.npz" for n in {*checkpoints, moves}] + ["training.csv"])
    som = som_for(cfg, run)
    episodes, t0 = [], time.perf_counter()
    snaps = train_td(cfg, som, moves, run.seed, run.backends, checkpoints, on_episode=episodes.append,
                     progress=True)
    seconds = time.perf_counter() - t0
    files = {}
    for n, nav in snaps.items():
        nav.save(out / f"td-{n}.npz", provenance=navigator_provenance(cfg, som, run.backends))
        files[n] = f"td-{n}.npz"
        print(f"wrote {out / files[n]}: TD after {n} training moves")
    write_episodes_csv(out / "training.csv", episodes)
    print(f"wrote {out / 'training.csv'}: {len(episodes)} training episodes in {seconds:.1f} s")
    _write_record(out / "train-td.json", "train-td", [*files.values(), "training.csv"], {
        "moves": moves, "checkpoints": files, "episodes": len(episodes),
        "platform_reached": int(sum(e.success for e in episodes)), **run.info(cfg, seconds)})


def run_train_rl(cfg: Config, run: Run, algo: str, steps: int, checkpoints: list[int]) -> None:
    """The deep-RL agent ``algo`` for ``steps`` environment steps: ``ALGO-N.npz`` (a numpy policy) after
    each of ``checkpoints`` and at the end, and ``train-rl.json``; a SOFM only where it observes the node."""
    out = run.out
    check_outputs(out, "train-rl", "train-rl.json", [f"{algo}-{n}.npz" for n in {*checkpoints, steps}])
    som = som_for(cfg, run, needed=observes_node(algo))
    t0 = time.perf_counter()
    snaps = train_rl(cfg, som, algo, steps, run.seed, run.backends, checkpoints, progress=True)
    seconds = time.perf_counter() - t0
    files = {}
    for n, nav in snaps.items():
        name = f"{algo}-{n}.npz"
        nav.save(out / name, provenance={**policy_provenance(cfg, algo, som, run.backends, n),
                                         "training": nav.training})
        files[n] = name
        print(f"wrote {out / name}: the {algo} policy that took step {n}")
    _write_record(out / "train-rl.json", "train-rl", list(files.values()), {"algo": algo, "steps": steps, "checkpoints": files,
                                        "observation": OBSERVATION[algo], **run.info(cfg, seconds),
                                        "som": str(run.som) if som is not None and run.som else
                                        ("som.npz" if som is not None else None)})


def run_evaluate(cfg: Config, run: Run, method: registry.Method, episodes: int | None = None,
                 transitions: Path | None = None, size: int | None = None, load: Path | None = None) -> None:
    """``episodes`` test episodes (default ``[evaluation] episodes``) of ``method``'s navigator, learning
    off, from uniformly random starts: ``episodes-METHOD.csv``, ``evaluate-METHOD.json`` and a summary line."""
    out, kind = run.out, method.name
    check_outputs(out, "evaluate", f"evaluate-{kind}.json", [f"episodes-{kind}.csv"])
    som = som_for(cfg, run, needed=method.reads_node)
    nav, size = navigator_for(cfg, som, method, run.seed, transitions, size, load)
    n = episodes or cfg.evaluation.episodes
    t0 = time.perf_counter()
    eps = evaluate(cfg, som, nav, n, run.seed, run.backends, _workers(run), progress=True)
    seconds = time.perf_counter() - t0
    write_episodes_csv(out / f"episodes-{kind}.csv", eps)
    print(f"wrote {out / f'episodes-{kind}.csv'}")
    s = summarise(eps)
    _write_record(out / f"evaluate-{kind}.json", "evaluate", [f"episodes-{kind}.csv"], {
        "navigator": kind, "training_size": size, **s, **run.info(cfg, seconds),
        "som": str(run.som) if run.som else ("som.npz" if som else None)})
    ci = "" if s["ci_low"] is None else f" (95% CI {s['ci_low']:.2f}..{s['ci_high']:.2f})"
    print(f"{kind}: {n} episodes, mean moves {s['mean_moves']:.2f}{ci}, "
          f"{s['success_rate']:.1%} reached the platform; {seconds:.1f} s")


def run_video(cfg: Config, run: Run, method: registry.Method, episodes: int, path: Path, fps: float,
              transitions: Path | None = None, size: int | None = None, load: Path | None = None) -> None:
    """A video (``path``, .mp4 or .gif) of test episodes ``0 .. episodes - 1`` of ``method``'s navigator,
    one frame per pose (``pipelines/video.py``); a new SOFM, where one is needed, goes to ``run.out``. An
    existing ``path`` is refused (nothing records that a video is this command's)."""
    if path.exists() or path.is_symlink():
        raise InputError(f"--out {str(path)!r} exists; move it away, or give another file name")
    som = som_for(cfg, run, needed=method.reads_node)
    nav, size = navigator_for(cfg, som, method, run.seed, transitions, size, load)
    label = method.name + (f", {size:,} {'steps' if 'sb3' in method.needs else 'transitions'}" if size else "")
    t0 = time.perf_counter()
    frames = record_trials(cfg, som, nav, episodes, run.seed, run.backends, path, label, fps)
    print(f"wrote {path}: {episodes} episodes, {frames} frames; {time.perf_counter() - t0:.1f} s")

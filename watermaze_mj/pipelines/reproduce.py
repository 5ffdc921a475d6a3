"""`watermaze reproduce`: the paper's Fig. 6 and Table I, the figures, a trial video and a report.

Stages (each resumable; results are files written atomically):

1. **maps**: per seed, a 20 x 20 SOFM from 10,000 random poses (``seed-S/som.npz``).
2. **training**: per seed, one collection of random-walk transitions of the
   largest training size (``seed-S/transitions.npz``; the graph at size N uses
   its first N) and one TD training run of that many moves, checkpointed at
   every size (``seed-S/td/td-N.npz``). Nested budgets: a seed costs its
   largest size, not the sum. On the fast path the seeds' TD runs move in lock
   step in one task (:func:`~watermaze_mj.experiments.training.train_td_seeds`,
   the same navigators as one run per seed).
3. **evaluation**: per seed, method (graph, td) and size, plus the random and
   oracle baselines: the test episodes from the seed's starts
   (``results/METHOD-SIZE-seedS.json``, one row of ``fig6.csv`` each).
4. **table1**: Table I on its own random poses, and Figs. 3, 4, 7 and the U-matrix.
5. **report**: ``fig6.csv``, ``fig6.png``, ``trial.mp4``, ``report.md``, ``run.json``.

Stages 2 and 3 are one pipeline of tasks on a local process pool (spawn) or on
Ray, one task per process: an evaluation starts as soon as the training task
it needs is done, while other seeds' TD runs go on; their results depend only on their arguments, so every
executor gives the same files. Stages 1 and 4 render in parallel themselves.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np
from navigation.storage import FORMAT_VERSION as NAVIGATOR_VERSION
from perception.sofm import FORMAT_VERSION as SOFM_VERSION
from perception.sofm import SOFM

from .. import io, methods as registry
from ..config import SCALES, Config, Scale, check_choice, from_dict, to_dict
from ..maze import Backends
from ..seeds import TABLE1_OFFSET
from ..experiments.coverage import WALK_MOVES
from ..analysis.diagnostics import diagnostics
from ..analysis.episodes import summarise
from ..errors import InputError, warn
from ..infra.executor import Task, run_tasks
from ..infra.runfolder import claim, holds_lock
from ..experiments.sampling import FORMAT_VERSION as SAMPLES_VERSION
from ..experiments.maps import load_sofm, save_sofm, train_sofm
from ..analysis.metrics import STRATEGIES, episode_metrics
from ..experiments.navigators import Sources, fresh, navigator
from ..experiments.rl import policy_provenance, require_sb3, train_rl
from ..experiments.training import FORMAT_VERSION as TRANSITIONS_VERSION
from ..experiments.training import (collect_transitions, evaluate, load_transitions, navigator_provenance,
                                    save_transitions, train_td, train_td_seeds)
from ..fingerprint import digest, of_file, recorded
from ..reports.fig6 import (aggregate, claims, mdp_check, plot_fig6, write_comparisons_csv, write_fig6_csv,
                            write_strategies_csv)
from ..reports.report import provenance, tree_state, versions, write_report
from ..reports.table1 import figure_captions, table1_markdown
from .table1 import FIGURE_MAPS, Table1Settings, make_table1
from .video import record_trials


RESULT_VERSION = 2
"""The format of ``results/*.json`` (one Fig. 6 point each; 2: with its diagnostics)."""
DERIVED = ("results", "seed-*", "fig6.csv", "fig6.png", "strategies.csv", "comparisons.csv", "table1.csv", "table1.md",
           "table1.json", "fig3.png", "fig4.png", "fig7.png", "umatrix.png", "trial.mp4", "report.md", "run.json")
"""What a reproduction writes into its folder (``--restart`` removes these; ``cache/`` is kept: its files are
checked against the settings whenever they are used, and made again where they differ)."""

# --------------------------------------------------------------------------- task functions (run in workers)


def task_collect(cfg: dict, seed: int, n: int, backends: Backends, som: str, out: str, fingerprint: str) -> None:
    tr = collect_transitions(from_dict(cfg), load_sofm(som), n, seed, backends, workers=1)
    save_transitions(out, tr, fingerprint)


def _save_checkpoints(cfg: Config, som: SOFM, backends: Backends, snaps: dict, folder: str, fingerprint: str) -> None:
    Path(folder).mkdir(parents=True, exist_ok=True)
    for n, nav in snaps.items():
        path = Path(folder) / f"td-{n}.npz"
        prov = navigator_provenance(cfg, som, backends, of_file(fingerprint, path))
        nav.save(path, provenance={**prov, "training": getattr(nav, "training", None)})


def _self_shares(snaps: dict) -> dict[str, float]:
    return {str(n): nav.training["self_transitions"] for n, nav in snaps.items() if getattr(nav, "training", None)}


def task_train_td(cfg: dict, seed: int, moves: int, checkpoints: list[int], backends: Backends, som: str,
                  folder: str, out: str, fingerprint: str) -> None:
    t0 = time.perf_counter()
    config, sofm = from_dict(cfg), load_sofm(som)
    snaps = train_td(config, sofm, moves, seed, backends, checkpoints=checkpoints)
    _save_checkpoints(config, sofm, backends, snaps, folder, fingerprint)
    io.write_json(out, {"seed": seed, "moves": moves, "checkpoints": sorted(snaps), "self_transitions": _self_shares(snaps),
                        "seconds": time.perf_counter() - t0, "fingerprint": of_file(fingerprint, out)})


def task_train_td_lockstep(cfg: dict, seeds: list[int], moves: int, checkpoints: list[int], backends: Backends,
                           soms: list[str], folders: list[str], outs: list[str], fingerprint: str) -> None:
    """The fast path's TD runs of all seeds in lock step (the same navigators as one run per seed)."""
    t0 = time.perf_counter()
    config, maps = from_dict(cfg), [load_sofm(p) for p in soms]
    runs = train_td_seeds(config, maps, moves, seeds, backends, checkpoints)
    seconds = time.perf_counter() - t0
    for seed, sofm, snaps, folder, out in zip(seeds, maps, runs, folders, outs):  # the last done.json: the task's
        _save_checkpoints(config, sofm, backends, snaps, folder, fingerprint)
        io.write_json(out, {"seed": seed, "moves": moves, "checkpoints": sorted(snaps),
                            "self_transitions": _self_shares(snaps), "seconds": seconds / len(seeds),
                            "lockstep_seeds": seeds, "fingerprint": of_file(fingerprint, out)})


def task_train_rl(cfg: dict, seed: int, algo: str, steps: int, checkpoints: list[int], backends: Backends, som: str,
                  folder: str, out: str, fingerprint: str) -> None:
    """One seed's deep-RL training run (``experiments/rl.py``): ``folder/ALGO-N.npz`` per checkpoint."""
    t0 = time.perf_counter()
    config, sofm = from_dict(cfg), load_sofm(som)
    snaps = train_rl(config, sofm, algo, steps, seed, backends, checkpoints=checkpoints)
    Path(folder).mkdir(parents=True, exist_ok=True)
    for n, nav in snaps.items():
        path = Path(folder) / f"{algo}-{n}.npz"
        nav.save(path, provenance={**policy_provenance(config, algo, sofm, backends, n, of_file(fingerprint, path)),
                                   "training": nav.training})
    io.write_json(out, {"seed": seed, "algo": algo, "steps": steps, "checkpoints": sorted(snaps),
                        "seconds": time.perf_counter() - t0, "fingerprint": of_file(fingerprint, out)})


def task_train_own(cfg: dict, seed: int, method: str, moves: int, checkpoints: list[int], backends: Backends,
                   som: str, folder: str, out: str, fingerprint: str) -> None:
    """One seed's training run of a method that learns from its own episodes (``learns = "episodes"``,
    watermaze_mj/methods.py): the TD run's episodes and streams with this method's navigator,
    ``folder/NAME-N.npz`` per checkpoint (saved by the navigator's own ``save``)."""
    t0 = time.perf_counter()
    config, sofm, m = from_dict(cfg), load_sofm(som), registry.get(method)
    snaps = train_td(config, sofm, moves, seed, backends, checkpoints=checkpoints, navigator=fresh(m, sofm, seed))
    Path(folder).mkdir(parents=True, exist_ok=True)
    for n, nav in snaps.items():
        path = Path(folder) / f"{m.name}-{n}.npz"
        nav.save(str(path), provenance=navigator_provenance(config, sofm, backends, of_file(fingerprint, path)))
    io.write_json(out, {"seed": seed, "method": m.name, "moves": moves, "checkpoints": sorted(snaps),
                        "self_transitions": _self_shares(snaps), "seconds": time.perf_counter() - t0,
                        "fingerprint": of_file(fingerprint, out)})


RESULT_FIELDS = ("method", "training_size", "seed", "mean_moves", "success_rate", "episodes", "ci_low", "ci_high")


def task_evaluate(cfg: dict, seed: int, method: str, size: int, episodes: int, backends: Backends,
                  seed_dir: str, out: str, fingerprint: str, td_dir: str | None = None, label: str | None = None) -> None:
    """One Fig. 6 point: ``method`` (a registered name or ``module:Class``) after ``size`` samples,
    ``episodes`` test episodes; ``td_dir``: the TD checkpoints' folder (default ``seed_dir/td``);
    ``label``: the method's name in the row (default its registered name)."""
    config, m = from_dict(cfg), registry.get(method)
    td_folder = Path(td_dir) if td_dir is not None else Path(seed_dir) / "td"
    som, nav = _navigator(config, m, size, Path(seed_dir), seed, td_folder)
    t0 = time.perf_counter()
    eps = evaluate(config, som, nav, episodes, seed, backends, workers=1)
    method = m.name
    row = {"method": label or method, "training_size": size, "seed": seed, **summarise(eps),
           "sim": backends.sim, "camera": backends.camera,
           **strategy_summary(config, eps[: config.evaluation.strategy_episodes]),
           "diagnostics": diagnostics(eps, nav, _training_self_share(method, size, Path(seed_dir), td_folder)),
           "seconds": time.perf_counter() - t0, "fingerprint": of_file(fingerprint, out)}
    io.write_json(out, row)


def _training_self_share(method: str, size: int, seed_dir: Path, td_dir: Path) -> float | None:
    """The self-transition share of the training data a point's navigator learned from: its
    first source's (the transitions before the TD run, for the hybrid)."""
    needs = registry.get(method).needs
    if size == 0 or not needs or needs[0] == "sb3":
        return None
    if needs[0] in ("td", "own"):
        done = td_dir / "done.json" if needs[0] == "td" else seed_dir / method / "done.json"
        return json.loads(done.read_text()).get("self_transitions", {}).get(str(size))
    tr = load_transitions(seed_dir / "transitions.npz").head(size)
    return float((tr.nodes == tr.next_nodes).mean())


def strategy_summary(cfg: Config, episodes) -> dict:
    """Search-strategy shares and the mean water-maze measures of ``episodes`` (metrics.py)."""
    ms = [episode_metrics(e, cfg) for e in episodes]
    if not ms:
        return {}
    keys = ("proximity", "cumulative_search_error", "path_length", "latency_s", "corridor_share", "heading_error",
            "target_share", "wall_share")
    mean = {k: float(np.nanmean([m[k] for m in ms])) for k in keys}
    return {"strategies": {s: sum(m["strategy"] == s for m in ms) / len(ms) for s in STRATEGIES},
            "strategy_episodes": len(ms), "measures": mean}


def _navigator(cfg: Config, method: "registry.Method", size: int, seed_dir: Path, seed: int,
               td_dir: Path | None = None):
    """The seed's SOFM and ``method``'s navigator after ``size`` samples (experiments/navigators.py)."""
    som = load_sofm(seed_dir / "som.npz")
    return som, navigator(method, cfg, som, seed, size, Sources.of_seed(seed_dir, td_dir))


# --------------------------------------------------------------------------- the run


def run_settings(cfg: Config, sc: Scale, seeds: list[int], backends: Backends, methods: tuple[str, ...]) -> dict:
    """Everything that determines the results of a reproduction (``settings.json``)."""
    return json.loads(json.dumps({
        "command": "reproduce", "scale": dataclasses.asdict(sc), "seeds": seeds, "methods": list(methods),
        "backends": {"sim": backends.sim, "camera": backends.camera}, "config": to_dict(cfg),
        "formats": {"results": RESULT_VERSION, "transitions": TRANSITIONS_VERSION, "samples": SAMPLES_VERSION,
                    "navigator": NAVIGATOR_VERSION, "sofm": SOFM_VERSION}, **_sources(methods)}))


def _sources(methods: tuple[str, ...]) -> dict:
    """The navigator classes of the methods that are not built in (their code decides the results too)."""
    outside = {registry.get(m).name: registry.get(m).entry_point for m in methods
               if registry.get(m).origin != "built-in"}
    return {"method_classes": outside} if outside else {}


def method_refs(methods) -> tuple[str, ...]:
    """``methods`` checked against the registry (watermaze_mj/methods.py), each once, as the workers will
    name them: a registered name, or ``module:Class`` for a class named on the command line; the
    [rl] extra checked where a method needs it. One line naming the method otherwise."""
    records = [registry.get(m) for m in methods]
    if not records:
        raise InputError("methods must name at least one of " + ", ".join(registry.names(learners=True)))
    seen = [m.name for m in records]
    twice = sorted({n for n in seen if seen.count(n) > 1})
    if twice:
        raise InputError(f"method {twice[0]!r} is named twice")
    baseline = [m.name for m in records if not m.learner]
    if baseline:
        raise InputError(f"method {baseline[0]!r} is a baseline, run beside every reproduction; name learners only")
    if any(m.extra == "rl" for m in records):
        require_sb3()
    return tuple(m.entry_point if m.origin == "named on the command line" else m.name for m in records)


SEEDS = {"quick": 1, "paper": 20}
"""The seeds a scale runs unless told (``--seeds``): the paper's claims need about 20 to be told apart at
1000 samples (docs/results.md, "How the claims are judged"); quick is the one-seed smoke run."""


@holds_lock
def reproduce(cfg: Config, scale: "str | Scale", out: Path, seeds: int | None = None, seed: int = 0,
              backends: Backends = Backends(), executor: str = "local", ray_address: str | None = None,
              workers: int | None = None, video: bool = True, table1: bool = True, progress: bool = True,
              restart: bool = False, methods: tuple[str, ...] | None = None) -> dict:
    """Run (or resume) a reproduction into ``out``; returns the run summary written to run.json.

    ``scale``: "quick" or "paper" (``cfg.scale.quick``, ``cfg.scale.paper``), or a :class:`Scale` (tests use
    tiny ones). ``seeds``: how many (``seed``, ``seed + 1``, ...; default :data:`SEEDS` of the scale, 1 for a
    :class:`Scale`). ``methods``: the learners of Fig. 6, registered names or ``module:Class`` (watermaze_mj/methods.py; default: the registry's
    defaults); the baselines (random, oracle) always run. A folder that holds a run of other settings is
    refused unless ``restart``, and one that another run is using is refused (``infra/runfolder.py``)."""
    methods = method_refs(registry.default_methods() if methods is None else methods)
    sc = scale if isinstance(scale, Scale) else getattr(cfg.scale, check_choice("scale", scale, SCALES))
    if seeds is None:
        seeds = SEEDS.get(scale, 1) if isinstance(scale, str) else 1
    scale = scale if isinstance(scale, str) else "custom"
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    seed_list = [seed + k for k in range(seeds)]
    cfg = cfg.replace(evaluation={"episodes": sc.episodes})
    run_fp = claim(out, run_settings(cfg, sc, seed_list, backends, methods), DERIVED, restart)
    tree = tree_state(out)
    timings: dict[str, float] = {}
    run = dict(executor=executor, workers=workers, ray_address=ray_address, progress=progress)

    t = time.perf_counter()
    _maps(cfg, out, seed_list, backends.camera, workers, progress, run_fp)
    timings["maps"] = time.perf_counter() - t

    # one pipeline: an evaluation starts as soon as its navigator's training task is done
    t = time.perf_counter()
    evaluations = _evaluation_tasks(cfg, out, seed_list, sc, backends, run_fp, methods)
    run_tasks(_training_tasks(cfg, out, seed_list, sc, backends, run_fp, methods) + evaluations,
              desc="training + evaluation", **run)
    timings["training + evaluation"] = time.perf_counter() - t

    rows = [json.loads(Path(task.out).read_text()) for task in evaluations]
    write_fig6_csv(out / "fig6.csv", rows)
    write_strategies_csv(out / "strategies.csv", rows)
    points = aggregate(rows, cfg.episode.max_moves)
    plot_fig6(points, out / "fig6.png", cfg, title=f"{scale} scale, {len(seed_list)} seed(s), {backends}")

    table1_md, figures = None, {"Fig. 6": "fig6.png"}
    if table1:
        t = time.perf_counter()
        table1_md = _table1(cfg, out, seed_list[0], sc, backends.camera, workers, progress)
        figures.update(figure_captions(*FIGURE_MAPS))
        timings["table1"] = time.perf_counter() - t
    if video:
        t = time.perf_counter()
        _video(cfg, out, seed_list[0], max(sc.sizes), backends, sc.video_episodes)
        figures["Trial video: the graph navigator after the largest training size"] = "trial.mp4"
        timings["video"] = time.perf_counter() - t

    claim_list = claims(points, rows)
    write_comparisons_csv(out / "comparisons.csv", claim_list)
    write_report(out, cfg=cfg, scale=scale, seeds=seed_list, sim=backends.sim, camera=backends.camera,
                 episodes=sc.episodes, points=points, claim_list=claim_list, table1_md=table1_md,
                 figures=figures, timings=timings, rows=rows)
    summary = {"scale": scale, "scale_settings": {"sizes": list(sc.sizes), "episodes": sc.episodes,
                                                   "table1_vectors": sc.table1_vectors},
               "seeds": seed_list, "sim": backends.sim, "camera": backends.camera, "executor": executor,
               "config": to_dict(cfg), "versions": versions(), **provenance(tree, out), "timings_s": timings,
               "task_seconds": _task_seconds(out, seed_list, rows),
               "claims": [c.__dict__ for c in claim_list],
               "mdp": [{"training_size": n, "held": v, "evidence": ev} for n, v, ev in mdp_check(points, rows)]}
    io.write_json(out / "run.json", summary)
    return summary


def _task_seconds(out: Path, seeds: list[int], rows: list[dict]) -> dict[str, float]:
    """Busy seconds summed over tasks: each seed's TD and deep-RL training runs, and the test
    episodes of each method."""
    def training(name: str) -> float:
        return float(sum(json.loads(p.read_text()).get("seconds", 0.0) for s in seeds
                         if (p := _seed_dir(out, s) / name / "done.json").exists()))

    out_s = {"td_training": training("td"), "evaluation": float(sum(r.get("seconds", 0.0) for r in rows))}
    trained = [m.name for m in registry.methods().values() if {"sb3", "own"} & set(m.needs)]
    out_s.update({f"{name}_training": t for name in trained if (t := training(name)) > 0})
    for method in sorted({r["method"] for r in rows}):
        out_s[f"evaluation_{method}"] = float(sum(r.get("seconds", 0.0) for r in rows if r["method"] == method))
    return out_s


def _seed_dir(out: Path, seed: int) -> Path:
    return out / f"seed-{seed}"


def _maps(cfg: Config, out: Path, seeds: list[int], camera: str, workers: int | None, progress: bool,
          run_fp: str) -> None:
    """Each seed's SOFM, made by :func:`~watermaze_mj.experiments.maps.train_sofm`, with the
    vectors cached in ``out/cache`` (a rerun after an interrupt does not render them again). A map
    file that does not record this run's fingerprint is made again, with a warning."""
    for s in seeds:
        path = _seed_dir(out, s) / "som.npz"
        fp = of_file(task_fingerprint(run_fp, f"som-{s}"), path)
        if path.exists() and recorded(path) == fp:
            continue
        if path.exists():
            warn(f"{path} was not made by this run (its fingerprint differs or is unreadable): making it again")
        som = train_sofm(cfg, s, camera, workers, progress, cache=out / "cache")
        save_sofm(som, path, cfg, camera, seed=s, fingerprint=fp)


TD_LOCKSTEP = "td-lockstep"  # the key of the fast path's one TD task for all seeds


def _td_key(seed: int, seeds: list[int], backends: Backends) -> str:
    """The training task a seed's TD checkpoints come from: on the fast path all seeds' runs move
    in lock step in one task (``backends.lockstep``), else one task per seed, in parallel."""
    return TD_LOCKSTEP if backends.lockstep and len(seeds) > 1 else f"td-{seed}"


def task_fingerprint(run_fp: str, key: str) -> str:
    """The fingerprint of the task ``key`` of the run of fingerprint ``run_fp``."""
    return digest([run_fp, key])


def _task(run_fp: str, key: str, fn: str, out: str, kwargs: dict, after: tuple = (), files: tuple = ()) -> Task:
    fp = task_fingerprint(run_fp, key)
    return Task(key, f"{__name__}:{fn}", out, {**kwargs, "out": out, "fingerprint": fp}, after, fp, files)


def _checkpoint_files(seed_dir: Path, sizes) -> tuple[str, ...]:
    return tuple(str(seed_dir / "td" / f"td-{n}.npz") for n in sorted(set(sizes)))


def _training_tasks(cfg: Config, out: Path, seeds: list[int], sc: Scale, backends: Backends,
                    run_fp: str, methods: tuple[str, ...] = ()) -> list[Task]:
    """The training tasks the ``methods`` (registered names or ``module:Class``) need (their records' ``needs``):
    per seed, one collection of random-walk transitions, TD's run, and each Stable-Baselines3 or own-episodes run."""
    top = max(sc.sizes)
    tasks = []
    if top == 0:
        return tasks
    records = [registry.get(m) for m in methods]
    needs = {n for m in records for n in m.needs}
    for s in seeds:
        d = _seed_dir(out, s)
        common = {"cfg": to_dict(cfg), "seed": s, "backends": backends, "som": str(d / "som.npz")}
        if "transitions" in needs:
            tasks.append(_task(run_fp, f"collect-{s}", "task_collect", str(d / "transitions.npz"), {**common, "n": top}))
        for ref, m in zip(methods, records):
            folder = d / m.name
            files = tuple(str(folder / f"{m.name}-{n}.npz") for n in sorted(set(sc.sizes)))
            if "sb3" in m.needs:
                tasks.append(_task(run_fp, f"{m.name}-train-{s}", "task_train_rl", str(folder / "done.json"),
                                   {**common, "algo": m.name, "steps": top, "checkpoints": list(sc.sizes),
                                    "folder": str(folder)}, files=files))
            if "own" in m.needs:
                tasks.append(_task(run_fp, f"{m.name}-train-{s}", "task_train_own", str(folder / "done.json"),
                                   {**common, "method": ref, "moves": top, "checkpoints": list(sc.sizes),
                                    "folder": str(folder)}, files=files))
        if "td" in needs and _td_key(s, seeds, backends) != TD_LOCKSTEP:
            tasks.append(_task(run_fp, f"td-{s}", "task_train_td", str(d / "td" / "done.json"),
                               {**common, "moves": top, "checkpoints": list(sc.sizes), "folder": str(d / "td")},
                               files=_checkpoint_files(d, sc.sizes)))
    if "td" in needs and _td_key(seeds[0], seeds, backends) == TD_LOCKSTEP:
        dirs = [_seed_dir(out, s) for s in seeds]
        outs = [str(d / "td" / "done.json") for d in dirs]
        fp = task_fingerprint(run_fp, TD_LOCKSTEP)
        files = tuple(outs[:-1]) + tuple(f for d in dirs for f in _checkpoint_files(d, sc.sizes))
        tasks.append(Task(TD_LOCKSTEP, f"{__name__}:task_train_td_lockstep", outs[-1],
                          {"cfg": to_dict(cfg), "seeds": seeds, "moves": top, "checkpoints": list(sc.sizes),
                           "backends": backends, "soms": [str(d / "som.npz") for d in dirs],
                           "folders": [str(d / "td") for d in dirs], "outs": outs, "fingerprint": fp},
                          fingerprint=fp, files=files))
    # the long sequential TD and deep-RL runs first, so that the rest fills the workers around them
    return sorted(tasks, key=lambda t: not (t.key.startswith("td-") or "-train-" in t.key))


def _needs(m: "registry.Method", seed: int, td_key: str) -> tuple[str, ...]:
    """The keys of the training tasks ``m``'s navigator of ``seed`` is built from."""
    keys = {"transitions": f"collect-{seed}", "td": td_key, "sb3": f"{m.name}-train-{seed}",
            "own": f"{m.name}-train-{seed}"}
    return tuple(keys[n] for n in m.needs)


def _evaluation_tasks(cfg: Config, out: Path, seeds: list[int], sc: Scale, backends: Backends,
                      run_fp: str, methods: tuple[str, ...] = ()) -> list[Task]:
    tasks = []
    points = [(m, n) for m in methods for n in sc.sizes] + [(b, 0) for b in registry.BASELINES]
    # the costliest first (untrained navigators walk the full 50 moves), so the pool ends evenly
    points.sort(key=lambda p: (p[0] == "oracle", p[1]))
    for s in seeds:
        for ref, n in points:
            m = registry.get(ref)
            trained = set(m.needs) & {"td", "sb3", "own"}
            if trained and n == 0 and max(sc.sizes) == 0:
                continue
            path = out / "results" / f"{m.name}-{n}-seed{s}.json"
            needs = _needs(m, s, _td_key(s, seeds, backends)) if max(sc.sizes) > 0 else ()
            tasks.append(_task(run_fp, f"{m.name}-{n}-{s}", "task_evaluate", str(path),
                               {"cfg": to_dict(cfg), "seed": s, "method": ref, "size": n,
                                "episodes": sc.episodes, "backends": backends, "seed_dir": str(_seed_dir(out, s))},
                               after=needs))
    return tasks


def _table1(cfg: Config, out: Path, seed: int, sc: Scale, camera: str, workers: int | None, progress: bool) -> str:
    """Table I of the run (``pipelines/table1.py``: reused when its inputs match ``table1.json``), and
    its text for the report."""
    st = Table1Settings(vectors=sc.table1_vectors, sizes=tuple(sc.table1_sizes),
                        train=min(cfg.sofm.train_samples, sc.table1_vectors), seed=seed, camera=camera,
                        poses_seed=seed + TABLE1_OFFSET if sc.table1_own_poses else seed)
    table = make_table1(cfg, st, out, out / "cache", workers, progress, stale="recompute")
    where = (f"{st.vectors:,} random poses of their own" if sc.table1_own_poses else
             f"the {st.vectors:,} poses the first seed's SOFM was trained on (no extra rendering at this scale)")
    return (f"Table I maps {where}, {camera} camera; each map trained on {st.train:,} of them. The self-transition "
            f"column: the share of {WALK_MOVES:,} random-walk moves that stay in their node.\n\n"
            + table1_markdown(table.rows))


def _video(cfg: Config, out: Path, seed: int, size: int, backends: Backends, episodes: int) -> None:
    som, nav = _navigator(cfg, registry.get("graph"), size, _seed_dir(out, seed), seed)
    record_trials(cfg, som, nav, episodes, seed, backends, out / "trial.mp4", label=f"graph, {size:,} transitions")

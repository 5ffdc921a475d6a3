"""`watermaze experiment sensitivity`: which readings of the paper decide its comparison of graph and TD.

Fig. 6 at the paper's training sizes (0 to 100,000), 1000 test episodes per point, over a grid
of readings, every seed with its own SOFM, data and test starts:

- the graph's edge probability: ``state`` (the text's n(A,C,B) / n(A), the default),
  ``state-action`` (Fig. 5's reading), ``pseudo-count`` (n(A,C,B) / (n(A,C) + alpha));
- TD's trace decay lambda in {0 (the Working Memory Toolkit's, the default), 0.9, 1}, each with its
  learning rate (:data:`TD_LAMBDAS`);
- TD's test policy: ``greedy-ties`` (greedy, ties broken at random: the policy before the
  readings were settled) and the default (``softmax``).

A *reading* is one graph and one TD variant; for each, each of the paper's three claims is
judged on paired per-seed differences (``reports/fig6.CLAIM_RULES``). A seed's collection of
random-walk transitions serves every graph reading, and one TD training run per lambda serves
both test policies (the test policy acts only at test time), so the grid costs 3 TD runs and
one collection per seed, plus its evaluations. Resumable and fingerprinted like ``reproduce``.

World readings (``Grid.worlds``, config.WORLD_READINGS): ``body`` (on the platform when any part of the
robot's footprint is over it) and ``half-move`` (a move recorded as three transitions): each a study of
the default reading alone, in ``world-NAME/``, on the same seeds; the report sets them beside the
defaults (the random policy's level, the self-transitions, the three claims; ``worlds.csv``).
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

from .. import io
from ..config import WORLD_READINGS, Config, Grid, to_dict
from ..infra.executor import Task, run_tasks
from ..infra.runfolder import claim, holds_lock
from ..fingerprint import digest
from ..maze import FAST, Backends
from ..reports.fig6 import CLAIM_RULES, aggregate, claims, write_fig6_csv
from ..reports.report import provenance, tree_state, versions
from ..reports.sensitivity import plot_small_multiples, write_sensitivity_report
from ..methods import BASELINES
from .reproduce import (RESULT_VERSION, Scale, _evaluation_tasks, _maps, _seed_dir, _task, _training_tasks,
                        method_refs, task_fingerprint)

GRAPH_READINGS = {
    "state": {"normalisation": "state"},
    "state-action": {"normalisation": "state-action"},
    "pseudo-count": {"normalisation": "pseudo-count", "alpha": 1.0},
}
"""The graph readings: name -> ``[graph]`` overrides."""
TD_LAMBDAS = {0.0: 0.3, 0.9: 0.03, 1.0: 0.1}
"""lambda -> its learning rate: the best of 0.03, 0.1, 0.3 on training episodes (30,000 moves, seeds 100
and 101: ``benchmarks/td_settings.py lr``, docs/navigation.md); lambda 0's is the default's."""
DEFAULT_READING = ("state", 0.0, "softmax")
"""(graph reading, lambda, test policy) of the defaults (``[graph]``, ``[td]`` of default.toml): the
study's first reading."""
TD_POLICIES = ("greedy-ties", "softmax")
"""The test policies compared: the one before the readings were settled, and the default."""


def graph_name(g: str) -> str:
    return f"graph:{g}"


def td_name(lam: float, policy: str) -> str:
    return f"td:lambda={lam:g},{policy}"


def readings(grid: Grid) -> list[tuple[str, float, str]]:
    """(graph reading, lambda, test policy) of every reading of the grid, the default first."""
    out = [(g, lam, p) for g in grid.graph for lam in grid.lambdas for p in grid.policies]
    return sorted(out, key=lambda r: r != DEFAULT_READING)


def _td_cfg(cfg: Config, lam: float) -> Config:
    return cfg.replace(td={"lam": lam, "lr": TD_LAMBDAS.get(lam, cfg.td.lr)})


def _tasks(cfg: Config, out: Path, seeds: list[int], grid: Grid, backends: Backends, run_fp: str) -> list[Task]:
    top = max(grid.sizes)
    tasks = []
    for s in seeds:
        d = _seed_dir(out, s)
        common = {"cfg": to_dict(cfg), "seed": s, "backends": backends, "som": str(d / "som.npz")}
        tasks.append(_task(run_fp, f"collect-{s}", "task_collect", str(d / "transitions.npz"), {**common, "n": top}))
    dirs = [_seed_dir(out, s) for s in seeds]
    for lam in grid.lambdas:
        key = f"td-lambda={lam:g}"
        tcfg = to_dict(_td_cfg(cfg, lam))
        if backends.lockstep:  # the fast path: all seeds' runs of this lambda in lock step, one task
            folders = [d / key for d in dirs]
            outs = [str(f / "done.json") for f in folders]
            fp = task_fingerprint(run_fp, key)
            files = tuple(outs[:-1]) + tuple(str(f / f"td-{n}.npz") for f in folders for n in sorted(set(grid.sizes)))
            tasks.append(Task(key, "watermaze_mj.pipelines.reproduce:task_train_td_lockstep", outs[-1],
                              {"cfg": tcfg, "seeds": seeds, "moves": top, "checkpoints": list(grid.sizes),
                               "backends": backends, "soms": [str(d / "som.npz") for d in dirs],
                               "folders": [str(f) for f in folders], "outs": outs, "fingerprint": fp},
                              fingerprint=fp, files=files))
            continue
        for s, d in zip(seeds, dirs):  # physics or rendering: one run per seed, in parallel
            f = d / key
            tasks.append(_task(run_fp, f"{key}-{s}", "task_train_td", str(f / "done.json"),
                               {"cfg": tcfg, "seed": s, "backends": backends, "som": str(d / "som.npz"),
                                "moves": top, "checkpoints": list(grid.sizes), "folder": str(f)},
                               files=tuple(str(f / f"td-{n}.npz") for n in sorted(set(grid.sizes)))))
    tasks.sort(key=lambda t: not t.key.startswith("td-"))  # the long runs first
    evaluations = []
    for s in seeds:
        d = _seed_dir(out, s)
        points = [("random", "random", 0, cfg, (), None)]
        for g in grid.graph:
            gcfg = cfg.replace(graph=GRAPH_READINGS[g])
            points += [(graph_name(g), "graph", n, gcfg, (f"collect-{s}",), None) for n in grid.sizes]
        for lam in grid.lambdas:
            for p in grid.policies:
                tcfg = _td_cfg(cfg, lam).replace(td={"test_policy": p})
                key = f"td-lambda={lam:g}"
                after = (key,) if backends.lockstep else (f"{key}-{s}",)
                points += [(td_name(lam, p), "td", n, tcfg, after, str(d / key)) for n in grid.sizes]
        for label, method, n, pcfg, after, td_dir in points:
            path = str(out / "results" / f"{label.replace(':', '_').replace(',', '_')}-{n}-seed{s}.json")
            kwargs = {"cfg": to_dict(pcfg), "seed": s, "method": method, "size": n, "episodes": grid.episodes,
                      "backends": backends, "seed_dir": str(d), "td_dir": td_dir, "label": label}
            evaluations.append(_task(run_fp, f"{label}-{n}-{s}", "task_evaluate", path, kwargs,
                                     after=after if max(grid.sizes) > 0 else ()))
    if grid.methods:  # as reproduce runs them, from the same seeds' transitions; the baselines are the study's
        sc = Scale(sizes=grid.sizes, episodes=grid.episodes, table1_vectors=0)
        keys = {t.key for t in tasks + evaluations}
        tasks += [t for t in _training_tasks(cfg, out, seeds, sc, backends, run_fp, grid.methods) if t.key not in keys]
        evaluations += [t for t in _evaluation_tasks(cfg, out, seeds, sc, backends, run_fp, grid.methods)
                        if t.key not in keys and t.kwargs["method"] not in BASELINES]
    evaluations.sort(key=lambda t: t.kwargs["size"])  # the untrained (the longest episodes) first
    return tasks + evaluations


DERIVED = ("results", "seed-*", "world-*", "fig6.csv", "sensitivity.png", "claims.csv", "comparisons.csv",
           "worlds.csv", "report.md", "run.json")


@holds_lock
def run_sensitivity(cfg: Config, out: Path, seeds: int = 10, seed: int = 0, backends: Backends = FAST,
                    grid: Grid = Grid(), workers: int | None = None, executor: str = "local", progress: bool = True,
                    restart: bool = False) -> dict:
    """Run (or resume) the sensitivity study into ``out`` (module docstring); returns run.json's summary."""
    if grid.methods:
        grid = dataclasses.replace(grid, methods=method_refs(grid.methods))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    seed_list = [seed + k for k in range(seeds)]
    settings = json.loads(json.dumps({
        "command": "experiment sensitivity", "seeds": seed_list, "grid": grid.recorded(), "td_lambdas": TD_LAMBDAS,
        "backends": {"sim": backends.sim, "camera": backends.camera}, "config": to_dict(cfg),
        "formats": {"results": RESULT_VERSION}}, default=list))
    run_fp = claim(out, settings, DERIVED, restart)
    tree = tree_state(out)
    timings = {}
    t = time.perf_counter()
    _maps(cfg, out, seed_list, backends.camera, workers, progress, run_fp)
    timings["maps"] = time.perf_counter() - t
    t = time.perf_counter()
    tasks = _tasks(cfg, out, seed_list, grid, backends, run_fp)
    ran = run_tasks(tasks, executor=executor, workers=workers, desc="sensitivity", progress=progress)
    timings["training + evaluation"] = time.perf_counter() - t
    rows = [json.loads(Path(task.out).read_text()) for task in tasks if task.fn.endswith(":task_evaluate")]
    write_fig6_csv(out / "fig6.csv", rows)
    points = aggregate(rows, cfg.episode.max_moves)
    table = []
    for g, lam, p in readings(grid):
        verdicts = claims(points, rows, graph=graph_name(g), td=td_name(lam, p))
        table.append({"graph": g, "lambda": lam, "lr": TD_LAMBDAS.get(lam, cfg.td.lr), "test_policy": p,
                      "claims": [c.__dict__ for c in verdicts]})
    plot_small_multiples(points, grid, out / "sensitivity.png", graph_name, td_name, cfg.episode.max_moves)
    t = time.perf_counter()
    worlds = {"defaults": {"rows": rows, "claims": table[0]["claims"]}} if readings(grid)[0] == DEFAULT_READING else {}
    for name in grid.worlds if worlds else ():
        world_grid = dataclasses.replace(grid, graph=(DEFAULT_READING[0],), lambdas=(DEFAULT_READING[1],),
                                         policies=(DEFAULT_READING[2],), methods=(), worlds=())
        run = run_sensitivity(cfg.replace(**WORLD_READINGS[name]), out / f"world-{name}", seeds, seed, backends,
                              world_grid, workers, executor, progress, restart)
        worlds[name] = {"rows": [json.loads(p.read_text()) for p in sorted((out / f"world-{name}" / "results").glob("*.json"))],
                        "claims": run["readings"][0]["claims"]}
    if grid.worlds:
        timings["world readings"] = time.perf_counter() - t
    session = {"finished": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "timings_s": timings,
               "minutes": sum(timings.values()) / 60, "tasks_run": len(ran), "tasks": len(tasks),
               **provenance(tree, out)}
    sessions = _sessions(out / "run.json", digest(settings)) + [session]
    write_sensitivity_report(out, table, rows, points, grid, seed_list, backends, sessions, CLAIM_RULES,
                             graph_name, td_name, worlds)
    summary = {"experiment": "sensitivity", "seeds": seed_list, "grid": grid.__dict__, "td_lambdas": TD_LAMBDAS,
               "sim": backends.sim, "camera": backends.camera, "config": to_dict(cfg), "readings": table,
               "timings_s": timings, "minutes": session["minutes"],
               "minutes_all_sessions": sum(x["minutes"] for x in sessions), "sessions": sessions,
               "versions": versions(), **{k: session[k] for k in ("commit", "clean", "changes") if k in session},
               "settings_fingerprint": digest(settings)}
    io.write_json(out / "run.json", summary)
    return summary


def _sessions(path: Path, fingerprint: str) -> list[dict]:
    """The earlier sessions of this run (run.json of the same settings), so that a resumed run
    keeps the wall time of every session that computed its results."""
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        return []
    if old.get("settings_fingerprint") != fingerprint:
        return []
    if "sessions" in old:
        return list(old["sessions"])
    # a run.json written before sessions were recorded: its one session, tasks not counted
    return [{"timings_s": old.get("timings_s", {}), "minutes": old.get("minutes", 0.0), "tasks_run": None,
             "tasks": None, "commit": old.get("commit")}] if "timings_s" in old else []

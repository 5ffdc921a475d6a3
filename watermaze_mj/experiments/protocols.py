"""Beyond the paper: the reversal, probe and delayed-matching-to-place protocols.

``watermaze experiment NAME --out DIR`` runs one of them over ``--seeds K``
seeds (one task per seed, on all cores; a rerun skips seeds already done).
Every seed first makes its own navigators as Fig. 6 does, at one training
size ``--train N`` (default 30,000): a 20 x 20 SOFM from its random poses,
a graph from the first N random-walk transitions, TD after N training moves.
Then, with the platform of the config at first:

``reversal``
    ``baseline`` episodes (learning on) at the platform, then the platform
    moves to the opposite quadrant (``(W - x, D - y)``) for ``after``
    episodes of three navigators: TD (learning on), the graph with its old
    transitions plus those of its own new episodes, and a graph rebuilt from
    its new episodes only. A learning graph adds an episode's transitions
    when the episode ends (it plans on a fixed map during a trial). Re-acquisition: the first episode ``e`` after the
    move such that episodes ``e .. e + window - 1`` average at most
    ``criterion`` (1.2) times the navigator's pre-move mean (the rebuilt
    graph is held to the old graph's).
``probe``
    the platform is removed (its detection radius becomes 1 um: no move ends
    on it) and each navigator (graph, TD, learning off, and random) makes
    one ``probe_moves``-move trial from each of four starts: the middle of
    the N, E, S and W walls, ``start.wall_margin`` from the wall, facing the
    room's centre. Measured against the former platform: time in its
    quadrant, crossings of its area, mean distance to it.
``dmp``
    delayed matching-to-place: ``days`` days of ``trials`` trials; each day
    the platform moves to a new place (uniform, at least 1.5 m from the walls
    and 2 m from the day before), learning on. Savings: trial 1 minus trial
    ``trials`` moves, per day.

Seeds of the protocols: key ``(3, p, ...)`` of
:func:`~watermaze_mj.experiments.training.stream` (``p`` = 0 reversal,
1 probe, 2 dmp); every navigator of a seed meets the same starts.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from ..config import Config, from_dict, to_dict
from .executor import Task, atomic_write_json, run_tasks

PROTOCOLS = ("reversal", "probe", "dmp")
PROTOCOL_KEY = 3
STARTS, DECISIONS, PLACES = 0, 1, 2


@dataclass(frozen=True)
class ProtocolSettings:
    train: int = 30_000  # graph transitions and TD training moves before the protocol
    baseline: int = 50  # reversal: learning-on episodes at the first platform
    after: int = 1000  # reversal: episodes after the move
    window: int = 10  # reversal: episodes averaged for the re-acquisition test
    criterion: float = 1.2  # reversal: re-acquired within this factor of the pre-move mean
    probe_moves: int = 50  # probe: moves per trial
    days: int = 8  # dmp
    trials: int = 4  # dmp: trials per day

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            low = 0 if f.name == "train" else 1
            if f.name == "criterion":
                if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 1):
                    raise ValueError(f"criterion must be a number >= 1, got {v!r}")
            elif isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ValueError(f"{f.name} must be an integer >= {low}, got {v!r}")
        if self.trials < 2:
            raise ValueError(f"trials must be an integer >= 2 (savings compare the first and the last), got {self.trials}")


def check_protocol(name: str) -> str:
    if name not in PROTOCOLS:
        raise ValueError(f"unknown experiment {name!r}; choose from {', '.join(map(repr, PROTOCOLS))}")
    return name


# --------------------------------------------------------------------------- one seed


def _prepare(cfg: Config, seed: int, sim: str, camera: str, train: int):
    """The seed's SOFM, graph (first ``train`` transitions) and TD (``train`` training moves)."""
    from navigation import GraphNavigator

    from .perceiver import train_sofm
    from .training import collect_transitions, td_navigator, train_td

    som = train_sofm(cfg, seed, camera)
    if train == 0:
        return som, GraphNavigator(som.n_nodes, cfg.graph.normalisation), td_navigator(cfg, som.n_nodes, seed)
    graph = collect_transitions(cfg, som, train, seed, sim, camera).graph(cfg.graph.normalisation)
    td = train_td(cfg, som, train, seed, sim, camera)[train]
    return som, graph, td


class _Runner:
    """Episodes of navigators in one maze per platform placement (learning as the navigator is set)."""

    def __init__(self, cfg: Config, som, sim: str, camera: str, seed: int, protocol: int):
        from .perceiver import Perceiver

        self.cfg, self.som, self.sim, self.seed, self.protocol = cfg, som, sim, seed, protocol
        self.state = Perceiver(som, camera)
        self._mazes: dict = {}

    def maze(self, cfg: Config):
        from ..maze import WaterMaze

        key = json.dumps(to_dict(cfg.platform), sort_keys=True)
        if key not in self._mazes:
            self._mazes[key] = WaterMaze(cfg, seed=0, sim=self.sim)
        return self._mazes[key]

    def start(self, cfg: Config, index: int):
        from ..maze import random_start
        from .training import generator

        return random_start(cfg, generator(self.seed, PROTOCOL_KEY, self.protocol, STARTS, index))

    def episode(self, cfg: Config, nav, index: int, stream: int, start=None, max_moves=None):
        """One episode; a learning graph adds the episode's transitions when it ends (it plans on a
        fixed map during a trial: one new plan per trial, not per move)."""
        from navigation import GraphNavigator

        from .episodes import run_episode
        from .training import generator

        rng = generator(self.seed, PROTOCOL_KEY, self.protocol, DECISIONS, stream, index)
        between = isinstance(nav, GraphNavigator) and nav.learning
        nav.learning = nav.learning and not between
        try:
            ep = run_episode(self.maze(cfg), nav, rng, self.state, start=start or self.start(cfg, index),
                             max_moves=max_moves)
        finally:
            nav.learning = nav.learning or between
        if between:
            nav.add_transitions(ep.nodes[:-1], ep.actions, ep.nodes[1:])
        return ep

    def close(self):
        for m in self._mazes.values():
            m.close()


def run_seed(name: str, cfg: dict, seed: int, sim: str, camera: str, settings: dict, folder: str, out: str) -> None:
    """One seed of protocol ``name`` (a task): writes ``folder/trajectories-NAV.csv`` and ``out`` (JSON)."""
    from .episodes import write_episodes_csv

    config, st = from_dict(cfg), ProtocolSettings(**settings)
    som, graph, td = _prepare(config, seed, sim, camera, st.train)
    runner = _Runner(config, som, sim, camera, seed, PROTOCOLS.index(name))
    try:
        result, episodes = {"reversal": _reversal, "probe": _probe, "dmp": _dmp}[name](config, st, runner, graph, td)
    finally:
        runner.close()
    Path(folder).mkdir(parents=True, exist_ok=True)
    for nav_name, eps in episodes.items():
        write_episodes_csv(Path(folder) / f"trajectories-{nav_name}.csv", eps)
    atomic_write_json(out, {"protocol": name, "seed": seed, "sim": sim, "camera": camera, **result})


def _reversal(cfg: Config, st: ProtocolSettings, run: _Runner, graph, td):
    from navigation import GraphNavigator

    pl, room = cfg.platform, cfg.room
    moved = cfg.replace(platform={"x": room.width - pl.x, "y": room.depth - pl.y})
    navs = {"td": td, "graph (old + new)": graph}
    records, episodes = [], {}
    pre = {}
    for k, (name, nav) in enumerate(navs.items()):
        nav.learning = True
        eps = [run.episode(cfg, nav, i, k) for i in range(st.baseline)]
        pre[name] = float(np.mean([e.moves for e in eps]))
        records += [_rec(name, "before", i, e) for i, e in enumerate(eps)]
        episodes[_slug(name) + "-before"] = eps
    fresh = GraphNavigator(graph.n_nodes, cfg.graph.normalisation)
    navs["graph (new only)"] = fresh
    pre["graph (new only)"] = pre["graph (old + new)"]
    reacquired = {}
    for k, (name, nav) in enumerate(navs.items()):
        nav.learning = True
        eps = [run.episode(moved, nav, st.baseline + i, 10 + k) for i in range(st.after)]
        records += [_rec(name, "after", i, e) for i, e in enumerate(eps)]
        episodes[_slug(name) + "-after"] = eps
        reacquired[name] = reacquisition([e.moves for e in eps], pre[name], st.window, st.criterion)
    return ({"pre_move_mean": pre, "episodes_to_reacquire": reacquired, "records": records,
             "platforms": [[pl.x, pl.y], [moved.platform.x, moved.platform.y]]}, episodes)


def reacquisition(moves, pre_mean: float, window: int, criterion: float) -> int | None:
    """The first episode e (counted from 1) after which ``window`` episodes average at most
    ``criterion * pre_mean`` moves; None if that never happens."""
    m = np.asarray(moves, float)
    if len(m) < window:
        return None
    avg = np.convolve(m, np.ones(window) / window, mode="valid")
    ok = np.flatnonzero(avg <= criterion * pre_mean)
    return int(ok[0]) + 1 if len(ok) else None


def probe_starts(cfg: Config) -> dict[str, tuple[float, float, float]]:
    """The four probe starts: each wall's middle, ``start.wall_margin`` from it, facing the centre."""
    W, D, m = cfg.room.width, cfg.room.depth, cfg.start.wall_margin
    points = {"N": (W / 2, D - m), "E": (W - m, D / 2), "S": (W / 2, m), "W": (m, D / 2)}
    return {k: (x, y, math.atan2(D / 2 - y, W / 2 - x)) for k, (x, y) in points.items()}


def _probe(cfg: Config, st: ProtocolSettings, run: _Runner, graph, td):
    from navigation import RandomNavigator

    from .metrics import episode_metrics

    pl = cfg.platform
    goal = (pl.x, pl.y, pl.radius)
    removed = cfg.replace(platform={"radius": 1e-6})
    navs = {"graph": graph, "td": td, "random": RandomNavigator(graph.n_nodes)}
    records, episodes = [], {}
    for k, (name, nav) in enumerate(navs.items()):
        nav.learning = False
        eps = []
        for i, (where, start) in enumerate(probe_starts(cfg).items()):
            ep = run.episode(removed, nav, i, k, start=start, max_moves=st.probe_moves)
            m = episode_metrics(ep, cfg, goal=goal)
            records.append({"navigator": name, "start": where, "moves_made": len(ep.actions),
                            **{key: m[key] for key in ("target_share", "crossings", "proximity", "path_length",
                                                        "quadrant_NE", "quadrant_NW", "quadrant_SW", "quadrant_SE",
                                                        "strategy")}})
            eps.append(ep)
        episodes[name] = eps
    return {"records": records, "former_platform": list(goal)}, episodes


def _dmp(cfg: Config, st: ProtocolSettings, run: _Runner, graph, td):
    from navigation import RandomNavigator

    from .training import generator

    rng = generator(run.seed, PROTOCOL_KEY, run.protocol, PLACES)
    W, D = cfg.room.width, cfg.room.depth
    places, prev = [], (cfg.platform.x, cfg.platform.y)
    while len(places) < st.days:
        x, y = rng.uniform(1.5, W - 1.5), rng.uniform(1.5, D - 1.5)
        if math.hypot(x - prev[0], y - prev[1]) >= 2.0:
            places.append((float(x), float(y)))
            prev = (x, y)
    navs = {"td": td, "graph": graph, "random": RandomNavigator(graph.n_nodes)}
    records, episodes = [], {}
    for k, (name, nav) in enumerate(navs.items()):
        nav.learning = True
        eps = []
        for d, (x, y) in enumerate(places):
            day = cfg.replace(platform={"x": x, "y": y})
            for t in range(st.trials):
                i = d * st.trials + t
                ep = run.episode(day, nav, i, k)
                records.append({"navigator": name, "day": d + 1, "trial": t + 1, "platform_x": x, "platform_y": y,
                                "moves": ep.moves, "success": ep.success})
                eps.append(ep)
        episodes[name] = eps
    return {"records": records, "places": places}, episodes


def _rec(name: str, phase: str, i: int, e) -> dict:
    return {"navigator": name, "phase": phase, "episode": i + 1, "moves": e.moves, "success": e.success}


def _slug(name: str) -> str:
    return name.replace(" (", "-").replace(")", "").replace(" + ", "+").replace(" ", "-")


# --------------------------------------------------------------------------- the run


def run_protocol(cfg: Config, name: str, out: Path, seeds: int = 5, seed: int = 0, sim: str = "physics",
                 camera: str = "rendered", settings: ProtocolSettings = ProtocolSettings(), workers: int | None = None,
                 executor: str = "local", progress: bool = True) -> dict:
    """Run (or resume) protocol ``name`` over ``seeds`` seeds into ``out``: per-seed JSON, CSVs, a figure, report.md."""
    import time

    check_protocol(name)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    seed_list = [seed + k for k in range(seeds)]
    t0 = time.perf_counter()
    tasks = [Task(f"{name}-{s}", f"{__name__}:run_seed", str(out / f"seed-{s}" / f"{name}.json"),
                  {"name": name, "cfg": to_dict(cfg), "seed": s, "sim": sim, "camera": camera,
                   "settings": asdict(settings), "folder": str(out / f"seed-{s}"),
                   "out": str(out / f"seed-{s}" / f"{name}.json")}) for s in seed_list]
    run_tasks(tasks, executor=executor, workers=workers, desc=f"{name}: seeds", progress=progress)
    results = [json.loads(Path(t.out).read_text()) for t in tasks]
    from ..reports.protocols import write_protocol_outputs

    summary = write_protocol_outputs(name, results, out, settings)
    from ..reports.report import git_commit, versions

    run = {"experiment": name, "seeds": seed_list, "sim": sim, "camera": camera, "settings": asdict(settings),
           "config": to_dict(cfg), "versions": versions(), "commit": git_commit(),
           "seconds": time.perf_counter() - t0, "summary": summary}
    atomic_write_json(out / "run.json", run)
    return run

"""Beyond the paper: the reversal, probe and delayed-matching-to-place protocols, one seed at a time
(:func:`protocol_episodes`); ``pipelines/protocols.py`` runs them over seeds as tasks and hands the
results to ``reports/protocols.py``.

Every seed first makes its own navigators as Fig. 6 does, at one training
size ``--train N`` (default 30,000): a 20 x 20 SOFM from its random poses,
a graph from the first N random-walk transitions, TD after N training moves.
Then, with the platform of the config at first:

``reversal``
    ``baseline`` episodes (learning on) at the platform, then the platform
    moves to the opposite quadrant (``(W - x, D - y)``) for ``after``
    episodes of three navigators: TD (learning on), the graph with its old
    transitions plus those of its own new episodes, and a graph rebuilt from
    its new episodes only; the random policy runs beside them as the
    reference. A learning graph adds an episode's transitions
    when the episode ends (``update="episode"``: it plans on a fixed map
    during a trial). Re-acquisition: the first episode ``e`` after the
    move such that episodes ``e .. e + window - 1`` average at most
    ``criterion`` (1.2) times the navigator's pre-move mean (the rebuilt
    graph is held to the old graph's). The criterion is relative: a
    navigator no better than random before the move meets it at once (the
    random policy does), so the report says whose pre-move mean is below
    random's.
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
``acquisition``
    naive robots, as a rat in its first water maze: the seed's SOFM is trained
    first (as the paper's is, from random poses) and every navigator's memory
    starts empty (``--train`` plays no part): the graph and the mdp navigator
    counting their own trials, TD learning from its own, the random policy,
    and the oracle (the floor). ``days`` days of ``trials`` trials (default 8
    x 4), learning on between and during trials as each navigator defines, at
    the config's platform; trial ``t`` of a day starts at a release point: the
    middle of the N, E, S or W wall, :data:`RELEASE_DISTANCE` from it, facing
    it, the four in an order shuffled afresh each day (as labs do; more than
    four trials a day take further shuffled rounds). Per trial: moves, path
    length, simulated seconds and the search strategy (the ``pathfinder``
    rules, analysis/pathfinder.py). Then, as labs do after acquisition, probe
    trials (learning off, the platform removed, one ``probe_moves``-move trial
    from each release point: time in its quadrant, crossings, distance) and
    ``reversal_days`` days of the same trials with the platform in the
    opposite quadrant (``(W - x, D - y)``; learning on, the oracle told the
    new place).

Seeds of the protocols: key ``(PROTOCOL, p, ...)`` of ``watermaze_mj/seeds.py``
(``p`` = 0 reversal, 1 probe, 2 dmp, 3 acquisition: its ``PLACES`` stream orders the release points); every navigator of a seed meets the same
starts. The navigators of one phase are independent, so they run in lock step
on the robots of one maze (``experiments/runner.py``), each on its own streams.
"""

from __future__ import annotations

import json
import math

import numpy as np
from navigation import GraphNavigator, MDPNavigator, RandomNavigator

from .. import methods as registry
from .. import seeds
from ..analysis.metrics import episode_metrics
from ..config import Config, ProtocolSettings, to_dict
from ..errors import InputError
from ..maze import Backends, BatchedMaze
from ..task import Task, random_start
from .maps import train_sofm
from .navigators import Sources, fresh, navigator
from .rl import ONLINE, OnlinePPO, train_rl
from .runner import EpisodeSpec, Job, run
from .training import collect_transitions, graph_of, oracle_navigator, robots_for, td_navigator, train_td

PROTOCOLS = ("reversal", "probe", "dmp", "acquisition")
"""The protocols, in the order of their seed key ``p`` (module docstring)."""
NAIVE = ("acquisition",)
"""The protocols whose navigators start with no memory (``--train`` plays no part); the others start naive
with ``--train 0``, the added methods then new navigators of their classes (:func:`starts_naive`)."""
RELEASE_DISTANCE = 1.0
"""Acquisition: how far from its wall a release point is (m; the standard protocol's "facing the wall,
close to it", kept out of the avoidance zone and the starts' wall margin)."""


def protocol_episodes(name: str, cfg: Config, st: ProtocolSettings, seed: int, backends: Backends) -> tuple[dict, dict]:
    """One seed of protocol ``name``: (the result that ``seed-S/NAME.json`` records, per navigator and
    episode; ``{slug: [Episode]}``, the episodes of each navigator and phase, one trajectory CSV each)."""
    som, graph, td, tr = _prepare(cfg, seed, backends, 0 if name in NAIVE else st.train)
    added = _naive_added(cfg, st, som, seed) if starts_naive(name, st) else _added(cfg, st, seed, backends, som, tr, td)
    graph.update = "episode"  # a learning graph plans on a fixed map during a trial
    runner = _Runner(cfg, som, backends, seed, PROTOCOLS.index(name))
    try:
        return {"reversal": _reversal, "probe": _probe, "dmp": _dmp, "acquisition": _acquisition}[name](
            cfg, st, runner, graph, td, added)
    finally:
        runner.close()


def _prepare(cfg: Config, seed: int, backends: Backends, train: int):
    """The seed's SOFM, graph (first ``train`` transitions), TD (``train`` training moves) and the transitions."""
    som = train_sofm(cfg, seed, backends.camera)
    if train == 0:
        return som, GraphNavigator(som.n_nodes, cfg.graph.normalisation, alpha=cfg.graph.alpha), \
            td_navigator(cfg, som.n_nodes, seed), None
    tr = collect_transitions(cfg, som, train, seed, backends)
    td = train_td(cfg, som, train, seed, backends)[train]
    return som, graph_of(cfg, tr), td, tr


def _added(cfg: Config, st: ProtocolSettings, seed: int, backends: Backends, som, tr, td) -> dict:
    """The navigators of ``st.methods`` after ``st.train`` samples, built as Fig. 6 builds them
    (experiments/navigators.py): from the seed's transitions and TD run, or trained here on their own."""
    trained, out = {("td", st.train): td}, {}
    for ref in st.methods:
        m = registry.get(ref)
        if "sb3" in m.needs:
            trained[(m.name, st.train)] = train_rl(cfg, som, m.name, st.train, seed, backends)[st.train]
        if "own" in m.needs:
            trained[(m.name, st.train)] = train_td(cfg, som, st.train, seed, backends,
                                                   navigator=fresh(m, som, seed))[st.train]
        out[m.name] = navigator(m, cfg, som, seed, st.train, Sources.in_memory(tr, trained))
    return out


def starts_naive(name: str, st: ProtocolSettings) -> bool:
    """Whether protocol ``name`` runs naive robots under ``st``: always for :data:`NAIVE`, else with
    ``train = 0``."""
    return name in NAIVE or st.train == 0


def check_naive_methods(methods) -> None:
    """A protocol of naive robots runs each added method as a new navigator of its class, and the PPO
    agents as PPO learning from their own trials (experiments/rl.py ``OnlinePPO``); methods built from
    others' products (the hybrid, of TD's run and the transitions) and DQN have none: a one-line error
    naming the first."""
    for ref in methods:
        m = registry.get(ref)
        if m.learns == "td" or (m.learns == "sb3" and m.name not in ONLINE):
            raise InputError(f"method {m.name!r} learns {m.learns!r} (it is built from a training run, not from "
                             "its own trials); a protocol of naive robots takes methods that learn from "
                             f"'nothing', 'transitions' or 'episodes', and of the deep-RL ones {', '.join(ONLINE)}")


def _naive_added(cfg: Config, st: ProtocolSettings, som, seed: int) -> dict:
    """The navigators of ``st.methods`` with no memory, for a protocol of naive robots: each a new one of
    its class (experiments/navigators.py ``fresh``), a PPO agent an :class:`~.rl.OnlinePPO`."""
    check_naive_methods(st.methods)
    methods = [registry.get(ref) for ref in st.methods]
    return {m.name: OnlinePPO(cfg, m.name, som, seed) if m.learns == "sb3" else fresh(m, som, seed) for m in methods}


class _Runner:
    """Phases of a protocol: the navigators' episodes in lock step, one maze per platform placement."""

    def __init__(self, cfg: Config, som, backends: Backends, seed: int, protocol: int):
        self.cfg, self.som, self.backends, self.seed, self.protocol = cfg, som, backends, seed, protocol
        self._mazes: dict = {}

    def _maze(self, cfg: Config, robots: int) -> tuple[BatchedMaze, Task]:
        key = (json.dumps(to_dict(cfg.platform), sort_keys=True), robots)
        if key not in self._mazes:
            self._mazes[key] = (BatchedMaze(cfg, robots, self.backends), Task(cfg))
        return self._mazes[key]

    def start(self, cfg: Config, index: int):
        return random_start(cfg, seeds.generator(self.seed, seeds.PROTOCOL, self.protocol, seeds.STARTS, index))

    def phase(self, cfg: Config, navs: dict, indices, streams, starts=None, cap: int | None = None) -> dict:
        """Episodes ``indices`` of each navigator of ``navs`` (name -> navigator; ``streams``: the
        decision stream of each), learning as each is set: ``{name: [Episode]}``. ``starts``: one
        pose per index instead of the random starts; ``cap``: moves per episode (default
        ``episode.max_moves``)."""
        cap = cfg.episode.max_moves if cap is None else cap

        def specs(stream: int):
            for j, i in enumerate(indices):
                rng = seeds.generator(self.seed, seeds.PROTOCOL, self.protocol, seeds.DECISIONS, stream, i)
                yield EpisodeSpec(self.start(cfg, i) if starts is None else starts[j], rng, cap)

        jobs = [Job(nav, specs(k), self.som) for nav, k in zip(navs.values(), streams)]
        maze, task = self._maze(cfg, robots_for(self.backends, len(jobs)))
        run(maze, task, jobs)
        return {name: job.results for name, job in zip(navs, jobs)}

    def close(self):
        for maze, _ in self._mazes.values():
            maze.close()


def _reversal(cfg: Config, st: ProtocolSettings, run: _Runner, graph, td, added: dict):
    pl, room = cfg.platform, cfg.room
    moved = cfg.replace(platform={"x": room.width - pl.x, "y": room.depth - pl.y})
    extra = _new(added, ("td", "graph (old + new)", "graph (new only)", "random"))
    rand = RandomNavigator(graph.n_nodes)
    navs = {"td": td, "graph (old + new)": graph, "random": rand, **extra}
    records, episodes, pre = [], {}, {}
    for nav in navs.values():
        nav.learning = True
    before = run.phase(cfg, navs, range(st.baseline), streams=range(len(navs)))
    for name, eps in before.items():
        pre[name] = float(np.mean([e.moves for e in eps]))
        records += [_rec(name, "before", i, e) for i, e in enumerate(eps)]
        episodes[_slug(name) + "-before"] = eps
    rebuilt = GraphNavigator(graph.n_nodes, cfg.graph.normalisation, alpha=cfg.graph.alpha)
    rebuilt.update = "episode"
    navs = {"td": td, "graph (old + new)": graph, "graph (new only)": rebuilt, "random": rand, **extra}  # streams 10, 11, ...
    pre["graph (new only)"] = pre["graph (old + new)"]
    after = run.phase(moved, navs, range(st.baseline, st.baseline + st.after), streams=[10 + k for k in range(len(navs))])
    reacquired = {}
    for name, eps in after.items():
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


def _probe(cfg: Config, st: ProtocolSettings, run: _Runner, graph, td, added: dict):
    pl = cfg.platform
    goal = (pl.x, pl.y, pl.radius)
    removed = cfg.replace(platform={"radius": 1e-6, "detection": "centre"})  # no reach left
    navs = {"graph": graph, "td": td, "random": RandomNavigator(graph.n_nodes), **_new(added, ("graph", "td", "random"))}
    for nav in navs.values():
        nav.learning = False
    where = probe_starts(cfg)
    trials = run.phase(removed, navs, range(len(where)), streams=range(len(navs)), starts=list(where.values()),
                       cap=st.probe_moves)
    records = []
    for name, eps in trials.items():
        for start, ep in zip(where, eps):
            m = episode_metrics(ep, cfg, goal=goal)
            records.append({"navigator": name, "start": start, "moves_made": len(ep.actions),
                            **{key: m[key] for key in ("target_share", "crossings", "proximity", "path_length",
                                                        "quadrant_NE", "quadrant_NW", "quadrant_SW", "quadrant_SE",
                                                        "strategy")}})
    return {"records": records, "former_platform": list(goal)}, trials


def _dmp(cfg: Config, st: ProtocolSettings, run: _Runner, graph, td, added: dict):
    rng = seeds.generator(run.seed, seeds.PROTOCOL, run.protocol, seeds.PLACES)
    W, D = cfg.room.width, cfg.room.depth
    places, prev = [], (cfg.platform.x, cfg.platform.y)
    while len(places) < st.days:
        x, y = rng.uniform(1.5, W - 1.5), rng.uniform(1.5, D - 1.5)
        if math.hypot(x - prev[0], y - prev[1]) >= 2.0:
            places.append((float(x), float(y)))
            prev = (x, y)
    navs = {"td": td, "graph": graph, "random": RandomNavigator(graph.n_nodes), **_new(added, ("td", "graph", "random"))}
    for nav in navs.values():
        nav.learning = True
    episodes: dict[str, list] = {name: [] for name in navs}
    records = []
    for d, (x, y) in enumerate(places):
        day = run.phase(cfg.replace(platform={"x": x, "y": y}), navs,
                        range(d * st.trials, (d + 1) * st.trials), streams=range(len(navs)))
        for name, eps in day.items():
            episodes[name] += eps
            records += [{"navigator": name, "day": d + 1, "trial": t + 1, "platform_x": x, "platform_y": y,
                         "moves": ep.moves, "success": ep.success} for t, ep in enumerate(eps)]
    order = {name: k for k, name in enumerate(navs)}
    records.sort(key=lambda r: order[r["navigator"]])  # navigator by navigator, as the CSV lists them
    return {"records": records, "places": places}, episodes


def release_points(cfg: Config) -> dict[str, tuple[float, float, float]]:
    """The four release points: each wall's middle, :data:`RELEASE_DISTANCE` from it, facing it."""
    W, D, r = cfg.room.width, cfg.room.depth, RELEASE_DISTANCE
    return {"N": (W / 2, D - r, math.pi / 2), "E": (W - r, D / 2, 0.0), "S": (W / 2, r, -math.pi / 2),
            "W": (r, D / 2, math.pi)}


def release_order(cfg: Config, seed: int, days: int, trials: int) -> list[list[str]]:
    """Per day, the release point of each trial: the four in an order shuffled afresh each day (further
    shuffled rounds where a day has more than four trials), from the seed's acquisition ``PLACES`` stream."""
    rng = seeds.generator(seed, seeds.PROTOCOL, PROTOCOLS.index("acquisition"), seeds.PLACES)
    names = list(release_points(cfg))
    out = []
    for _ in range(days):
        day: list[str] = []
        while len(day) < trials:
            day += [names[k] for k in rng.permutation(len(names))]
        out.append(day[:trials])
    return out


ACQUISITION_MEASURES = ("moves", "success", "path_length", "latency_s", "strategy")
"""What the acquisition records of each trial (analysis/metrics.py, the ``pathfinder`` rules' strategy)."""


PROBE_INDEX = 10_000
"""Acquisition: the index of its first probe trial's decision stream (after every trial of the days)."""


def _acquisition(cfg: Config, st: ProtocolSettings, run: _Runner, graph, td, added: dict):
    n = graph.n_nodes
    mdp = MDPNavigator(n, horizon=cfg.episode.max_moves, alpha=cfg.graph.alpha)
    navs = {"graph": graph, "td": td, "mdp": mdp, "random": RandomNavigator(n), "oracle": oracle_navigator(cfg),
            **_new(added, ("graph", "td", "mdp", "random", "oracle"))}
    where = release_points(cfg)
    order = release_order(cfg, run.seed, st.days + st.reversal_days, st.trials)
    records, episodes = _trial_days(cfg, st, run, navs, order[:st.days], 0, "acquisition")
    # probe trials: the platform removed, one trial from each release point, learning off
    for nav in navs.values():
        nav.learning = False
    removed = cfg.replace(platform={"radius": 1e-6, "detection": "centre"})  # no reach left
    trials = run.phase(removed, navs, range(PROBE_INDEX, PROBE_INDEX + len(where)), streams=range(len(navs)),
                       starts=list(where.values()), cap=st.probe_moves)
    pl = cfg.platform
    probe = []
    for name, eps in trials.items():
        episodes[f"{_slug(name)}-probe"] = eps
        for point, ep in zip(where, eps):
            m = episode_metrics(ep, cfg, goal=(pl.x, pl.y, pl.radius))
            probe.append({"navigator": name, "release": point, "moves_made": len(ep.actions),
                          **{k: m[k] for k in ("target_share", "crossings", "proximity", "strategy")}})
    # reversal: the platform in the opposite quadrant, trials as before, learning on; the oracle knows the new place
    moved = cfg.replace(platform={"x": cfg.room.width - pl.x, "y": cfg.room.depth - pl.y})
    if st.reversal_days:
        navs["oracle"] = oracle_navigator(moved)
        more, eps = _trial_days(moved, st, run, navs, order[st.days:], st.days, "reversal")
        records += more
        for name, e in eps.items():
            episodes[f"{_slug(name)}-reversal"] = e
    rank = {name: k for k, name in enumerate(navs)}
    records.sort(key=lambda r: rank[r["navigator"]])
    return {"records": records, "probe": probe, "release_points": {k: list(v) for k, v in where.items()},
            "platforms": [[pl.x, pl.y], [moved.platform.x, moved.platform.y]]}, episodes


def _trial_days(cfg: Config, st: ProtocolSettings, run: _Runner, navs: dict, days: list, first: int, phase: str):
    """Days of trials from the release points (``days``: each day's points), learning on; day ``first + 1``
    onwards: (records, {name: [Episode]})."""
    for nav in navs.values():
        nav.learning = True
    where = release_points(cfg)
    episodes: dict[str, list] = {name: [] for name in navs}
    records = []
    for d, day in enumerate(days, start=first):
        trials = run.phase(cfg, navs, range(d * st.trials, (d + 1) * st.trials), streams=range(len(navs)),
                           starts=[where[k] for k in day])
        for name, eps in trials.items():
            episodes[name] += eps
            for t, (point, ep) in enumerate(zip(day, eps)):
                m = episode_metrics(ep, cfg, rules="pathfinder")
                records.append({"navigator": name, "phase": phase, "day": d + 1, "trial": t + 1,
                                "index": d * st.trials + t + 1, "release": point,
                                **{k: m[k] for k in ACQUISITION_MEASURES}})
    return records, episodes


def _new(added: dict, own: tuple[str, ...]) -> dict:
    """The added navigators, named ``NAME (added)`` where the protocol runs one of that name itself."""
    return {(f"{k} (added)" if k in own else k): v for k, v in added.items()}


def _rec(name: str, phase: str, i: int, e) -> dict:
    return {"navigator": name, "phase": phase, "episode": i + 1, "moves": e.moves, "success": e.success}


def _slug(name: str) -> str:
    return name.replace(" (", "-").replace(")", "").replace(" + ", "+").replace(" ", "-")

"""Training and test runs of the navigators: random-walk transitions for the graph,
TD's own training episodes, and test episodes.

Every run is a function of its arguments: the same seed gives the same results,
whatever the number of worker processes or the size of their chunks.

Seeds
    Everything comes from one ``np.random.SeedSequence(seed)``, one generator per
    concern. :func:`stream` ``(seed, *key)`` is the SeedSequence with
    ``spawn_key = key``: ``stream(seed, i) == SeedSequence(seed).spawn(i + 1)[i]``
    and so on down (``stream(seed, i, j) == stream(seed, i).spawn(j + 1)[j]``).

    ==========================  ============================================
    key                         concern
    ==========================  ============================================
    ``(0, w, 0)``, ``(0, w, 1)``  random walk ``w``: its starts, its actions
    ``(1, 0)``, ``(1, 1)``        TD training: its episodes' starts, exploration
    ``(2, i, 0)``, ``(2, i, 1)``  test episode ``i``: its start, its decisions
    ==========================  ============================================

    TD's initial weights come from ``TDNavigator(seed=seed)``. A test episode's
    start depends on the seed and its index alone: every navigator and training
    size meets the same 1000 starts.

Transitions (the graph's training data)
    Transition ``j`` belongs to random walk ``w = j // B`` (``B =
    cfg.graph.walk_block``, 1000). Walk ``w`` starts at a random start, takes
    uniform random actions and, when a move reaches the platform (``next_node =
    GOAL``), goes on from a new random start; all from its own two streams. The
    collection is walk 0's ``B`` transitions in time order, then walk 1's, ...; the
    last walk is cut at ``n``. Workers compute whole walks and the parent joins
    them in walk order, so the result does not depend on the number of workers,
    and ``collect_transitions(n)`` is the first ``n`` of ``collect_transitions(m)``
    for every ``m >= n``: the graph at size ``N`` uses the first ``N`` transitions of
    ONE collection.

TD checkpoints
    :func:`train_td` trains one navigator on its own episodes (learning on,
    exploring; at most ``max_moves`` each, from random starts) until ``moves``
    moves. The snapshot at checkpoint ``N`` is the navigator after exactly ``N``
    training moves: a copy taken after the ``N``-th move whose episode in progress
    is ended there (``end_episode``: in ``"episode"`` mode its stored moves are
    applied, the last one terminal; no timeout punishment unless that was the
    episode's 50th move), while training goes on with the original, unaffected.
    So checkpoint ``N`` of a long run equals the result of a run of ``N`` moves.

Processes
    Workers are ``spawn``ed (a renderer does not survive a fork) and each makes its
    own maze; nothing here creates a renderer in the parent before the pool starts.
"""

from __future__ import annotations

import atexit
import copy
import hashlib
import json
import math
import multiprocessing as mp
import os
import signal
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
from tqdm import tqdm

from navigation import GOAL, N_ACTIONS, GraphNavigator, Navigator, OracleNavigator, TDNavigator
from perception.sofm import SOFM

from ..config import Config, to_dict
from ..maze import SIMS, WaterMaze, random_start
from .episodes import NO_NODE, Episode, run_episode
from .perceiver import Perceiver, check_camera

WALKS, TD_TRAINING, TEST = 0, 1, 2  # first keys of the seed streams (module docstring)
STARTS, DECISIONS = 0, 1  # second / third keys: starts, then actions / exploration / decisions

FORMAT = "watermaze-mj transitions"
FORMAT_VERSION = 1


# --------------------------------------------------------------------------- seeds


def stream(seed: int, *key: int) -> np.random.SeedSequence:
    """The SeedSequence of ``seed`` with ``spawn_key = key`` (see the module docstring)."""
    return np.random.SeedSequence(seed, spawn_key=tuple(int(k) for k in key))


def generator(seed: int, *key: int) -> np.random.Generator:
    """``np.random.default_rng(stream(seed, *key))``: one generator per concern."""
    return np.random.default_rng(stream(seed, *key))


def test_start(cfg: Config, seed: int, episode: int) -> tuple[float, float, float]:
    """The start (x m, y m, heading rad) of test episode ``episode``: from the seed and index alone."""
    return random_start(cfg, generator(seed, TEST, episode, STARTS))


# --------------------------------------------------------------------------- checks


def check_sim(sim: str) -> str:
    """``sim`` if it is a simulator path of :data:`watermaze_mj.maze.SIMS`, else a one-line ValueError."""
    if sim not in SIMS:
        raise ValueError(f"unknown sim {sim!r}; choose from {', '.join(map(repr, SIMS))}")
    return sim


def check_count(name: str, value, minimum: int = 1) -> int:
    """An integer >= ``minimum`` (a one-line ValueError naming ``name`` otherwise)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def check_nodes(navigator: Navigator, som: SOFM) -> None:
    """The navigator was made for the SOFM's number of nodes (or for any)."""
    if navigator.n_nodes is not None and navigator.n_nodes != som.n_nodes:
        raise ValueError(f"the {navigator.kind} navigator was made for {navigator.n_nodes} SOFM nodes, "
                         f"but the SOFM has {som.n_nodes} ({som.rows}x{som.cols}); train it again for this SOFM")


# --------------------------------------------------------------------------- workers


class Context:
    """What one process runs episodes with: a maze, the state function, optionally a navigator."""

    def __init__(self, cfg: Config, som: SOFM, sim: str, camera: str, navigator: Navigator | None = None):
        self.cfg = cfg
        self.maze = WaterMaze(cfg, seed=0, sim=sim)  # its own rng is never used: starts are given
        self.state = Perceiver(som, camera)
        self.navigator = navigator

    def close(self) -> None:
        self.maze.close()


_WORKER: dict = {}


def _init_worker(cfg: Config, som: SOFM, sim: str, camera: str, navigator: Navigator | None) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: it cancels pending tasks
    ctx = _WORKER["ctx"] = Context(cfg, som, sim, camera, navigator)
    atexit.register(ctx.close)  # an OSMesa renderer left to the garbage collector complains at exit


def _in_worker(fn: Callable, args: tuple):
    return fn(_WORKER["ctx"], *args)


def run_tasks(cfg: Config, som: SOFM, sim: str, camera: str, fn: Callable, tasks: Sequence[tuple],
              workers: int = 1, navigator: Navigator | None = None, bar: tqdm | None = None,
              sizes: Sequence[int] | None = None) -> list:
    """``[fn(ctx, *task) for task in tasks]``, in task order, in ``workers`` spawned processes.

    ``fn`` is a module-level function; ``ctx`` a :class:`Context` made once per process.
    With ``workers <= 1`` (or one task) everything runs here. ``bar`` advances by
    ``sizes[k]`` when task ``k`` is done.
    """
    sizes = sizes if sizes is not None else [1] * len(tasks)
    if workers <= 1 or len(tasks) <= 1:
        return _run_here(cfg, som, sim, camera, fn, tasks, navigator, bar, sizes)
    from .executor import one_blas_thread_per_worker

    one_blas_thread_per_worker()
    pool = ProcessPoolExecutor(max_workers=min(workers, len(tasks)), mp_context=mp.get_context("spawn"),
                               initializer=_init_worker, initargs=(cfg, som, sim, camera, navigator))
    try:
        futures = [pool.submit(_in_worker, fn, task) for task in tasks]
        results = []
        for future, size in zip(futures, sizes):
            results.append(future.result())
            if bar is not None:
                bar.update(size)
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()
    return results


def _run_here(cfg, som, sim, camera, fn, tasks, navigator, bar, sizes) -> list:
    ctx = Context(cfg, som, sim, camera, navigator)
    try:
        results = []
        for task, size in zip(tasks, sizes):
            results.append(fn(ctx, *task))
            if bar is not None:
                bar.update(size)
        return results
    finally:
        ctx.close()


def default_workers() -> int:
    """All cores."""
    return os.cpu_count() or 1


# --------------------------------------------------------------------------- transitions


@dataclass(frozen=True)
class Transitions:
    """Recorded moves of random walks, in collection order (module docstring); n = len."""

    nodes: np.ndarray  # (n,) int64 node before the move
    actions: np.ndarray  # (n,) int64 action 0..4
    next_nodes: np.ndarray  # (n,) int64 node after the move; GOAL (-1) when it reached the platform
    poses: np.ndarray  # (n, 3) float64 pose before the move (x m, y m, heading rad)
    next_poses: np.ndarray  # (n, 3) float64 pose after the move
    avoided: np.ndarray  # (n,) bool: obstacle avoidance engaged
    sim_time: np.ndarray  # (n,) float64 simulated seconds of the move
    walk: np.ndarray  # (n,) int64 index of the random walk
    meta: dict = field(default_factory=dict)  # seed, sim, camera, walk_block, sofm, config

    ARRAYS = ("nodes", "actions", "next_nodes", "poses", "next_poses", "avoided", "sim_time", "walk")

    def __len__(self) -> int:
        return len(self.actions)

    @property
    def on_platform(self) -> np.ndarray:
        """(n,) bool: the move reached the platform (the walk then restarts)."""
        return self.next_nodes == GOAL

    def head(self, n: int) -> "Transitions":
        """The first ``n`` transitions (``n`` in 0..len)."""
        if not 0 <= n <= len(self):
            raise ValueError(f"training size must be in 0..{len(self)} (the transitions collected), got {n}")
        return Transitions(*(getattr(self, k)[:n] for k in self.ARRAYS), meta={**self.meta, "n": n})

    def graph(self, normalisation: str = "state-action", n: int | None = None) -> GraphNavigator:
        """A graph navigator that has counted the first ``n`` transitions (all by default)."""
        t = self if n is None else self.head(n)
        nav = GraphNavigator(int(self.meta["sofm"]["rows"] * self.meta["sofm"]["cols"]), normalisation)
        nav.add_transitions(t.nodes, t.actions, t.next_nodes)
        return nav

    def segments(self) -> list[Episode]:
        """The walks cut into episodes (a new one at each restart) for the episodes CSV."""
        cut = np.flatnonzero(self.on_platform[:-1] | (self.walk[1:] != self.walk[:-1])) + 1
        out = []
        for lo, hi in zip(np.r_[0, cut], np.r_[cut, len(self)]):
            if hi > lo:
                out.append(self._segment(lo, hi))
        return out

    def _segment(self, lo: int, hi: int) -> Episode:
        poses = np.vstack([self.poses[lo:hi], self.next_poses[hi - 1 : hi]])
        nodes = np.r_[self.nodes[lo:hi], self.next_nodes[hi - 1]]
        return Episode(poses, nodes, self.actions[lo:hi], self.avoided[lo:hi], self.on_platform[lo:hi],
                       self.sim_time[lo:hi], max_moves=hi - lo, truncated=not self.on_platform[hi - 1])


def collect_transitions(cfg: Config, som: SOFM, n: int, seed: int, sim: str = "physics", camera: str = "rendered",
                        workers: int = 1, progress: bool = False) -> Transitions:
    """``n`` transitions of random-action walks (order: module docstring), nodes from ``som``.

    ``sim``: ``"physics"`` or ``"kinematic"``; ``camera``: ``"rendered"`` or ``"analytic"``;
    ``workers``: processes (the result does not depend on it). On the fast path
    (kinematic + analytic) all walks move in lock step in this process
    (:func:`~watermaze_mj.experiments.lockstep.collect_lockstep`, the same arrays).
    """
    n = check_count("n", n)
    check_sim(sim), check_camera(camera)
    block = cfg.graph.walk_block
    lengths = [min(block, n - lo) for lo in range(0, n, block)]
    tasks = [(seed, w, length) for w, length in enumerate(lengths)]
    with tqdm(total=n, desc="random walks", unit="move", disable=not progress) as bar:
        if sim == "kinematic" and camera == "analytic":  # every walk in lock step: the same arrays, faster
            from .lockstep import collect_lockstep

            arrays = collect_lockstep(cfg, som, n, seed)
            bar.update(n)
        else:
            parts = run_tasks(cfg, som, sim, camera, random_walk, tasks, workers, bar=bar, sizes=lengths)
            arrays = {k: np.concatenate([p[k] for p in parts]) for k in Transitions.ARRAYS}
    meta = {"n": n, "seed": seed, "sim": sim, "camera": camera, "walk_block": block, "sofm": sofm_id(som),
            "config": to_dict(cfg)}
    return Transitions(**arrays, meta=meta)


def random_walk(ctx: Context, seed: int, walk: int, length: int) -> dict[str, np.ndarray]:
    """The first ``length`` transitions of random walk ``walk`` (arrays of :class:`Transitions`)."""
    starts, actions = generator(seed, WALKS, walk, STARTS), generator(seed, WALKS, walk, DECISIONS)
    maze, cfg = ctx.maze, ctx.cfg
    batch = ctx.state.camera == "analytic"  # nodes afterwards, in one vectorised call
    maze.reset(random_start(cfg, starts), observe=False)
    node = NO_NODE if batch else ctx.state(maze)
    rec = {k: [] for k in ("nodes", "actions", "next_nodes", "poses", "next_poses", "avoided", "sim_time", "on")}
    for _ in range(length):
        action = int(actions.integers(N_ACTIONS))
        pose = maze.pose
        res = maze.move(action)
        if res.on_platform:
            nxt = GOAL
        else:
            nxt = NO_NODE if batch else ctx.state(maze)
        for k, v in zip(rec, (node, action, nxt, pose, res.pose, res.avoided, res.sim_time, res.on_platform)):
            rec[k].append(v)
        if res.on_platform:  # a new random start
            maze.reset(random_start(cfg, starts), observe=False)
            nxt = NO_NODE if batch else ctx.state(maze)
        node = nxt
    return _walk_arrays(ctx.cfg, ctx.state, rec, walk, batch)


def _walk_arrays(cfg: Config, state: Perceiver, rec: dict, walk: int, batch: bool) -> dict[str, np.ndarray]:
    out = {"nodes": np.array(rec["nodes"], np.int64), "actions": np.array(rec["actions"], np.int64),
           "next_nodes": np.array(rec["next_nodes"], np.int64),
           "poses": np.array(rec["poses"], np.float64).reshape(-1, 3),
           "next_poses": np.array(rec["next_poses"], np.float64).reshape(-1, 3),
           "avoided": np.array(rec["avoided"], bool), "sim_time": np.array(rec["sim_time"], np.float64)}
    out["walk"] = np.full(len(out["actions"]), walk, np.int64)
    if batch:
        out["nodes"] = state.nodes_at(cfg, out["poses"])
        goal = np.array(rec["on"], bool)  # (NO_NODE and GOAL are both -1)
        out["next_nodes"] = np.where(goal, GOAL, state.nodes_at(cfg, out["next_poses"]))
    return out


def sofm_id(som: SOFM) -> dict:
    """What identifies a map in saved files: its size and a digest of its prototypes."""
    digest = hashlib.sha256(np.ascontiguousarray(som.weights, np.float64).tobytes()).hexdigest()[:16]
    return {"rows": som.rows, "cols": som.cols, "digest": digest}


class TransitionsFileError(ValueError):
    """A transitions file that cannot be used: one line saying why."""


def save_transitions(path: str | Path, tr: Transitions) -> None:
    """Write one ``.npz`` (``allow_pickle=False``): the arrays and ``meta`` (JSON), atomically."""
    path = Path(path)
    meta = {"format": FORMAT, "version": FORMAT_VERSION, **tr.meta}
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(tmp, meta=np.array(json.dumps(meta)), **{k: getattr(tr, k) for k in Transitions.ARRAYS})
    os.replace(tmp, path)


def load_transitions(path: str | Path, som: SOFM | None = None) -> Transitions:
    """Read a transitions file; with ``som``, check that it was collected with that map.

    Any problem (missing, not a transitions file, another SOFM size or another map)
    is a one-line :class:`TransitionsFileError`.
    """
    name = str(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in Transitions.ARRAYS}
            meta = json.loads(str(z["meta"]))
    except FileNotFoundError:
        raise TransitionsFileError(f"transitions file {name!r} does not exist") from None
    except KeyError as exc:
        raise TransitionsFileError(f"{name!r} has no {exc.args[0]!r} array: not a transitions file") from None
    except Exception as exc:  # truncated, not an npz, bad JSON
        raise TransitionsFileError(f"transitions file {name!r} cannot be read ({type(exc).__name__}: {exc})") from None
    _check_meta(name, meta, arrays)
    if som is not None:
        _check_sofm(name, meta["sofm"], som)
    meta = {k: v for k, v in meta.items() if k not in ("format", "version")}
    return Transitions(**arrays, meta=meta)


def _check_meta(name: str, meta: dict, arrays: dict) -> None:
    if not isinstance(meta, dict) or meta.get("format") != FORMAT or meta.get("version") != FORMAT_VERSION:
        got = (meta.get("format"), meta.get("version")) if isinstance(meta, dict) else None
        raise TransitionsFileError(f"{name!r} is {got!r}, not format {FORMAT!r} version {FORMAT_VERSION}")
    n = len(arrays["actions"])
    if any(len(a) != n for a in arrays.values()) or arrays["poses"].shape != (n, 3):
        raise TransitionsFileError(f"{name!r} holds arrays of unequal lengths: a damaged transitions file")


def _check_sofm(name: str, made: dict, som: SOFM) -> None:
    rows, cols = made["rows"], made["cols"]
    if (rows, cols) != (som.rows, som.cols):
        raise TransitionsFileError(
            f"{name!r} was collected with a {rows}x{cols} SOFM ({rows * cols} nodes), but the SOFM given is "
            f"{som.rows}x{som.cols} ({som.n_nodes} nodes); collect again with this SOFM")
    if made["digest"] != sofm_id(som)["digest"]:
        raise TransitionsFileError(
            f"{name!r} was collected with another {rows}x{cols} SOFM (its prototypes differ); "
            "use the SOFM it was collected with, or collect again")


# --------------------------------------------------------------------------- TD training


def td_navigator(cfg: Config, n_nodes: int, seed: int) -> TDNavigator:
    """A fresh TD navigator with the ``[td]`` settings of ``cfg``; initial weights from ``seed``."""
    return TDNavigator(n_nodes, seed=seed, **to_dict(cfg.td))


def snapshot(nav: TDNavigator) -> TDNavigator:
    """A copy of ``nav`` with its episode in progress ended (the checkpoint rule)."""
    snap = copy.deepcopy(nav)
    snap.end_episode(False)
    return snap


def train_td(cfg: Config, som: SOFM, moves: int, seed: int, sim: str = "physics", camera: str = "rendered",
             checkpoints: Sequence[int] = (), navigator: TDNavigator | None = None,
             on_episode: Callable[[Episode], None] | None = None, progress: bool = False) -> dict[int, TDNavigator]:
    """Train a TD navigator on its own episodes for ``moves`` moves: ``{checkpoint: snapshot}``.

    ``checkpoints``: move counts in ``0..moves`` (``moves`` itself is always one); the
    rule is in the module docstring. ``navigator``: train this one (in place) instead of
    a fresh :func:`td_navigator`. ``on_episode(episode)`` is called after each training
    episode (the last one may be ``truncated``). Runs in this process (one sequential run).
    """
    moves = check_count("moves", moves)
    marks = _checkpoints(checkpoints, moves)
    check_sim(sim), check_camera(camera)
    nav = navigator if navigator is not None else td_navigator(cfg, som.n_nodes, seed)
    check_nodes(nav, som)
    nav.learning = True
    starts, explore = generator(seed, TD_TRAINING, STARTS), generator(seed, TD_TRAINING, DECISIONS)
    snaps = {0: snapshot(nav)} if 0 in marks else {}
    done = 0

    def on_move(*_):
        nonlocal done
        done += 1
        if done in marks:
            snaps[done] = snapshot(nav)

    ctx = Context(cfg, som, sim, camera)
    try:
        with tqdm(total=moves, desc="TD training", unit="move", disable=not progress) as bar:
            while done < moves:
                ep = run_episode(ctx.maze, nav, explore, ctx.state, start=random_start(cfg, starts),
                                 budget=moves - done, on_move=on_move)
                bar.update(len(ep.actions))
                if on_episode is not None:
                    on_episode(ep)
    finally:
        ctx.close()
    return dict(sorted(snaps.items()))


def _checkpoints(checkpoints: Sequence[int], moves: int) -> set[int]:
    marks = {check_count("checkpoint", c, minimum=0) for c in checkpoints}
    late = sorted(c for c in marks if c > moves)
    if late:
        raise ValueError(f"checkpoints must be in 0..{moves} (the training moves), got {late[0]}")
    return marks | {moves}


# --------------------------------------------------------------------------- testing


def oracle_navigator(cfg: Config) -> OracleNavigator:
    """The oracle for ``cfg``'s platform and moves (it is given the true pose)."""
    pl = cfg.platform
    return OracleNavigator((pl.x, pl.y, pl.radius), turns=tuple(math.radians(t) for t in cfg.motion.turns),
                           step=cfg.motion.step)


def evaluate(cfg: Config, som: SOFM, navigator: Navigator, episodes: int, seed: int, sim: str = "physics",
             camera: str = "rendered", workers: int = 1, chunk: int | None = None,
             progress: bool = False) -> list[Episode]:
    """``episodes`` test episodes of ``navigator`` (learning off), in episode order.

    Episode ``i`` starts at :func:`test_start` ``(cfg, seed, i)`` and draws its decisions
    (TD's ties, the graph's random actions where it has no path, the random policy)
    from its own stream, so the results do not depend on ``workers`` or on ``chunk``
    (episodes per task; default ``cfg.evaluation.chunk``). ``navigator`` is not changed:
    a copy is tested, its episode in progress (TD) ended first, as :func:`snapshot` does.
    """
    episodes = check_count("episodes", episodes)
    chunk = check_count("chunk", chunk if chunk is not None else cfg.evaluation.chunk)
    check_sim(sim), check_camera(camera), check_nodes(navigator, som)
    nav = copy.deepcopy(navigator)
    nav.end_episode(False)  # a TD episode left in progress is ended (the checkpoint rule), in the copy
    nav.learning = False
    bounds = [(lo, min(lo + chunk, episodes)) for lo in range(0, episodes, chunk)]
    tasks = [(seed, lo, hi) for lo, hi in bounds]
    with tqdm(total=episodes, desc=f"test episodes ({nav.kind})", unit="ep", disable=not progress) as bar:
        parts = run_tasks(cfg, som, sim, camera, test_episodes, tasks, workers, navigator=nav, bar=bar,
                          sizes=[hi - lo for lo, hi in bounds])
    return [ep for part in parts for ep in part]


def test_episodes(ctx: Context, seed: int, lo: int, hi: int) -> list[Episode]:
    """Test episodes ``lo .. hi - 1`` of ``ctx.navigator`` (which must not be learning)."""
    out = []
    for i in range(lo, hi):
        rng = generator(seed, TEST, i, DECISIONS)
        out.append(run_episode(ctx.maze, ctx.navigator, rng, ctx.state, start=test_start(ctx.cfg, seed, i)))
    return out


test_start.__test__ = False  # not pytest tests, whatever their names
test_episodes.__test__ = False

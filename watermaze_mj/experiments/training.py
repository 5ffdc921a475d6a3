"""Training and test runs of the navigators, all through the one episode loop (``runner.py``):
random-walk transitions for the graph, TD's own training episodes, and test episodes.

Every run is a function of its arguments: the same seed gives the same results,
whatever the number of worker processes, the size of their chunks, or the
number of robots moved in lock step. Seeds come from ``watermaze_mj/seeds.py``.

Transitions (the graph's training data)
    Transition ``j`` belongs to random walk ``w = j // B`` (``B =
    cfg.graph.walk_block``, 1000). Walk ``w`` starts at a random start, takes
    uniform random actions and, when a move reaches the platform (``next_node =
    GOAL``), goes on from a new random start; all from its own two streams. The
    collection is walk 0's ``B`` transitions in time order, then walk 1's, ...; the
    last walk is cut at ``n``. So ``collect_transitions(n)`` is the first ``n`` of
    ``collect_transitions(m)`` for every ``m >= n``: the graph at size ``N`` uses the
    first ``N`` transitions of ONE collection.

TD checkpoints
    :func:`train_td` trains one navigator on its own episodes (learning on,
    exploring; at most ``max_moves`` each, from random starts) until ``moves``
    moves. The snapshot at checkpoint ``N`` is the navigator after exactly ``N``
    training moves: a copy taken after the ``N``-th move whose episode in progress
    is ended there (``end_episode``: in ``"episode"`` mode its stored moves are
    applied, the last one terminal; no timeout punishment unless that was the
    episode's 50th move), while training goes on with the original, unaffected.
    So checkpoint ``N`` of a long run equals the result of a run of ``N`` moves.
    :func:`train_td_seeds` trains several seeds' navigators at once, one robot each.

Test episodes
    Episode ``i`` of a seed starts at :func:`test_start` and draws its decisions from
    its own stream: every navigator and training size meets the same starts.

Processes
    Where several processes help (physics or rendering), tasks of whole walks or
    chunks of test episodes go to the pool of ``pool.py``; each worker makes its
    own maze (a renderer does not survive a fork).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator, Sequence

import numpy as np
from tqdm import tqdm

from navigation import GOAL, GraphNavigator, MDPNavigator, Navigator, OracleNavigator, RandomNavigator, TDNavigator
from perception.sofm import SOFM

from .. import io, seeds
from ..fingerprint import WORLD_SECTIONS, digest, first_difference, of_file, world
from ..config import Config, from_dict, to_dict
from ..maze import Backends, BatchedMaze
from ..task import Task, random_start
from ..analysis.episodes import Episode
from ..infra.pool import run_ordered
from .recording import half_move_nodes, half_moves, moves_for
from .runner import EpisodeSpec, Job, one_episode, run
from ..errors import InputError

FORMAT = "watermaze-mj transitions"
FORMAT_VERSION = 1

TransitionsFileError = io.ArtifactError
"""A transitions file that cannot be used (one line saying why)."""


# --------------------------------------------------------------------------- checks and streams


def check_count(name: str, value, minimum: int = 1) -> int:
    """An integer >= ``minimum`` (a one-line ValueError naming ``name`` otherwise)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InputError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def check_nodes(navigator, som: SOFM | None) -> None:
    """The navigator was made for the SOFM's number of nodes (or for any; or it runs without a SOFM)."""
    n = getattr(navigator, "n_nodes", None)
    if n is not None and som is not None and n != som.n_nodes:
        raise InputError(f"the {navigator.kind} navigator was made for {n} SOFM nodes, "
                         f"but the SOFM has {som.n_nodes} ({som.rows}x{som.cols}); train it again for this SOFM")


def test_start(cfg: Config, seed: int, episode: int) -> tuple[float, float, float]:
    """The start (x m, y m, heading rad) of test episode ``episode``: from the seed and index alone."""
    return random_start(cfg, seeds.generator(seed, seeds.TEST, episode, seeds.STARTS))


def test_decisions(seed: int, episode: int) -> np.random.Generator:
    """The generator of test episode ``episode``'s decisions."""
    return seeds.generator(seed, seeds.TEST, episode, seeds.DECISIONS)


MAX_ROBOTS = 4096  # robots one maze moves in lock step at most


def robots_for(backends: Backends, jobs: int) -> int:
    """How many robots one maze should move in lock step for ``jobs`` jobs: all of them where
    one vectorised step serves every robot (``backends.lockstep``), else one (a physics robot
    holds a 14 MB ``MjData`` and is stepped on its own anyway; rendering is per robot)."""
    return max(1, min(jobs, MAX_ROBOTS)) if backends.lockstep else 1


class MazeContext:
    """What one process runs jobs with: a maze of ``robots`` robots, the task, and optionally the
    navigator and SOFM that the jobs of a pool task share."""

    def __init__(self, cfg: Config, backends: Backends, robots: int = 1, navigator=None, som=None):
        self.cfg, self.backends, self.navigator, self.som = cfg, backends, navigator, som
        self.maze = BatchedMaze(cfg, robots, backends)
        self.task = Task(cfg)

    def run(self, jobs: list[Job], tick=None) -> list[Job]:
        return run(self.maze, self.task, jobs, tick)

    def close(self) -> None:
        self.maze.close()


def _context(cfg_dict: dict, backends: Backends, robots: int, navigator=None, som=None) -> MazeContext:
    """A pool worker's context (the config travels as plain data)."""
    return MazeContext(from_dict(cfg_dict), backends, robots, navigator, som)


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
            raise InputError(f"training size must be in 0..{len(self)} (the transitions collected), got {n}")
        return Transitions(*(getattr(self, k)[:n] for k in self.ARRAYS), meta={**self.meta, "n": n})

    def graph(self, normalisation: str = "state", n: int | None = None, alpha: float = 1.0) -> GraphNavigator:
        """A graph navigator that has counted the first ``n`` transitions (all by default)."""
        t = self if n is None else self.head(n)
        nav = GraphNavigator(int(self.meta["sofm"]["rows"] * self.meta["sofm"]["cols"]), normalisation, alpha=alpha)
        nav.add_transitions(t.nodes, t.actions, t.next_nodes)
        return nav

    def segments(self) -> list[Episode]:
        """The walks cut into episodes (a new one at each restart) for the episodes CSV."""
        cut = np.flatnonzero(self.on_platform[:-1] | (self.walk[1:] != self.walk[:-1])) + 1
        return [self._segment(lo, hi) for lo, hi in zip(np.r_[0, cut], np.r_[cut, len(self)]) if hi > lo]

    def _segment(self, lo: int, hi: int) -> Episode:
        poses = np.vstack([self.poses[lo:hi], self.next_poses[hi - 1 : hi]])
        nodes = np.r_[self.nodes[lo:hi], self.next_nodes[hi - 1]]
        return Episode(poses, nodes, self.actions[lo:hi], self.avoided[lo:hi], self.on_platform[lo:hi],
                       self.sim_time[lo:hi], max_moves=hi - lo, truncated=not self.on_platform[hi - 1])


def walk_lengths(cfg: Config, n: int) -> list[int]:
    """The lengths of the random walks that make ``n`` transitions."""
    block = cfg.graph.walk_block
    return [min(block, n - lo) for lo in range(0, n, block)]


class UniformRandom:
    """The random policy without a state (no SOFM): each of the five actions with probability 1/5
    (``navigation.RandomNavigator`` draws the same actions from the same generator)."""

    def act(self, node: int, rng: np.random.Generator) -> int:
        return int(rng.integers(5))


def walk_policy(som: SOFM | None):
    """The random walks' policy: stateless, so the walks of a task share one (the runner asks it for all
    their robots of a lock step at once, each robot drawing from its own walk's generator)."""
    if som is None:
        return UniformRandom()
    policy = RandomNavigator(som.n_nodes)
    policy.learning = False
    return policy


def walk_job(cfg: Config, som: SOFM | None, seed: int, walk: int, length: int, policy=None) -> Job:
    """Random walk ``walk`` as a job: uniform random actions, a new random start after each
    platform hit, ``length`` moves in all (no cap per episode). Without ``som`` no node is computed.
    ``policy``: :func:`walk_policy`'s, shared by the walks of a task (default: one of its own)."""
    starts = seeds.generator(seed, seeds.WALKS, walk, seeds.STARTS)
    actions = seeds.generator(seed, seeds.WALKS, walk, seeds.DECISIONS)
    policy = walk_policy(som) if policy is None else policy

    def episodes() -> Iterator[EpisodeSpec]:
        while True:
            yield EpisodeSpec(random_start(cfg, starts), actions, cap=None)

    return Job(policy, episodes(), som, budget=length)


def walk_arrays(job: Job, walk: int) -> dict[str, np.ndarray]:
    """The transitions of a finished walk job (arrays of :class:`Transitions`)."""
    eps = job.results
    out = {"nodes": np.concatenate([e.nodes[:-1] for e in eps]), "actions": np.concatenate([e.actions for e in eps]),
           "next_nodes": np.concatenate([e.nodes[1:] for e in eps]),
           "poses": np.concatenate([e.poses[:-1] for e in eps]), "next_poses": np.concatenate([e.poses[1:] for e in eps]),
           "avoided": np.concatenate([e.avoided for e in eps]), "sim_time": np.concatenate([e.sim_time for e in eps])}
    out["walk"] = np.full(len(out["actions"]), walk, np.int64)
    return out


def _walks_task(ctx: MazeContext, seed: int, walks: list[tuple[int, int]]) -> list[dict]:
    policy = walk_policy(ctx.som)
    jobs = [walk_job(ctx.cfg, ctx.som, seed, w, length, policy) for w, length in walks]
    ctx.run(jobs)
    return [walk_arrays(job, w) for job, (w, _) in zip(jobs, walks)]


def collect_transitions(cfg: Config, som: SOFM, n: int, seed: int, backends: Backends = Backends(),
                        workers: int = 1, progress: bool = False) -> Transitions:
    """``n`` transitions of random-action walks (order: module docstring), nodes from ``som``.

    On the fast path (``backends.lockstep``) every walk moves in lock step in this process;
    otherwise whole walks go to ``workers`` processes (the result does not depend on either).
    Under ``graph.record = "half-move"`` a move records three transitions (experiments/recording.py):
    the walks make ``ceil(n / 3)`` moves, and the first ``n`` of their transitions are kept.
    """
    n = check_count("n", n)
    lengths = walk_lengths(cfg, moves_for(cfg, n))
    walks = list(enumerate(lengths))
    batches = [walks] if backends.lockstep else [[w] for w in walks]
    robots = robots_for(backends, max(len(b) for b in batches))
    with tqdm(total=n, desc="random walks", unit="move", disable=not progress) as bar:
        parts = run_ordered(_walks_task, [(seed, b) for b in batches], 1 if len(batches) == 1 else workers,
                            factory=_context, args=(to_dict(cfg), backends, robots, None, som),
                            on_done=lambda k, _: bar.update(sum(length for _, length in batches[k])))
    arrays = {k: np.concatenate([a[k] for part in parts for a in part]) for k in Transitions.ARRAYS}
    if cfg.graph.record == "half-move":
        inner = half_move_nodes(cfg, som, backends.camera, arrays["poses"], arrays["next_poses"])
        arrays = {k: v[:n] for k, v in half_moves(arrays, inner).items()}
    meta = {"n": n, "seed": seed, "sim": backends.sim, "camera": backends.camera, "walk_block": cfg.graph.walk_block,
            "sofm": sofm_id(som), "config": to_dict(cfg)}
    return Transitions(**arrays, meta=meta)


def graph_of(cfg: Config, tr: Transitions, n: int | None = None) -> GraphNavigator:
    """The graph of ``cfg``'s ``[graph]`` reading (normalisation, prior count) on the first ``n`` of ``tr``."""
    return tr.graph(cfg.graph.normalisation, n, cfg.graph.alpha)


def mdp_of(cfg: Config, tr: Transitions, n: int | None = None) -> MDPNavigator:
    """The mdp navigator (the model with ``graph.alpha``'s prior, the episode's cap as its horizon)
    on the first ``n`` of ``tr``."""
    part = tr.head(len(tr) if n is None else n)
    n_nodes = int(tr.meta["sofm"]["rows"] * tr.meta["sofm"]["cols"])
    nav = MDPNavigator(n_nodes, horizon=cfg.episode.max_moves, alpha=cfg.graph.alpha)
    nav.add_transitions(part.nodes, part.actions, part.next_nodes)
    return nav


def sofm_id(som: SOFM) -> dict:
    """What identifies a map in saved files: its size and a digest of its prototypes."""
    return {"rows": som.rows, "cols": som.cols, "digest": digest(np.asarray(som.weights, np.float64))}


def save_transitions(path: str | Path, tr: Transitions, fingerprint: str | None = None) -> None:
    """Write one ``.npz`` (``allow_pickle=False``): the arrays and ``meta`` (JSON), atomically;
    ``fingerprint``: the task's (the file records ``fingerprint.of_file`` of it)."""
    meta = tr.meta if fingerprint is None else {**tr.meta, "fingerprint": of_file(fingerprint, path)}
    io.write_artifact(path, FORMAT, FORMAT_VERSION, meta, {k: getattr(tr, k) for k in Transitions.ARRAYS})


_SHAPES = {k: io.Array(("n", 3) if k in ("poses", "next_poses") else ("n",)) for k in Transitions.ARRAYS}
"""The arrays of a transitions file: ``n`` (its header's count) of each."""


def load_transitions(path: str | Path, som: SOFM | None = None, cfg: Config | None = None) -> Transitions:
    """Read a transitions file; with ``som``, check that it was collected with that map; with ``cfg``,
    in that world (:data:`~watermaze_mj.fingerprint.WORLD_SECTIONS`).

    Any problem (missing, not a transitions file, another SOFM size or another map, another
    world) is a one-line :class:`TransitionsFileError`.
    """
    name = str(path)
    meta, arrays = _read_transitions(path)
    if som is not None:
        _check_sofm(name, meta["sofm"], som)
    if cfg is not None:
        there = {k: meta.get("config", {}).get(k) for k in WORLD_SECTIONS}
        diff = first_difference(there, world(cfg))
        if diff is not None:
            raise TransitionsFileError(f"{name!r} was collected in another world ({diff}); collect again "
                                       "with this config, or use the config it was collected with")
    return Transitions(**{k: arrays[k] for k in Transitions.ARRAYS}, meta=meta)


_READ: dict[tuple, tuple[dict, dict]] = {}
READ_KEEP = 4
"""Transitions files a process keeps once read (:func:`_read_transitions`): the evaluation tasks of one seed
read its file again and again (a graph point twice: its navigator and its data's self-transition share),
4.4 MB compressed, 9 MB of arrays and ~30 ms to inflate at 100,000 transitions."""


def _read_transitions(path: str | Path) -> tuple[dict, dict]:
    """``io.read_artifact`` of a transitions file, once per process while the file stays the same (its
    real path, inode, size and modification time): the arrays are shared and read-only, the header a copy."""
    try:
        st = Path(path).stat()
        key = (str(Path(path).resolve()), st.st_ino, st.st_size, st.st_mtime_ns)
    except OSError:
        key = None  # read_artifact says what is wrong, in one line
    got = _READ.get(key) if key is not None else None
    if got is None:
        got = io.read_artifact(path, FORMAT, FORMAT_VERSION, _SHAPES, what="transitions file")
        for a in got[1].values():
            a.setflags(write=False)
        if key is not None:
            while len(_READ) >= READ_KEEP:
                _READ.pop(next(iter(_READ)))
            _READ[key] = got
    return copy.deepcopy(got[0]), got[1]


def navigator_provenance(cfg: Config, som: SOFM, backends: Backends, fingerprint: str | None = None) -> dict:
    """What a saved navigator records of its making: the SOFM's identity, the world, the backends."""
    out = {"sofm": sofm_id(som), "world": world(cfg), "backends": {"sim": backends.sim, "camera": backends.camera}}
    return out if fingerprint is None else {**out, "fingerprint": fingerprint}


def check_navigator_file(name: str, nav, som: SOFM, cfg: Config) -> None:
    """A loaded navigator was made with ``som`` in ``cfg``'s world (when its file says): else one
    line naming the mismatch. Files saved without provenance are checked for their node count only."""
    prov = getattr(nav, "provenance", None)
    if not isinstance(prov, dict):
        return
    made = prov.get("sofm", {})
    if made.get("digest") is not None and made.get("digest") != sofm_id(som)["digest"]:
        raise InputError(f"{name!r} was trained with another SOFM (its prototypes differ from the map given); "
                         "use the SOFM it was trained with, or train it again")
    if "world" in prov:
        diff = first_difference(prov["world"], world(cfg))
        if diff is not None:
            raise InputError(f"{name!r} was trained in another world ({diff}); train it again with this config, "
                             "or use the config it was trained with")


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


def td_job(cfg: Config, som: SOFM, nav: TDNavigator, moves: int, seed: int, marks: set[int], snaps: dict,
           on_episode: Callable | None = None) -> Job:
    """One seed's TD training run as a job: episodes from random starts, exploring, until
    ``moves`` moves; ``snaps[N]`` is filled at each checkpoint ``N`` of ``marks``, its
    ``training`` attribute holding the share of the N moves that stayed in their node."""
    starts = seeds.generator(seed, seeds.TD_TRAINING, seeds.STARTS)
    explore = seeds.generator(seed, seeds.TD_TRAINING, seeds.DECISIONS)
    stayed = [0]

    def episodes() -> Iterator[EpisodeSpec]:
        while True:
            yield EpisodeSpec(random_start(cfg, starts), explore, cfg.episode.max_moves)

    def checkpoint(job: Job, robot: int, move) -> None:
        stayed[0] += move.node == move.next_node
        if job.moves in marks:
            snaps[job.moves] = snapshot(nav)
            snaps[job.moves].training = {"moves": job.moves, "self_transitions": stayed[0] / job.moves}

    episode_hook = None if on_episode is None else (lambda job, ep: on_episode(ep))
    return Job(nav, episodes(), som, budget=moves, on_move=checkpoint, on_episode=episode_hook, keep=False)


def train_td_seeds(cfg: Config, soms: Sequence[SOFM], moves: int, seed_list: Sequence[int],
                   backends: Backends = Backends(), checkpoints: Sequence[int] = (),
                   navigators: Sequence[TDNavigator] | None = None, on_episode: Callable[[Episode], None] | None = None,
                   progress: bool = False) -> list[dict[int, TDNavigator]]:
    """TD training runs of several seeds, one robot each, in lock step: ``[{checkpoint: snapshot}]``.

    Each seed keeps its own navigator, map, start and exploration streams, so the result
    of each equals that seed's run alone. ``checkpoints``: move counts in ``0..moves``
    (``moves`` itself is always one); the rule is in the module docstring.
    ``navigators``: train these (in place) instead of fresh :func:`td_navigator`\\ s.
    """
    moves = check_count("moves", moves)
    if len(soms) != len(seed_list) or not seed_list:
        raise InputError(f"give one SOFM per seed, got {len(soms)} for {len(seed_list)} seeds")
    marks = _checkpoints(checkpoints, moves)
    navs = list(navigators) if navigators is not None else [td_navigator(cfg, m.n_nodes, s) for m, s in zip(soms, seed_list)]
    runs: list[dict] = []
    jobs = []
    for nav, som, s in zip(navs, soms, seed_list):
        check_nodes(nav, som)
        nav.learning = True
        snaps = {0: snapshot(nav)} if 0 in marks else {}
        runs.append(snaps)
        jobs.append(td_job(cfg, som, nav, moves, s, marks, snaps, on_episode))
    ctx = MazeContext(cfg, backends, robots=len(jobs))
    try:
        with tqdm(total=moves * len(jobs), desc="TD training", unit="move", disable=not progress) as bar:
            ctx.run(jobs, tick=lambda m, _: bar.update(m))
    finally:
        ctx.close()
    return [dict(sorted(s.items())) for s in runs]


def train_td(cfg: Config, som: SOFM, moves: int, seed: int, backends: Backends = Backends(),
             checkpoints: Sequence[int] = (), navigator: TDNavigator | None = None,
             on_episode: Callable[[Episode], None] | None = None, progress: bool = False) -> dict[int, TDNavigator]:
    """Train a TD navigator on its own episodes for ``moves`` moves: ``{checkpoint: snapshot}``
    (one seed of :func:`train_td_seeds`; runs in this process)."""
    return train_td_seeds(cfg, [som], moves, [seed], backends, checkpoints,
                          None if navigator is None else [navigator], on_episode, progress)[0]


def _checkpoints(checkpoints: Sequence[int], moves: int) -> set[int]:
    marks = {check_count("checkpoint", c, minimum=0) for c in checkpoints}
    late = sorted(c for c in marks if c > moves)
    if late:
        raise InputError(f"checkpoints must be in 0..{moves} (the training moves), got {late[0]}")
    return marks | {moves}


# --------------------------------------------------------------------------- testing


def oracle_navigator(cfg: Config) -> OracleNavigator:
    """The oracle for ``cfg``'s platform and moves (it is given the true pose)."""
    pl = cfg.platform
    return OracleNavigator((pl.x, pl.y, pl.reach), turns=tuple(math.radians(t) for t in cfg.motion.turns),
                           step=cfg.motion.step)


def test_jobs(cfg: Config, som: SOFM | None, nav, seed: int, lo: int, hi: int, **hooks) -> list[Job]:
    """Test episodes ``lo .. hi - 1`` of ``nav`` as jobs of one episode each (the starts and decisions of
    :func:`test_start` and :func:`test_decisions`, their generators made at once: seeds.generators)."""
    episodes = range(lo, hi)
    starts = seeds.generators(seed, seeds.TEST, episodes, seeds.STARTS)
    decisions = seeds.generators(seed, seeds.TEST, episodes, seeds.DECISIONS)
    return [one_episode(nav, random_start(cfg, s), d, som, cfg.episode.max_moves, **hooks)
            for s, d in zip(starts, decisions)]


def _test_task(ctx: MazeContext, seed: int, lo: int, hi: int) -> list[Episode]:
    jobs = ctx.run(test_jobs(ctx.cfg, ctx.som, ctx.navigator, seed, lo, hi))
    return [job.results[0] for job in jobs]


def evaluate(cfg: Config, som: SOFM, navigator: Navigator, episodes: int, seed: int, backends: Backends = Backends(),
             workers: int = 1, chunk: int | None = None, progress: bool = False, lo: int = 0) -> list[Episode]:
    """Test episodes ``lo .. lo + episodes - 1`` of ``navigator`` (learning off), in episode order.

    Episode ``i`` starts at :func:`test_start` ``(cfg, seed, i)`` and draws its decisions
    (TD's ties, the graph's random actions where it has no path, the random policy)
    from its own stream, so the results do not depend on ``workers`` or on ``chunk``
    (episodes per task; default: all of them on the fast path, where one maze moves them
    in lock step, else ``cfg.evaluation.chunk``). ``navigator`` is not
    changed: a copy is tested, its episode in progress (TD) ended first, as
    :func:`snapshot` does.
    """
    episodes = check_count("episodes", episodes)
    default = episodes if backends.lockstep and workers <= 1 else cfg.evaluation.chunk
    chunk = check_count("chunk", chunk if chunk is not None else default)
    check_nodes(navigator, som)
    nav = copy.deepcopy(navigator)
    nav.end_episode(False)  # a TD episode left in progress is ended (the checkpoint rule), in the copy
    nav.learning = False
    bounds = [(a, min(a + chunk, lo + episodes)) for a in range(lo, lo + episodes, chunk)]
    robots = robots_for(backends, chunk)
    with tqdm(total=episodes, desc=f"test episodes ({nav.kind})", unit="ep", disable=not progress) as bar:
        parts = run_ordered(_test_task, [(seed, a, b) for a, b in bounds], workers, factory=_context,
                            args=(to_dict(cfg), backends, robots, nav, som),
                            on_done=lambda k, _: bar.update(bounds[k][1] - bounds[k][0]))
    return [ep for part in parts for ep in part]


test_start.__test__ = False  # not pytest tests, whatever their names
test_jobs.__test__ = False
test_decisions.__test__ = False

"""The one episode loop: jobs of episodes, run on the robots of a batched maze in lock step.

Everything that runs episodes goes through :func:`run`: the random walks of
the graph's data, TD's training runs, test episodes, the protocols, the trial
videos and the demo. A :class:`Job` is one navigator's sequence of episodes
(one test episode; a seed's whole TD training run; one random walk). Each
robot of the maze runs one job at a time; every step moves all busy robots in
one call (``maze.move``) and computes their new nodes in one call
(``maze.vectors``, then the SOFM), so that on the fast path a thousand test
episodes cost little more than one.

The loop talks to a navigator through its protocol (docs/navigation.md):
``reset()`` at an episode's start; per move ``act(node, rng)`` (with
``pose=`` the task's privileged pose for a navigator whose ``uses_pose`` is
set: the oracle; with ``moves_left=`` the moves left in the episode for one whose
``uses_moves_left`` is set: the mdp navigator; with ``vector=`` the current 54-vector for one
whose ``uses_vector`` is true: the deep-RL policies and ``fdm``; both the pose and the vector where both
flags are set: ``fdm-coord``; or, for the robots one navigator drives at once,
one ``act_many(nodes, rngs)`` call (with ``pose=`` an (m, 3) array, or ``moves_left=`` an (m,) array, as
``act`` would be given them; the deep-RL policies are asked one robot at a time), whose default is ``act``
of each), the move, and -- while it is ``learning`` --
``observe(node, action, next_node, reward)``, ``next_node`` being ``GOAL``
on the platform and the reward the task's (:class:`~watermaze_mj.task.Task`);
``end_episode(success)`` at the end. Any object with ``act(node, rng)`` works
as a policy.

The robots step through a :class:`~watermaze_mj.steps.Steps`, the one step of
the Gymnasium environments too: it counts each episode's moves and ends it on
the platform, at its cap of moves (``EpisodeSpec.cap``; the capped move off the
platform is punished as a timeout), or when its job's ``budget`` of moves is
spent (the episode is then ``truncated``, not punished). Results depend only
on each job's own streams (its episodes' starts and decision generators),
never on how many robots the maze has or which robot ran the job.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Iterable, Iterator

import numpy as np

from navigation import GOAL
from perception.sofm import MapSet

from ..maze import BatchedMaze
from ..steps import Steps
from ..task import NO_LIMIT, Task
from ..analysis.episodes import NO_NODE, Episode, EpisodeBuffers
from ..errors import InputError


@dataclass
class EpisodeSpec:
    """How one episode starts: the pose, the generator of the navigator's decisions, the cap."""

    start: tuple[float, float, float]  # x m, y m, heading rad
    rng: np.random.Generator
    cap: int | None = 50  # most moves; None: no cap (a random walk goes on to the platform)


@dataclass(frozen=True)
class Move:
    """What :func:`run` tells a job's ``on_move`` hook after each move."""

    node: int  # the state the navigator acted on
    action: int
    next_node: int  # GOAL on the platform
    on_platform: bool
    avoided: bool
    reward: float
    moves: int  # moves made in this episode so far


@dataclass
class Job:
    """One navigator's sequence of episodes on one robot.

    ``episodes``: the episodes' specs, drawn lazily (the next one when the last has ended,
    so that a job's start stream is consumed in episode order). ``som``: the SOFM that
    turns the robot's 54-vector into its node (None: the node is ``NO_NODE`` and the
    navigator is never told its moves). ``budget``: moves over all episodes (None: until
    ``episodes`` is exhausted). Hooks, called in the worker that runs the job:
    ``on_start(job, robot, node)`` when an episode has started, ``on_move(job, robot, move)``
    after each move (once the navigator has observed it), ``on_episode(job, episode)``
    when one ended. ``keep``: keep the episode records in ``results``.
    """

    navigator: object
    episodes: Iterable[EpisodeSpec]
    som: object | None = None
    budget: int | None = None
    on_start: Callable | None = None
    on_move: Callable | None = None
    on_episode: Callable | None = None
    keep: bool = True
    moves: int = 0  # moves made so far
    results: list[Episode] = field(default_factory=list)
    _specs: Iterator[EpisodeSpec] | None = field(default=None, repr=False)

    def next_episode(self) -> EpisodeSpec | None:
        if self.budget is not None and self.moves >= self.budget:
            return None
        if self._specs is None:
            self._specs = iter(self.episodes)
        return next(self._specs, None)


def one_episode(navigator, start, rng: np.random.Generator, som=None, cap: int | None = 50, **hooks) -> Job:
    """A job of one episode."""
    return Job(navigator, [EpisodeSpec(tuple(start), rng, cap)], som, **hooks)


class _Robot:
    """What the loop keeps per busy robot (its node is in the loop's array of nodes, its records in
    the loop's :class:`~watermaze_mj.analysis.episodes.EpisodeBuffers`)."""

    __slots__ = ("job", "spec", "vector", "each_move")

    def __init__(self, job: Job):
        self.job, self.spec = job, None
        self.vector = None  # the current 54-vector, kept for a navigator that observes it (uses_vector)
        # told about each move: a learning navigator (with a SOFM) or an on_move hook; the others
        # are looked at only when their episode ends
        self.each_move = job.on_move is not None or (job.som is not None and getattr(job.navigator, "learning", False))


def run(maze: BatchedMaze, task: Task, jobs: Iterable[Job], tick: Callable[[int, int], None] | None = None) -> list[Job]:
    """Run every job on the robots of ``maze`` (module docstring); returns the jobs, in order.

    ``tick(moves, episodes)`` is called after each step with the moves made and the episodes
    ended in it (for progress bars).
    """
    jobs = list(jobs)
    _check_learners(jobs)
    waiting = deque(jobs)
    busy: dict[int, _Robot] = {}
    steps = Steps(maze, task)
    records = EpisodeBuffers(maze.n)
    nodes = np.full(maze.n, NO_NODE, np.int64)  # each robot's node
    maps = _Maps(maze.n)
    each_move = np.zeros(maze.n, bool)  # its robot's _Robot.each_move
    idle = list(range(maze.n))  # robots without an episode: their job's next, or the next job's
    while True:
        if idle:
            _begin_episodes(steps, busy, idle, waiting, records, nodes, each_move, maps)
            idle = []  # a robot left without an episode now has no job left to run
        if not busy:
            return jobs
        robots = np.fromiter(busy, np.int64, len(busy))
        actions = _actions(task, busy, robots.tolist(), maze, steps, nodes)
        step = steps.step(actions, robots)
        m = step.moves
        next_nodes = maps.next_nodes(maze, busy, robots, m.on_platform)
        records.add(robots, m.poses, m.on_platform, m.avoided, m.sim_time, actions, next_nodes)
        told = each_move[robots]
        rows = slice(None) if told.all() else np.flatnonzero(told | step.ended)  # in robot order, as always
        for r, *row in zip(robots[rows].tolist(), actions[rows].tolist(), next_nodes[rows].tolist(),
                           m.on_platform[rows].tolist(), m.avoided[rows].tolist(), step.reward[rows].tolist(),
                           step.made[rows].tolist(), step.ended[rows].tolist(), step.cut[rows].tolist()):
            if _after_move(busy[r], r, int(nodes[r]), records, *row):
                idle.append(r)
        nodes[robots] = next_nodes
        if tick is not None:
            tick(len(robots), len(idle))


def _begin_episodes(steps: Steps, busy: dict, idle: list[int], waiting: deque, records: EpisodeBuffers,
                    nodes: np.ndarray, each_move: np.ndarray, maps: _Maps) -> None:
    """Start an episode on each of ``idle``: the next of its job, or of the next waiting job
    (a robot with neither leaves ``busy`` for good)."""
    starting: list[int] = []
    for r in idle:
        state = busy.get(r)
        spec = state.job.next_episode() if state is not None else None
        while spec is None:
            busy.pop(r, None)
            if not waiting:
                break
            state = busy[r] = _Robot(waiting.popleft())
            each_move[r] = state.each_move
            maps.assign(r, state.job)
            spec = state.job.next_episode()
        if spec is not None:
            state.spec = spec
            starting.append(r)
    if not starting:
        return
    robots, maze = np.array(starting, np.int64), steps.maze
    states = [busy[r] for r in starting]
    steps.begin(robots, np.array([s.spec.start for s in states], np.float64),
                caps=[NO_LIMIT if s.spec.cap is None else s.spec.cap for s in states],
                budgets=[NO_LIMIT if s.job.budget is None else s.job.budget - s.job.moves for s in states])
    start_nodes = maps.nodes(maze, busy, robots)
    nodes[robots] = start_nodes
    records.begin(robots, maze.locomotion.poses(robots), start_nodes)
    for r, node in zip(starting, start_nodes.tolist()):
        state = busy[r]
        reset = getattr(state.job.navigator, "reset", None)
        if reset is not None:
            reset()
        if state.job.on_start is not None:
            state.job.on_start(state.job, r, node)


def _check_learners(jobs: list[Job]) -> None:
    """A learning navigator learns from one episode at a time: it may not be in two jobs of a run."""
    seen: set[int] = set()
    for job in jobs:
        nav = job.navigator
        if job.som is not None and getattr(nav, "learning", False):
            if id(nav) in seen:
                raise InputError(f"a learning {getattr(nav, 'kind', type(nav).__name__)} navigator is in two jobs "
                                 "at once; give each job its own navigator, or set learning = False")
            seen.add(id(nav))


class _Maps:
    """Which SOFM turns each robot's 54-vector into its node (its job's; none: ``NO_NODE``), and whether
    its navigator keeps the vector (``uses_vector``): per robot, set when a job takes the robot; the
    distinct maps of the run asked at once (:class:`~perception.sofm.MapSet`)."""

    def __init__(self, n: int):
        self.of = np.full(n, -1, np.int64)  # index into self.soms; -1: no SOFM
        self.keep = np.zeros(n, bool)
        self.soms: list = []
        self._index: dict[int, int] = {}
        self._set: MapSet | None = None
        self.plain = True  # every robot so far has a SOFM and keeps no vector: no per-step checks

    def assign(self, robot: int, job: Job) -> None:
        som = job.som
        if som is None:
            self.of[robot] = -1
            self.plain = False
        else:
            k = self._index.get(id(som))
            if k is None:
                k = self._index[id(som)] = len(self.soms)
                self.soms.append(som)  # held, so that its id stays its own
                self._set = None
            self.of[robot] = k
        self.keep[robot] = getattr(job.navigator, "uses_vector", False)
        self.plain = self.plain and not self.keep[robot]

    def nodes(self, maze: BatchedMaze, busy: dict, robots: np.ndarray) -> np.ndarray:
        """(m,) int64 nodes of ``robots``: one camera call, then one call of the maps; a robot whose
        navigator observes the vector keeps it in its state."""
        if self.plain:  # the common cases: one SOFM (test episodes), or one per seed (TD's training)
            if len(self.soms) == 1:
                return self.soms[0].winner(maze.vectors(robots)).astype(np.int64, copy=False)
            return self._maps().winner(maze.vectors(robots), self.of[robots])
        of, keep = self.of[robots], self.keep[robots]
        first = int(of[0])
        if first >= 0 and not keep.any() and (of == first).all():
            return self.soms[first].winner(maze.vectors(robots)).astype(np.int64, copy=False)
        out = np.full(len(robots), NO_NODE, np.int64)
        wanted = np.flatnonzero((of >= 0) | keep)
        if not len(wanted):
            return out
        vectors = maze.vectors(robots[wanted])
        for row in np.flatnonzero(keep[wanted]).tolist():
            busy[int(robots[wanted[row]])].vector = vectors[row]
        mapped = of[wanted] >= 0
        if mapped.any():
            out[wanted[mapped]] = self._maps().winner(vectors[mapped], of[wanted][mapped])
        return out

    def _maps(self) -> MapSet:
        if self._set is None:
            self._set = MapSet(self.soms)
        return self._set

    def next_nodes(self, maze: BatchedMaze, busy: dict, robots: np.ndarray, on_platform: np.ndarray) -> np.ndarray:
        """The nodes after a move: ``GOAL`` on the platform."""
        out = np.full(len(robots), GOAL, np.int64)
        off = np.flatnonzero(~on_platform)
        if len(off):
            out[off] = self.nodes(maze, busy, robots[off])
        return out


def _actions(task: Task, busy: dict, robots: list[int], maze: BatchedMaze, steps: Steps,
             nodes: np.ndarray) -> np.ndarray:
    """(m,) int64 actions of ``robots``: the robots that one navigator drives at once (its test
    episodes, in lock step) through one ``act_many`` call, the others one ``act`` each."""
    out = np.empty(len(robots), np.int64)
    i = 0
    while i < len(robots):
        nav = busy[robots[i]].job.navigator
        j = i + 1
        while j < len(robots) and busy[robots[j]].job.navigator is nav:
            j += 1
        many = getattr(nav, "act_many", None)
        mine = robots[i:j]
        pose = getattr(nav, "uses_pose", False)  # what _act passes, in its order: the pose, else the moves left
        left = [steps.moves_left(r) for r in mine] if not pose and getattr(nav, "uses_moves_left", False) else ()
        if j - i == 1 or many is None or getattr(nav, "uses_vector", False) or None in left:
            for k in range(i, j):
                out[k] = _act(task, busy[robots[k]], int(nodes[robots[k]]), maze, robots[k], steps)
        else:
            per_robot = ({"pose": np.array([task.privileged(maze.pose(r)) for r in mine], np.float64)} if pose else
                         {"moves_left": np.array(left, np.int64)} if left else {})
            out[i:j] = many(nodes[mine], [busy[r].spec.rng for r in mine], **per_robot)
        i = j
    return out


def _act(task: Task, state: _Robot, node: int, maze: BatchedMaze, robot: int, steps: Steps) -> int:
    nav = state.job.navigator
    given = {}  # what its flags ask for, each by its keyword (fdm-coord reads two)
    if getattr(nav, "uses_pose", False):
        given["pose"] = task.privileged(maze.pose(robot))
    if getattr(nav, "uses_vector", False):  # the panel heights it observes (a deep-RL policy, fdm)
        given["vector"] = state.vector
    if getattr(nav, "uses_moves_left", False) and not given:  # its clock is the episode's, not the navigator's
        given["moves_left"] = steps.moves_left(robot)
    return int(nav.act(node, state.spec.rng, **given))


def _after_move(state: _Robot, robot: int, node: int, records: EpisodeBuffers, action: int, next_node: int,
                on: bool, avoided: bool, reward: float, made: int, ended: bool, cut: bool) -> bool:
    """For a robot told about each move (``each_move``): count it, tell the navigator, call the hook;
    for every robot whose episode the step ended (``cut``: by its job's budget): close it. Returns
    ``ended``."""
    job, spec = state.job, state.spec
    nav = job.navigator
    if state.each_move:
        job.moves += 1
        if job.som is not None and getattr(nav, "learning", False):
            nav.observe(node, action, next_node, reward)
        if job.on_move is not None:
            job.on_move(job, robot, Move(node, action, next_node, on, avoided, reward, made))
    if not ended:
        return False
    if not state.each_move:
        job.moves += made  # the moves of the episode, counted at its end
    end = getattr(nav, "end_episode", None)
    if end is not None:
        end(on)
    episode = records.episode(robot, spec.cap if spec.cap is not None else made, truncated=cut)
    if job.keep:
        job.results.append(episode)
    if job.on_episode is not None:
        job.on_episode(job, episode)
    state.spec = None
    return True

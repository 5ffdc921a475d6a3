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
whose ``uses_vector`` is true: the deep-RL policies; or, for the robots one navigator drives at once,
one ``act_many(nodes, rngs)`` call, whose default is ``act`` of each), the move, and -- while it is ``learning`` --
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

from ..maze import BatchedMaze
from ..steps import Steps
from ..task import NO_LIMIT, Task
from ..analysis.episodes import NO_NODE, Episode, EpisodeRecorder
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
    """What the loop keeps per busy robot."""

    __slots__ = ("job", "spec", "node", "record", "vector")

    def __init__(self, job: Job):
        self.job, self.spec, self.node, self.record = job, None, NO_NODE, None
        self.vector = None  # the current 54-vector, kept for a navigator that observes it (uses_vector)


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
    idle = list(range(maze.n))  # robots without an episode: their job's next, or the next job's
    while True:
        if idle:
            _begin_episodes(steps, busy, idle, waiting)
            idle = []  # a robot left without an episode now has no job left to run
        if not busy:
            return jobs
        robots = np.fromiter(busy, np.int64, len(busy))
        actions = _actions(task, busy, robots.tolist(), maze, steps)
        step = steps.step(actions, robots)
        m = step.moves
        next_nodes = _next_nodes(maze, busy, robots, m.on_platform)
        ended = 0
        for r, *row in zip(robots.tolist(), actions.tolist(), next_nodes.tolist(), m.on_platform.tolist(),
                           m.avoided.tolist(), m.sim_time.tolist(), m.poses.tolist(), step.reward.tolist(),
                           step.made.tolist(), step.ended.tolist(), step.cut.tolist()):
            if _after_move(busy[r], r, *row):
                ended += 1
                idle.append(r)
        if tick is not None:
            tick(len(robots), ended)


def _begin_episodes(steps: Steps, busy: dict, idle: list[int], waiting: deque) -> None:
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
    nodes = _nodes(maze, busy, robots)
    poses = maze.locomotion.poses(robots)
    for r, node, pose in zip(starting, nodes.tolist(), poses.tolist()):
        state = busy[r]
        state.node = node
        reset = getattr(state.job.navigator, "reset", None)
        if reset is not None:
            reset()
        state.record = EpisodeRecorder(tuple(pose), node)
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


def _nodes(maze: BatchedMaze, busy: dict, robots: np.ndarray) -> np.ndarray:
    """(m,) int64 nodes of ``robots``: one camera call, then one ``winner`` call per SOFM. A robot
    whose navigator observes the vector (``uses_vector``) keeps it in its state."""
    soms = [busy[r].job.som for r in robots.tolist()]
    keep = [getattr(busy[r].job.navigator, "uses_vector", False) for r in robots.tolist()]
    first = soms[0]
    if all(s is first for s in soms) and first is not None and not any(keep):  # the common case: one SOFM
        return first.winner(maze.vectors(robots)).astype(np.int64, copy=False)
    out = np.full(len(robots), NO_NODE, np.int64)
    wanted = np.flatnonzero([s is not None or k for s, k in zip(soms, keep)])
    if not len(wanted):
        return out
    vectors = maze.vectors(robots[wanted])
    groups: dict[int, list[int]] = {}
    for row, k in enumerate(wanted.tolist()):
        if keep[k]:
            busy[int(robots[k])].vector = vectors[row]
        if soms[k] is not None:
            groups.setdefault(id(soms[k]), []).append(row)
    for rows in groups.values():
        members = wanted[rows]
        out[members] = soms[members[0]].winner(vectors[rows])
    return out


def _next_nodes(maze: BatchedMaze, busy: dict, robots: np.ndarray, on_platform: np.ndarray) -> np.ndarray:
    out = np.full(len(robots), GOAL, np.int64)
    off = np.flatnonzero(~on_platform)
    if len(off):
        out[off] = _nodes(maze, busy, robots[off])
    return out


def _actions(task: Task, busy: dict, robots: list[int], maze: BatchedMaze, steps: Steps) -> np.ndarray:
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
        if j - i == 1 or many is None or getattr(nav, "uses_pose", False) or getattr(nav, "uses_vector", False):
            for k in range(i, j):
                out[k] = _act(task, busy[robots[k]], maze, robots[k], steps)
        else:
            states = [busy[r] for r in robots[i:j]]
            nodes = np.array([s.node for s in states], np.int64)
            rngs = [s.spec.rng for s in states]
            if getattr(nav, "uses_moves_left", False):
                left = [steps.moves_left(r) for r in robots[i:j]]
                got = (many(nodes, rngs, moves_left=np.array(left, np.int64)) if None not in left else
                       [_act(task, busy[r], maze, r, steps) for r in robots[i:j]])
            else:
                got = many(nodes, rngs)
            out[i:j] = got
        i = j
    return out


def _act(task: Task, state: _Robot, maze: BatchedMaze, robot: int, steps: Steps) -> int:
    nav = state.job.navigator
    if getattr(nav, "uses_pose", False):
        return int(nav.act(state.node, state.spec.rng, pose=task.privileged(maze.pose(robot))))
    if getattr(nav, "uses_vector", False):  # a deep-RL policy: the panel heights it observes
        return int(nav.act(state.node, state.spec.rng, vector=state.vector))
    if getattr(nav, "uses_moves_left", False):  # its clock is the episode's, not the navigator's
        return int(nav.act(state.node, state.spec.rng, moves_left=steps.moves_left(robot)))
    return int(nav.act(state.node, state.spec.rng))


def _after_move(state: _Robot, robot: int, action: int, next_node: int, on: bool, avoided: bool, sim_time: float,
                pose: list, reward: float, made: int, ended: bool, cut: bool) -> bool:
    """Tell the navigator, record, call the hooks; close the episode if the step ended it (``cut``:
    by its job's budget). Returns ``ended``."""
    job, spec = state.job, state.spec
    job.moves += 1
    nav = job.navigator
    if job.som is not None and getattr(nav, "learning", False):
        nav.observe(state.node, action, next_node, reward)
    state.record.add(pose, on, avoided, sim_time, action, next_node)
    if job.on_move is not None:
        job.on_move(job, robot, Move(state.node, action, next_node, on, avoided, reward, made))
    state.node = next_node
    if not ended:
        return False
    end = getattr(nav, "end_episode", None)
    if end is not None:
        end(on)
    episode = state.record.episode(spec.cap if spec.cap is not None else made, truncated=cut)
    if job.keep:
        job.results.append(episode)
    if job.on_episode is not None:
        job.on_episode(job, episode)
    state.spec = state.record = None
    return True

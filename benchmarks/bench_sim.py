"""Simulator speed: one physics move against its physics steps, one observe() against the raw MuJoCo
renderer, each measured in one run.

    .venv/bin/python benchmarks/bench_sim.py [--moves N] [--rounds R] [--frames F]

The move: ``N`` moves of a random walk under the random policy (a reset on reaching the platform) give
``N`` start states and actions. In each of ``R`` rounds every sample is timed, interleaved, from its start
state (restored with ``mj_copyData``, outside the timings):

- the event-driven controller, ``WheelRobot.move`` (watermaze_mj/robot/physics.py, the default: lazy
  sensors, computed only where the drive loop reads them);
- the same with ``lazy_sensors = False`` (the sensors in every physics step, as before);
- the per-step controller, the same with ``event_driven = False`` (the reference: one loop per control
  period, as before);
- ``PhysicsLocomotion.move`` with the event-driven controller: the move plus its ``mj_forward``, the
  stability check and the platform sensor;
- the limit: the move's physics steps in one ``mujoco.mj_step(model, data, nstep=steps)`` call from the
  same state (the physics alone, no Python per step); and, for comparison, the median of single
  ``mj_step`` calls times the steps;
- the stricter limit: the same call with the model's sensors disabled (``mjDSBL_SENSOR``): the physics
  without the range finder's 19 rays, which a move needs at its drive loops only; the wheel commands
  stay those of the start state (the robot at rest after its last move);
- the move's own physics steps: its blocks' commands (``WheelRobot.blocks``) held for their steps, the
  sensors disabled, in one compiled call (``event_loops.replay``): the physics of the move itself, the
  robot turning and driving, without the law, the bounds or the readings. Issue 23's target: a move
  <= 1.4 x this.

A stage's time is the mean over the samples (the median over rounds); its ratio is ours / limit in the
same run, so machine load cancels out. "plain" moves are those without avoidance or the platform (the
paper's primitive: a turn, then 0.5 m).
"""

from __future__ import annotations

import argparse
import time

import watermaze_mj  # noqa: F401  (headless GL before mujoco)
import mujoco
import numpy as np

from watermaze_mj import WaterMaze
from watermaze_mj.robot import event_loops
from watermaze_mj.robot.physics import SENSORS_OFF

CLOCKS = ("wall", "cpu")
"""The two clocks of the move timings: ``time.perf_counter`` and ``time.thread_time``."""


def median_ms(fn, n: int) -> float:
    times = []
    for _ in range(n):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times) * 1e3)


def _timed(fn) -> tuple[float, float]:
    """(wall-clock seconds, this thread's CPU seconds) of one call: the CPU time leaves out the time the
    thread waited for a core on a loaded machine."""
    t, c = time.perf_counter(), time.thread_time()
    fn()
    return time.perf_counter() - t, time.thread_time() - c


def measure_moves(moves: int = 300, rounds: int = 7, seed: int = 0) -> dict:
    """Seconds per move of each variant (the module docstring), and the samples' physics steps."""
    maze = WaterMaze(seed=seed)
    rng = np.random.default_rng(seed)
    model, data = maze.model, maze.data
    loco = maze.batch.locomotion
    robot = loco.controllers[0]
    maze.reset(observe=False)
    starts, actions, kinds = [], [], []
    for _ in range(moves):  # the samples: a random walk's start states
        snap = mujoco.MjData(model)
        mujoco.mj_copyData(snap, model, data)
        a = int(rng.integers(5))
        res = maze.move(a)
        starts.append(snap)
        actions.append(a)
        kinds.append("platform" if res.on_platform else "avoided" if res.avoided else "plain")
        if res.on_platform:
            maze.reset(observe=False)
    robots = np.array([0])
    flags = model.opt.disableflags

    def restore(j):
        mujoco.mj_copyData(data, model, starts[j])

    steps = np.zeros(moves, int)
    ref_steps = np.zeros(moves, int)
    names = ("events", "eager", "per_step", "locomotion", "limit", "limit_bare", "limit_own", "limit_per_step")
    per_round = {(k, clock): np.zeros((rounds, moves)) for k in names for clock in CLOCKS}
    outs = {}

    def controller(a, event_driven, lazy=True):
        robot.event_driven, robot.lazy_sensors = event_driven, lazy
        outs[event_driven, lazy] = robot.move(a)
        robot.lazy_sensors = True

    def locomotion(acts):
        robot.event_driven = True
        loco.move(robots, acts)

    traces = []  # each sample's blocks under the event-driven controller (its own commands)
    for j in range(moves):
        restore(j)
        robot.blocks = []
        robot.move(actions[j])
        traces.append(np.array(robot.blocks, np.float64).reshape(-1, 5))
        robot.blocks = None
    ptrs = event_loops.pointers(model, data)

    def own(j):
        event_loops.replay(ptrs, data.ctrl, robot._I, traces[j])

    for r in range(rounds):
        for j in range(moves):
            a, acts = actions[j], np.array([actions[j]])
            runs = (("events", lambda: controller(a, True)), ("eager", lambda: controller(a, True, False)),
                    ("per_step", lambda: controller(a, False)), ("locomotion", lambda: locomotion(acts)))
            for name, fn in (runs if (r + j) % 2 == 0 else runs[::-1]):
                restore(j)
                for clock, t in zip(CLOCKS, _timed(fn)):
                    per_round[name, clock][r, j] = t
            steps[j], ref_steps[j] = outs[True, True].steps, outs[False, True].steps
            assert outs[True, False].steps == steps[j]  # lazy sensors: the same move
            n = int(steps[j])
            assert int(traces[j][-1, 0]) == n  # the blocks hold every step of the move
            limits = ("limit", "limit_bare", "limit_own")
            for name in (limits if (r + j) % 2 == 0 else limits[::-1]):
                restore(j)
                model.opt.disableflags = flags | (SENSORS_OFF if name != "limit" else 0)
                fn = (lambda: own(j)) if name == "limit_own" else (lambda: mujoco.mj_step(model, data, nstep=n))
                for clock, t in zip(CLOCKS, _timed(fn)):
                    per_round[name, clock][r, j] = t
                model.opt.disableflags = flags
        restore(0)
        singles = np.array([_timed(lambda: mujoco.mj_step(model, data)) for _ in range(500)])
        for i, clock in enumerate(CLOCKS):
            per_round["limit_per_step", clock][r] = np.median(singles[:, i]) * steps
    robot.event_driven = True
    maze.close()
    kinds = np.array(kinds)
    plain = kinds == "plain"
    out = {"kinds": kinds, "steps": steps, "ref_steps": ref_steps}
    for (k, clock), v in per_round.items():
        out[k, clock] = float(np.median(v.mean(axis=1)))
        out[k + "_plain", clock] = float(np.median(v[:, plain].mean(axis=1)))
    return out


def measure_observe(frames: int = 200) -> dict:
    """Seconds of one observe() and of the three raw renders back to back, interleaved rounds."""
    maze = WaterMaze(seed=0)
    maze.reset(pose=(5.0, 4.0, 0.5))
    cam = maze.config.cameras
    raw = mujoco.Renderer(maze.model, height=cam.height_px, width=cam.width)
    opt = mujoco.MjvOption()
    opt.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] = 0

    def raw_render(camera="cam_forward"):
        raw.update_scene(maze.data, camera=camera, scene_option=opt)
        raw.render()

    def raw_three():
        for camera in ("cam_left", "cam_forward", "cam_right"):
            raw_render(camera)

    observe_ms, raw_ms, three_ms = [], [], []
    for _ in range(10):  # interleaved rounds: all three see the same machine load
        observe_ms.append(median_ms(maze.observe, frames // 10))
        raw_ms.append(median_ms(raw_render, frames // 10))
        three_ms.append(median_ms(raw_three, frames // 10))
    raw.close()
    maze.close()
    obs, one, three = (float(np.median(v)) / 1e3 for v in (observe_ms, raw_ms, three_ms))
    return {"observe": obs, "one": one, "three": three, "width": cam.width, "height": cam.height_px}


def table_rows(moves: int = 300, rounds: int = 7, frames: int = 200, clock: str = "wall",
               _measured=None) -> list[dict]:
    """The common benchmark table's rows of this file, measured in this call (one run); the moves by
    ``clock`` ("wall": ``time.perf_counter``; "cpu": ``time.thread_time``, which leaves out the waits for a
    core on a loaded machine)."""
    if clock not in CLOCKS:
        raise ValueError(f"clock must be one of {', '.join(map(repr, CLOCKS))}, got {clock!r}")
    mv, ob = _measured if _measured is not None else (measure_moves(moves, rounds), measure_observe(frames))
    steps = float(np.mean(mv["steps"][mv["kinds"] == "plain"]))
    limit = "its physics steps in one mj_step(nstep) call"
    bare = "its physics steps in one mj_step(nstep) call, the model's sensors disabled"
    own = "its physics steps with its own commands, the sensors disabled (event_loops.replay)"
    return [
        {"stage": f"one physics move, plain (turn + 0.5 m, {steps:.0f} steps): WheelRobot.move",
         "ours_s": mv["events_plain", clock], "limit_s": mv["limit_plain", clock], "limit": limit, "target": 1.2},
        {"stage": "one physics move, plain: WheelRobot.move against its own physics steps without sensors",
         "ours_s": mv["events_plain", clock], "limit_s": mv["limit_own_plain", clock], "limit": own,
         "target": 1.4},  # issue 23's target
        {"stage": "one physics move, plain: WheelRobot.move against the physics at rest without sensors",
         "ours_s": mv["events_plain", clock], "limit_s": mv["limit_bare_plain", clock], "limit": bare,
         "target": None},  # for comparison: the commands of the start state (the robot at rest)
        {"stage": "one physics move, plain: the same, sensors in every step (before)",
         "ours_s": mv["eager_plain", clock], "limit_s": mv["limit_plain", clock], "limit": limit,
         "target": None},
        {"stage": "one physics move, random-walk mix: WheelRobot.move",
         "ours_s": mv["events", clock], "limit_s": mv["limit", clock], "limit": limit, "target": 1.2},
        {"stage": "one physics move, random-walk mix: PhysicsLocomotion.move (+ mj_forward, checks)",
         "ours_s": mv["locomotion", clock], "limit_s": mv["limit", clock], "limit": limit, "target": 1.2},
        {"stage": f"observe(), 3 cameras {ob['width']}x{ob['height']}",
         "ours_s": ob["observe"], "limit_s": ob["three"], "limit": "3 raw Renderer calls back to back",
         "target": 1.5},
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--moves", type=int, default=300, help="sample moves (default 300)")
    ap.add_argument("--rounds", type=int, default=7, help="interleaved rounds (default 7)")
    ap.add_argument("--frames", type=int, default=200)
    args = ap.parse_args()

    mv = measure_moves(args.moves, args.rounds)
    ob = measure_observe(args.frames)
    kinds = mv["kinds"]
    counts = {k: int(np.sum(kinds == k)) for k in ("plain", "avoided", "platform")}
    print(f"{args.moves} moves of a random walk ({counts}), {args.rounds} interleaved rounds")
    for label, sfx, mask in (("plain moves", "_plain", kinds == "plain"), ("all moves", "", slice(None))):
        steps, ref = np.mean(mv["steps"][mask]), np.mean(mv["ref_steps"][mask])
        print(f"  {label}: {steps:.1f} physics steps (the per-step controller's: {ref:.1f})")
        for clock in CLOCKS:
            lim, lim1 = mv["limit" + sfx, clock], mv["limit_per_step" + sfx, clock]
            print(f"    {clock} clock: the limit, one mj_step(nstep) call: {lim * 1e3:.3f} ms "
                  f"({lim / steps * 1e6:.1f} us a step; single mj_step calls x steps: {lim1 * 1e3:.3f} ms)")
            bare, mine = mv["limit_bare" + sfx, clock], mv["limit_own" + sfx, clock]
            print(f"    {clock} clock: the same call with the sensors disabled: {bare * 1e3:.3f} ms; the move's "
                  f"own commands, sensors disabled: {mine * 1e3:.3f} ms (the move {mv['events' + sfx, clock] / mine:.2f} x)")
            for name, key in (("event-driven WheelRobot.move", "events"),
                              ("  the same, sensors in every step", "eager"),
                              ("per-step WheelRobot.move (before)", "per_step"),
                              ("event-driven PhysicsLocomotion.move", "locomotion")):
                t = mv[key + sfx, clock]
                print(f"      {name:36s} {t * 1e3:.3f} ms = {t / lim:.2f} x the limit "
                      f"({t / lim1:.2f} x single calls)")
    print(f"observe() 3 cameras {ob['width']}x{ob['height']}: median {ob['observe'] * 1e3:.2f} ms; raw "
          f"mujoco.Renderer update_scene + render, one camera: {ob['one'] * 1e3:.2f} ms, the three cameras back "
          f"to back: {ob['three'] * 1e3:.2f} ms")
    print(f"observe / (3 raw renders back to back) = {ob['observe'] / ob['three']:.2f}   target < 1.5;  "
          f"observe / (3 x one isolated raw render) = {ob['observe'] / (3 * ob['one']):.2f}")
    for clock in CLOCKS:
        print(f"table rows, moves by the {clock} clock (ours / limit, same run):")
        for row in table_rows(clock=clock, _measured=(mv, ob)):
            ratio = row["ours_s"] / row["limit_s"]
            target = row["target"]
            verdict = "(for comparison)" if target is None else (
                f"(target <= {target}) {'ok' if ratio <= target else 'OVER'}")
            print(f"  {row['stage']}: {row['ours_s'] * 1e3:.3f} ms vs {row['limit']} {row['limit_s'] * 1e3:.3f} "
                  f"ms = {ratio:.2f} x {verdict}")


if __name__ == "__main__":
    main()

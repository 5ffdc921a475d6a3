"""The motion primitive under physics: turn, then 0.5 m, measured from the simulation state."""

import math

import numpy as np
import pytest

from watermaze_mj.robot import wrap

TURNS = (30, 15, 0, -15, -30)


def open_floor_poses(n, seed):
    """Poses at least 1 m from every wall and 1.5 m from the platform's centre: no avoidance, no platform."""
    rng = np.random.default_rng(seed)
    poses = []
    while len(poses) < n:
        x, y = rng.uniform(1.0, 9.0), rng.uniform(1.0, 7.0)
        if math.hypot(x - 7.5, y - 6.0) > 2.4:
            poses.append((x, y, rng.uniform(-math.pi, math.pi)))
    return poses


def test_each_action_turns_then_drives_half_a_metre(maze):
    worst = dict(heading=0.0, distance=0.0, drift=0.0)
    for pose in open_floor_poses(50, seed=1):
        for action, turn in enumerate(TURNS):
            maze.reset(pose=pose, observe=False)
            res = maze.move(action)
            assert not res.avoided and not res.on_platform and not res.timed_out
            want = pose[2] + math.radians(turn)
            dx, dy = res.pose[0] - pose[0], res.pose[1] - pose[1]
            along = dx * math.cos(want) + dy * math.sin(want)
            across = -dx * math.sin(want) + dy * math.cos(want)
            worst["heading"] = max(worst["heading"], abs(math.degrees(wrap(res.pose[2] - want))))
            worst["distance"] = max(worst["distance"], abs(along - 0.5))
            worst["drift"] = max(worst["drift"], abs(across))
    print(f"worst over 250 moves: heading {worst['heading']:.3f} deg, distance {worst['distance'] * 1000:.1f} mm, "
          f"drift {worst['drift'] * 1000:.1f} mm")
    assert worst["heading"] < 1.0
    assert worst["distance"] < 0.02
    assert worst["drift"] < 0.02


def test_pose_is_read_from_the_simulation(maze):
    maze.reset(pose=(3.0, 2.0, 1.0), observe=False)
    q = maze.data.qpos
    assert (q[0], q[1]) == pytest.approx((3.0, 2.0))
    assert maze.pose[2] == pytest.approx(1.0)


def test_platform_sensor_reads_the_offset_in_the_platforms_frame(maze):
    maze.reset(pose=(7.0, 6.2, 0.0), observe=False)
    np.testing.assert_allclose(maze.data.sensor("platform_pos").data[:2], [-0.5, 0.2], atol=1e-9)
    assert maze.on_platform


# --- the event-driven controller (watermaze_mj/robot/physics.py) against the per-step one it replaces


@pytest.fixture
def robot(maze):
    """The maze's physics controller; left event-driven (the default) after the test."""
    robot = maze.batch.locomotion.controllers[0]
    yield robot
    robot.event_driven = True


@pytest.mark.slow
@pytest.mark.parametrize("event_driven", [True, False])
def test_turns_end_within_a_fifth_of_a_degree_and_drives_within_a_centimetre(maze, robot, event_driven):
    """The issue's accuracy: each action's turn ends within 0.2 deg of its target, the drive within 1 cm of
    0.5 m along the heading, the event-driven controller as the per-step reference."""
    robot.event_driven = event_driven
    turn_to, ends = robot.turn_to, []

    def recorded(target, out):
        turn_to(target, out)
        ends.append(abs(math.degrees(wrap(robot.pose[2] - target))))

    robot.turn_to = recorded
    worst_drive = 0.0
    try:
        for pose in open_floor_poses(50, seed=2):
            for action, turn in enumerate(TURNS):
                maze.reset(pose=pose, observe=False)
                ends.clear()
                res = maze.move(action)
                assert not res.avoided and not res.on_platform and not res.timed_out
                want = pose[2] + math.radians(turn)
                along = (res.pose[0] - pose[0]) * math.cos(want) + (res.pose[1] - pose[1]) * math.sin(want)
                assert len(ends) == 1 and ends[0] < 0.2, (pose, action, ends)
                worst_drive = max(worst_drive, abs(along - 0.5))
    finally:
        del robot.turn_to
    assert worst_drive < 0.01


@pytest.mark.slow
def test_event_driven_moves_follow_the_per_step_ones(maze, robot):
    """Same start, same action: the event-driven move ends where the per-step one does (within 2 mm and
    0.3 deg), with the same outcome, in about the same simulated time, in far fewer loops."""
    calls = {"loops": 0}
    step = robot._step

    def counted_step(out, periods=1):
        calls["loops"] += 1
        step(out, periods)

    robot._step = counted_step
    loops = {True: 0, False: 0}
    sim = {True: 0.0, False: 0.0}
    try:
        for pose in open_floor_poses(40, seed=3):
            for action in range(5):
                res = {}
                for ev in (False, True):
                    robot.event_driven = ev
                    maze.reset(pose=pose, observe=False)
                    calls["loops"] = 0
                    res[ev] = maze.move(action)
                    loops[ev] += calls["loops"]
                    sim[ev] += res[ev].sim_time
                a, b = res[True], res[False]
                assert (a.avoided, a.on_platform, a.timed_out) == (b.avoided, b.on_platform, b.timed_out)
                assert math.hypot(a.pose[0] - b.pose[0], a.pose[1] - b.pose[1]) < 0.002
                assert abs(math.degrees(wrap(a.pose[2] - b.pose[2]))) < 0.3
    finally:
        del robot._step
    print(f"loops per move: event-driven {loops[True] / 200:.1f}, per-step {loops[False] / 200:.1f}; "
          f"simulated time {sim[True] / 200:.3f} s vs {sim[False] / 200:.3f} s")
    assert loops[True] < 0.5 * loops[False]
    assert sim[True] == pytest.approx(sim[False], rel=0.05)


def test_a_block_is_the_per_step_physics(maze, robot):
    """One mj_step(nstep=k) call, as the blocks make it, is k single steps bit for bit (the ground for
    holding the command over a block: where the law is saturated, the block is the per-step loop)."""
    import mujoco

    maze.reset(pose=(3.0, 3.0, 0.3), observe=False)
    robot._command(0.8, 1.5)
    start = mujoco.MjData(maze.model)
    mujoco.mj_copyData(start, maze.model, maze.data)
    mujoco.mj_step(maze.model, maze.data, nstep=10)
    blocked = (maze.data.qpos.copy(), maze.data.sensordata.copy())
    mujoco.mj_copyData(maze.data, maze.model, start)
    for _ in range(10):
        mujoco.mj_step(maze.model, maze.data)
    np.testing.assert_array_equal(maze.data.qpos, blocked[0])
    np.testing.assert_array_equal(maze.data.sensordata, blocked[1])


@pytest.mark.slow
def test_the_random_policy_reaches_the_platform_as_under_the_per_step_controller():
    """100 random-policy episodes of the seed's test starts under physics, both controllers in one run (the
    same starts and actions): the event-driven mean moves lies within the per-step mean's 95 % interval, its
    success rate within the per-step rate's 95 % (normal) interval (README: 1000 episodes, 38.0 [37.0, 39.0]
    moves, 44.5 % success). The single moves are compared where they can differ: on the open floor above
    (``test_event_driven_moves_follow_the_per_step_ones``, 200 moves) and at the walls, where avoidance
    stops the drive (tests/test_avoidance.py: 64 approaches and 300 near-wall starts); this test looks for what
    those cannot see, a difference that builds up over whole episodes."""
    from watermaze_mj.analysis.episodes import summarise
    from watermaze_mj.experiments.runner import run
    from watermaze_mj.experiments.training import UniformRandom, test_jobs
    from watermaze_mj.task import Task

    from watermaze_mj import WaterMaze

    n = 100
    summary = {}
    with WaterMaze(seed=0, camera="analytic") as maze:
        cfg = maze.config
        for ev in (False, True):
            maze.batch.locomotion.event_driven = ev
            jobs = run(maze.batch, Task(cfg), test_jobs(cfg, None, UniformRandom(), 0, 0, n))
            summary[ev] = summarise([job.results[0] for job in jobs])
    ref, new = summary[False], summary[True]
    half = 1.96 * math.sqrt(ref["success_rate"] * (1 - ref["success_rate"]) / n)
    print(f"random policy, {n} episodes: per-step {ref['mean_moves']:.2f} [{ref['ci_low']:.2f}, {ref['ci_high']:.2f}] "
          f"moves, {ref['success_rate']:.1%} success; event-driven {new['mean_moves']:.2f} moves, "
          f"{new['success_rate']:.1%}")
    assert ref["ci_low"] <= new["mean_moves"] <= ref["ci_high"]
    assert abs(new["success_rate"] - ref["success_rate"]) <= half


@pytest.mark.slow
def test_lazy_sensors_leave_every_move_the_same_bit_for_bit(maze, robot):
    """The event-driven controller with the sensors computed only where the drive loop reads them
    (``mj_sensorPos`` on the last step's kinematics; the default) and with the sensors in every physics
    step: 400 random-walk moves from the same start, with walls (avoidance) and the platform on the way,
    give the same state, sensor readings, outcome and step count after every move; the model's flags are
    as before after each move."""
    rng = np.random.default_rng(5)
    actions = rng.integers(0, 5, 400)
    flags = maze.model.opt.disableflags
    runs = {}
    try:
        for lazy in (True, False):
            robot.lazy_sensors = lazy
            maze.reset(pose=(6.5, 5.0, 0.4), observe=False)
            rows = []
            for a in actions.tolist():
                res = maze.move(a)
                assert maze.model.opt.disableflags == flags
                rows.append((maze.data.qpos.copy(), maze.data.qvel.copy(), maze.data.sensordata.copy(),
                             res.avoided, res.on_platform, res.sim_time))
                if res.on_platform:
                    maze.reset(pose=tuple(rng.uniform((1, 1, -3), (9, 7, 3))), observe=False)
            runs[lazy] = rows
            rng = np.random.default_rng(5)
            rng.integers(0, 5, 400)
    finally:
        robot.lazy_sensors = True
    events = {"avoided": 0, "platform": 0}
    for a, b in zip(runs[True], runs[False]):
        for x, y in zip(a[:3], b[:3]):
            np.testing.assert_array_equal(x, y)
        assert a[3:] == b[3:]
        events["avoided"] += a[3]
        events["platform"] += a[4]
    assert events["avoided"] >= 10 and events["platform"] >= 1, events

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
    loops = {True: 0, False: 0}
    sim = {True: 0.0, False: 0.0}
    try:
        for pose in open_floor_poses(40, seed=3):
            for action in range(5):
                res = {}
                for ev in (False, True):
                    robot.event_driven = ev
                    maze.reset(pose=pose, observe=False)
                    robot.blocks = []  # the loops, one row a block
                    res[ev] = maze.move(action)
                    loops[ev] += len(robot.blocks)
                    assert robot.blocks[-1][0] * maze.model.opt.timestep == pytest.approx(res[ev].sim_time)
                    sim[ev] += res[ev].sim_time
                a, b = res[True], res[False]
                assert (a.avoided, a.on_platform, a.timed_out) == (b.avoided, b.on_platform, b.timed_out)
                assert math.hypot(a.pose[0] - b.pose[0], a.pose[1] - b.pose[1]) < 0.002
                assert abs(math.degrees(wrap(a.pose[2] - b.pose[2]))) < 0.3
    finally:
        robot.blocks = None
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
    """40 random-policy episodes of the seed's test starts under physics, both controllers in one run (the
    same starts and actions), compared episode by episode: at least 90 % of them end after the same
    number of moves with the same outcome, and the mean moves differ by less than one move. Paired, this sees a drift of one move on average,
    which the per-step mean's 95 % interval over 100 unpaired episodes (several moves wide) could not; the
    single moves are compared where they can differ: on the open floor above
    (``test_event_driven_moves_follow_the_per_step_ones``, 200 moves) and at the walls, where avoidance
    stops the drive (tests/test_avoidance.py: 64 approaches and 300 near-wall starts); this test looks for what
    those cannot see, a difference that builds up over whole episodes."""
    from watermaze_mj.experiments.runner import run
    from watermaze_mj.experiments.training import UniformRandom, test_jobs
    from watermaze_mj.task import Task

    from watermaze_mj import WaterMaze

    n = 40
    ends = {}
    with WaterMaze(seed=0, camera="analytic") as maze:
        cfg = maze.config
        for ev in (False, True):
            maze.batch.locomotion.event_driven = ev
            jobs = run(maze.batch, Task(cfg), test_jobs(cfg, None, UniformRandom(), 0, 0, n))
            ends[ev] = [(len(e.actions), e.success) for e in (job.results[0] for job in jobs)]
    ref, new = np.array(ends[False]), np.array(ends[True])
    same = (ref == new).all(axis=1).mean()
    print(f"random policy, {n} episodes: per-step {ref[:, 0].mean():.2f} moves, {ref[:, 1].mean():.1%} success; "
          f"event-driven {new[:, 0].mean():.2f} moves, {new[:, 1].mean():.1%}; {same:.0%} of episodes the same")
    assert same >= 0.9
    assert abs(new[:, 0].mean() - ref[:, 0].mean()) < 1.0
    assert 0 < ref[:, 1].sum() < n  # both outcomes occur: the comparison covers reaching and missing the platform


@pytest.mark.slow
def test_lazy_sensors_leave_every_move_the_same_bit_for_bit(maze, robot):
    """The event-driven controller with the sensors computed only where the drive loop reads them (the
    forward rays cast with ``mj_ray`` on the last step's kinematics; the default) and with the sensors in
    every physics step: 400 random-walk moves from the same start, with walls (avoidance) and the platform on the way,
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


def test_the_blocks_of_a_move_hold_its_every_step_and_command(maze, robot):
    """The compiled loops' record of a move (``WheelRobot.blocks``: each block's steps and held wheel
    commands), replayed from the move's start state with nothing else (``event_loops.replay``: no law, no
    readings), ends in the very state the move ended in, bit for bit: 80 random-walk moves with avoidance and
    the platform among them. So the benchmark's limit of a move (benchmarks/bench_sim.py) is the move's own
    physics, and the loops step MuJoCo nowhere else."""
    import mujoco

    from watermaze_mj.robot import event_loops

    rng = np.random.default_rng(12)
    model, data = maze.model, maze.data
    start = mujoco.MjData(model)
    ptrs = event_loops.pointers(model, data)
    kinds = {"avoided": 0, "platform": 0}
    maze.reset(pose=(8.6, 6.6, 0.3), observe=False)  # near the corner, 1.2 m from the platform's centre
    for i, a in enumerate(rng.integers(0, 5, 80).tolist()):
        mujoco.mj_copyData(start, model, data)
        robot.blocks = []
        out = robot.move(a)
        blocks, robot.blocks = np.array(robot.blocks).reshape(-1, 5), None
        end = (data.qpos.copy(), data.qvel.copy(), data.time)
        assert blocks[-1, 0] == out.steps and np.all(np.diff(blocks[:, 0]) > 0)
        mujoco.mj_copyData(data, model, start)
        event_loops.replay(ptrs, data.ctrl, robot._I, blocks)
        np.testing.assert_array_equal(data.qpos, end[0])
        np.testing.assert_array_equal(data.qvel, end[1])
        assert data.time == end[2]
        kinds["avoided"] += out.avoided
        kinds["platform"] += out.on_platform
        if out.on_platform or i % 10 == 9:  # again from 1.2-1.6 m below the platform, heading for it
            maze.reset(pose=(rng.uniform(7.2, 7.8), rng.uniform(4.4, 4.8), rng.uniform(1.2, 1.9)), observe=False)
        else:
            mujoco.mj_forward(model, data)
    assert kinds["avoided"] > 0 and kinds["platform"] > 0, kinds


def test_the_forward_rays_cast_one_at_a_time_give_the_moves_cast_at_once(maze, robot):
    """The lazy sensors' forward rays: all from the lasers' one point in one ``mj_multiRay`` call (the
    default model's fan) or one ``mj_ray`` a laser (a fan whose lasers lie apart): 120 random-walk moves
    with walls on the way give the same states and readings either way, bit for bit."""
    rng = np.random.default_rng(9)
    actions = rng.integers(0, 5, 120).tolist()
    assert robot._rays[:, 2].all()  # the default fan: one point
    runs = {}
    try:
        for one_point in (1, 0):
            robot._rays[:, 2] = one_point
            maze.reset(pose=(8.8, 1.4, -0.6), observe=False)
            rows, avoided = [], 0
            for a in actions:
                res = maze.move(a)
                avoided += res.avoided
                rows.append(np.concatenate([maze.data.qpos, maze.data.qvel, maze.data.sensordata]))
            runs[one_point] = np.array(rows)
            assert avoided >= 5
    finally:
        robot._rays[:, 2] = 1
    np.testing.assert_array_equal(runs[1], runs[0])


def test_a_mujoco_whose_ray_casts_changed_their_arguments_is_refused(monkeypatch):
    """The compiled loops call MuJoCo's ray casts by address: a release whose ``mj_multiRay`` (or
    ``mj_ray``) takes other arguments is refused with one line naming both lists, not called wrongly."""
    import mujoco

    from watermaze_mj.robot import event_loops

    class Older:  # mj_multiRay of a release before its normals
        __doc__ = ("mj_multiRay(m: MjModel, d: MjData, pnt: float, vec: float, geomgroup: int, flg_static: bool, "
                   "bodyexclude: int, geomid: int, dist: float, nray: int, cutoff: float) -> None\n\nIntersect ...")

    monkeypatch.setattr(mujoco, "mj_multiRay", Older())
    with pytest.raises(ImportError, match=r"mj_multiRay takes \(m, d, pnt, vec, geomgroup, flg_static, bodyexclude, "
                                          r"geomid, dist, nray, cutoff\), the compiled physics loops .* call it with "
                                          r"\(.*dist, normal, nray, cutoff\)"):
        event_loops._check_signatures()
    monkeypatch.undo()
    event_loops._check_signatures()  # the installed MuJoCo's: as the kernels call them

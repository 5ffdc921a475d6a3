"""Obstacle avoidance from the range finder, corners included."""

import math

import numpy as np
import pytest

from watermaze_mj import WaterMaze
from watermaze_mj.robot import avoidance_heading, estimate_walls, wrap

# wall name -> (inward normal angle, the robot's distance to it from a pose)
WALLS = {
    "south": (math.pi / 2, lambda x, y: y),
    "north": (-math.pi / 2, lambda x, y: 8 - y),
    "west": (0.0, lambda x, y: x),
    "east": (math.pi, lambda x, y: 10 - x),
}


def approach(wall, incidence, side):
    """A pose that reaches `wall` at `incidence` (deg between heading and wall) during one forward move."""
    normal, _ = WALLS[wall]
    inc = math.radians(incidence)
    start = 0.4 + 0.6 * 0.5 * math.sin(inc)  # reaches 0.4 m after 60 % of the move
    # heading: into the wall (opposite the inward normal), tilted towards one side
    heading = wrap(normal + math.pi + side * (math.pi / 2 - inc))
    cx, cy = 5.0, 4.0
    if wall == "south":
        return (cx, start, heading)
    if wall == "north":
        return (cx, 8 - start, heading)
    if wall == "west":
        return (start, cy, heading)
    return (10 - start, cy, heading)


@pytest.mark.parametrize("wall", sorted(WALLS))
def test_avoidance_at_incidences_10_to_80_degrees(maze, wall):
    normal, dist = WALLS[wall]
    for incidence in range(10, 81, 10):
        for side in (1, -1):
            pose = approach(wall, incidence, side)
            maze.reset(pose=pose, observe=False)
            closest = [dist(*maze.pose[:2])]
            robot = maze.batch.locomotion.controllers[0]  # the physics controller of the maze's robot
            robot.blocks = []  # where the robot was at the end of each block
            try:
                res = maze.move(2)
            finally:
                blocks, robot.blocks = robot.blocks, None
            closest += [dist(x, y) for _, x, y, _, _ in blocks]
            assert res.avoided, (wall, incidence, side)
            assert min(closest) >= 0.35, (wall, incidence, side, min(closest))
            # the heading's angle from the wall line, positive = pointing away from the wall
            beyond = math.degrees(math.asin(math.cos(res.pose[2] - normal)))
            assert beyond == pytest.approx(30, abs=3), (wall, incidence, side, beyond)


def test_walls_are_estimated_from_the_readings_alone():
    angles = np.radians(np.arange(-90, 91, 10))
    # a wall 0.5 m away, its normal (wall -> robot) pointing at -160 deg in the robot frame
    n = math.radians(-160)
    to_wall = n + math.pi
    cos = np.cos(angles - to_wall)
    ranges = np.where(cos > 0.05, 0.5 / np.maximum(cos, 1e-9), -1.0)
    walls = estimate_walls(ranges, angles)
    assert walls[0].distance == pytest.approx(0.5)
    assert math.degrees(wrap(walls[0].normal - n)) == pytest.approx(0, abs=1e-6)
    turn = avoidance_heading(walls, math.radians(30))
    # 30 degrees beyond parallel, away from the wall: 60 degrees from the normal
    assert abs(math.degrees(wrap(turn - n))) == pytest.approx(60)


@pytest.mark.parametrize("corner", [(0.45, 0.45), (9.55, 0.45), (9.55, 7.55), (0.45, 7.55)])
def test_corners_release_the_robot(maze, corner):
    x, y = corner
    into = math.atan2(4 - y, 5 - x) + math.pi  # facing the corner
    for offset in (-0.3, 0.0, 0.3):
        maze.reset(pose=(x, y, into + offset), observe=False)
        for action in (2, 0, 4, 2, 2):
            res = maze.move(action)
            assert not res.timed_out
            assert 0.17 < res.pose[0] < 9.83 and 0.17 < res.pose[1] < 7.83


def near_wall_starts(rng, n):
    """Poses 0.42-0.75 m from a wall (every third near a corner), facing it give or take 60 degrees."""
    out = []
    for k in range(n):
        d = rng.uniform(0.42, 0.75, 2)
        sx, sy = rng.integers(2, size=2)
        x, y = (d[0] if sx == 0 else 10 - d[0]), (d[1] if sy == 0 else 8 - d[1])
        if k % 3:  # along one wall, anywhere
            if rng.integers(2):
                x = rng.uniform(0.42, 9.58)
            else:
                y = rng.uniform(0.42, 7.58)
        cx, cy = (0 if x < 5 else 10), (0 if y < 4 else 8)
        towards = math.atan2(cy - y, 0) if abs(cy - y) < abs(cx - x) else math.atan2(0, cx - x)
        out.append((x, y, towards + rng.uniform(-math.pi / 3, math.pi / 3)))
    return out


@pytest.mark.slow
def test_random_moves_near_walls_and_corners_stay_in_the_room_and_end_in_bounded_time():
    """A soak of obstacle avoidance where it fires: 850 walks of three random moves from near-wall starts
    (2,550 moves, 1,283 of them avoidance, 536 in corners; 10,000 moves of a random walk through the
    room gave 1,170 and 155, at four times the cost)."""
    maze = WaterMaze(seed=7)
    rng = np.random.default_rng(7)
    worst, clearance, avoided, in_corner = 0.0, math.inf, 0, 0
    for start in near_wall_starts(rng, 850):
        maze.reset(pose=start, observe=False)
        for _ in range(3):
            res = maze.move(int(rng.integers(5)))
            x, y, _ = res.pose
            clearance = min(clearance, x, y, 10 - x, 8 - y)
            worst = max(worst, res.sim_time)
            avoided += res.avoided
            in_corner += res.avoided and min(x, 10 - x) < 1.0 and min(y, 8 - y) < 1.0
            assert not res.timed_out
            if res.on_platform:
                break
    print(f"near-wall soak: {avoided} avoidance moves ({in_corner} in corners), closest approach to a wall "
          f"{clearance:.3f} m, longest move {worst:.2f} s simulated")
    assert avoided >= 1000 and in_corner >= 300  # the soak exercised what it is for
    assert clearance >= 0.35
    assert worst < maze.config.motion.max_move_time


@pytest.mark.slow
def test_batched_wall_fits_and_turns_equal_one_scan_at_a_time():
    """estimate_walls_many (the fast path's batch) gives exactly estimate_walls's walls, scan by scan, and
    avoidance_turns exactly avoidance_heading's turns."""
    import numpy as np

    from watermaze_mj import Config
    from watermaze_mj.robot import KinematicMoves, estimate_walls, estimate_walls_many
    from watermaze_mj.robot.walls import avoidance_turns

    km = KinematicMoves(Config.default())
    rng = np.random.default_rng(0)
    n = 3000  # near walls and corners, where avoidance fires, and anywhere
    x = np.where(rng.random(n) < 0.5, rng.choice([0.4, 9.6], n) + rng.normal(0, 0.05, n), rng.uniform(0.3, 9.7, n))
    y = np.where(rng.random(n) < 0.5, rng.choice([0.4, 7.6], n) + rng.normal(0, 0.05, n), rng.uniform(0.3, 7.7, n))
    scans = km.ranges(np.clip(x, 0.2, 9.8), np.clip(y, 0.2, 7.8), rng.uniform(-np.pi, np.pi, n))
    batch = estimate_walls_many(scans, km.ray_angles)
    assert sum(len(w) for w in batch) > n  # most scans see one wall or two
    for scan, walls in zip(scans, batch):
        assert walls == estimate_walls(scan, km.ray_angles)  # dataclass equality: exact floats
    from kinematic_reference import reference_walls_many  # the runs found by the Python loop, as before

    assert batch == reference_walls_many(scans, km.ray_angles)
    for beyond in (km.beyond, math.radians(10), math.radians(60)):  # the compiled turn is avoidance_heading's
        want = [avoidance_heading(walls, beyond) for walls in batch]
        got = avoidance_turns(scans, km.ray_angles, beyond)
        assert np.array_equal(got, [math.nan if w is None else w for w in want], equal_nan=True)
    assert 0 < np.isnan(got).sum() < n // 2  # scans that see no wall, and many more that do


def _stops(maze, starts, actions, event_driven):
    """The nearest forward reading (m) where each avoidance brake ended (None: no avoidance), and the moves."""
    import mujoco

    robot = maze.batch.locomotion.controllers[0]
    robot.event_driven = event_driven
    avoid, stops, results = robot._avoid, [], []

    def recorded(out):
        mujoco.mj_forward(maze.model, maze.data)
        stops[-1] = robot._wall_ahead()
        avoid(out)

    robot._avoid = recorded
    try:
        for start, action in zip(starts, actions):
            maze.reset(pose=start, observe=False)
            stops.append(None)
            results.append(maze.move(action))
    finally:
        del robot._avoid
        robot.event_driven = True
    return stops, results


@pytest.mark.slow
def test_avoidance_stops_with_the_wall_at_the_avoidance_distance_as_per_step(maze):
    """The issue's accuracy: where avoidance engages, the robot stops with the nearest wall reading at 0.4 m
    +- 2 cm, event-driven as per-step, and both engage on the same moves (the approaches above and 300
    near-wall starts)."""
    rng = np.random.default_rng(5)
    starts = [approach(w, inc, side) for w in sorted(WALLS) for inc in range(10, 81, 10) for side in (1, -1)]
    starts += near_wall_starts(rng, 300)
    actions = [2] * 64 + rng.integers(5, size=300).tolist()
    new, new_res = _stops(maze, starts, actions, True)
    ref, ref_res = _stops(maze, starts, actions, False)
    assert [s is None for s in new] == [s is None for s in ref]
    assert [r.on_platform for r in new_res] == [r.on_platform for r in ref_res]
    engaged = [(a, b) for a, b in zip(new, ref) if a is not None]
    assert len(engaged) >= 200
    worst = max(abs(a - 0.4) for a, _ in engaged)
    worst_ref = max(abs(b - 0.4) for _, b in engaged)
    apart = max(abs(a - b) for a, b in engaged)
    print(f"{len(engaged)} avoidance stops: the wall at 0.4 m within {worst * 100:.2f} cm (per-step "
          f"{worst_ref * 100:.2f} cm), the two stops within {apart * 1000:.1f} mm of each other")
    assert worst <= 0.02 and worst_ref <= 0.02

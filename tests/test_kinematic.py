"""The kinematic fast path against the physics path: same starts, same actions."""

import math

import numpy as np
import pytest

from watermaze_mj import WaterMaze
from watermaze_mj.robot import wrap


pytestmark = pytest.mark.xdist_group("test_kinematic")  # one worker builds the module's fixtures, once

@pytest.fixture(scope="module")
def pairs():
    phys, kin = WaterMaze(seed=0, sim="physics"), WaterMaze(seed=0, sim="kinematic")
    rng = np.random.default_rng(11)
    out = []
    for _ in range(400):  # anywhere in the room, walls and platform included
        pose = (rng.uniform(0.45, 9.55), rng.uniform(0.45, 7.55), rng.uniform(-math.pi, math.pi))
        action = int(rng.integers(5))
        phys.reset(pose=pose, observe=False)
        kin.reset(pose=pose, observe=False)
        out.append((phys.move(action), kin.move(action)))
    return out


def _gap(a, b):
    return math.hypot(a.pose[0] - b.pose[0], a.pose[1] - b.pose[1]), abs(math.degrees(wrap(a.pose[2] - b.pose[2])))


@pytest.mark.slow
def test_the_two_paths_agree_on_avoidance_and_platform(pairs):
    flags = [(p.avoided, p.on_platform) == (k.avoided, k.on_platform) for p, k in pairs]
    assert all(flags)
    assert sum(p.avoided for p, _ in pairs) >= 10 and sum(p.on_platform for p, _ in pairs) >= 5


@pytest.mark.parametrize("kind,metres,degrees", [
    ("plain", 0.002, 0.5),      # turn + 0.5 m: the physics primitive is accurate to a millimetre
    ("avoided", 0.03, 1.0),     # physics brakes from the planned speed, kinematic stops at 0.4 m
    ("platform", 0.10, 2.0),    # physics needs its braking distance after the platform's edge
])
def test_poses_agree_within_stated_tolerances(pairs, kind, metres, degrees):
    chosen = [(p, k) for p, k in pairs
              if kind == ("platform" if p.on_platform else "avoided" if p.avoided else "plain")]
    gaps = np.array([_gap(p, k) for p, k in chosen])
    print(f"\n{kind}: {len(chosen)} moves, position within {gaps[:, 0].max() * 100:.1f} cm, "
          f"heading within {gaps[:, 1].max():.2f} deg")
    assert gaps[:, 0].max() <= metres
    assert gaps[:, 1].max() <= degrees


def test_kinematic_moves_stay_in_the_room():
    maze = WaterMaze(seed=3, sim="kinematic")
    rng = np.random.default_rng(3)
    maze.reset(observe=False)
    for _ in range(5000):
        res = maze.move(int(rng.integers(5)))
        x, y, _ = res.pose
        assert 0.35 <= x <= 9.65 and 0.35 <= y <= 7.65
        if res.on_platform:
            maze.reset(observe=False)


def test_unknown_sim_lists_the_choices():
    with pytest.raises(ValueError, match="unknown sim 'teleport'; choose from 'physics', 'kinematic'"):
        WaterMaze(sim="teleport")

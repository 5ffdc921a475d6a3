"""The platform is checked continuously: a move that crosses it ends on it."""

import math

import numpy as np
import pytest

PX, PY, R = 7.5, 6.0, 0.8


@pytest.mark.parametrize("chord", [0.0, 0.4, 0.7, 0.78])
def test_a_move_that_crosses_the_platform_ends_on_it(maze, chord):
    # start 0.3 m before the platform's edge along a line `chord` m from its centre, heading east
    x0 = PX - math.sqrt(R**2 - chord**2) - 0.3
    maze.reset(pose=(x0, PY + chord, 0.0), observe=False)
    res = maze.move(2)
    assert res.on_platform
    assert not res.avoided
    x, y, _ = res.pose
    assert math.hypot(x - PX, y - PY) <= R
    assert x - x0 < 0.5 - 0.1  # it stopped early, on entering


def test_a_move_that_misses_does_not_end_on_it(maze):
    maze.reset(pose=(PX - 1.2, PY + 0.85, 0.0), observe=False)
    res = maze.move(2)
    assert not res.on_platform


def test_random_starts_are_off_the_platform_and_away_from_walls(maze):
    for _ in range(2000):
        x, y, h = maze.random_pose()
        assert 0.5 <= x <= 9.5 and 0.5 <= y <= 7.5
        assert math.hypot(x - PX, y - PY) > R
        assert -math.pi <= h < math.pi

"""The robot's camera images."""

import math

import numpy as np
import pytest

from perception import segment
from perception.colours import classify_rgb

FACING = {"north": (math.pi / 2, "green"), "east": (0.0, "yellow"), "south": (-math.pi / 2, "blue"),
          "west": (math.pi, "red")}


def test_images_are_three_uint8_frames(maze):
    obs = maze.reset(pose=(5.0, 4.0, 0.3))
    assert obs.images.shape == (3, 120, 160, 3)
    assert obs.images.dtype == np.uint8
    assert obs.ranges.shape == (19,)
    assert obs.on_platform is False


@pytest.mark.parametrize("wall", sorted(FACING))
def test_facing_a_wall_the_forward_camera_sees_only_its_colour(maze, wall):
    heading, colour = FACING[wall]
    obs = maze.reset(pose=(5.0, 4.0, heading))
    colours = {b.colour for b in segment(obs.images[1])}
    assert colours == {colour}


def test_each_panel_material_is_in_the_colour_class_perception_expects(maze):
    m = maze.model
    for i in range(m.nmat):
        name = m.material(i).name
        expected = name.removeprefix("panel_") if name.startswith("panel_") else None
        assert classify_rgb(tuple(m.mat_rgba[i][:3])) == expected, name


def test_range_finder_rays_and_the_platform_are_not_drawn(maze):
    # standing on the platform, looking at the floor-level view: no yellow ray blobs, no platform
    obs = maze.reset(pose=(7.5, 6.0, math.pi / 2))
    assert obs.on_platform
    blobs = segment(obs.images[1])
    assert {b.colour for b in blobs} == {"green"}


def test_observe_renders_the_current_state(maze):
    a = maze.reset(pose=(5.0, 4.0, 0.0)).images
    maze.move(2)
    b = maze.observe().images
    assert not np.array_equal(a, b)

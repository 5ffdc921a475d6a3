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


@pytest.mark.slow
def test_one_pass_perceive_equals_the_per_colour_reference_on_500_rendered_poses(maze):
    """perceive (the compiled run-length labelling, perception/runs.py) and perceive_opencv (one colour
    conversion, one labelling for the three images) give bit for bit the vectors of the per-image,
    per-colour labelling they replaced (tests/perception_reference.py), on rendered poses: 300 random
    starts, 200 within 0.5 m of a wall (corners included); and perceive_batch equals perceive pose by
    pose."""
    from perception import SegmentParams, perceive, perceive_batch
    from perception.blobs import perceive_opencv
    from perception_reference import perceive as reference_perceive
    from watermaze_mj.task import random_start

    rng = np.random.default_rng(2007)
    room, r = maze.config.room, float(maze.model.geom("chassis").size[0])
    poses = [random_start(maze.config, rng) for _ in range(300)]
    for _ in range(200):  # hug one wall or two: x or y (or both) within 0.5 m of a wall
        near = rng.integers(1, 4)
        x, y = rng.uniform(r, room.width - r), rng.uniform(r, room.depth - r)
        if near & 1:
            x = rng.choice([rng.uniform(r, r + 0.5), rng.uniform(room.width - r - 0.5, room.width - r)])
        if near & 2:
            y = rng.choice([rng.uniform(r, r + 0.5), rng.uniform(room.depth - r - 0.5, room.depth - r)])
        poses.append((float(x), float(y), float(rng.uniform(-math.pi, math.pi))))
    images = np.stack([maze.reset(pose=pose).images for pose in poses])
    leftmost = SegmentParams(overflow="leftmost")
    for params in (SegmentParams(), leftmost):
        want = np.stack([reference_perceive(pose_images, params) for pose_images in images])
        got = np.stack([perceive(pose_images, params) for pose_images in images])
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(perceive_batch(images, params), got)
        np.testing.assert_array_equal(np.stack([perceive_opencv(pose_images, params) for pose_images in images]),
                                      want)
    assert np.count_nonzero(want.any(axis=1)) > 450  # the poses see panels

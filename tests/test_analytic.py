"""The analytic camera against the real path (MuJoCo render + OpenCV segmentation)."""

import math

import numpy as np
import pytest

from watermaze_mj import Config
from watermaze_mj.analytic import AnalyticCamera
from watermaze_mj.experiments.sampling import draw_poses, render_vectors_here

from analytic_reference import NumpyAnalyticCamera


pytestmark = pytest.mark.xdist_group("test_analytic")  # one worker builds the module's fixtures, once

@pytest.fixture(scope="module")
def both():
    cfg = Config.default()
    poses = draw_poses(cfg, 500, seed=2024)
    return poses, render_vectors_here(cfg, poses), AnalyticCamera(cfg).vectors(poses)


@pytest.mark.slow
def test_rendered_and_analytic_agree_over_500_random_poses(both):
    poses, rendered, analytic = both
    diff = np.abs(rendered - analytic)
    within = float(np.mean(diff <= 1))
    exact = float(np.mean(diff == 0))
    visibility = float(np.mean((rendered > 0) != (analytic > 0)))
    print(f"\n500 poses x 54 bins: {within:.2%} within 1 px ({exact:.2%} exact, max {diff.max():.0f} px), "
          f"{visibility:.3%} differ on visible vs not visible")
    assert within >= 0.99
    assert visibility <= 0.001


@pytest.mark.slow
def test_analytic_vectors_are_plausible(both):
    _, _, analytic = both
    assert analytic.dtype == np.float32 and analytic.shape == (500, 54)
    assert analytic.min() >= 0 and analytic.max() <= 120
    assert np.all(analytic.sum(axis=1) > 0)  # some panel is always in view


def test_facing_the_west_wall_from_close_the_forward_camera_sees_red_only():
    cam = AnalyticCamera(Config.default())
    v = cam.vectors(np.array([[1.0, 4.0, math.pi]]))[0].reshape(3, 18)
    forward = v[1]
    assert np.all(forward[:15] == 0) and forward[15] > 0  # red bins start at 15


def test_heights_follow_the_pinhole_model():
    cfg = Config.default()
    cam = AnalyticCamera(cfg)
    # 4 m in front of the middle red panel (y = 4.0 on the west wall), looking at it
    x = 4.0
    v = cam.vectors(np.array([[x, 4.0, math.pi]]))[0].reshape(3, 18)
    depth = x - cfg.panels.thickness  # the front face stands off the wall
    f = 60 / math.tan(math.radians(cfg.cameras.fovy) / 2)
    top, bottom = 60 - f * (1.05 - 0.40) / depth, 60 + f * (0.40 - 0.25) / depth
    expected = math.floor(bottom - 0.5) - math.ceil(top - 0.5) + 1
    assert v[1][15] == expected


def test_bad_poses_are_refused():
    cam = AnalyticCamera(Config.default())
    with pytest.raises(ValueError, match=r"expected finite poses of shape \(n, 3\), got float64 \(3,\)"):
        cam.vectors(np.zeros(3))


def _hard_poses(cfg, n=500, seed=7):
    """Random poses, a third of them near walls and corners (0.2 to 0.6 m off), some headings exactly
    along the axes and diagonals (rays parallel to walls: the clipping's zero slopes)."""
    rng = np.random.default_rng(seed)
    W, D = cfg.room.width, cfg.room.depth
    x, y = rng.uniform(0.2, W - 0.2, n), rng.uniform(0.2, D - 0.2, n)
    near = rng.uniform(0.2, 0.6, n)
    side = rng.integers(0, 4, n)
    third = np.arange(n) % 3 == 0
    x = np.where(third & (side == 0), near, np.where(third & (side == 1), W - near, x))
    y = np.where(third & (side == 2), near, np.where(third & (side == 3), D - near, y))
    corner = np.arange(n) % 10 == 1
    x = np.where(corner, np.where(side < 2, near, W - near), x)
    y = np.where(corner, np.where(side % 2 == 0, rng.uniform(0.2, 0.6, n), D - rng.uniform(0.2, 0.6, n)), y)
    h = np.where(np.arange(n) % 5 == 2, rng.integers(-4, 4, n) * (np.pi / 4), rng.uniform(-np.pi, np.pi, n))
    return np.column_stack([x, y, h])


TOUCHING = {"panels": {"north": {"centres": [1.0, 1.62, 2.24, 2.86, 9.0], "widths": [0.6, 0.6, 0.6, 0.6, 0.5]}}}
"""Four green panels 2 cm apart: from a few metres their images touch and merge (the default room
never merges two panels)."""


@pytest.mark.parametrize("overrides", [{}, TOUCHING], ids=["default", "touching"])
def test_one_pose_at_a_time_equals_the_batch_and_the_numpy_implementation_bit_for_bit(overrides):
    cfg = Config.default().replace(**overrides)
    cam, reference = AnalyticCamera(cfg), NumpyAnalyticCamera(cfg)
    poses = np.concatenate([_hard_poses(cfg), draw_poses(cfg, 500, seed=2024)])
    batch = cam.vectors(poses)
    one_by_one = np.concatenate([cam.vectors(p[None]) for p in poses])
    assert batch.dtype == np.float32 and batch.shape == (1000, 54)
    np.testing.assert_array_equal(one_by_one.view(np.uint32), batch.view(np.uint32))
    np.testing.assert_array_equal(batch.view(np.uint32), reference.vectors(poses).view(np.uint32))
    ours, theirs = cam.boxes(poses), reference.boxes(poses)
    for key in ("c0", "c1", "r0", "r1", "visible"):
        assert ours[key].dtype == theirs[key].dtype
        np.testing.assert_array_equal(ours[key], theirs[key])
    # the five green panels fill the five green bins (0..4) unless two merged
    green_boxes = ours["visible"][:, :, :5].sum(axis=2)
    green_bins = (batch.reshape(-1, 3, 18)[:, :, :5] > 0).sum(axis=2)
    merged = int((green_bins < green_boxes).sum())
    assert merged == 0 if not overrides else merged >= 50


def test_bad_poses_are_refused_by_boxes_too():
    cam = AnalyticCamera(Config.default())
    with pytest.raises(ValueError, match=r"expected finite poses of shape \(n, 3\), got float64 \(1, 3\)"):
        cam.boxes(np.array([[1.0, np.nan, 0.0]]))
    with pytest.raises(ValueError, match=r"expected finite poses of shape \(n, 3\), got float64 \(1, 3\)"):
        cam.vectors(np.array([[1.0, 2.0, np.inf]]))

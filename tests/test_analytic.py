"""The analytic camera against the real path (MuJoCo render + OpenCV segmentation)."""

import math

import numpy as np
import pytest

from watermaze_mj import Config
from watermaze_mj.analytic import AnalyticCamera
from watermaze_mj.experiments.sampling import draw_poses, render_vectors_here


pytestmark = pytest.mark.xdist_group("test_analytic")  # one worker builds the module's fixtures, once

@pytest.fixture(scope="module")
def both():
    cfg = Config.default()
    poses = draw_poses(cfg, 500, seed=2024)
    return poses, render_vectors_here(cfg, poses), AnalyticCamera(cfg).vectors(poses)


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

"""Video frames (watermaze_mj/frames.py): the cameras separated as in cameras.png, the caption inside its bar."""

import imageio.v3 as iio
import numpy as np
import pytest

from watermaze_mj import Config
from watermaze_mj.frames import (CAM_W, CAPTION_BG, CAPTION_H, CAPTION_MIN_SCALE, CAPTION_PAD, CAPTION_SCALE,
                                 FRAME_W, MAP_H, MAP_W, SEP_PX, SEP_RGB, Caption, camera_strip, caption_bar,
                                 caption_boxes, caption_layout, compose)
from watermaze_mj.maze import ACTION_NAMES
from watermaze_mj.reports.images import write_pose_images


def cameras(h=120, w=160, seed=0):
    return np.random.default_rng(seed).integers(30, 256, (3, h, w, 3), dtype=np.uint8)


def frame_of(cams, caption="random  episode 0\nmove 0  start  node 5"):
    overhead = np.full((MAP_H, MAP_W, 3), 90, np.uint8)
    return compose(overhead, np.array([[100.0, 100.0], [120.0, 110.0]]), np.array([120.0, 110.0]), 0.3, cams,
                   caption, (300.0, 100.0, 30.0))


def longest_caption(cfg=Config.default()):
    """The widest caption a trial video gives: the reproduce pipeline's label at 100,000 transitions
    (pipelines/reproduce.py), episode 999 of the paper's 1000, the last move, the widest action, a node
    of the 20 x 20 map, both flags."""
    act = max(range(len(ACTION_NAMES)), key=lambda a: len(ACTION_NAMES[a]))
    return Caption(999, cfg.episode.max_moves, act, 399, True, True, "graph, 100,000 transitions").text()


def lit_extent(bar):
    """(x0, y0, x1, y1), exclusive ends, of the bar's pixels that are not its background."""
    ys, xs = np.nonzero((bar != CAPTION_BG).any(axis=2))
    return xs.min(), ys.min(), xs.max() + 1, ys.max() + 1


def test_a_frame_at_the_default_size_is_a_multiple_of_16():
    frame = frame_of(cameras())
    assert frame.shape == (MAP_H + 120 + CAPTION_H, FRAME_W, 3) == (544, 496, 3)
    assert frame.shape[0] % 16 == 0 and frame.shape[1] % 16 == 0


def test_the_cameras_are_separated_as_in_cameras_png(tmp_path):
    cams = cameras()
    frame = frame_of(cams)
    row = frame[MAP_H:MAP_H + 120]
    for k in range(3):  # each image whole, at its own resolution
        x = SEP_PX + k * (CAM_W + SEP_PX)
        np.testing.assert_array_equal(row[:, x:x + CAM_W], cams[k])
    for x in (0, CAM_W + SEP_PX, 2 * (CAM_W + SEP_PX), 3 * (CAM_W + SEP_PX)):  # the gaps, the ends included
        assert (row[:, x:x + SEP_PX] == SEP_RGB).all(), x
    write_pose_images(cams, np.zeros((8, 8, 3), np.uint8), tmp_path)
    png = iio.imread(tmp_path / "cameras.png")
    np.testing.assert_array_equal(row[:, SEP_PX:-SEP_PX], png)
    np.testing.assert_array_equal(png, camera_strip(cams))


def test_cameras_of_another_size_are_scaled_to_the_frame_and_keep_their_gaps():
    frame = frame_of(cameras(240, 320))
    assert frame.shape[1] == FRAME_W
    row = frame[MAP_H:MAP_H + 120]
    for x in (0, CAM_W + SEP_PX, 2 * (CAM_W + SEP_PX), 3 * (CAM_W + SEP_PX)):
        assert (row[:, x:x + SEP_PX] == SEP_RGB).all(), x


def test_the_longest_caption_fits_at_the_full_scale_inside_the_bar():
    text = longest_caption()
    assert "AVOID" in text and "PLATFORM" in text and "hard right" in text
    scale, placed = caption_layout(text, FRAME_W)
    assert scale == CAPTION_SCALE and [line for line, _ in placed] == text.split("\n")  # nothing shrunk or cut
    for x0, y0, x1, y1 in caption_boxes(text, FRAME_W):
        assert CAPTION_PAD[0] <= x0 < x1 <= FRAME_W - CAPTION_PAD[0], (x0, x1)
        assert CAPTION_PAD[1] <= y0 < y1 <= CAPTION_H - CAPTION_PAD[1], (y0, y1)
    frame = frame_of(cameras(), text)
    x0, y0, x1, y1 = lit_extent(frame[-CAPTION_H:])
    assert x0 >= 2 and y0 >= 1 and x1 <= FRAME_W - 2 and y1 <= CAPTION_H - 1


def test_the_drawn_text_lies_inside_the_measured_boxes():
    text = longest_caption()
    boxes = np.array(caption_boxes(text, FRAME_W))
    x0, y0, x1, y1 = lit_extent(caption_bar(text, FRAME_W))
    assert x0 >= boxes[:, 0].min() - 1 and x1 <= boxes[:, 2].max() + 1  # anti-aliasing: one pixel at most
    assert y0 >= boxes[:, 1].min() - 1 and y1 <= boxes[:, 3].max() + 1


@pytest.mark.parametrize("text", [
    "graph, 1,000,000,000 transitions of a navigator with a long label  episode 123456\n"
    "move 5000  hard right  node 9999  AVOID  PLATFORM",
    "x" * 400 + "\n" + "W" * 300,
    "one\ntwo\nthree\nfour\nfive",
    "a single line " * 20,
])
def test_a_caption_too_long_for_the_bar_is_shrunk_or_cut_short_never_cut_off(text):
    scale, placed = caption_layout(text, FRAME_W)
    assert CAPTION_MIN_SCALE <= scale <= CAPTION_SCALE
    for x0, y0, x1, y1 in caption_boxes(text, FRAME_W):
        assert 0 <= x0 < x1 <= FRAME_W - CAPTION_PAD[0] and 0 <= y0 < y1 <= CAPTION_H - CAPTION_PAD[1]
    x0, y0, x1, y1 = lit_extent(caption_bar(text, FRAME_W))
    assert x0 >= 2 and y0 >= 1 and x1 <= FRAME_W - 2 and y1 <= CAPTION_H - 1
    lines = text.split("\n")
    for k, (line, _) in enumerate(placed):  # each line whole, or the start of its line and "..."
        stem = line.removesuffix("...").removesuffix(" ").removesuffix(" ...")
        assert line == lines[k] or (line.endswith("...") and stem and lines[k].startswith(stem)), line
    assert len(placed) == len(lines) or placed[-1][0].endswith("...")


def test_captions_say_what_happened():
    assert Caption(2, 7, 0, 13, True, False, "td").lines() == ("td  episode 2", "move 7  hard left  node 13  AVOID")
    assert Caption(0, 0, None, -1, False, True).lines() == ("episode 0", "move 0  start  node -  PLATFORM")

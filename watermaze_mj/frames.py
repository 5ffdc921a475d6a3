"""Frames of a robot's trial: the one place that composes them, for trial videos and ``render()``.

A frame shows the top-down view (walls, panels, the platform's outline, the
trajectory so far, the robot), the three camera images below it, and a
caption of two lines (the navigator and episode; the move, action, node and
whether avoidance fired).

The camera images are :func:`camera_strip`'s, as in ``cameras.png``
(``watermaze_mj/reports/images.py``): each at full resolution, a dark gap of
:data:`SEP_PX` pixels between them, and the same gap at both ends of the row,
which makes a frame :data:`FRAME_W` = 496 pixels wide. The caption is drawn
at the largest font scale up to :data:`CAPTION_SCALE` at which every line's
extent, measured by ``cv2.getTextSize``, lies inside its bar
(:func:`caption_layout`).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .cameras import OverheadView
from .maze import ACTION_NAMES, BatchedMaze

SEP_PX = 4
"""The dark gap between the camera images (and at both ends of their row), pixels."""
SEP_RGB = (20, 20, 20)
"""The gap's colour."""
CAM_W = 160
"""Each camera image's width in a frame: the default camera width; other widths are scaled to it."""
FRAME_W = 3 * CAM_W + 4 * SEP_PX
"""496 = 31 x 16: the three cameras, a gap between them and at both ends."""
MAP_W, MAP_H = FRAME_W, 384  # even, and multiples of 16 (no resizing by the video encoder)
CAPTION_H = 40  # 384 + 120 + 40 = 544 = 34 x 16
CAPTION_BG = (24, 24, 24)
CAPTION_RGB = (235, 235, 235)
CAPTION_FONT = cv2.FONT_HERSHEY_SIMPLEX
CAPTION_SCALE = 0.45
"""The caption's font scale when its lines fit (two lines of 15 pixels in the 40-pixel bar)."""
CAPTION_MIN_SCALE = 0.25
"""Below this the caption's lines are cut short with "..." instead of shrunk further."""
CAPTION_PAD = (8, 2)
"""The least margin, pixels, between the caption's text and the bar's (left and right, top and bottom) edges."""
CAPTION_LEAD = 4  # pixels between one line's descenders and the next line's capitals
TRAIL = (255, 140, 0)
ROBOT = (255, 255, 255)


@dataclass(frozen=True)
class Caption:
    episode: int
    move: int  # 0 = the start
    action: int | None
    node: int
    avoided: bool
    on_platform: bool
    navigator: str = ""

    def lines(self) -> tuple[str, str]:
        """(the navigator and episode, the move, action, node and flags)."""
        act = "start" if self.action is None else ACTION_NAMES[self.action]
        flags = ("  AVOID" if self.avoided else "") + ("  PLATFORM" if self.on_platform else "")
        node = "-" if self.node < 0 else str(self.node)
        who = f"{self.navigator}  episode {self.episode}" if self.navigator else f"episode {self.episode}"
        return who, f"move {self.move}  {act}  node {node}{flags}"

    def text(self) -> str:
        """The two :meth:`lines`, joined by a newline (how :func:`compose` takes a caption)."""
        return "\n".join(self.lines())


class FrameMaker:
    """Frames of one robot of ``maze``; keeps its trail (:meth:`new_episode` clears it)."""

    def __init__(self, maze: BatchedMaze, robot: int = 0):
        self.maze, self.robot = maze, robot
        self.view = OverheadView(maze.model, MAP_W, MAP_H)
        self.trail: list[tuple[float, float]] = []

    def new_episode(self) -> None:
        self.trail = []

    def frame(self, caption: str, images: np.ndarray | None = None) -> np.ndarray:
        """The frame of the robot's current state, (H, W, 3) uint8; adds its position to the trail."""
        x, y, h = self.maze.pose(self.robot)
        self.trail.append((x, y))
        if images is None:
            images = self.maze.images([self.robot])[0]
        pl = self.maze.config.platform
        view = self.view
        platform = (*view.to_pixels(np.array([pl.x, pl.y])), pl.radius * view.scale)
        return compose(view.render(self.maze.data(self.robot)), view.to_pixels(np.array(self.trail)),
                       view.to_pixels(np.array([x, y])), h, images, caption, platform)

    def close(self) -> None:
        self.view.close()

    def __enter__(self) -> "FrameMaker":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def camera_strip(images: np.ndarray, gap: int = SEP_PX) -> np.ndarray:
    """The three (H, W, 3) camera images left to right with a gap of ``gap`` pixels in :data:`SEP_RGB`
    between them, (H, 3W + 2 gap, 3) uint8: ``cameras.png`` and the row of cameras in a frame."""
    images = list(images)
    sep = np.full((images[0].shape[0], gap, 3), SEP_RGB, np.uint8)
    return np.concatenate([images[0], sep, images[1], sep, images[2]], axis=1)


def camera_row(cameras: np.ndarray, width: int = FRAME_W) -> np.ndarray:
    """The cameras of a frame ``width`` wide: each scaled to :data:`CAM_W` wide (unchanged at the default
    160), :func:`camera_strip`, centred with :data:`SEP_RGB` at both ends; (h, width, 3) uint8."""
    scaled = [c if c.shape[1] == CAM_W else
              cv2.resize(c, (CAM_W, round(c.shape[0] * CAM_W / c.shape[1])),
                         interpolation=cv2.INTER_AREA if c.shape[1] > CAM_W else cv2.INTER_NEAREST)
              for c in cameras]
    strip = camera_strip(scaled)
    spare = width - strip.shape[1]
    if spare < 0:
        raise ValueError(f"a frame {width} pixels wide cannot hold the cameras' {strip.shape[1]} pixels")
    left = np.full((strip.shape[0], spare // 2, 3), SEP_RGB, np.uint8)
    right = np.full((strip.shape[0], spare - spare // 2, 3), SEP_RGB, np.uint8)
    return np.concatenate([left, strip, right], axis=1)


def _measure(lines: list[str], scale: float) -> tuple[int, int, int]:
    """(the widest line's width, a line's height: the tallest ascent plus the deepest descent, that ascent)."""
    sizes = [cv2.getTextSize(line, CAPTION_FONT, scale, 1) for line in lines]
    ascent = max(h for (_, h), _ in sizes)
    return max(w for (w, _), _ in sizes), ascent + max(base for _, base in sizes), ascent


def _block(n: int, tall: int) -> int:
    """The height of ``n`` lines ``tall`` pixels high, :data:`CAPTION_LEAD` apart."""
    return n * tall + (n - 1) * CAPTION_LEAD


def _fits(lines: list[str], scale: float, width: int, height: int) -> bool:
    wide, tall, _ = _measure(lines, scale)
    return wide <= width - 2 * CAPTION_PAD[0] and _block(len(lines), tall) <= height - 2 * CAPTION_PAD[1]


def _shorten(line: str, scale: float, room: int) -> str:
    """``line`` cut short and ending in "..." so that it is at most ``room`` pixels wide at ``scale``."""
    while line and cv2.getTextSize(line + "...", CAPTION_FONT, scale, 1)[0][0] > room:
        line = line[:-1]
    return line.rstrip() + "..."


def caption_layout(text: str, width: int, height: int = CAPTION_H) -> tuple[float, list[tuple[str, tuple[int, int]]]]:
    """Where ``text`` (lines split at newlines) goes in a caption bar ``width`` x ``height``: (the font
    scale, [(line, its origin (x, baseline y))]).

    The scale is the largest up to :data:`CAPTION_SCALE` at which every line's box (``cv2.getTextSize``:
    its width, the height above the baseline and the descent below it) keeps :data:`CAPTION_PAD` from
    the bar's edges; the lines are centred vertically. Text that would need a scale under
    :data:`CAPTION_MIN_SCALE` keeps that scale: lines that do not fit below each other are dropped (the
    last one kept ends in "..."), and lines too wide are cut short with "...".
    """
    lines = text.split("\n")
    scale = CAPTION_SCALE
    while scale > CAPTION_MIN_SCALE and not _fits(lines, scale, width, height):
        scale = max(CAPTION_MIN_SCALE, scale * 0.95)
    if not _fits(lines, scale, width, height):
        _, tall, _ = _measure(lines, scale)
        n = len(lines)
        while n > 1 and _block(n, tall) > height - 2 * CAPTION_PAD[1]:
            n -= 1
        lines = lines[:n - 1] + [lines[n - 1] + (" ..." if n < len(lines) else "")]
        room = width - 2 * CAPTION_PAD[0]
        lines = [line if cv2.getTextSize(line, CAPTION_FONT, scale, 1)[0][0] <= room else _shorten(line, scale, room)
                 for line in lines]
    _, tall, ascent = _measure(lines, scale)
    top = (height - _block(len(lines), tall)) // 2
    return scale, [(line, (CAPTION_PAD[0], top + ascent + k * (tall + CAPTION_LEAD))) for k, line in enumerate(lines)]


def caption_boxes(text: str, width: int, height: int = CAPTION_H) -> list[tuple[int, int, int, int]]:
    """Each line's box (x0, y0, x1, y1), pixels of the bar, as ``cv2.getTextSize`` measures it at
    :func:`caption_layout`'s scale and origin (y0 the top of its tallest glyph, y1 its descent)."""
    scale, placed = caption_layout(text, width, height)
    boxes = []
    for line, (x, y) in placed:
        (w, h), base = cv2.getTextSize(line, CAPTION_FONT, scale, 1)
        boxes.append((x, y - h, x + w, y + base))
    return boxes


def caption_bar(text: str, width: int, height: int = CAPTION_H) -> np.ndarray:
    """The caption bar (height, width, 3) uint8 with ``text`` laid out by :func:`caption_layout`."""
    bar = np.full((height, width, 3), CAPTION_BG, np.uint8)
    scale, placed = caption_layout(text, width, height)
    for line, org in placed:
        cv2.putText(bar, line, org, CAPTION_FONT, scale, CAPTION_RGB, 1, cv2.LINE_AA)
    return bar


def compose(overhead: np.ndarray, trail_px: np.ndarray, robot_px: np.ndarray, heading: float,
            cameras: np.ndarray, caption: str, platform_px: tuple[float, float, float] | None = None) -> np.ndarray:
    """One frame: the map with the platform's outline, the trail and the robot, the three cameras
    below (:func:`camera_row`), the caption at the bottom (:func:`caption_bar`; a newline starts a
    second line). The frame is as wide as ``overhead`` (:data:`MAP_W` in :class:`FrameMaker`). Pixel
    coordinates are (column, row) of ``overhead``."""
    top = np.ascontiguousarray(overhead)
    if platform_px is not None:
        cx, cy, r = (int(round(v)) for v in platform_px)
        cv2.circle(top, (cx, cy), r, (250, 250, 250), 1, lineType=cv2.LINE_AA)
    pts = np.round(trail_px).astype(np.int32).reshape(-1, 1, 2)
    if len(pts) > 1:
        cv2.polylines(top, [pts], isClosed=False, color=TRAIL, thickness=2, lineType=cv2.LINE_AA)
    c = tuple(int(v) for v in np.round(robot_px))
    tip = (int(round(c[0] + 14 * np.cos(heading))), int(round(c[1] - 14 * np.sin(heading))))
    cv2.circle(top, c, 6, ROBOT, -1, lineType=cv2.LINE_AA)
    cv2.arrowedLine(top, c, tip, ROBOT, 2, line_type=cv2.LINE_AA, tipLength=0.4)
    width = top.shape[1]
    frame = np.concatenate([top, camera_row(cameras, width), caption_bar(caption, width)], axis=0)
    if frame.shape[0] % 2:  # encoders want even sizes
        frame = frame[:-1]
    return frame

"""Frames of a robot's trial: the one place that composes them, for trial videos and ``render()``.

A frame shows the top-down view (walls, panels, the platform's outline, the
trajectory so far, the robot), the three camera images below it, and a
caption line (episode, move, action, node, whether avoidance fired).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .cameras import OverheadView
from .maze import ACTION_NAMES, BatchedMaze

MAP_W, MAP_H = 480, 384  # even, and multiples of 16 (no resizing by the video encoder)
CAPTION_H = 40  # 384 + 120 + 40 = 544 = 34 x 16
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

    def text(self) -> str:
        act = "start" if self.action is None else ACTION_NAMES[self.action]
        flags = (" AVOID" if self.avoided else "") + (" PLATFORM" if self.on_platform else "")
        node = "-" if self.node < 0 else str(self.node)
        return f"{self.navigator} ep {self.episode}  move {self.move:2d}  {act:10s} node {node}{flags}"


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


def compose(overhead: np.ndarray, trail_px: np.ndarray, robot_px: np.ndarray, heading: float,
            cameras: np.ndarray, caption: str, platform_px: tuple[float, float, float] | None = None) -> np.ndarray:
    """One frame: the map with the platform's outline, the trail and the robot, the three cameras
    below, a caption at the bottom. Pixel coordinates are (column, row) of ``overhead``."""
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
    strip = np.concatenate(list(cameras), axis=1)  # (H, 3 W, 3)
    if strip.shape[1] != MAP_W:
        strip = cv2.resize(strip, (MAP_W, round(strip.shape[0] * MAP_W / strip.shape[1])), interpolation=cv2.INTER_NEAREST)
    bar = np.full((CAPTION_H, MAP_W, 3), 24, np.uint8)
    cv2.putText(bar, caption, (8, 26), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (235, 235, 235), 1, cv2.LINE_AA)
    frame = np.concatenate([top, strip, bar], axis=0)
    if frame.shape[0] % 2:  # encoders want even sizes
        frame = frame[:-1]
    return frame

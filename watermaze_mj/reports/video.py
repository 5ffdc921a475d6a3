"""Videos of trials: one frame per pose (the start, then after every move).

Each frame shows the top-down view (walls, panels, the platform's outline,
the trajectory so far, the robot), the three camera images, and a caption
line: episode, move, action, node, and whether avoidance fired. mp4 through
imageio-ffmpeg (libx264), or GIF, by the file's suffix.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import imageio.v2 as imageio
import numpy as np

from ..cameras import OverheadView
from ..maze import ACTION_NAMES

MAP_W, MAP_H = 480, 384  # even, and multiples of 16 (no resizing by the encoder)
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


class TrialVideo:
    """Writes frames of a maze's trials to ``path`` (.mp4 or .gif); use as a context manager."""

    def __init__(self, maze, path: Path, fps: float = 4.0):
        path = Path(path)
        if path.suffix not in (".mp4", ".gif"):
            raise ValueError(f"video file {str(path)!r} must end in .mp4 or .gif")
        self.maze, self.path = maze, path
        self.view = OverheadView(maze.model, MAP_W, MAP_H)
        if path.suffix == ".mp4":
            self._writer = imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=16,
                                              ffmpeg_log_level="error")
        else:
            self._writer = imageio.get_writer(path, mode="I", duration=1.0 / fps, loop=0)
        self.trail: list[tuple[float, float]] = []
        self.frames = 0

    def new_episode(self) -> None:
        self.trail = []

    def add(self, caption: Caption, images: np.ndarray | None = None) -> np.ndarray:
        """Append the frame of the maze's current state; returns it (H, W, 3) uint8."""
        frame = maze_frame(self.maze, self.view, self.trail, caption.text(), images)
        self._writer.append_data(frame)
        self.frames += 1
        return frame

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None
            self.view.close()
        if self.path.suffix == ".mp4" and (not self.path.exists() or self.path.stat().st_size == 0):
            raise RuntimeError(f"the video encoder wrote nothing to {self.path}")

    def __enter__(self) -> "TrialVideo":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def maze_frame(maze, view: OverheadView, trail: list, caption: str, images: np.ndarray | None = None) -> np.ndarray:
    """The frame of ``maze``'s current state; appends its position to ``trail`` (a list of (x, y))."""
    x, y, h = maze.pose
    maze.robot.sync()  # the kinematic robot updates the MuJoCo state lazily
    trail.append((x, y))
    if images is None:
        images = maze.observe().images
    px, py, pr = maze.platform
    platform = (*view.to_pixels(np.array([px, py])), pr * view.scale)
    return compose(view.render(maze.data), view.to_pixels(np.array(trail)), view.to_pixels(np.array([x, y])), h,
                   images, caption, platform)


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


def record_trials(cfg, som, navigator, episodes: int, seed: int, sim: str, camera: str, path: Path,
                  label: str = "", fps: float = 4.0) -> int:
    """Test episodes of ``navigator`` (learning off; the starts and decisions of
    :func:`~watermaze_mj.experiments.training.evaluate`) written as a video; returns the frames."""
    import copy

    from navigation import OracleNavigator

    from ..maze import WaterMaze
    from ..experiments.episodes import run_episode
    from ..experiments.perceiver import Perceiver
    from ..experiments.training import DECISIONS, TEST, generator, test_start

    nav = copy.deepcopy(navigator)
    nav.learning = False
    state = None if isinstance(nav, OracleNavigator) and som is None else Perceiver(som, camera)
    with WaterMaze(cfg, seed=seed, sim=sim) as maze, TrialVideo(maze, path, fps=fps) as video:
        for i in range(episodes):
            start = test_start(cfg, seed, i)
            maze.reset(pose=start, observe=False)
            node = state(maze) if state else -1
            video.new_episode()
            video.add(Caption(i, 0, None, node, False, False, label))
            count = [0]

            def frame(node, action, next_node, info, i=i, count=count):
                count[0] += 1
                video.add(Caption(i, count[0], action, next_node, info.avoided, info.on_platform, label))

            run_episode(maze, nav, generator(seed, TEST, i, DECISIONS), state, start=start, on_move=frame)
        return video.frames

"""Trial videos: test episodes of a navigator, one frame per pose (the start, then after every move)."""

from __future__ import annotations

import copy
from pathlib import Path

from ..config import Config
from ..frames import Caption, FrameMaker
from ..maze import Backends, BatchedMaze
from ..reports.video import VideoWriter
from ..task import Task
from ..experiments.runner import one_episode, run
from ..experiments.training import test_decisions, test_start


def record_trials(cfg: Config, som, navigator, episodes: int, seed: int, backends: Backends, path: Path,
                  label: str = "", fps: float = 4.0) -> int:
    """Test episodes ``0 .. episodes - 1`` of ``navigator`` (learning off; the starts and decisions
    of :func:`~watermaze_mj.experiments.training.evaluate`) written as a video; returns the frames."""
    nav = copy.deepcopy(navigator)
    nav.learning = False
    with BatchedMaze(cfg, 1, backends) as maze, FrameMaker(maze) as frames, VideoWriter(path, fps) as video:

        def start(i, job, robot, node):
            frames.new_episode()
            video.append(frames.frame(Caption(i, 0, None, node, False, False, label).text()))

        def moved(i, job, robot, move):
            caption = Caption(i, move.moves, move.action, move.next_node, move.avoided, move.on_platform, label)
            video.append(frames.frame(caption.text()))

        jobs = [one_episode(nav, test_start(cfg, seed, i), test_decisions(seed, i), som, cfg.episode.max_moves,
                            on_start=lambda job, r, node, i=i: start(i, job, r, node),
                            on_move=lambda job, r, move, i=i: moved(i, job, r, move))
                for i in range(episodes)]
        run(maze, Task(cfg), jobs)
        return video.frames

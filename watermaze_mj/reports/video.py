"""Video files of frames (``watermaze_mj/frames.py`` composes them): mp4 through imageio-ffmpeg
(libx264), or GIF, by the file's suffix. Nothing here runs episodes."""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import numpy as np
from ..errors import InputError

VIDEO_SUFFIXES = (".mp4", ".gif")


class VideoWriter:
    """Appends frames to ``path`` (.mp4 or .gif); use as a context manager. An mp4 that ends up
    empty is an error (and is removed)."""

    def __init__(self, path: Path, fps: float = 4.0):
        path = Path(path)
        if path.suffix not in VIDEO_SUFFIXES:
            raise InputError(f"video file {str(path)!r} must end in .mp4 or .gif")
        self.path, self.frames = path, 0
        if path.suffix == ".mp4":
            self._writer = imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=16,
                                              ffmpeg_log_level="error")
        else:
            self._writer = imageio.get_writer(path, mode="I", duration=1.0 / fps, loop=0)

    def append(self, frame: np.ndarray) -> None:
        self._writer.append_data(frame)
        self.frames += 1

    def close(self) -> None:
        if self._writer is None:
            return
        self._writer.close()
        self._writer = None
        if not self.path.exists() or self.path.stat().st_size == 0 or self.frames == 0:
            self.path.unlink(missing_ok=True)
            raise RuntimeError(f"the video encoder wrote nothing to {self.path}")

    def __enter__(self) -> "VideoWriter":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is None:
            self.close()
            return
        try:  # an error is under way: leave no empty file, raise nothing new
            self.close()
        except RuntimeError:
            pass

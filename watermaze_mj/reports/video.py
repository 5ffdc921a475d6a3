"""Video files of frames (``watermaze_mj/frames.py`` composes them): mp4 through imageio-ffmpeg
(libx264), or GIF, by the file's suffix. Nothing here runs episodes."""

from __future__ import annotations

import math
import os
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
from ..errors import InputError, OutputError

VIDEO_SUFFIXES = (".mp4", ".gif")


class VideoWriter:
    """Appends frames to ``path`` (.mp4 or .gif); use as a context manager. The frames go to a
    temporary file beside ``path``, renamed to ``path`` once the encoder has finished: a failure
    (a full disk, the encoder's pipe closed) leaves no file, not even an empty one, and is one
    :class:`~watermaze_mj.errors.OutputError` line naming ``path``."""

    def __init__(self, path: Path, fps: float = 4.0):
        path = Path(path)
        if path.suffix not in VIDEO_SUFFIXES:
            raise InputError(f"video file {str(path)!r} must end in .mp4 or .gif")
        if not (math.isfinite(fps) and fps > 0):
            raise InputError(f"fps must be a finite number > 0, got {fps!r}")
        self.path, self.frames = path, 0
        self._tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
        try:
            if path.suffix == ".mp4":
                self._writer = imageio.get_writer(self._tmp, fps=fps, codec="libx264", quality=7,
                                                  macro_block_size=16, ffmpeg_log_level="error")
            else:
                self._writer = imageio.get_writer(self._tmp, mode="I", duration=1.0 / fps, loop=0)
        except OSError as exc:
            raise self._failed(exc) from exc

    def append(self, frame: np.ndarray) -> None:
        try:
            self._writer.append_data(frame)
        except OSError as exc:  # BrokenPipeError from the encoder, ENOSPC, ...
            raise self._failed(exc) from exc
        self.frames += 1

    def close(self) -> None:
        if self._writer is None:
            return
        writer, self._writer = self._writer, None
        try:
            writer.close()
        except OSError as exc:
            raise self._failed(exc) from exc
        if not self._tmp.exists() or self._tmp.stat().st_size == 0 or self.frames == 0:
            self._tmp.unlink(missing_ok=True)
            raise OutputError(f"the video encoder wrote nothing to {str(self.path)!r}")
        try:
            os.replace(self._tmp, self.path)
        except OSError as exc:
            raise self._failed(exc) from exc

    def _failed(self, exc: OSError) -> OutputError:
        """Remove the temporary file; the one-line error naming the video file."""
        if self._writer is not None:
            try:
                self._writer.close()
            except Exception:  # noqa: BLE001  (the encoder is already failing; its own error is the cause)
                pass
            self._writer = None
        self._tmp.unlink(missing_ok=True)
        return OutputError(f"cannot write {str(self.path)!r}: {exc.strerror or exc}")

    def __enter__(self) -> "VideoWriter":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is None:
            self.close()
            return
        try:  # an error is under way: leave no file, raise nothing new
            if self._writer is not None:
                self._writer.close()
        except Exception:  # noqa: BLE001  (the error under way is the one to report)
            pass
        self._writer = None
        self._tmp.unlink(missing_ok=True)

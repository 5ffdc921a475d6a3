"""Perception of a pose in one compiled pass: colour classes by table, run-length labelling.

``perceive`` (perception/blobs.py) calls :func:`label_pose` for the three
images of a pose. One numba kernel (``@njit(cache=True)``: compiled once, then
loaded from the cache by every process) walks the stacked images row by row:

1. A row equal to the row above it, byte for byte, has the same colour runs:
   its runs join the components of the runs above (no new unions can arise:
   two runs of one colour in a row are at least one pixel apart, so each
   touches only its own copy above, under 8- and 4-connectivity alike); only
   their areas, column sums and bottom rows grow. Rendered frames repeat most
   rows (panels are upright), so most rows cost one 8-byte-word compare.
2. Any other row is classified pixel by pixel through a table of all 2**24
   RGB colours (:func:`rgb_class_table`: ``cv2.cvtColor(..., COLOR_RGB2HSV)``
   and ``colours.class_flags`` applied once to every colour, so each pixel's
   class bit is exactly the one the OpenCV pipeline gives it), cut into runs of
   one class, and each run is joined to the runs of its colour above that it
   touches (8-connected: the columns ``[s - 1, e]`` of the row above; 4: ``[s,
   e - 1]``) with a union-find over runs.
3. Every run's counts are added to its component's root: per component its
   image, colour bit, x0, x1, y0, y1, area and column sum, exact integers.

Blobs of different colours never merge; no image joins another (each image is
labelled on its own). The result equals labelling each colour's mask of each
image with ``cv2.connectedComponentsWithStats`` (what
tests/perception_reference.py does and the tests compare bit for bit), and
the OpenCV one-pass pipeline it replaced in ``perceive``
(``blobs.perceive_opencv``); ``benchmarks/bench_perception.py`` measures the two
beside ``cv2.cvtColor`` of the three images.

The table costs 16 MiB and about 0.1 s to build, once per process, on the first
call.
"""

from __future__ import annotations

import threading

import cv2
import numba
import numpy as np

from perception.colours import class_flags

_TABLE: np.ndarray | None = None
_TABLE_LOCK = threading.Lock()


def rgb_class_table() -> np.ndarray:
    """(2**24,) uint8: the class bit (``colours.class_flags``) of RGB colour ``r << 16 | g << 8 | b``.

    Made once per process by converting every colour with ``cv2.cvtColor`` and classifying it with
    ``class_flags``: the same functions, so the same bit as the OpenCV pipeline for every pixel.
    """
    global _TABLE
    if _TABLE is None:
        with _TABLE_LOCK:
            if _TABLE is None:
                # every colour once, in code order (r, g, b the C-order axes), built by broadcasting: 48 MiB
                # written once, not the 64 MiB uint32 codes and their shifted copies (0.2-0.5 s -> 0.1 s a process)
                level = np.arange(256, dtype=np.uint8)
                rgb = np.empty((256, 256, 256, 3), np.uint8)
                rgb[..., 0] = level[:, None, None]
                rgb[..., 1] = level[None, :, None]
                rgb[..., 2] = level[None, None, :]
                hsv = cv2.cvtColor(rgb.reshape(4096, 4096, 3), cv2.COLOR_RGB2HSV)
                _TABLE = np.ascontiguousarray(class_flags(hsv).reshape(-1))
    return _TABLE


_kernel = numba.njit(cache=True, error_model="numpy")


@_kernel
def _find(parent, i):
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:  # path compression
        nxt = parent[i]
        parent[i] = root
        i = nxt
    return root


@_kernel
def _label(rgb, words, table, n_images, height, eight, parent, run_s, run_e, run_c, run_row, run_w, cls,
           out):
    """Components of each colour of each image of ``rgb`` ((n_images * height, W, 3) uint8).

    ``words``: the same rows as (rows, W * 3 / 8) uint64 for the row compare, or a (0, 0) array (byte
    compare). Scratch: ``parent, run_s, run_e, run_c, run_row, run_w`` (one entry per run; a run of
    repeated rows is stored once, with its row count in ``run_w``), ``cls`` (W,). ``out`` (capacity,
    8) int64 rows (image, colour bit, x0, x1, y0, y1, area, column sum). Returns the number of
    components, or -1 if the scratch is too small.
    """
    width = rgb.shape[1]
    n_runs = 0
    n_out = 0
    capacity = parent.shape[0]
    use_words = words.shape[0] > 0
    n_words = words.shape[1]
    for image in range(n_images):
        first_run = n_runs
        prev_start = n_runs  # runs of the row above: [prev_start, prev_end)
        prev_end = n_runs
        for r in range(height):
            y = image * height + r
            same = False
            if r > 0:
                same = True
                if use_words:
                    for k in range(n_words):
                        if words[y, k] != words[y - 1, k]:
                            same = False
                            break
                else:
                    for x in range(width):
                        if (rgb[y, x, 0] != rgb[y - 1, x, 0] or rgb[y, x, 1] != rgb[y - 1, x, 1]
                                or rgb[y, x, 2] != rgb[y - 1, x, 2]):
                            same = False
                            break
            if same:  # the runs above, one more row each
                for j in range(prev_start, prev_end):
                    run_w[j] += 1
                continue
            for x in range(width):
                cls[x] = table[(np.int64(rgb[y, x, 0]) << 16) | (np.int64(rgb[y, x, 1]) << 8)
                               | np.int64(rgb[y, x, 2])]
            row_start = n_runs
            above = prev_start
            x = 0
            while x < width:
                c = cls[x]
                if c == 0:
                    x += 1
                    continue
                s = x
                while x < width and cls[x] == c:
                    x += 1
                if n_runs >= capacity:
                    return -1
                j = n_runs
                n_runs += 1
                parent[j] = j
                run_s[j], run_e[j], run_c[j], run_row[j], run_w[j] = s, x, c, r, 1
                # the runs above that this one touches: columns [lo, hi) of the row above
                lo = s - 1 if eight else s
                hi = x + 1 if eight else x
                while above < prev_end and run_e[above] <= lo:
                    above += 1
                k = above
                while k < prev_end and run_s[k] < hi:
                    if run_c[k] == c:
                        a, b = _find(parent, k), _find(parent, j)
                        if a != b:
                            if a < b:
                                parent[b] = a
                            else:
                                parent[a] = b
                    k += 1
            prev_start, prev_end = row_start, n_runs
        # the image's components: each run's counts into its root (roots are the smallest run index)
        for j in range(first_run, n_runs):
            root = _find(parent, j)
            if root == j:
                if n_out >= out.shape[0]:
                    return -1
                out[n_out, 0] = image
                out[n_out, 1] = run_c[j]
                out[n_out, 2] = run_s[j]
                out[n_out, 3] = run_e[j]
                out[n_out, 4] = run_row[j]
                out[n_out, 5] = run_row[j] + run_w[j]
                out[n_out, 6] = 0
                out[n_out, 7] = 0
                run_row[j] = -1 - n_out  # the root's output row, for the runs below it
                n_out += 1
            o = -1 - run_row[root]
            s, e, w = run_s[j], run_e[j], run_w[j]
            if s < out[o, 2]:
                out[o, 2] = s
            if e > out[o, 3]:
                out[o, 3] = e
            if root != j:
                top = run_row[j]
                if top < out[o, 4]:
                    out[o, 4] = top
                if top + w > out[o, 5]:
                    out[o, 5] = top + w
            out[o, 6] += w * (e - s)
            out[o, 7] += w * ((s + e - 1) * (e - s) // 2)
    return n_out


class _Scratch(threading.local):
    """Per-thread scratch arrays of the kernel, grown on demand."""

    def __init__(self) -> None:
        self.size = 0
        self.width = 0

    def get(self, runs: int, width: int) -> tuple:
        if runs > self.size or width > self.width:
            self.size, self.width = max(runs, self.size), max(width, self.width)
            n = self.size
            self.arrays = (np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64),
                           np.empty(n, np.uint8), np.empty(n, np.int64), np.empty(n, np.int64),
                           np.empty(self.width, np.uint8), np.empty((n, 8), np.int64))
        return self.arrays


_SCRATCH = _Scratch()
_NO_WORDS = np.zeros((0, 0), np.uint64)


def label_pose(images: np.ndarray, n_images: int, height: int, connectivity: int = 8) -> np.ndarray:
    """The components of each colour of each image of stacked RGB images (the module docstring).

    Args:
        images: (n_images, height, W, 3) or (height, W, 3) uint8 RGB, any memory layout.
        n_images, height: how the images are stacked.
        connectivity: 8 or 4.

    Returns:
        (m, 8) int64: per component (image, colour bit, x0, x1, y0, y1, area, column sum), ordered by
        image, then by the first run of the component in row-major order; x1 and y1 exclusive, rows
        within the component's image, the column sum over its pixels.
    """
    width = images.shape[-2]
    rgb = np.ascontiguousarray(images).reshape(n_images * height, width, 3)
    if not rgb.flags.writeable:  # read-only images copied: the kernel has one signature, compiled once
        rgb = rgb.copy()
    words = _NO_WORDS
    if (width * 3) % 8 == 0 and rgb.ctypes.data % 8 == 0:
        words = rgb.reshape(n_images * height, width * 3).view(np.uint64)
    table = rgb_class_table()
    runs = n_images * height * 8  # rendered frames: a few runs per distinct row
    while True:
        parent, run_s, run_e, run_c, run_row, run_w, cls, out = _SCRATCH.get(runs, width)
        n = _label(rgb, words, table, n_images, height, connectivity == 8, parent, run_s, run_e, run_c,
                   run_row, run_w, cls, out)
        if n >= 0:
            return out[:n].copy()
        runs = max(runs * 4, n_images * height * ((width + 1) // 2 + 1))  # the most runs there can be

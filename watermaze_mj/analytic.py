"""The analytic camera: the 54 panel heights computed from poses, without rendering.

Each panel is a thin vertical box on a wall. Seen from a horizontal pinhole
camera, its vertical edges stay vertical, so its image is a trapezoid between
two columns. For every pose, camera and panel this module

1. clips the panel's footprint (its front face and its two 2 mm end faces, as
   segments in the floor plane) to the camera's horizontal field of view,
2. takes the pixel columns whose centres lie inside the clipped silhouette,
3. takes, at the nearer end column, the pixel rows whose centres lie between
   the panel's top and bottom edges (the bounding-box height the renderer
   would give: the nearer end is the tallest),
4. drops what segmentation drops (narrower than ``min_width`` or lower than
   ``min_height`` pixels), merges panels of one colour whose pixels touch, as
   8-connected labelling does, and fills each colour's bins left to right.

One numba kernel (``@njit(cache=True)``: compiled once, then loaded from the
cache by every process) does the four steps in scalar code, looping over poses,
cameras and panels: one code path for one pose and for many, so a pose's vector
does not depend on the batch it comes in, and one pose costs a call, not a
hundred numpy calls (``benchmarks/bench_fastpath.py``). The heading's cosine and sine come from numpy;
everything else is the same IEEE arithmetic, operation for operation, as the numpy
implementation it replaced (``tests/analytic_reference.py``), so the vectors are
equal bit for bit (``tests/test_analytic.py``). It is the test oracle for the
rendered path (``tests/test_analytic.py`` states how closely they agree) and the
fast path for large datasets; the rendered path stays the default.

A convex room means no wall hides another; the robot's own body is never in
its cameras' view.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from perception.colours import BIN_OFFSETS, BINS_PER_COLOUR, N_BINS
from perception.blobs import SegmentParams

from .config import Config
from .world import panel_layout
from .errors import InputError

NEAR = 0.05  # m: points nearer than this to the camera plane are clipped (MuJoCo's znear is ~0.06 m here)


class AnalyticCamera:
    """The 54-vector of a pose computed by projecting the panels (see the module docstring)."""

    def __init__(self, cfg: Config, params: SegmentParams | None = None):
        params = cfg.segment if params is None else params  # the config's [segment]
        cam = cfg.cameras
        self.width, self.height = cam.width, cam.height_px
        self.focal = (cam.height_px / 2) / math.tan(math.radians(cam.fovy) / 2)  # pixels
        self.tan_half = math.tan(math.radians(cam.fov) / 2)
        self.yaws = np.radians(np.array(cam.yaws))
        self.cam_height = cam.height
        self.params = params
        panels = panel_layout(cfg)
        self.panels = panels
        front_a = np.array([[p.centre[0] - p.along[0] * p.width / 2, p.centre[1] - p.along[1] * p.width / 2] for p in panels])
        front_b = np.array([[p.centre[0] + p.along[0] * p.width / 2, p.centre[1] + p.along[1] * p.width / 2] for p in panels])
        back = np.array([[-p.normal[0] * p.thickness, -p.normal[1] * p.thickness] for p in panels])
        # what does not depend on the pose, per panel (P, 10): the box footprint (the front face a-b
        # and the back corners behind a and b, x then y), then f dz of its top and bottom edges
        corners = np.stack([front_a, front_b, front_a + back, front_b + back], axis=1).reshape(len(panels), 8)
        dz_top = np.array([p.top - cam.height for p in panels])
        dz_bot = np.array([p.bottom - cam.height for p in panels])
        camera = [[self.width, self.height, self.focal, self.tan_half, params.min_width, params.min_height, 0, 0, 0, 0]]
        self._panel = np.ascontiguousarray(np.vstack([np.column_stack([corners, self.focal * dz_top, self.focal * dz_bot]),
                                                      camera]))  # (P + 1, 10): the last row is the camera's
        # the colour groups, in bin order: each group's panels (in layout order), first bin and bin count
        group_panels, group = [], []
        for colour in BINS_PER_COLOUR:
            mine = [i for i, p in enumerate(panels) if p.colour == colour]
            if mine:
                group.append((len(group_panels), len(group_panels) + len(mine), BIN_OFFSETS[colour],
                              BINS_PER_COLOUR[colour]))
                group_panels += mine
        groups = np.zeros((len(group) + 1, max(4, len(panels))), np.int64)  # the last row: the panels
        groups[: len(group), :4] = np.array(group, np.int64).reshape(-1, 4)
        groups[-1, : len(group_panels)] = group_panels
        self._groups = groups

    # ------------------------------------------------------------------ public
    def vectors(self, poses: np.ndarray) -> np.ndarray:
        """(n, 54) float32 perception vectors of poses (n, 3) = (x m, y m, heading rad)."""
        heading = self._headings(poses)
        out = np.zeros((len(heading), len(self.yaws) * N_BINS), np.float32)
        _vectors_kernel(heading, np.cos(heading), np.sin(heading), self._panel, self._groups, out)
        return out

    def vectors_at(self, locomotion, robots: np.ndarray) -> np.ndarray:
        """The ``camera="analytic"`` backend of the maze: the vectors of ``robots``' poses."""
        return self.vectors(locomotion.poses(robots))

    def close(self) -> None:
        """Nothing to release (the rendered sibling releases its renderer)."""

    def boxes(self, poses: np.ndarray) -> dict[str, np.ndarray]:
        """Per pose, camera and panel (n, 3, P): pixel columns ``c0..c1`` and rows ``r0..r1``
        (inclusive) covered, and ``visible`` after the sliver rules, before merging."""
        heading = self._headings(poses)
        box = np.zeros((len(heading), len(self.yaws), len(self.panels), 5))
        _boxes_kernel(heading, np.cos(heading), np.sin(heading), self._panel, box)
        return {"c0": box[..., 0], "c1": box[..., 1], "r0": box[..., 2], "r1": box[..., 3],
                "visible": box[..., 4] != 0}

    def _headings(self, poses) -> np.ndarray:
        """(n, 2 + cameras): each pose's x, y and its cameras' headings (what the kernels take; the
        cosines and sines come from numpy, as they did), or the one-line error for bad poses."""
        poses = np.asarray(poses, float)
        ok = poses.ndim == 2 and poses.shape[1] == 3
        heading = _headings(poses, self.yaws) if ok else None
        if heading is None:
            raise InputError(f"expected finite poses of shape (n, 3), got {poses.dtype} {poses.shape}")
        return heading


# ---------------------------------------------------------------------- the kernel
# Scalar code, one pose, camera and panel at a time. Each expression is the numpy
# implementation's (tests/analytic_reference.py), operation for operation and in the
# same order, so every value is the same IEEE double (no fastmath: no contraction
# into fused multiply-adds, no reassociation; numpy's error model: x / 0 is inf or nan).
_kernel = numba.njit(cache=True, error_model="numpy")


@_kernel
def _headings(poses, yaws):
    """(n, 2 + cameras): x, y and heading + yaw of each camera; None if a pose is not finite."""
    out = np.empty((poses.shape[0], 2 + yaws.shape[0]))
    for i in range(poses.shape[0]):
        x, y, h = poses[i, 0], poses[i, 1], poses[i, 2]
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(h)):
            return None
        out[i, 0], out[i, 1] = x, y
        for k in range(yaws.shape[0]):
            out[i, 2 + k] = h + yaws[k]
    return out


@_kernel
def _depth_at_column(col, da, xa, db, xb, half_w, f):
    """Depth where the ray through pixel column ``col``'s centre meets the line a-b (camera coordinates)."""
    s = (col + 0.5 - half_w) / f
    t = (s * da - xa) / ((xb - xa) - s * (db - da))
    if t != t:  # nan_to_num(t, nan=0, posinf=1, neginf=0)
        t = 0.0
    elif t == math.inf:
        t = 1.0
    elif t == -math.inf:
        t = 0.0
    t = min(max(t, -0.01), 1.01)
    return da + t * (db - da)


@_kernel
def _camera_boxes(px, py, cos, sin, panel, box):
    """The boxes of every panel (P, 5: c0, c1, r0, r1, visible) seen by one camera at (px, py) whose
    heading has cosine ``cos`` and sine ``sin``. ``panel``: rows 0..P-1 the panels' constants, row P
    the camera's (image width and height, focal length, tan of half the field of view, min width
    and height)."""
    n_panels = panel.shape[0] - 1
    W, H, f, tan_half, min_w, min_h = panel[-1, 0], panel[-1, 1], panel[-1, 2], panel[-1, 3], panel[-1, 4], panel[-1, 5]
    half_w, half_h = W / 2, H / 2
    inf = math.inf
    for p in range(n_panels):
        # the four footprint corners in camera coordinates
        rx = panel[p, 0] - px
        ry = panel[p, 1] - py
        da, xa = rx * cos + ry * sin, rx * sin - ry * cos
        rx = panel[p, 2] - px
        ry = panel[p, 3] - py
        db, xb = rx * cos + ry * sin, rx * sin - ry * cos
        # the front face a-b clipped to the view: its parameter range [lo, hi]; each constraint
        # g(t) = g0 + t (g1 - g0) >= 0 of d >= NEAR, x <= d tan_half, -x <= d tan_half
        lo, hi, empty = 0.0, 1.0, False
        for c in range(3):
            if c == 0:
                g0, g1 = da - NEAR, db - NEAR
            elif c == 1:
                g0, g1 = da * tan_half - xa, db * tan_half - xb
            else:
                g0, g1 = da * tan_half + xa, db * tan_half + xb
            slope = g1 - g0
            if slope > 0:
                lo = max(lo, -g0 / slope)
            elif slope < 0:
                hi = min(hi, -g0 / slope)
            elif g0 < 0:
                empty = True
        if empty:
            hi = -1.0
        if lo <= hi:
            d_lo, d_hi = da + lo * (db - da), da + hi * (db - da)
            u_lo = half_w + f * (xa + lo * (xb - xa)) / (d_lo if d_lo > NEAR else 1.0)
            u_hi = half_w + f * (xa + hi * (xb - xa)) / (d_hi if d_hi > NEAR else 1.0)
            u_min, u_max = min(u_lo, u_hi), max(u_lo, u_hi)
        else:
            u_min, u_max = inf, -inf
        # the end faces add the back corners that are in view
        for k in (4, 6):
            rx = panel[p, k] - px
            ry = panel[p, k + 1] - py
            dk, xk = rx * cos + ry * sin, rx * sin - ry * cos
            if dk > NEAR and abs(xk) <= dk * tan_half:
                u = half_w + f * xk / dk
                u_min, u_max = min(u_min, u), max(u_max, u)
        seen = u_min != inf
        if seen:
            c0 = min(max(np.ceil(u_min - 0.5), 0.0), W - 1)
            c1 = min(max(np.floor(u_max - 0.5), -1.0), W - 1)
        else:
            c0, c1 = 0.0, -1.0  # (the numpy implementation's clip(ceil(0 - 0.5)) and clip(floor(-1 - 0.5)))
        # depth of the front face at the two end columns; the nearer one is the tallest
        depth = max(min(_depth_at_column(c0, da, xa, db, xb, half_w, f),
                        _depth_at_column(c1, da, xa, db, xb, half_w, f)), NEAR)
        r0 = min(max(np.ceil(half_h - panel[p, 8] / depth - 0.5), 0.0), H)
        r1 = min(max(np.floor(half_h - panel[p, 9] / depth - 0.5), -1.0), H - 1)
        box[p, 0], box[p, 1], box[p, 2], box[p, 3] = c0, c1, r0, r1
        box[p, 4] = 1.0 if seen and c1 - c0 + 1 >= min_w and r1 - r0 + 1 >= min_h else 0.0


@_kernel
def _boxes_kernel(heading, cos, sin, panel, box):
    """:func:`_camera_boxes` of every pose and camera into ``box`` (n, cameras, P, 5)."""
    for i in range(heading.shape[0]):
        for k in range(box.shape[1]):
            _camera_boxes(heading[i, 0], heading[i, 1], cos[i, 2 + k], sin[i, 2 + k], panel, box[i, k])


@_kernel
def _vectors_kernel(heading, cos, sin, panel, groups, out):
    """The vectors (n, cameras x 18) of poses into ``out`` (zeros): per pose and camera the boxes, then
    per colour its visible boxes left to right (ties in panel order), merged where their pixels touch
    (8-connected, as labelling merges them: coplanar panels never overlap in the image, so a box can
    only touch the last kept box before it), their heights filling the colour's bins in order.
    ``groups``: one row per colour (where its panels start and stop in the last row, which lists the
    panels sorted by colour; its first bin; its number of bins), then that list."""
    n_panels = panel.shape[0] - 1
    n_cams = heading.shape[1] - 2
    box = np.empty((n_panels, 5))
    order = np.empty(n_panels, np.int64)
    n_bins = out.shape[1] // n_cams
    group_panels = groups[-1]
    for i in range(heading.shape[0]):
        for k in range(n_cams):
            _camera_boxes(heading[i, 0], heading[i, 1], cos[i, 2 + k], sin[i, 2 + k], panel, box)
            for g in range(groups.shape[0] - 1):
                start, stop, first_bin, n_colour_bins = groups[g, 0], groups[g, 1], groups[g, 2], groups[g, 3]
                m = 0  # the visible boxes of this colour, sorted by c0 (stable insertion sort)
                for j in range(start, stop):
                    p = group_panels[j]
                    if box[p, 4] != 0.0:
                        q = m
                        while q > 0 and box[order[q - 1], 0] > box[p, 0]:
                            order[q] = order[q - 1]
                            q -= 1
                        order[q] = p
                        m += 1
                if m == 0:
                    continue
                p = order[0]
                k_c1, k_r0, k_r1 = box[p, 1], box[p, 2], box[p, 3]
                at = 0  # the slot of the carried box; slots past the colour's bins are dropped
                if n_colour_bins > 0:
                    out[i, k * n_bins + first_bin] = k_r1 - k_r0 + 1
                for j in range(1, m):
                    p = order[j]
                    if box[p, 0] <= k_c1 + 1 and box[p, 2] <= k_r1 + 1 and k_r0 <= box[p, 3] + 1:
                        k_c1, k_r0, k_r1 = max(k_c1, box[p, 1]), min(k_r0, box[p, 2]), max(k_r1, box[p, 3])
                    else:
                        k_c1, k_r0, k_r1 = box[p, 1], box[p, 2], box[p, 3]
                        at += 1
                    if at < n_colour_bins:
                        out[i, k * n_bins + first_bin + at] = k_r1 - k_r0 + 1

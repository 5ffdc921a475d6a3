"""The analytic camera as it was before its numba kernel (watermaze_mj/analytic.py): numpy, vectorised over
poses. Kept only as the reference that the kernel must equal bit for bit (tests/test_analytic.py) and as
the baseline of benchmarks/bench_fastpath.py; nothing in the package imports it."""

from __future__ import annotations

import math

import numpy as np

from perception.colours import BIN_OFFSETS, BINS_PER_COLOUR, N_BINS
from perception.blobs import DEFAULT_PARAMS, SegmentParams

from watermaze_mj.config import Config
from watermaze_mj.errors import InputError
from watermaze_mj.world import panel_layout

CHUNK = 512  # poses per vectorised block (bounds the temporary arrays)
NEAR = 0.05  # m: points nearer than this to the camera plane are clipped (MuJoCo's znear is ~0.06 m here)


class NumpyAnalyticCamera:
    """The 54-vector of a pose computed by projecting the panels (watermaze_mj/analytic.py's module docstring)."""

    def __init__(self, cfg: Config, params: SegmentParams = DEFAULT_PARAMS):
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
        # the box footprint: the front face a-b and the back corners behind a and b
        self._corners = np.stack([front_a, front_b, front_a + back, front_b + back])  # (4, P, 2)
        self._dz_top = np.array([p.top - cam.height for p in panels])
        self._dz_bot = np.array([p.bottom - cam.height for p in panels])
        # after sorting by colour, slot j holds the j-th panel of its colour: the bin it fills
        ranks = {c: k for k, c in enumerate(BINS_PER_COLOUR)}
        self._colour_rank = np.array([ranks[p.colour] for p in panels], float)
        sorted_colours = sorted(p.colour for p in panels)
        sorted_colours.sort(key=lambda c: ranks[c])
        self._same_colour_next = np.array([a == b for a, b in zip(sorted_colours, sorted_colours[1:])], bool)
        slot_bin, self._sorted_groups, lo = [], [], 0
        for colour in BINS_PER_COLOUR:
            k = sorted_colours.count(colour)
            slot_bin += [BIN_OFFSETS[colour] + j if j < BINS_PER_COLOUR[colour] else -1 for j in range(k)]
            if k:
                self._sorted_groups.append((colour, lo, lo + k))
            lo += k
        slot_bin = np.array(slot_bin)
        self._slot_has_bin = np.flatnonzero(slot_bin >= 0)
        self._bin_of_slot = slot_bin[slot_bin >= 0]

    # ------------------------------------------------------------------ public
    def vectors(self, poses: np.ndarray) -> np.ndarray:
        """(n, 54) float32 perception vectors of poses (n, 3) = (x m, y m, heading rad)."""
        poses = np.asarray(poses, float)
        if poses.ndim != 2 or poses.shape[1] != 3 or not np.all(np.isfinite(poses)):
            raise InputError(f"expected finite poses of shape (n, 3), got {poses.dtype} {poses.shape}")
        out = np.zeros((len(poses), len(self.yaws) * N_BINS), np.float32)
        for lo in range(0, len(poses), CHUNK):
            out[lo : lo + CHUNK] = self._vectors(poses[lo : lo + CHUNK])
        return out

    def vectors_at(self, locomotion, robots: np.ndarray) -> np.ndarray:
        """The ``camera="analytic"`` backend of the maze: the vectors of ``robots``' poses."""
        return self.vectors(locomotion.poses(robots))

    def close(self) -> None:
        """Nothing to release (the rendered sibling releases its renderer)."""

    def boxes(self, poses: np.ndarray) -> dict[str, np.ndarray]:
        """Per pose, camera and panel (n, 3, P): pixel columns ``c0..c1`` and rows ``r0..r1``
        (inclusive) covered, and ``visible`` after the sliver rules, before merging."""
        return self._boxes(np.asarray(poses, float))

    # ------------------------------------------------------------------ steps
    def _vectors(self, poses: np.ndarray) -> np.ndarray:
        b = self._boxes(poses)
        n, n_cams, n_panels = b["c0"].shape
        out = np.zeros((n, n_cams, N_BINS), np.float32)
        # one sort for all colours: by colour, then visible boxes left to right, invisible last
        key = self._colour_rank * 1e4 + np.where(b["visible"], b["c0"], 5e3)
        order = np.argsort(key, axis=-1, kind="stable")
        stacked = np.stack([b["c0"], b["c1"], b["r0"], b["r1"], b["visible"]])  # one gather for all five
        c0, c1, r0, r1, vis = np.take_along_axis(stacked, np.broadcast_to(order, stacked.shape), axis=-1)
        vis = vis != 0
        # neighbours of one colour whose pixels touch merge (8-connected); rare, so checked first
        same = self._same_colour_next
        touch = vis[..., :-1] & vis[..., 1:] & same & (c0[..., 1:] <= c1[..., :-1] + 1) & \
            (r0[..., 1:] <= r1[..., :-1] + 1) & (r0[..., :-1] <= r1[..., 1:] + 1)
        heights = np.where(vis, r1 - r0 + 1, 0.0)
        rows = np.flatnonzero(touch.reshape(-1, n_panels - 1).any(axis=1)) if n_panels > 1 else []
        if len(rows):
            flat = lambda a: a.reshape(-1, n_panels)  # noqa: E731
            h = flat(heights)
            for colour, lo, hi in self._sorted_groups:
                sl = slice(lo, hi)
                h[rows, sl] = _merge_and_order(flat(c0)[rows, sl], flat(c1)[rows, sl], flat(r0)[rows, sl],
                                               flat(r1)[rows, sl], flat(vis)[rows, sl])
        out[..., self._bin_of_slot] = heights[..., self._slot_has_bin]
        return out.reshape(n, -1)

    def _boxes(self, poses: np.ndarray) -> dict[str, np.ndarray]:
        # Few, large numpy operations (one pose costs their overhead, not their arithmetic):
        # the four footprint corners, the two clip ends and the two end columns each go
        # through one stacked expression. Every value is the same elementwise arithmetic.
        W, H, f = self.width, self.height, self.focal
        with np.errstate(divide="ignore", invalid="ignore"):
            heading = poses[:, 2:3] + self.yaws[None, :]  # (n, 3 cams)
            cos, sin = np.cos(heading)[..., None, None], np.sin(heading)[..., None, None]  # (n, cams, 1, 1)
            rx = self._corners[..., 0] - poses[:, 0, None, None, None]  # (n, 1, 4, P)
            ry = self._corners[..., 1] - poses[:, 1, None, None, None]
            depth, right = rx * cos + ry * sin, rx * sin - ry * cos  # (n, cams, 4 corners, P)
            da, db, xa, xb = depth[:, :, 0], depth[:, :, 1], right[:, :, 0], right[:, :, 1]
            # the front face a-b, clipped to the view: its parameter range [lo, hi]
            lo, hi = _clip_to_wedge(da, xa, db, xb, self.tan_half)
            front = lo <= hi
            ends = np.stack([lo, hi])
            d_end = da + ends * (db - da)
            u_ends = W / 2 + f * (xa + ends * (xb - xa)) / np.where(d_end > NEAR, d_end, 1.0)
            u_min = np.where(front, np.minimum(u_ends[0], u_ends[1]), np.inf)
            u_max = np.where(front, np.maximum(u_ends[0], u_ends[1]), -np.inf)
            # its end faces add the back corners that are in view
            dk, xk = depth[:, :, 2:], right[:, :, 2:]
            inside = (dk > NEAR) & (np.abs(xk) <= dk * self.tan_half)
            u = W / 2 + f * xk / np.where(dk > NEAR, dk, 1.0)
            u_min = np.minimum(u_min, np.where(inside, u, np.inf).min(axis=2))
            u_max = np.maximum(u_max, np.where(inside, u, -np.inf).max(axis=2))
            seen = np.isfinite(u_min)
            c0 = np.clip(np.ceil(np.where(seen, u_min, 0) - 0.5), 0, W - 1)
            c1 = np.clip(np.floor(np.where(seen, u_max, -1) - 0.5), -1, W - 1)
            # depth of the front face at the two end columns; the nearer one is the tallest
            col_depth = _depth_at_column(np.stack([c0, c1]), da, xa, db, xb, W, f)
            depth_min = np.maximum(np.minimum(col_depth[0], col_depth[1]), NEAR)
            r0 = np.clip(np.ceil(H / 2 - f * self._dz_top / depth_min - 0.5), 0, H)
            r1 = np.clip(np.floor(H / 2 - f * self._dz_bot / depth_min - 0.5), -1, H - 1)
        p = self.params
        visible = seen & (c1 - c0 + 1 >= p.min_width) & (r1 - r0 + 1 >= p.min_height)
        return {"c0": c0, "c1": c1, "r0": r0, "r1": r1, "visible": visible}


def _clip_to_wedge(d0, x0, d1, x1, tan_half):
    """The parameter range [lo, hi] of segment (d, x)(t), t in [0, 1], inside the camera's
    horizontal view: d >= NEAR and |x| <= d tan_half. lo > hi where none is inside.

    Each constraint is g(t) = g0 + t (g1 - g0) >= 0; the three are stacked."""
    g0 = np.stack([d0 - NEAR, d0 * tan_half - x0, d0 * tan_half + x0])
    g1 = np.stack([d1 - NEAR, d1 * tan_half - x1, d1 * tan_half + x1])
    slope = g1 - g0
    t = -g0 / slope
    lo = np.maximum(0.0, np.where(slope > 0, t, 0.0).max(axis=0))
    hi = np.minimum(1.0, np.where(slope < 0, t, 1.0).min(axis=0))
    return lo, np.where(((slope == 0) & (g0 < 0)).any(axis=0), -1.0, hi)


def _depth_at_column(col, da, xa, db, xb, W, f):
    """Depth where the ray through pixel column ``col``'s centre meets the line a-b (camera coordinates)."""
    s = (col + 0.5 - W / 2) / f
    t = (s * da - xa) / ((xb - xa) - s * (db - da))
    t = np.clip(np.nan_to_num(t, nan=0.0, posinf=1.0, neginf=0.0), -0.01, 1.01)
    return da + t * (db - da)


def _merge_and_order(c0, c1, r0, r1, visible) -> np.ndarray:
    """Heights (..., k) of one colour's blobs, left to right, merging boxes whose pixels touch
    (8-connected); invisible entries end up last with height 0.

    Coplanar panels never overlap in the image, so a box can only touch the last
    kept box before it in left-to-right order: one pass with a carried box.
    """
    order = np.argsort(np.where(visible, c0, np.inf), axis=-1, kind="stable")
    take = lambda a: np.take_along_axis(a, order, axis=-1)  # noqa: E731
    c0, c1, r0, r1, vis = take(c0), take(c1).copy(), take(r0).copy(), take(r1).copy(), take(visible).copy()
    heights = np.zeros(c0.shape)
    # the carried box (the last kept one) and where its height goes
    k_c1, k_r0, k_r1, k_at = c1[..., 0], r0[..., 0], r1[..., 0], np.zeros(c0.shape[:-1], int)
    have = vis[..., 0]
    slot = have.astype(int)  # next free output slot
    heights[..., 0] = np.where(have, r1[..., 0] - r0[..., 0] + 1, 0)
    for j in range(1, c0.shape[-1]):
        v = vis[..., j]
        touch = v & have & (c0[..., j] <= k_c1 + 1) & (r0[..., j] <= k_r1 + 1) & (k_r0 <= r1[..., j] + 1)
        new = v & ~touch
        k_c1 = np.where(touch, np.maximum(k_c1, c1[..., j]), np.where(new, c1[..., j], k_c1))
        k_r0 = np.where(touch, np.minimum(k_r0, r0[..., j]), np.where(new, r0[..., j], k_r0))
        k_r1 = np.where(touch, np.maximum(k_r1, r1[..., j]), np.where(new, r1[..., j], k_r1))
        k_at = np.where(new, slot, k_at)
        slot = slot + new
        have = have | v
        np.put_along_axis(heights, k_at[..., None], np.where(have, k_r1 - k_r0 + 1, 0)[..., None], axis=-1)
    return heights

"""Node coverage of a SOFM: the paper's Table I (Experiment 2, section V.B).

Random poses are mapped to SOFM nodes through their 54-vectors. For every
node with at least one vector this module measures where in the room its
vectors come from:

- ``sigma_x``, ``sigma_y``: the standard deviation of the poses' x and y, m
  (population form, ``ddof=0``: a node with one vector has 0);
- ``area_m2``: the area of the convex hull of the poses' positions, m^2
  (``scipy.spatial.ConvexHull``); a node with fewer than 3 distinct positions,
  or only collinear ones, has area 0 and is counted as 0 in the average;
- ``heading_spread_deg``: beyond the paper, the circular standard deviation
  of the headings, ``sqrt(-2 ln R)`` in degrees with ``R`` the mean resultant
  length (0 for identical headings; it grows without bound as ``R -> 0``, so
  ``R`` is floored at 1e-12, about 424 degrees).

Averages are over the non-empty nodes, as the paper does; ``empty_share``
(beyond the paper) is the share of nodes with no vector. The per-node
moments are vectorised with ``np.bincount``; only the hulls loop over nodes.

Each map of Table I is trained on ``train_n`` vectors (10,000 in the paper),
a seeded random subset of the evaluation vectors
(:func:`watermaze_mj.experiments.maps.train_maps`), and evaluated on all of
them (300,000 in the paper); ``watermaze_mj/pipelines/table1.py`` runs it and
``watermaze_mj/reports/table1.py`` writes it. The vectors come from
``watermaze_mj/experiments/coverage.py`` (the cached samples, the random walk's
moves); this module runs no episode and imports nothing of the maze.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from perception.sofm import SOFM

from ..errors import InputError

PAPER_SIZES: tuple[tuple[int, int], ...] = ((4, 4), (8, 8), (12, 12), (14, 14), (16, 16), (20, 20))
"""The six map sizes of the paper's Table I, (rows, cols)."""

R_FLOOR = 1e-12  # smallest mean resultant length used in the circular standard deviation


# --------------------------------------------------------------------------- per-node statistics


@dataclass(frozen=True)
class NodeCoverage:
    """Where in the room each node's vectors come from.

    Per-node arrays, (n_nodes,) float64, NaN for empty nodes (``counts`` is
    int64): ``counts``, ``sigma_x`` and ``sigma_y`` (m), ``area_m2`` (m^2),
    ``heading_spread_deg`` (degrees). See the module docstring for the
    definitions.
    """

    counts: np.ndarray
    sigma_x: np.ndarray
    sigma_y: np.ndarray
    area_m2: np.ndarray
    heading_spread_deg: np.ndarray

    @property
    def used(self) -> np.ndarray:
        """(n_nodes,) bool: nodes with at least one vector."""
        return self.counts > 0

    @property
    def nodes_used(self) -> int:
        """Number of nodes with at least one vector."""
        return int(self.used.sum())

    @property
    def empty_share(self) -> float:
        """Share of the nodes with no vector, in [0, 1]."""
        return 1.0 - self.nodes_used / len(self.counts)

    def averages(self) -> dict[str, float]:
        """The Table I row: the statistics averaged over non-empty nodes, plus counts."""
        u = self.used
        return {
            "sigma_x": float(self.sigma_x[u].mean()),
            "sigma_y": float(self.sigma_y[u].mean()),
            "area_m2": float(self.area_m2[u].mean()),
            "heading_spread_deg": float(self.heading_spread_deg[u].mean()),
            "empty_share": self.empty_share,
            "nodes_used": self.nodes_used,
            "vectors": int(self.counts.sum()),
        }


def coverage_of_nodes(nodes: np.ndarray, poses: np.ndarray, n_nodes: int) -> NodeCoverage:
    """Coverage statistics of a node assignment.

    Args:
        nodes: (n,) int node id of each pose, in ``0 .. n_nodes - 1``.
        poses: (n, 3) float poses (x m, y m, heading rad).
        n_nodes: number of nodes of the map.
    """
    nodes, poses = _check_assignment(nodes, poses, n_nodes)
    counts = np.bincount(nodes, minlength=n_nodes)
    with np.errstate(invalid="ignore", divide="ignore"):
        sx = np.sqrt(_grouped_variance(nodes, poses[:, 0], counts))
        sy = np.sqrt(_grouped_variance(nodes, poses[:, 1], counts))
        spread = _circular_std_deg(nodes, poses[:, 2], counts)
    area = _hull_areas(nodes, poses[:, :2], counts)
    return NodeCoverage(counts, sx, sy, area, spread)


def node_coverage(som: SOFM, poses: np.ndarray, vectors: np.ndarray) -> NodeCoverage:
    """Coverage of ``som``'s nodes by ``poses`` (n, 3) through their ``vectors`` (n, 54)."""
    return coverage_of_nodes(som.winner(vectors), poses, som.n_nodes)


def _check_assignment(nodes, poses, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Validated (n,) int64 nodes and (n, 3) float64 poses."""
    nodes, poses = np.asarray(nodes), np.asarray(poses, np.float64)
    if poses.ndim != 2 or poses.shape[1] != 3:
        raise InputError(f"poses must be (n, 3) (x, y, heading), got shape {poses.shape}")
    if nodes.shape != (len(poses),) or nodes.dtype.kind not in "iu":
        raise InputError(f"nodes must be ({len(poses)},) integers, got {nodes.dtype} {nodes.shape}")
    if len(nodes) and (nodes.min() < 0 or nodes.max() >= n_nodes):
        raise InputError(f"node ids must lie in 0..{n_nodes - 1}, got {nodes.min()}..{nodes.max()}")
    return nodes.astype(np.int64), poses


def _grouped_variance(nodes: np.ndarray, values: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """(n_nodes,) population variance of ``values`` per node (two passes; NaN where empty)."""
    mean = np.bincount(nodes, values, minlength=len(counts)) / counts
    dev = values - mean[nodes]
    return np.bincount(nodes, dev * dev, minlength=len(counts)) / counts


def _circular_std_deg(nodes: np.ndarray, angles: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """(n_nodes,) circular standard deviation of ``angles`` (rad) per node, degrees."""
    c = np.bincount(nodes, np.cos(angles), minlength=len(counts)) / counts
    s = np.bincount(nodes, np.sin(angles), minlength=len(counts)) / counts
    r = np.clip(np.hypot(c, s), R_FLOOR, 1.0)
    return np.degrees(np.sqrt(-2.0 * np.log(r)))


def _hull_areas(nodes: np.ndarray, xy: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """(n_nodes,) convex hull area of each node's positions, m^2 (NaN where empty)."""
    order = np.argsort(nodes, kind="stable")
    ends = np.cumsum(counts)
    area = np.where(counts > 0, 0.0, np.nan)
    for k in np.flatnonzero(counts >= 3):
        area[k] = hull_area(xy[order[ends[k] - counts[k] : ends[k]]])
    return area


def hull_area(points: np.ndarray) -> float:
    """Area of the convex hull of (m, 2) points, m^2; 0 for < 3 distinct or collinear points."""
    distinct = np.unique(points, axis=0)
    if len(distinct) < 3:
        return 0.0
    from scipy.spatial import ConvexHull, QhullError  # scipy.spatial: 0.3 s to import, for Table I only

    try:
        return float(ConvexHull(distinct).volume)  # in 2-d Qhull's "volume" is the area
    except QhullError:  # all collinear: a flat initial simplex
        return 0.0


# --------------------------------------------------------------------------- Table I


def table1_rows(maps: dict, poses: np.ndarray, vectors: np.ndarray, progress: bool = False,
                walk: tuple[np.ndarray, np.ndarray] | None = None) -> list[dict]:
    """One Table I row (a dict keyed by ``reports/table1.py``'s ``COLUMNS``) per map of ``maps``, in its order. ``walk``:
    the vectors before and after random-walk moves (:func:`watermaze_mj.experiments.coverage.walk_vectors`) for
    the self-transition column (the share of moves that stay in their node; the paper: "about half")."""
    rows = []
    for (r, c), som in tqdm(list(maps.items()), desc="node coverage", unit="map", disable=not progress):
        stay = float((som.winner(walk[0]) == som.winner(walk[1])).mean()) if walk is not None else float("nan")
        rows.append({"rows": r, "cols": c, **node_coverage(som, poses, vectors).averages(), "self_transitions": stay})
    return rows


def falls_with_size(rows: list[dict], key: str) -> bool:
    """Whether ``key`` strictly falls from each row to the next (rows in growing map size)."""
    values = [r[key] for r in rows]
    return all(b < a for a, b in zip(values, values[1:]))

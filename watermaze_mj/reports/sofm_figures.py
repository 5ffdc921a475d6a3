"""Figures of a trained SOFM, as PNG: the paper's Figs. 3, 4 and 7, and the U-matrix.

- :func:`prototypes_figure` (Fig. 3): one camera's segment of every node's
  prototype, 18 bars per node coloured by panel colour, heights relative to
  the largest bin of that segment over the whole map.
- :func:`node_figure` (Figs. 4 and 7): the poses whose vectors map to one
  node, as arrows along their headings over a map of the room, shaded by
  how close each vector is to the prototype (terciles of the Euclidean
  distance, as the paper), beside the node's prototype (all 54 bins, pixels).
  The paper draws the terciles red, green and blue; here the room's panels
  and the prototype's bars carry those colours, so the terciles are greys
  (:data:`TERCILE_COLOURS`: the closer, the darker) with a colour bar that
  gives each third's range of distances.
- :func:`umatrix_figure`: each node's mean prototype distance to its four
  grid neighbours.

Figures are built on :class:`matplotlib.figure.Figure` with the Agg canvas
(no pyplot, no global state) at :data:`DPI`, with fixed sizes (no tight
bounding box), so a figure's pixel size is its ``*_SIZE`` times ``DPI``.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from perception.colours import COLOUR_TABLE, N_BINS
from perception.sofm import SOFM

from .. import io, seeds
from ..config import Config, check_choice
from .roommap import draw_room
from ..errors import InputError

if TYPE_CHECKING:  # matplotlib takes 0.4 s to import: the drawing functions import it when they run
    from matplotlib.axes import Axes
    from matplotlib.colorbar import Colorbar
    from matplotlib.figure import Figure
    from matplotlib.quiver import Quiver


DPI = 100
FIG3_SIZE = (10.0, 8.0)  # inches: 1000 x 800 pixels
NODE_SIZE = (12.0, 5.6)  # inches: 1200 x 560 pixels
UMATRIX_SIZE = (6.4, 5.2)  # inches: 640 x 520 pixels
CAMERA_NAMES = ("left", "forward", "right")
TERCILE_COLOURS = ((0.0, 0.0, 0.0), (0.45, 0.45, 0.45), (0.72, 0.72, 0.72))
"""RGB in [0, 1] of the closest, middle and farthest third of a node's vectors (Figs. 4, 7): greys,
which no panel colour (:data:`BIN_RGB`, ``watermaze_mj/models/materials.xml``) comes near; the closer,
the darker."""
TERCILE_NAMES = ("closest third", "middle third", "farthest third")
ARROW_M = 0.3  # arrow length in the room, m

BIN_RGB = [c.material_rgb for c in COLOUR_TABLE for _ in range(c.n_bins)]
"""(18,) the panel colour of each bin of one camera's segment."""


def camera_index(camera: str) -> int:
    """Position of ``camera`` ("left", "forward", "right") in the 54-vector's camera order."""
    return CAMERA_NAMES.index(check_choice("camera", camera, CAMERA_NAMES))


def busiest_node(winners: np.ndarray, n_nodes: int) -> int:
    """The node with the most vectors (the lowest id among ties)."""
    return int(np.argmax(np.bincount(winners, minlength=n_nodes)))


def _save(fig: Figure, path: Path) -> Path:
    return io.save_figure(fig, path, dpi=DPI)


# --------------------------------------------------------------------------- Fig. 3


def prototypes_figure(som: SOFM, path: Path, camera: str = "forward") -> Path:
    """Fig. 3: ``camera``'s segment of every prototype of ``som``, one small bar chart per node."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=FIG3_SIZE)
    ax = fig.add_axes((0.03, 0.03, 0.94, 0.90))
    draw_prototype_grid(ax, som, camera)
    fig.suptitle(f"{camera} camera's segment of the {som.rows} x {som.cols} SOFM: "
                 "panel colour and relative height per bin", fontsize=12)
    return _save(fig, path)


def draw_prototype_grid(ax: Axes, som: SOFM, camera: str, gap: float = 3.0, row_gap: float = 0.3) -> None:
    """All nodes' segments on one axes: node (r, c) at column c, row r from the top.

    Each node is a box ``N_BINS`` wide and 1 high (``gap`` bins and
    ``row_gap`` heights apart); bar heights are the bins (pixels) divided by
    the segment's maximum over the map.
    """
    from matplotlib.patches import Rectangle

    k = camera_index(camera)
    seg = som.weights[:, :, k * N_BINS : (k + 1) * N_BINS]  # (rows, cols, 18) pixels
    top = seg.max()
    rel = seg / top if top > 0 else np.zeros_like(seg)
    rows, cols = som.rows, som.cols
    px, py = N_BINS + gap, 1.0 + row_gap  # node pitch
    r, c, b = np.meshgrid(np.arange(rows), np.arange(cols), np.arange(N_BINS), indexing="ij")
    x0, y0 = c * px, (rows - 1 - r) * py
    ax.bar((x0 + b + 0.5).ravel(), rel.ravel(), width=0.85, bottom=y0.ravel(),
           color=np.array(BIN_RGB)[b.ravel()], linewidth=0)
    for rr in range(rows):
        for cc in range(cols):
            ax.add_patch(Rectangle((cc * px, (rows - 1 - rr) * py), N_BINS, 1.0, fill=False,
                                   edgecolor="0.75", lw=0.6))
    ax.set_xlim(-gap / 2, cols * px - gap / 2)
    ax.set_ylim(-row_gap / 2, rows * py - row_gap / 2)
    ax.set_axis_off()


# --------------------------------------------------------------------------- Figs. 4 and 7


def node_figure(cfg: Config, som: SOFM, poses: np.ndarray, vectors: np.ndarray, path: Path,
                node: int | None = None, winners: np.ndarray | None = None, max_arrows: int = 2000,
                seed: int = 0) -> tuple[Path, int]:
    """Figs. 4 / 7: the poses (n, 3) whose vectors (n, 54) map to ``node`` of ``som``.

    ``node`` defaults to the node with the most vectors; ``winners`` (n,) may
    be passed to save recomputing them. At most ``max_arrows`` arrows are
    drawn (a seeded random subset; the terciles use all of the node's
    vectors). Returns the path and the node drawn.
    """
    fig, node = draw_node_figure(cfg, som, poses, vectors, node, winners, max_arrows, seed)
    return _save(fig, path), node


def draw_node_figure(cfg: Config, som: SOFM, poses: np.ndarray, vectors: np.ndarray, node: int | None = None,
                     winners: np.ndarray | None = None, max_arrows: int = 2000,
                     seed: int = 0) -> tuple[Figure, int]:
    """The figure of :func:`node_figure`, not saved: (the figure, the node drawn).

    Its axes, in order: (a) the room with the arrows, (b) the prototype, the colour bar of the terciles.
    """
    from matplotlib.figure import Figure

    winners = som.winner(vectors) if winners is None else winners
    node = busiest_node(winners, som.n_nodes) if node is None else _check_node(node, som.n_nodes)
    mine = np.flatnonzero(winners == node)
    fig = Figure(figsize=NODE_SIZE)
    room_ax = fig.add_axes((0.05, 0.09, 0.52, 0.80))
    bars_ax = fig.add_axes((0.64, 0.34, 0.34, 0.55))
    bar_ax = fig.add_axes((0.66, 0.12, 0.30, 0.04))
    draw_room(room_ax, cfg)
    distances = som.distances(vectors[mine], np.full(len(mine), node))
    tercile = closeness_terciles(distances)
    shown = _subset(len(mine), max_arrows, seed)
    draw_pose_arrows(room_ax, poses[mine][shown], tercile[shown])
    draw_closeness_colourbar(bar_ax, distances, tercile)
    draw_prototype_bars(bars_ax, som.weights.reshape(som.n_nodes, -1)[node])
    r, c = divmod(node, som.cols)
    note = f"{len(mine):,} poses" + (f", {len(shown):,} drawn" if len(shown) < len(mine) else "")
    room_ax.set_title(f"(a) node {node} (row {r}, col {c}) of the {som.rows} x {som.cols} SOFM: {note}", fontsize=10)
    bars_ax.set_title("(b) its prototype", fontsize=10)
    if not len(mine):
        room_ax.text(cfg.room.width / 2, cfg.room.depth / 2, f"no vectors map to node {node}", ha="center")
    return fig, node


def _check_node(node: int, n_nodes: int) -> int:
    if not 0 <= int(node) < n_nodes:
        raise InputError(f"node must lie in 0..{n_nodes - 1}, got {node}")
    return int(node)


def _subset(n: int, k: int, seed: int) -> np.ndarray:
    """Sorted indices of at most ``k`` of ``n`` items, a seeded random choice when n > k."""
    if n <= k:
        return np.arange(n)
    rng = seeds.tagged(seed, seeds.FIGURE)
    return np.sort(rng.choice(n, k, replace=False))


def closeness_terciles(distances: np.ndarray) -> np.ndarray:
    """(m,) 0, 1, 2 for the closest, middle and farthest third of ``distances`` (by rank, ties by order)."""
    m = len(distances)
    ranks = np.empty(m, np.int64)
    ranks[np.argsort(distances, kind="stable")] = np.arange(m)
    return ranks * 3 // max(m, 1)


def draw_pose_arrows(ax: Axes, poses: np.ndarray, tercile: np.ndarray) -> list[Quiver]:
    """Arrows of ``ARROW_M`` metres from each pose (x, y) along its heading, in :data:`TERCILE_COLOURS`,
    farthest third drawn first (the closest on top).

    ``poses`` (m, 3), ``tercile`` (m,) in 0, 1, 2; returns the three quivers, farthest first.
    """
    quivers = []
    for t in (2, 1, 0):
        p = poses[tercile == t]
        quivers.append(ax.quiver(p[:, 0], p[:, 1], np.cos(p[:, 2]), np.sin(p[:, 2]), color=TERCILE_COLOURS[t],
                                 angles="xy", scale_units="xy", scale=1 / ARROW_M, width=0.0025, headwidth=4,
                                 zorder=3 + (2 - t)))
    return quivers


def tercile_ranges(distances: np.ndarray, tercile: np.ndarray) -> list[tuple[float, float] | None]:
    """(smallest, largest) of ``distances`` in each third (0, 1, 2), or None for an empty third."""
    return [(float(d.min()), float(d.max())) if len(d) else None
            for d in (distances[tercile == t] for t in range(3))]


def draw_closeness_colourbar(ax: Axes, distances: np.ndarray, tercile: np.ndarray) -> Colorbar:
    """A horizontal colour bar on ``ax`` of the three :data:`TERCILE_COLOURS`, each third labelled with its
    range of ``distances`` (pixels); ``tercile`` (m,) is :func:`closeness_terciles` of ``distances``."""
    from matplotlib.cm import ScalarMappable
    from matplotlib.colorbar import Colorbar
    from matplotlib.colors import BoundaryNorm, ListedColormap

    mappable = ScalarMappable(BoundaryNorm([0, 1, 2, 3], 3), ListedColormap(TERCILE_COLOURS))
    bar = Colorbar(ax, mappable, orientation="horizontal", ticks=[0.5, 1.5, 2.5])
    labels = [f"{name}\n" + ("none" if r is None else f"{r[0]:.1f} - {r[1]:.1f}")
              for name, r in zip(TERCILE_NAMES, tercile_ranges(distances, tercile))]
    bar.set_ticklabels(labels, fontsize=9)
    ax.tick_params(length=0)
    ax.set_title(f"distance of each of the {len(distances):,} vectors to the prototype (pixels)", fontsize=9)
    return bar


def draw_prototype_bars(ax: Axes, prototype: np.ndarray) -> None:
    """The 54 bins of one prototype (pixels), grouped by camera left, forward, right."""
    gap = 2
    x = np.concatenate([np.arange(N_BINS) + k * (N_BINS + gap) for k in range(3)])
    ax.bar(x, prototype, width=0.85, color=BIN_RGB * 3, linewidth=0)
    ax.set_xticks([k * (N_BINS + gap) + (N_BINS - 1) / 2 for k in range(3)], CAMERA_NAMES)
    ax.set_ylabel("panel height (pixels)")
    ax.set_xlim(-1, 3 * N_BINS + 2 * gap)
    ax.tick_params(axis="x", length=0)


# --------------------------------------------------------------------------- U-matrix


def umatrix_figure(som: SOFM, path: Path) -> Path:
    """The U-matrix of ``som``: mean distance of each prototype to its 4 grid neighbours (pixels)."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    fig = Figure(figsize=UMATRIX_SIZE)
    ax = fig.add_axes((0.08, 0.08, 0.72, 0.82))
    cax = fig.add_axes((0.84, 0.08, 0.04, 0.82))
    im = ax.imshow(som.u_matrix(), cmap="viridis", origin="upper", interpolation="nearest")
    fig.colorbar(im, cax=cax, label="mean distance to the 4 neighbours (pixels)")
    ax.set_title(f"U-matrix of the {som.rows} x {som.cols} SOFM", fontsize=11)
    ax.set_xlabel("column")
    ax.set_ylabel("row")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    return _save(fig, path)


# --------------------------------------------------------------------------- the set of Table I


def table1_figures(cfg: Config, som8: SOFM, som20: SOFM, poses: np.ndarray, vectors: np.ndarray, out: Path,
                   fig3_camera: str = "forward", fig4_node: int | None = None, fig7_node: int | None = None,
                   max_arrows: int = 2000, seed: int = 0) -> tuple[Path, ...]:
    """Write ``fig3.png`` (8x8), ``fig4.png`` (20x20), ``fig7.png`` (8x8) and ``umatrix.png`` (20x20) into ``out``.

    ``poses`` (n, 3) and ``vectors`` (n, 54) are the evaluation data; nodes
    default to the busiest. Returns the four paths in that order.
    """
    out = Path(out)
    fig4, _ = node_figure(cfg, som20, poses, vectors, out / "fig4.png", fig4_node, max_arrows=max_arrows, seed=seed)
    fig7, _ = node_figure(cfg, som8, poses, vectors, out / "fig7.png", fig7_node, max_arrows=max_arrows, seed=seed)
    fig3 = prototypes_figure(som8, out / "fig3.png", fig3_camera)
    return fig3, fig4, fig7, umatrix_figure(som20, out / "umatrix.png")


__all__ = ["prototypes_figure", "table1_figures", "node_figure", "draw_node_figure", "umatrix_figure", "busiest_node",
           "closeness_terciles", "tercile_ranges", "draw_prototype_grid", "draw_pose_arrows",
           "draw_closeness_colourbar", "draw_prototype_bars", "camera_index"]

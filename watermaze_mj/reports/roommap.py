"""A top-down map of the room for figures: walls, the coloured panels, the platform outline.

Drawn with matplotlib in room coordinates (metres, x east, y north, origin at
the south-west corner), equal aspect, so figures can plot poses over it.
Shared by the SOFM figures and the trial videos.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from perception.colours import COLOUR_TABLE

from ..config import Config
from ..world import WALL_THICKNESS, panel_layout

if TYPE_CHECKING:  # matplotlib is imported by the drawing functions when they run (0.4 s)
    from matplotlib.axes import Axes

PANEL_RGB = {c.name: c.material_rgb for c in COLOUR_TABLE}
"""Colour name -> the panel material's RGB in [0, 1]."""

WALL_COLOUR = "0.35"
GRID_COLOUR = "0.9"
PANEL_LINE_PT = 5.0  # panel strip thickness, points
MARGIN = 0.3  # m of white around the walls


def draw_room(ax: Axes, cfg: Config, grid: bool = True) -> Axes:
    """Draw the room of ``cfg`` on ``ax``: walls, the panels in their colours, the platform dashed.

    A light one-metre grid (as the paper's Fig. 1) when ``grid``. Sets the
    limits to the room plus a margin, equal aspect, axes labelled in metres.
    Returns ``ax``.
    """
    W, D = cfg.room.width, cfg.room.depth
    if grid:
        _draw_grid(ax, W, D)
    _draw_walls(ax, W, D)
    _draw_panels(ax, cfg)
    _draw_platform(ax, cfg)
    pad = WALL_THICKNESS + MARGIN
    ax.set_xlim(-pad, W + pad)
    ax.set_ylim(-pad, D + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return ax


def _draw_grid(ax: Axes, W: float, D: float) -> None:
    for x in np.arange(1.0, W):
        ax.plot([x, x], [0, D], color=GRID_COLOUR, lw=0.6, zorder=0)
    for y in np.arange(1.0, D):
        ax.plot([0, W], [y, y], color=GRID_COLOUR, lw=0.6, zorder=0)


def _draw_walls(ax: Axes, W: float, D: float) -> None:
    """The walls as a grey frame of the walls' thickness around the floor."""
    from matplotlib.patches import Rectangle

    t = WALL_THICKNESS
    frame = [(-t, -t, W + 2 * t, t), (-t, D, W + 2 * t, t), (-t, 0, t, D), (W, 0, t, D)]
    for x, y, w, h in frame:
        ax.add_patch(Rectangle((x, y), w, h, facecolor=WALL_COLOUR, edgecolor="none", zorder=1))


def _draw_panels(ax: Axes, cfg: Config) -> None:
    """Each panel as a thick strip along its wall's inner face, in its colour."""
    for p in panel_layout(cfg):
        (cx, cy), (ax_, ay), half = p.centre, p.along, p.width / 2
        ax.plot([cx - ax_ * half, cx + ax_ * half], [cy - ay * half, cy + ay * half],
                color=PANEL_RGB[p.colour], lw=PANEL_LINE_PT, solid_capstyle="butt", zorder=2)


def _draw_platform(ax: Axes, cfg: Config) -> None:
    from matplotlib.patches import Circle

    pl = cfg.platform
    ax.add_patch(Circle((pl.x, pl.y), pl.radius, fill=False, linestyle="--", edgecolor="0.2", lw=1.2, zorder=2))

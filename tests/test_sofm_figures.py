"""Figs. 4 and 7 (watermaze_mj/reports/sofm_figures.py): the closeness colours cannot be mistaken for the
panels' colours, which the same figure draws (the room's panels, the prototype's bars)."""

import itertools

import numpy as np
import pytest

from perception.colours import COLOUR_TABLE
from perception.sofm import SOFM
from watermaze_mj import Config
from watermaze_mj.reports.roommap import PANEL_RGB
from watermaze_mj.reports.sofm_figures import (BIN_RGB, TERCILE_COLOURS, closeness_terciles, draw_node_figure,
                                               node_figure, tercile_ranges)

PANELS = {tuple(rgb) for rgb in [c.material_rgb for c in COLOUR_TABLE] + list(PANEL_RGB.values()) + BIN_RGB}
MIN_RGB_DISTANCE = 0.4  # Euclidean, RGB in [0, 1]


def test_closeness_colours_are_far_from_every_panel_colour_and_from_each_other():
    assert len(PANELS) == 4
    for shade, panel in itertools.product(TERCILE_COLOURS, PANELS):
        assert np.linalg.norm(np.subtract(shade, panel)) > MIN_RGB_DISTANCE, (shade, panel)
    for a, b in itertools.combinations(TERCILE_COLOURS, 2):
        assert np.linalg.norm(np.subtract(a, b)) > 0.3, (a, b)
    levels = [np.mean(c) for c in TERCILE_COLOURS]
    assert levels == sorted(levels), "the closer third is the darker"
    assert all(max(c) - min(c) < 1e-9 for c in TERCILE_COLOURS), "greys"


def hand_made(n=600, seed=0):
    """A 2 x 2 map of hand-set prototypes, n poses in the room with vectors near them."""
    cfg = Config.default()
    rng = np.random.default_rng(seed)
    weights = rng.uniform(0, 40, (2, 2, 54))
    som = SOFM.from_weights(weights)
    poses = np.column_stack([rng.uniform(0.5, cfg.room.width - 0.5, n), rng.uniform(0.5, cfg.room.depth - 0.5, n),
                             rng.uniform(-np.pi, np.pi, n)])
    vectors = weights.reshape(4, 54)[rng.integers(0, 4, n)] + rng.normal(0, 4, (n, 54))
    return cfg, som, poses, vectors


def rgb_of(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].astype(int)


def test_the_arrows_are_drawn_in_the_closeness_colours_and_the_floor_holds_no_panel_colour():
    from matplotlib.quiver import Quiver

    cfg, som, poses, vectors = hand_made()
    fig, node = draw_node_figure(cfg, som, poses, vectors)
    room_ax, _, bar_ax = fig.axes
    quivers = [c for c in room_ax.collections if isinstance(c, Quiver)]
    assert len(quivers) == 3
    drawn = {tuple(np.round(q.get_facecolor()[0][:3], 6)) for q in quivers if len(q.get_offsets())}
    assert drawn == {tuple(c) for c in TERCILE_COLOURS}
    assert [t.get_text().split("\n")[0] for t in bar_ax.get_xticklabels()] == [
        "closest third", "middle third", "farthest third"]
    # the pixels of the floor (30 cm inside the walls, clear of the panels' strips): white, grey lines, grey arrows
    rgb = rgb_of(fig)
    h = rgb.shape[0]
    (x0, y0), (x1, y1) = room_ax.transData.transform([(0.3, 0.3), (cfg.room.width - 0.3, cfg.room.depth - 0.3)])
    floor = rgb[int(h - y1) + 1:int(h - y0), int(x0) + 1:int(x1)]
    chroma = floor.max(axis=2) - floor.min(axis=2)
    assert chroma.max() <= 2, "a coloured pixel on the floor"
    assert (floor.max(axis=2) < 40).sum() > 100, "the closest third's arrows are drawn (dark)"


def test_the_colour_bar_gives_each_third_its_range_of_distances():
    distances = np.array([5.0, 1, 3, 2, 4, 6])
    tercile = closeness_terciles(distances)
    assert tercile_ranges(distances, tercile) == [(1.0, 2.0), (3.0, 4.0), (5.0, 6.0)]
    assert tercile_ranges(distances[:1], closeness_terciles(distances[:1])) == [(5.0, 5.0), None, None]
    cfg, som, poses, vectors = hand_made()
    winners = som.winner(vectors)
    winners[winners == 3] = 2  # node 3 left empty
    fig, node = draw_node_figure(cfg, som, poses, vectors, node=3, winners=winners)
    labels = [t.get_text() for t in fig.axes[2].get_xticklabels()]
    assert node == 3 and labels == ["closest third\nnone", "middle third\nnone", "farthest third\nnone"]


@pytest.mark.parametrize("node", [None, 1])
def test_node_figure_writes_the_png(tmp_path, node):
    cfg, som, poses, vectors = hand_made()
    path, drawn = node_figure(cfg, som, poses, vectors, tmp_path / "fig.png", node=node)
    assert path.stat().st_size > 0 and (node is None or drawn == node)

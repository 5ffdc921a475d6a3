"""How fdm-coord's settings were chosen, and why its coordinates do not form in 32 trials
(docs/navigation.md, "fdm-coord"), on the fast path (kinematic moves, analytic camera).

    python benchmarks/fdm_coordinates.py settings    # width x coord_lr x coord_lambda on seeds 100, 101
    python benchmarks/fdm_coordinates.py diagnose    # the defaults' coordinates day by day, seeds 0..3
    python benchmarks/fdm_coordinates.py views       # how far apart in the room views within a width lie

``settings``: the acquisition protocol (8 days of 4 trials from the release points,
experiments/protocols.py) of fdm-coord alone on seeds 100 and 101 (outside the study's
seeds), for each setting; the score is the mean moves over all 32 trials (lower is
better), printed with the coordinates' fit on the last day. Nothing of a reported
seed is tuned on.

``diagnose``: the same protocol with the defaults on seeds 0..3; after each day the
navigator's estimate (X, Y) at every pose of that day's trials (its view's cells, learning
off) against the true position: the least-squares slope of X on x and of Y on y (1 for a
coordinate system, 0 for none) and the rms error left once the mean offset is removed.

``views``: 20,000 random poses' 54-vectors (scaled by the image height); for the pairs of
views closer than a cell's width, their distance in the room and in heading: a cell covers
a place *and* a heading.

Not a test: minutes (settings ~4, diagnose ~1, views ~0.5 on 2 cores).
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np
from navigation.fdm import FDMCoordNavigator

from watermaze_mj import Config
from watermaze_mj.analytic import AnalyticCamera
from watermaze_mj.experiments import protocols
from watermaze_mj.experiments.maps import train_sofm
from watermaze_mj.maze import FAST

DAYS, TRIALS = 8, 4
WIDTHS, RATES, LAMBDAS = (0.3, 0.6), (0.1, 0.3, 1.0), (0.9, 1.0)


def acquisition(cfg: Config, seed: int, nav_kw: dict, each_day=None) -> list[int]:
    """The moves of fdm-coord's 32 acquisition trials on ``seed`` (``each_day(day, nav, episodes)`` after each day)."""
    som = train_sofm(cfg, seed, FAST.camera)
    run = protocols._Runner(cfg, som, FAST, seed, protocols.PROTOCOLS.index("acquisition"))
    nav = FDMCoordNavigator(som.n_nodes, **nav_kw)
    where, moves = protocols.release_points(cfg), []
    try:
        for d, day in enumerate(protocols.release_order(cfg, seed, DAYS, TRIALS)):
            eps = run.phase(cfg, {"fdm-coord": nav}, range(d * TRIALS, (d + 1) * TRIALS), streams=[0],
                            starts=[where[k] for k in day])["fdm-coord"]
            moves += [e.moves for e in eps]
            if each_day is not None:
                each_day(d, nav, eps)
    finally:
        run.close()
    return moves


def fit(cfg: Config, nav: FDMCoordNavigator, eps) -> tuple[float, float, float]:
    """(slope of X on x, slope of Y on y, rms error after the mean offset) at the poses of ``eps``."""
    poses = np.concatenate([e.poses for e in eps])
    vectors = AnalyticCamera(cfg).vectors(poses)
    learning, nav.learning = nav.learning, False
    est = np.array([nav.coordinates(nav.features(v)) for v in vectors])
    nav.learning = learning
    off = est - poses[:, :2]
    slopes = [np.polyfit(poses[:, k], est[:, k], 1)[0] for k in (0, 1)]
    return slopes[0], slopes[1], float(np.sqrt(((off - off.mean(0)) ** 2).sum(1).mean()))


def settings(cfg: Config) -> None:
    print("width  coord_lr  coord_lambda  mean moves (seeds 100, 101)  slope X, Y on the last day")
    for width, lr, lam in itertools.product(WIDTHS, RATES, LAMBDAS):
        kw = {"width": width, "coord_lr": lr, "coord_lambda": lam}
        scores, last = [], []
        for seed in (100, 101):
            def keep(d, nav, eps):
                if d == DAYS - 1:
                    last.append(fit(cfg, nav, eps)[:2])
            scores.append(np.mean(acquisition(cfg, seed, kw, keep)))
        print(f"{width:5.1f}  {lr:8.1f}  {lam:12.1f}  {np.mean(scores):27.1f}  "
              f"{np.mean([s[0] for s in last]):.2f}, {np.mean([s[1] for s in last]):.2f}")


def diagnose(cfg: Config) -> None:
    print("seed  day  moves of its 4 trials   cells  slope X  slope Y  rms error (m)  goal stored")
    for seed in range(4):
        def show(d, nav, eps):
            sx, sy, err = fit(cfg, nav, eps)
            print(f"{seed:4d}  {d + 1:3d}  {str([e.moves for e in eps]):22s}  {nav.n_cells:5d}  {sx:7.2f}  {sy:7.2f}  "
                  f"{err:13.2f}  {'yes' if nav.has_goal else 'no'}")
        acquisition(cfg, seed, {}, show)


def views(cfg: Config) -> None:
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(0)
    n = 20_000
    poses = np.c_[rng.uniform(0.5, cfg.room.width - 0.5, n), rng.uniform(0.5, cfg.room.depth - 0.5, n),
                  rng.uniform(-np.pi, np.pi, n)]
    tree = cKDTree(AnalyticCamera(cfg).vectors(poses) / cfg.cameras.height_px)
    print("width  pairs within it  room distance median / 90th pct (m)  heading difference median / 90th (deg)")
    for width in (0.3, 0.6, 1.0):
        pairs = tree.query_pairs(width, output_type="ndarray")
        room = np.hypot(*(poses[pairs[:, 0], :2] - poses[pairs[:, 1], :2]).T)
        turn = np.degrees(np.abs(np.angle(np.exp(1j * (poses[pairs[:, 0], 2] - poses[pairs[:, 1], 2])))))
        print(f"{width:5.1f}  {len(pairs) / (n * (n - 1) / 2):15.2%}  {np.median(room):19.2f} / {np.percentile(room, 90):.2f}"
              f"  {np.median(turn):26.0f} / {np.percentile(turn, 90):.0f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("settings", "diagnose", "views"))
    what = ap.parse_args().what
    {"settings": settings, "diagnose": diagnose, "views": views}[what](Config.default())


if __name__ == "__main__":
    main()

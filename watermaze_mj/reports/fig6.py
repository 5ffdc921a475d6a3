"""Fig. 6 (moves per episode against log10 training size) and the paper's three claims.

Input: the rows of ``fig6.csv`` (one per method, training size and seed).
Across seeds the band is the 95 % t-interval of the seed means; with one
seed it is that seed's interval over episodes (``ci_low``, ``ci_high``).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import io
from .intervals import t_half_width

PAPER_UNTRAINED = {"graph": 36.2, "td": 36.4}
COLUMNS = ("method", "training_size", "seed", "mean_moves", "success_rate", "episodes", "ci_low", "ci_high")
COLOURS = {"graph": "#1f77b4", "td": "#d62728", "hybrid": "#2ca02c"}
UNTRAINED_TOLERANCE = 0.10  # "about 36": within 10 % of the paper's value


@dataclass(frozen=True)
class Point:
    method: str
    size: int
    mean: float
    low: float
    high: float
    seeds: int


def write_fig6_csv(path: Path, rows: list[dict]) -> None:
    rows = sorted(rows, key=lambda r: (r["method"], r["training_size"], r["seed"]))
    io.write_csv(path, COLUMNS, ([f"{r[k]:.6g}" if isinstance(r[k], float) else "" if r[k] is None else r[k]
                                  for k in COLUMNS] for r in rows))


STRATEGY_COLUMNS = ("method", "training_size", "seed", "strategy", "share", "episodes")


def write_strategies_csv(path: Path, rows: list[dict]) -> None:
    """One row per (method, size, seed, strategy): the share of the classified test episodes."""
    rows = sorted((r for r in rows if "strategies" in r), key=lambda r: (r["method"], r["training_size"], r["seed"]))
    io.write_csv(path, STRATEGY_COLUMNS, ([r["method"], r["training_size"], r["seed"], name, f"{share:.6g}",
                                           r["strategy_episodes"]] for r in rows for name, share in r["strategies"].items()))


def strategy_shares(rows: list[dict]) -> dict[tuple[str, int], dict[str, float]]:
    """Mean share of each strategy per (method, training size), across seeds."""
    groups: dict = {}
    for r in rows:
        if "strategies" in r:
            groups.setdefault((r["method"], r["training_size"]), []).append(r["strategies"])
    return {k: {s: float(np.mean([v[s] for v in vs])) for s in vs[0]} for k, vs in sorted(groups.items())}


def hybrid_check(points: dict[tuple[str, int], Point]) -> list[tuple[int, str, str]]:
    """Per training size: is the hybrid at or below the better of graph and TD, within the intervals?
    (held: its mean is lower, or its interval reaches the better one's)."""
    out = []
    for (m, s), h in sorted(points.items(), key=lambda kv: kv[0][1]):
        if m != "hybrid" or ("graph", s) not in points or ("td", s) not in points:
            continue
        g, t = points[("graph", s)], points[("td", s)]
        best_name, best = ("graph", g) if g.mean <= t.mean else ("TD", t)
        ok = h.mean <= best.mean or h.low <= best.high
        out.append((s, "held" if ok else "not held", f"hybrid {_fmt(h)}, better: {best_name} {_fmt(best)}"))
    return out


def read_fig6_csv(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return [{"method": r["method"], "training_size": int(r["training_size"]), "seed": int(r["seed"]),
                 "mean_moves": float(r["mean_moves"]), "success_rate": float(r["success_rate"]),
                 "episodes": int(r["episodes"]), "ci_low": _number(r["ci_low"]), "ci_high": _number(r["ci_high"])}
                for r in csv.DictReader(fh)]


def _number(text: str) -> float | None:
    return None if text == "" else float(text)


def aggregate(rows: list[dict], max_moves: int = 50) -> dict[tuple[str, int], Point]:
    """One point per (method, training size), across seeds; intervals within 0..``max_moves``
    (NaN where absent: one seed of one episode)."""
    groups: dict[tuple[str, int], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["method"], r["training_size"]), []).append(r)
    points = {}
    for (method, size), rs in groups.items():
        means = np.array([r["mean_moves"] for r in rs])
        if len(rs) == 1:
            low, high = (math.nan if v is None else v for v in (rs[0]["ci_low"], rs[0]["ci_high"]))
        else:
            half = t_half_width(means)
            low, high = max(means.mean() - half, 0.0), min(means.mean() + half, float(max_moves))
        points[(method, size)] = Point(method, size, float(means.mean()), float(low), float(high), len(rs))
    return points


def plot_fig6(points: dict[tuple[str, int], Point], path: Path, title: str = "") -> None:
    """Mean moves per episode vs log10(training size + 1 for 0), a 95 % band per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=120)
    for method in sorted({m for m, _ in points} - {"random", "oracle"}):
        pts = sorted((p for (m, _), p in points.items() if m == method), key=lambda p: p.size)
        x = np.array([_logx(p.size) for p in pts])
        ax.plot(x, [p.mean for p in pts], "o-", color=COLOURS.get(method), label=_label(method))
        ax.fill_between(x, [p.low for p in pts], [p.high for p in pts], color=COLOURS.get(method), alpha=0.2)
    for method, style in (("random", ":"), ("oracle", "--")):
        if (method, 0) in points:
            p = points[(method, 0)]
            ax.axhline(p.mean, color="grey", ls=style, lw=1, label=f"{method} ({p.mean:.1f})")
    for method, value in PAPER_UNTRAINED.items():
        ax.plot([0], [value], marker="x", ms=9, color=COLOURS[method], ls="none", label=f"paper, {method} untrained ({value})")
    ax.set_xlabel("log10(training data size)  (0 samples drawn at 0)")
    ax.set_ylabel("moves per episode (failures count 50)")
    ax.set_ylim(0, 52)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _logx(size: int) -> float:
    return 0.0 if size <= 0 else math.log10(size)


def _label(method: str) -> str:
    return {"graph": "graph search", "td": "TD learning", "hybrid": "hybrid (graph + TD)"}.get(method, method)


# --------------------------------------------------------------------------- the paper's claims


@dataclass(frozen=True)
class Claim:
    text: str
    held: str  # "held", "not held", "not distinguishable", "not measured"
    evidence: str


def _fmt(p: Point) -> str:
    return f"{p.mean:.1f} [{p.low:.1f}, {p.high:.1f}]"


def _compare(a: Point, b: Point) -> str:
    """'a' if a is better (fewer moves) with separate intervals, 'b' likewise, else 'tie'."""
    if a.high < b.low:
        return "a"
    if b.high < a.low:
        return "b"
    return "tie"


def claims(points: dict[tuple[str, int], Point]) -> list[Claim]:
    """The three claims of the paper's Section V.A, judged on our points."""
    out = []
    g0, t0 = points.get(("graph", 0)), points.get(("td", 0))
    if g0 and t0:
        ok = all(abs(p.mean - PAPER_UNTRAINED[m]) <= UNTRAINED_TOLERANCE * PAPER_UNTRAINED[m] for m, p in
                 (("graph", g0), ("td", t0)))
        out.append(Claim("With no training both give about 36 moves (paper: 36.2 graph, 36.4 TD).",
                         "held" if ok else "not held",
                         f"graph {_fmt(g0)}, TD {_fmt(t0)}; rule: each within {UNTRAINED_TOLERANCE:.0%} of the paper's value"))
    g1, t1 = points.get(("graph", 1000)), points.get(("td", 1000))
    if g1 and t1:
        c = _compare(g1, t1)
        out.append(Claim("With about 1000 samples the graph search does considerably better than TD.",
                         {"a": "held", "b": "not held", "tie": "not distinguishable"}[c],
                         f"at 1000: graph {_fmt(g1)}, TD {_fmt(t1)}; rule: 95 % intervals apart"))
    else:
        out.append(Claim("With about 1000 samples the graph search does considerably better than TD.", "not measured", ""))
    big = sorted(s for (m, s) in points if m == "td" and s >= 10_000 and ("graph", s) in points)
    if big:
        verdicts = {s: _compare(points[("td", s)], points[("graph", s)]) for s in big}
        held = all(v == "a" for v in verdicts.values())
        lost = any(v == "b" for v in verdicts.values())
        ev = "; ".join(f"at {s}: TD {_fmt(points[('td', s)])}, graph {_fmt(points[('graph', s)])}" for s in big)
        out.append(Claim("From about 10,000 samples TD outperforms the graph search.",
                         "held" if held else ("not held" if lost else "not distinguishable"),
                         ev + "; rule: TD better with 95 % intervals apart at every size >= 10,000"))
    else:
        out.append(Claim("From about 10,000 samples TD outperforms the graph search.", "not measured",
                         "no training size >= 10,000 in this run"))
    return out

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
from .. import methods as registry
from .intervals import ALPHA, difference_p, equivalence_p, format_p, holm, seeds_for_power, t_half_width

PAPER_UNTRAINED = {"graph": 36.2, "td": 36.4}
PAPER_RANDOM_LIKE = 36.3
"""The paper's untrained navigators, about the level of a random policy in its room."""
COLUMNS = ("method", "training_size", "seed", "mean_moves", "success_rate", "episodes", "ci_low", "ci_high")
COLOURS = registry.colours
"""Each registered method's colour (watermaze_mj/methods.py)."""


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


MDP_TARGETS = {3000: 20.0, 100_000: 12.0}
"""The mdp navigator's targets beyond "at or below the best of the others": mean moves at these sizes."""


def mdp_check(points: dict[tuple[str, int], Point], rows: list[dict]) -> list[tuple[int, str, str]]:
    """Per training size: is the mdp navigator at or below the best of graph, TD and hybrid (the lowest
    mean)? With 2+ seeds on the paired per-seed difference to the best: held when its mean is at or below
    0, not held when the paired t-test puts it above 0 (p < 0.05), not distinguishable when it is above 0
    by less than the test can tell; with one seed the same on the means, the per-episode intervals
    standing in for the test (apart: not held). At :data:`MDP_TARGETS`' sizes its mean must also meet the
    target (missed: not held)."""
    out = []
    for (m, s), pt in sorted(points.items(), key=lambda kv: kv[0][1]):
        if m != "mdp":
            continue
        others = [(o, points[(o, s)]) for o in ("graph", "td", "hybrid") if (o, s) in points]
        if not others:
            continue
        name, best = min(others, key=lambda kv: kv[1].mean)
        d = differences(rows, ("mdp", s), (name, s)) if rows else np.empty(0)
        if len(d) >= 2:
            p = difference_p(d)
            above, worse = d.mean() > 0, d.mean() > 0 and p < ALPHA
            ev = f"mdp - {name}: {paired_of(d).text()}, p {format_p(p)}"
        else:
            above, worse = pt.mean > best.mean, pt.low > best.high
            ev = f"mdp {_fmt(pt)}, best: {name} {_fmt(best)} (one seed: per-episode intervals)"
        verdict = "not held" if worse else "not distinguishable" if above else "held"
        target = MDP_TARGETS.get(s)
        if target is not None:
            ev += f"; target <= {target:g}: {pt.mean:.1f}"
            if pt.mean > target:
                verdict = "not held"
        out.append((s, verdict, ev))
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


ZERO_GAP = 1.0
"""Decades between the 0 slot and the smallest positive training size on Fig. 6's x axis."""


@dataclass(frozen=True)
class SizeAxis:
    """Training sizes on a log10 x axis with the 0 samples point set apart: a slot :data:`ZERO_GAP`
    decades left of the smallest positive size, behind a break in the axis. Ticks: the 0 slot and
    each power of ten from the smallest to the largest size present (labelled 10, 100, 1k, ...);
    the other sizes present get unlabelled minor ticks."""

    sizes: tuple[int, ...]

    @classmethod
    def of(cls, sizes) -> "SizeAxis":
        return cls(tuple(sorted(set(int(s) for s in sizes))))

    @property
    def positive(self) -> tuple[int, ...]:
        return tuple(s for s in self.sizes if s > 0)

    @property
    def zero(self) -> float:
        """The x of 0 samples."""
        return math.log10(self.positive[0]) - ZERO_GAP if self.positive else 0.0

    def x(self, size: int) -> float:
        return self.zero if size <= 0 else math.log10(size)

    def major(self) -> list[int]:
        """The sizes ticked and labelled: 0, then the powers of ten the sizes present span."""
        pos = self.positive
        if not pos:
            return [0]
        lo, hi = math.floor(math.log10(pos[0])), math.ceil(math.log10(pos[-1]) - 1e-9)
        return [0] + [10 ** k for k in range(lo, hi + 1)]

    def draw(self, ax, label: str | None = None) -> None:
        """Ticks, labels, limits and the break marks of ``ax``'s x axis."""
        from matplotlib.transforms import blended_transform_factory

        major = self.major()
        ax.set_xticks([self.x(s) for s in major], [size_label(s) for s in major])
        ax.set_xticks([self.x(s) for s in self.positive if s not in major], minor=True)
        top = self.x(max(major))
        ax.set_xlim(self.zero - 0.45, top + 0.3)
        if self.positive:  # the break: two slashes on the x axis, a faint band up the plot
            cut = self.zero + ZERO_GAP / 2
            ax.axvspan(cut - 0.06, cut + 0.06, color="white", zorder=0.5)
            ax.axvline(cut, color="0.85", lw=0.8, zorder=0.6)
            tr = blended_transform_factory(ax.transData, ax.transAxes)
            for dx in (-0.05, 0.05):
                ax.plot([cut + dx - 0.04, cut + dx + 0.04], [-0.02, 0.02], transform=tr, color="k", lw=1,
                        clip_on=False, zorder=5)
        if label is not None:
            ax.set_xlabel(label)


def size_label(n: int) -> str:
    """A training size as a tick label: 0, 10, 300, 1k, 30k, 1M."""
    for unit, name in ((1_000_000, "M"), (1_000, "k")):
        if n >= unit and n % unit == 0:
            return f"{n // unit}{name}"
    return f"{n:,}"


def draw_line(ax, axis: SizeAxis, pts: list[Point], colour, shift: float = 0.0, **kw) -> np.ndarray:
    """``pts``' means as a line on ``axis`` (shifted ``shift`` decades): solid between positive sizes,
    dotted across the break to the 0 slot; returns the points' x."""
    x = np.array([axis.x(p.size) + shift for p in pts])
    mean = np.array([p.mean for p in pts])
    pos = np.array([p.size > 0 for p in pts])
    ax.plot(x[pos], mean[pos], "-", color=colour, **kw)
    if pos.any() and not pos.all():
        first = int(np.argmax(pos))
        ax.plot(x[[first - 1, first]], mean[[first - 1, first]], ":", color=colour, **{**kw, "label": None})
    return x


DODGE = 0.045
"""Decades between neighbouring methods' points at one training size (their error bars stay apart)."""


def fig6_figure(points: dict[tuple[str, int], Point], cfg, title: str = ""):
    """Fig. 6 as a :class:`matplotlib.figure.Figure`: mean moves per episode against the training size
    (:class:`SizeAxis`), each method's 95 % interval as an error bar, the methods set a little apart
    along x (:data:`DODGE`) so that no bar hides another, with a light band; the y axis runs to
    ``cfg.episode.max_moves`` (what a failure counts), the x label names ``cfg.sofm``'s map size."""
    from matplotlib.figure import Figure

    max_moves = cfg.episode.max_moves
    axis = SizeAxis.of(s for _, s in points)
    fig = Figure(figsize=(8.6, 4.2), dpi=120, layout="tight")
    ax = fig.add_subplot()
    learners = sorted({m for m, _ in points} - set(registry.BASELINES), key=lambda m: (registry.order_key(m), m))
    for k, method in enumerate(learners):
        pts = sorted((p for (m, _), p in points.items() if m == method), key=lambda p: p.size)
        colour = COLOURS.get(method)
        x = draw_line(ax, axis, pts, colour, (k - (len(learners) - 1) / 2) * DODGE, lw=1.4)
        mean = np.array([p.mean for p in pts])
        low, high = np.array([p.low for p in pts]), np.array([p.high for p in pts])
        pos = np.array([p.size > 0 for p in pts])
        if pos.sum() > 1:
            ax.fill_between(x[pos], low[pos], high[pos], color=colour, alpha=0.07, lw=0)
        err = np.vstack([mean - low, high - mean])
        ax.errorbar(x, mean, yerr=np.where(np.isfinite(err), err, 0.0), fmt="o", ms=4, color=colour, capsize=2.5,
                    elinewidth=1.1, label=_label(method))
    for method, style in zip(registry.BASELINES, (":", "--")):
        if (method, 0) in points:
            p = points[(method, 0)]
            ax.axhline(p.mean, color="grey", ls=style, lw=1, label=f"{method} ({p.mean:.1f})")
    for method, value in PAPER_UNTRAINED.items():
        ax.plot([axis.zero], [value], marker="x", ms=9, color=COLOURS[method], ls="none",
                label=f"paper, {method} untrained ({value})")
    axis.draw(ax, f"training size (samples, log scale; 0 set apart); SOFM {cfg.sofm.rows} x {cfg.sofm.cols}")
    ax.set_ylabel(f"moves per episode (a failure counts {max_moves})")
    ax.set_ylim(0, max_moves + 2)
    ax.grid(alpha=0.3)
    ax.grid(False, axis="x", which="minor")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)  # beside: it hides no point
    if title:
        ax.set_title(title, fontsize=9)
    return fig


def plot_fig6(points: dict[tuple[str, int], Point], path: Path, cfg, title: str = ""):
    """Write :func:`fig6_figure` to ``path`` (atomically); returns the figure."""
    fig = fig6_figure(points, cfg, title)
    io.save_figure(fig, path)
    return fig


def _label(method: str) -> str:
    return registry.label(method)


# --------------------------------------------------------------------------- the paper's claims


@dataclass(frozen=True)
class Claim:
    text: str
    held: str  # "held", "not held", "not distinguishable", "not measured"
    evidence: str
    comparisons: tuple = ()  # one dict per size and pair of methods (:func:`claims`), in order


def _fmt(p: Point) -> str:
    return f"{p.mean:.1f} [{p.low:.1f}, {p.high:.1f}]"


def _compare(a: Point, b: Point) -> str:
    """'a' if a is better (fewer moves) with separate intervals, 'b' likewise, else 'tie'."""
    if a.high < b.low:
        return "a"
    if b.high < a.low:
        return "b"
    return "tie"


@dataclass(frozen=True)
class Paired:
    """The per-seed difference ``a - b`` of mean moves (same seeds, same test starts): its mean, 95 %
    t-interval over the seeds (None with one seed) and the number of seeds."""

    mean: float
    low: float | None
    high: float | None
    seeds: int

    def text(self) -> str:
        if self.low is None:
            return f"{self.mean:+.1f} (1 seed)"
        return f"{self.mean:+.1f} [{self.low:+.1f}, {self.high:+.1f}] ({self.seeds} seeds)"


def differences(rows: list[dict], a: tuple[str, int], b: tuple[str, int]) -> np.ndarray:
    """The per-seed differences ``a - b`` (method, training size) of mean moves, over the seeds both were
    run for, in seed order."""
    def by_seed(key):
        return {r["seed"]: r["mean_moves"] for r in rows if (r["method"], r["training_size"]) == key}

    ma, mb = by_seed(a), by_seed(b)
    return np.array([ma[s] - mb[s] for s in sorted(set(ma) & set(mb))], np.float64)


def paired(rows: list[dict], a: tuple[str, int], b: tuple[str, int]) -> Paired | None:
    """``a - b`` (method, training size) over the seeds both were run for; None if none."""
    return paired_of(differences(rows, a, b))


def paired_of(d: np.ndarray) -> Paired | None:
    """The mean of per-seed differences ``d`` with its 95 % t-interval; None if there are none."""
    if not len(d):
        return None
    if len(d) < 2:
        return Paired(float(d.mean()), None, None, 1)
    half = float(t_half_width(d))
    return Paired(float(d.mean()), float(d.mean() - half), float(d.mean() + half), len(d))


EQUIVALENCE_MARGIN = 1.0
"""Moves: "performs like the random policy" is equivalence within this margin (two one-sided tests)."""

CLAIM_RULES = (
    "Each claim is judged at each of its training sizes on paired per-seed differences (the same seed's map, "
    "data and test starts for both methods). \"Considerably better\" and \"outperforms\": the two-sided paired "
    "t-test; held when p < 0.05 with the difference on the claimed side, not held when p < 0.05 on the other "
    "side, not distinguishable otherwise. \"Performs like the random policy\": two one-sided t-tests (TOST) of "
    f"equivalence within +-{EQUIVALENCE_MARGIN:g} move; held when p < 0.05, not held when the paired t-test "
    "shows a difference (p < 0.05), not distinguishable when neither. The p-values of a claim's comparisons "
    "(its two navigators for claim 1, its sizes for claim 3) are adjusted by Holm's method. A claim holds when "
    "every comparison holds and fails when one fails. Seeds for 80 % power: how many seeds the comparison's "
    "test would need to reach p < 0.05 four times in five if the effect and the per-seed spread were those "
    "observed (none: out of reach, e.g. an effect of 0, or one beyond the margin). With one seed the "
    "per-episode 95 % intervals decide instead: apart, or overlapping.")

_VERDICT = {"a": "held", "b": "not held", "tie": "not distinguishable"}


def _comparisons(rows: list[dict], points: dict, pairs: list[tuple[tuple[str, int], tuple[str, int]]],
                 kind: str) -> list[dict]:
    """One claim's comparisons (``a`` against ``b`` for each pair), judged by :data:`CLAIM_RULES`:
    ``kind`` "better" (a claimed to need fewer moves) or "like" (a claimed equivalent to b)."""
    out = []
    for a, b in pairs:
        d = differences(rows, a, b) if rows else np.empty(0)
        c = {"size": a[1], "a": a[0], "b": b[0], "kind": kind, "seeds": int(len(d))}
        if len(d) >= 2:
            pd = paired_of(d)
            c.update(mean=pd.mean, low=pd.low, high=pd.high, sd=float(d.std(ddof=1)),
                     p_difference=difference_p(d),
                     p_equivalence=equivalence_p(d, EQUIVALENCE_MARGIN) if kind == "like" else None)
        else:
            pa, pb = points[a], points[b]
            c.update(mean=pa.mean - pb.mean, low=None, high=None, sd=None, p_difference=None, p_equivalence=None,
                     one_seed=_compare(pa, pb), evidence=f"{a[0]} {_fmt(pa)}, {b[0]} {_fmt(pb)} "
                                                         "(one seed: per-episode intervals)")
        out.append(c)
    tested = [c for c in out if c["p_difference"] is not None]
    for key in ("p_difference", "p_equivalence"):
        if tested and tested[0][key] is not None:
            for c, adjusted in zip(tested, holm([c[key] for c in tested])):
                c[key + "_holm"] = adjusted
    for c in out:
        if c["p_difference"] is None:
            v = _VERDICT[c.pop("one_seed")]
            c["verdict"] = ("held" if v == "not distinguishable" else "not held") if kind == "like" else v
            c["seeds_for_power"] = None
            continue
        different = c["p_difference_holm"] < ALPHA
        if kind == "like":
            c["verdict"] = ("held" if c["p_equivalence_holm"] < ALPHA else
                            "not held" if different else "not distinguishable")
            c["seeds_for_power"] = seeds_for_power("equivalence", c["mean"], c["sd"], EQUIVALENCE_MARGIN)
            test = f"TOST p {format_p(c['p_equivalence'])} (Holm {format_p(c['p_equivalence_holm'])})"
        else:
            c["verdict"] = ("not distinguishable" if not different else "held" if c["mean"] < 0 else "not held")
            c["seeds_for_power"] = seeds_for_power("difference", c["mean"], c["sd"])
            test = f"p {format_p(c['p_difference'])} (Holm {format_p(c['p_difference_holm'])})"
        c["evidence"] = (f"{c['a']} - {c['b']}: {c['mean']:+.1f} [{c['low']:+.1f}, {c['high']:+.1f}] "
                         f"({c['seeds']} seeds), {test}")
    return out


def _claim(text: str, comparisons: list[dict], label=lambda c: "") -> Claim:
    verdicts = [c["verdict"] for c in comparisons]
    held = ("held" if all(v == "held" for v in verdicts) else
            "not held" if "not held" in verdicts else "not distinguishable")
    return Claim(text, held, "; ".join(label(c) + c["evidence"] for c in comparisons), tuple(comparisons))


COMPARISON_COLUMNS = ("claim", "size", "a", "b", "test", "mean", "low", "high", "seeds", "p", "p_holm", "verdict",
                      "seeds_for_power")


def comparison_test(c: dict) -> tuple[str, float | None, float | None]:
    """(test, p, p after Holm) of one comparison of :func:`claims`: TOST for "like", the paired t-test for
    "better"; ("one seed", None, None) where one seed decided."""
    like = c["kind"] == "like"
    key = "p_equivalence" if like else "p_difference"
    if c.get(key) is None:
        return "one seed", None, None
    return (f"TOST +-{EQUIVALENCE_MARGIN:g}" if like else "paired t"), c[key], c[key + "_holm"]


def comparison_rows(claim_list: list[Claim]) -> list[list]:
    """Every comparison behind the claims as the cells of :data:`COMPARISON_COLUMNS` (one per claim,
    size and pair; p: the claim's test, TOST for "like", the paired t-test for "better"; p_holm: adjusted
    over the claim's comparisons; empty where one seed decided)."""
    def cell(v):
        return "" if v is None else f"{v:.6g}" if isinstance(v, float) else v

    out = []
    for k, claim in enumerate(claim_list):
        for c in claim.comparisons:
            test, p, p_holm = comparison_test(c)
            out.append([cell(v) for v in (k + 1, c["size"], c["a"], c["b"], test, c["mean"], c["low"], c["high"],
                                          c["seeds"], p, p_holm, c["verdict"], c["seeds_for_power"])])
    return out


def write_comparisons_csv(path: Path, claim_list: list[Claim]) -> None:
    io.write_csv(path, COMPARISON_COLUMNS, comparison_rows(claim_list))


UNTRAINED = "With no training both navigators perform like the random policy (the paper: 36.2 graph, 36.4 TD)."
AT_1000 = "With about 1000 samples the graph search does considerably better than TD."
FROM_10000 = "From about 10,000 samples TD outperforms the graph search."


def claims(points: dict[tuple[str, int], Point], rows: list[dict] | None = None, graph: str = "graph",
           td: str = "td") -> list[Claim]:
    """The three claims of the paper's Section V.A, judged on our results (:data:`CLAIM_RULES`) at each
    of their sizes; ``graph``, ``td``: the methods' names in ``rows`` and ``points`` (a reading's, in the
    sensitivity study)."""
    rows = rows or []
    out = []
    if all(k in points for k in ((graph, 0), (td, 0), ("random", 0))):
        pairs = [((m, 0), ("random", 0)) for m in (graph, td)]
        out.append(_claim(UNTRAINED, _comparisons(rows, points, pairs, "like")))
    else:
        out.append(Claim(UNTRAINED, "not measured", ""))
    if (graph, 1000) in points and (td, 1000) in points:
        out.append(_claim(AT_1000, _comparisons(rows, points, [((graph, 1000), (td, 1000))], "better"),
                          lambda c: "at 1000: "))
    else:
        out.append(Claim(AT_1000, "not measured", ""))
    big = sorted(s for (m, s) in points if m == td and s >= 10_000 and (graph, s) in points)
    if big:
        pairs = [((td, s), (graph, s)) for s in big]
        out.append(_claim(FROM_10000, _comparisons(rows, points, pairs, "better"), lambda c: f"at {c['size']:,}: "))
    else:
        out.append(Claim(FROM_10000, "not measured", "no training size >= 10,000 in this run"))
    return out

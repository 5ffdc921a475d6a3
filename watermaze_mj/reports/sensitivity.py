"""The sensitivity study's report: the reading x claim table, the small-multiples figure, the why."""

from __future__ import annotations

from itertools import combinations
from pathlib import Path

import numpy as np

from .. import io
from .fig6 import (COMPARISON_COLUMNS, EQUIVALENCE_MARGIN, PAPER_RANDOM_LIKE, Claim, Point, SizeAxis, comparison_rows, draw_line,
                   paired)
from .intervals import ALPHA, equivalence_p, format_p, interval

SHORT = {"held": "held", "not held": "NOT held", "not distinguishable": "n.d.", "not measured": "-"}


def plot_small_multiples(points: dict[tuple[str, int], Point], grid, path: Path, graph_name, td_name,
                         max_moves: int):
    """One panel per TD variant (lambda x test policy): TD and every graph reading, with 95 % bands, on
    Fig. 6's x axis (:class:`~watermaze_mj.reports.fig6.SizeAxis`: 0 set apart); y up to ``max_moves``
    (the config's ``episode.max_moves``, what a failure counts). Written atomically; returns the figure."""
    from matplotlib.figure import Figure  # noqa: PLC0415  (matplotlib: 0.4 s to import; figures import it when they run)

    variants = [(lam, p) for lam in grid.lambdas for p in grid.policies]
    cols = len(grid.policies)
    rows = len(grid.lambdas)
    fig = Figure(figsize=(4.2 * cols, 3.0 * rows), dpi=110, layout="tight")
    axes = fig.subplots(rows, cols, sharex=True, sharey=True, squeeze=False)
    colours = {"state": "#1f77b4", "state-action": "#17becf", "pseudo-count": "#9467bd"}
    rand = points.get(("random", 0))
    axis = SizeAxis.of(s for _, s in points)
    for ax, (lam, p) in zip(axes.flat, variants):
        for name, colour, label in ([(graph_name(g), colours.get(g, "k"), f"graph {g}") for g in grid.graph] +
                                    [(td_name(lam, p), "#d62728", "TD")]):
            pts = sorted((pt for (m, _), pt in points.items() if m == name), key=lambda pt: pt.size)
            if not pts:
                continue
            x = draw_line(ax, axis, pts, colour, marker="o", ms=3, label=label)
            band = [k for k, pt in enumerate(pts) if pt.size > 0]  # the band stops at the break; 0 gets a bar
            ax.fill_between(x[band], [pts[k].low for k in band], [pts[k].high for k in band], color=colour,
                            alpha=0.15)
            for k in (k for k, pt in enumerate(pts) if pt.size <= 0):
                ax.errorbar(x[k], pts[k].mean, yerr=[[pts[k].mean - pts[k].low], [pts[k].high - pts[k].mean]],
                            color=colour, capsize=2, elinewidth=1)
        if rand:
            ax.axhline(rand.mean, color="grey", ls=":", lw=1, label=f"random ({rand.mean:.1f})")
        ax.set_title(f"TD lambda {lam:g}, test policy {p}", fontsize=9)
        ax.set_ylim(0, max_moves + 2)
        axis.draw(ax)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("training size (log scale; 0 set apart)")
    for ax in axes[:, 0]:
        ax.set_ylabel(f"moves per episode (failure: {max_moves})")
    axes.flat[0].legend(fontsize=7, loc="lower left")
    io.save_figure(fig, path)
    return fig


def _mean(rows: list[dict], method: str, size: int, key: str) -> float | None:
    v = [r["diagnostics"][key] for r in rows if r["method"] == method and r["training_size"] == size
         and r.get("diagnostics", {}).get(key) is not None]
    return float(np.mean(v)) if v else None


def write_sensitivity_report(out: Path, table: list[dict], rows: list[dict], points, grid, seeds, backends,
                             sessions: list[dict], rules: str, graph_name, td_name, worlds: dict | None = None) -> Path:
    """``report.md``, ``claims.csv`` (one row per reading and claim) and ``comparisons.csv`` (one per
    reading and comparison, :func:`~watermaze_mj.reports.fig6.comparison_rows`) of the study; ``sessions``: the timings of each session that
    worked on it (``run.json``), this one last."""
    header = ["graph", "lambda", "lr", "test_policy", "claim", "verdict", "evidence"]
    io.write_csv(out / "claims.csv", header, ([t["graph"], t["lambda"], t["lr"], t["test_policy"], k + 1, c["held"],
                                               c["evidence"]] for t in table for k, c in enumerate(t["claims"])))
    io.write_csv(out / "comparisons.csv", header[:4] + list(COMPARISON_COLUMNS),
                 ([t["graph"], t["lambda"], t["lr"], t["test_policy"], *row] for t in table
                  for row in comparison_rows([Claim(**c) for c in t["claims"]])))
    lines = ["# Which readings of the paper decide graph vs TD", "",
             f"Fig. 6 at training sizes {', '.join(f'{s:,}' for s in grid.sizes)}, {grid.episodes} test episodes "
             f"per point, {len(seeds)} seeds ({seeds[0]}..{seeds[-1]}), {backends}. Each seed has its own SOFM, "
             "transitions and TD runs; within a seed every method and size meets the same test starts, so the "
             "methods are compared seed by seed.", "",
             "The claims: **1** with no training both navigators perform like the random policy; **2** with about "
             "1000 samples the graph does considerably better than TD; **3** from about 10,000 samples TD "
             "outperforms the graph.", "", rules, "",
             "![small multiples](sensitivity.png)", "",
             "| graph reading | TD lambda (lr) | TD test policy | claim 1 | claim 2 | claim 3 |",
             "|---|---|---|---|---|---|"]
    for k, t in enumerate(table):
        cells = [f"**{SHORT[c['held']]}**" for c in t["claims"]]
        default = " (defaults)" if k == 0 else ""
        lines.append(f"| {t['graph']}{default} | {t['lambda']:g} ({t['lr']:g}) | {t['test_policy']} | "
                     + " | ".join(cells) + " |")
    lines += ["", "Paired differences behind the verdicts (moves; negative: the first method needs fewer):", ""]
    for t in table:
        g, td = graph_name(t["graph"]), td_name(t["lambda"], t["test_policy"])
        ev = "; ".join(f"{k + 1}: {c['evidence']}" for k, c in enumerate(t["claims"]))
        lines.append(f"- {g} vs {td}: {ev}")
    lines += ["", "## Which reading decides each claim", ""] + deciders(table)
    if worlds and len(worlds) > 1:
        lines += world_section(out, worlds, graph_name(table[0]["graph"]), max(grid.sizes))
    elif grid.worlds:
        lines += ["", "## The two gaps: readings of the world", "",
                  f"Not run: the world readings ({', '.join(grid.worlds)}) run the default reading (state, lambda 0, "
                  "softmax), which this grid does not hold."]
    lines += ["", "## Why", ""] + _why(rows, grid, graph_name, td_name)
    lines += ["", "## Timings", "", "Wall time of each session that worked on this folder (a rerun resumes: it "
              "computes only what is missing).", "", "| session | tasks run | maps (s) | training + evaluation (s) | "
              "total (min) |", "|---|---|---|---|---|"]
    for k, x in enumerate(sessions):
        t, run = x.get("timings_s", {}), x.get("tasks_run")
        tasks = "?" if run is None else f"{run} of {x.get('tasks')}"
        lines.append(f"| {k + 1} | {tasks} | {t.get('maps', 0):.0f} | {t.get('training + evaluation', 0):.0f} | "
                     f"{x.get('minutes', 0):.1f} |")
    lines.append(f"| all | | | | {sum(x.get('minutes', 0) for x in sessions):.1f} |")
    return io.write_text(out / "report.md", "\n".join(lines) + "\n")


ABOUT_HALF = (0.5, 0.1)
"""The paper's "self transitions occur in about half of the sample transitions", read as a share within
0.1 of 0.5 (equivalence by two one-sided t-tests over the seeds, as "like random" is judged)."""
WORLD_COLUMNS = ("world", "seeds", "random", "random_low", "random_high", "random_minus_defaults",
                 "random_minus_defaults_low", "random_minus_defaults_high", "self_share", "self_share_low",
                 "self_share_high", "p_paper_level", "p_about_half", "claim_1", "claim_2", "claim_3")


def _per_seed(rows: list[dict], method: str, size: int, value) -> dict[int, float]:
    return {r["seed"]: v for r in rows if r["method"] == method and r["training_size"] == size
            and (v := value(r)) is not None}


def _interval(values) -> tuple[float, float, float]:
    """Mean and 95 % t-interval over the seeds (:func:`~watermaze_mj.reports.intervals.interval`)."""
    return interval(values)[:3]


def world_table(worlds: dict, graph: str, top: int) -> list[dict]:
    """Per world reading (the defaults first): the random policy's level and the self-transition share of
    the graph's training data (its largest size), 95 % t-intervals over the seeds, the level's paired
    per-seed difference to the defaults', and the three claims' verdicts under the default reading."""
    base = _per_seed(worlds["defaults"]["rows"], "random", 0, lambda r: r["mean_moves"])
    out = []
    for name, w in worlds.items():
        level = _per_seed(w["rows"], "random", 0, lambda r: r["mean_moves"])
        share = _per_seed(w["rows"], graph, top, lambda r: r.get("diagnostics", {}).get("training_self_share"))
        both = sorted(set(level) & set(base))
        mid, margin = ABOUT_HALF
        out.append({"world": name, "seeds": len(level), "random": _interval(level.values()),
                    "minus_defaults": _interval(level[s] - base[s] for s in both) if name != "defaults" else None,
                    "self_share": _interval(share.values()) if share else None,
                    "p_level": _tost([v - PAPER_RANDOM_LIKE for v in level.values()], EQUIVALENCE_MARGIN),
                    "p_half": _tost([v - mid for v in share.values()], margin),
                    "claims": [c["held"] for c in w["claims"]]})
    return out


def _tost(d: list[float], margin: float) -> float | None:
    """The p-value of equivalence within +-``margin`` of the per-seed values ``d`` (None under 2 seeds)."""
    return equivalence_p(np.asarray(d, np.float64), margin) if len(d) >= 2 else None


def world_section(out: Path, worlds: dict, graph: str, top: int) -> list[str]:
    """The world readings beside the defaults (``worlds.csv`` and the report's lines): which of them
    reproduces the paper's untrained level (36.2, 36.4: the random policy within +-1 move of their mean,
    TOST over the seeds) and its "about half" self-transitions (:data:`ABOUT_HALF`)."""
    table = world_table(worlds, graph, top)

    def cells(iv):
        return [f"{x:.4g}" for x in iv] if iv else ["", "", ""]

    def p(v):
        return "" if v is None else f"{v:.4g}"

    io.write_csv(out / "worlds.csv", WORLD_COLUMNS,
                 ([t["world"], t["seeds"], *cells(t["random"]), *cells(t["minus_defaults"]), *cells(t["self_share"]),
                   p(t["p_level"]), p(t["p_half"]), *t["claims"]] for t in table))

    def fmt(iv, pct=False, sign=False):
        if iv is None:
            return ""
        k, f = (100, ".0f") if pct else (1, "+.1f" if sign else ".1f")
        return f"{k * iv[0]:{f}} [{k * iv[1]:{f}}, {k * iv[2]:{f}}]" + (" %" if pct else "")

    mid, margin = ABOUT_HALF
    lines = ["", "## The two gaps: readings of the world", "",
             "The paper's untrained navigators needed 36.2 (graph) and 36.4 (TD) moves, about a random policy's; "
             '"self transitions occur in about half of the sample transitions". Each world reading below is the default '
             "reading (state, lambda 0, softmax) in a world that differs in one thing: `body`, the robot is on the "
             "platform when any part of its footprint is over it (`platform.detection`); `half-move`, a move is "
             "recorded as three transitions, the turn and each half of the drive (`graph.record`; "
             f"experiments/recording.py). Self-transitions: the share in the graph's training data at {top:,} "
             f'samples. The paper\'s level reproduced: the random policy within +-{EQUIVALENCE_MARGIN:g} move of '
             f"{PAPER_RANDOM_LIKE:g} (the mean of 36.2 and 36.4), by two one-sided t-tests over the seeds (p < "
             f'0.05); "about half": the share within {100 * margin:.0f} points of {100 * mid:.0f} %, the same way. '
             "95 % t-intervals over the seeds; the random level's difference to the defaults is paired by seed.", "",
             "| world | seeds | random policy | - defaults (paired) | self-transitions | claim 1 | claim 2 | claim 3 |",
             "|---|---|---|---|---|---|---|---|"]
    for t in table:
        lines.append(f"| {t['world']} | {t['seeds']} | {fmt(t['random'])} | {fmt(t['minus_defaults'], sign=True)} | "
                     f"{fmt(t['self_share'], pct=True)} | " + " | ".join(f"**{SHORT[c]}**" for c in t["claims"]) + " |")
    def named(key, value):
        hits = [f"**{t['world']}** ({value(t)}, p {format_p(t[key])})" for t in table if t[key] is not None and t[key] < ALPHA]
        return ", ".join(hits) if hits else "none of these readings"

    lines += ["", "- The paper's untrained level is reproduced under: "
              + named("p_level", lambda t: f"{t['random'][0]:.1f} moves") + ".",
              '- "About half" self-transitions under: '
              + named("p_half", lambda t: f"{100 * t['self_share'][0]:.0f} %") + "."]
    return lines


FACTORS = (("graph", "the graph's normalisation"), ("lambda", "TD's lambda"), ("test_policy", "TD's test policy"))
CLAIM_NAMES = ("untrained, both like random", "graph better at 1000", "TD better from 10,000")


def deciders(table: list[dict]) -> list[str]:
    """Per claim: its verdicts over the readings, and the fewest settings that decide them (every
    reading with the same values of those settings has the same verdict), with the verdict of each
    combination of their values."""
    out = []
    for k, name in enumerate(CLAIM_NAMES):
        verdicts = [t["claims"][k]["held"] for t in table]
        counts = ", ".join(f"{v} {verdicts.count(v)}" for v in dict.fromkeys(verdicts))
        line = f"- **{k + 1}** ({name}): {counts} of {len(table)} readings"
        if len(set(verdicts)) == 1:
            out.append(line + ": no reading of the grid changes it.")
            continue
        found = None
        for size in range(1, len(FACTORS) + 1):
            for combo in combinations(FACTORS, size):
                by_value: dict = {}
                for t, v in zip(table, verdicts):
                    by_value.setdefault(tuple(t[key] for key, _ in combo), set()).add(v)
                if all(len(vs) == 1 for vs in by_value.values()):
                    found = (combo, by_value)
                    break
            if found:
                break
        combo, by_value = found  # all three settings together always decide (one reading each)
        if len(combo) == len(FACTORS):
            usual = max(dict.fromkeys(verdicts), key=verdicts.count)
            where = "; ".join(f"{t['graph']}, lambda {t['lambda']:g}, {t['test_policy']}: {v}"
                              for t, v in zip(table, verdicts) if v != usual)
            out.append(line + f"; every setting plays a part; {usual} except {where}.")
            continue
        names = " and ".join(label for _, label in combo)
        rest = [label for key, label in FACTORS if (key, label) not in combo]
        cases = "; ".join(", ".join(_value(key, v) for (key, _), v in zip(combo, values)) + f": {next(iter(vs))}"
                          for values, vs in by_value.items())
        tail = f" ({', '.join(rest)}: no part)" if rest else ""
        out.append(line + f"; decided by {names}{tail}: {cases}.")
    return out


def _value(key: str, v) -> str:
    return f"lambda {v:g}" if key == "lambda" else str(v)


def _why(rows: list[dict], grid, graph_name, td_name) -> list[str]:
    """The diagnostics that explain the verdicts, at the sizes the claims turn on."""
    out = []
    for g in grid.graph:
        name = graph_name(g)
        single, trapped = _mean(rows, name, 1000, "single_observation_share"), _mean(rows, name, 1000, "trapped_share")
        d = paired(rows, (name, 1000), ("random", 0))
        if single is not None and d is not None:
            out.append(f"- graph `{g}` at 1000 transitions: {single:.0%} of its decisions rest on a once-seen "
                       f"(node, action), {trapped:.0%} of its episodes are trapped; against random {d.text()}.")
    for p in grid.policies:
        name = td_name(grid.lambdas[0], p)
        trapped = _mean(rows, name, 0, "trapped_share")
        d = paired(rows, (name, 0), ("random", 0))
        if d is not None:
            out.append(f"- untrained TD, test policy `{p}`: {trapped:.0%} of episodes trapped; against random "
                       f"{d.text()}.")
    policy, top, g0 = grid.policies[-1], max(grid.sizes), graph_name(grid.graph[0])
    for lam in grid.lambdas:
        name = td_name(lam, policy)
        early = paired(rows, (name, 1000), ("random", 0))
        late = paired(rows, (name, top), (g0, top))
        if early is not None and late is not None:
            out.append(f"- TD lambda {lam:g} (`{policy}`): at 1000 moves against random {early.text()}; at {top:,} "
                       f"against graph `{grid.graph[0]}` {late.text()}.")
    self_share = _mean(rows, graph_name(grid.graph[0]), max(grid.sizes), "training_self_share")
    if self_share is not None:
        out.append(f"- {self_share:.0%} of the random walks' moves stay in their node (the paper: \"about half\"). "
                   "Under Fig. 5's reading n(A,C,B) / n(A,C) an action seen once from a node leads to its one "
                   "observed successor with probability 1; under the text's n(A,C,B) / n(A) it weighs as its "
                   "share of the node's visits, so rarely tried actions look less certain.")
    return out

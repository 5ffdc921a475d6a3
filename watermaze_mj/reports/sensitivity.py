"""The sensitivity study's report: the reading x claim table, the small-multiples figure, the why."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import io
from .fig6 import Point, paired

SHORT = {"held": "held", "not held": "NOT held", "not distinguishable": "n.d.", "not measured": "-"}


def _logx(size: int) -> float:
    return 0.0 if size <= 0 else float(np.log10(size))


def plot_small_multiples(points: dict[tuple[str, int], Point], grid, path: Path, graph_name, td_name) -> None:
    """One panel per TD variant (lambda x test policy): TD and every graph reading, with 95 % bands."""
    import matplotlib  # noqa: PLC0415  (matplotlib: 0.4 s to import; figures import it when they run)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    variants = [(lam, p) for lam in grid.lambdas for p in grid.policies]
    cols = len(grid.policies)
    rows = len(grid.lambdas)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), dpi=110, sharex=True, sharey=True,
                             squeeze=False)
    colours = {"state": "#1f77b4", "state-action": "#17becf", "pseudo-count": "#9467bd"}
    rand = points.get(("random", 0))
    for ax, (lam, p) in zip(axes.flat, variants):
        for name, colour, label in ([(graph_name(g), colours.get(g, "k"), f"graph {g}") for g in grid.graph] +
                                    [(td_name(lam, p), "#d62728", "TD")]):
            pts = sorted((pt for (m, _), pt in points.items() if m == name), key=lambda pt: pt.size)
            if not pts:
                continue
            x = [_logx(pt.size) for pt in pts]
            ax.plot(x, [pt.mean for pt in pts], "o-", ms=3, color=colour, label=label)
            ax.fill_between(x, [pt.low for pt in pts], [pt.high for pt in pts], color=colour, alpha=0.15)
        if rand:
            ax.axhline(rand.mean, color="grey", ls=":", lw=1, label=f"random ({rand.mean:.1f})")
        ax.set_title(f"TD lambda {lam:g}, test policy {p}", fontsize=9)
        ax.set_ylim(0, 52)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("log10(training size)")
    for ax in axes[:, 0]:
        ax.set_ylabel("moves per episode")
    axes.flat[0].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _mean(rows: list[dict], method: str, size: int, key: str) -> float | None:
    v = [r["diagnostics"][key] for r in rows if r["method"] == method and r["training_size"] == size
         and r.get("diagnostics", {}).get(key) is not None]
    return float(np.mean(v)) if v else None


def write_sensitivity_report(out: Path, table: list[dict], rows: list[dict], points, grid, seeds, backends,
                             timings: dict, rules: str, graph_name, td_name) -> Path:
    """``report.md`` and ``claims.csv`` of the study."""
    header = ["graph", "lambda", "lr", "test_policy", "claim", "verdict", "evidence"]
    io.write_csv(out / "claims.csv", header, ([t["graph"], t["lambda"], t["lr"], t["test_policy"], k + 1, c["held"],
                                               c["evidence"]] for t in table for k, c in enumerate(t["claims"])))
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
    lines += ["", "## Why", ""] + _why(rows, grid, graph_name, td_name)
    lines += ["", "## Timings", "", "| stage | seconds |", "|---|---|"]
    lines += [f"| {k} | {v:.0f} |" for k, v in timings.items()]
    lines.append(f"| total | {sum(timings.values()):.0f} ({sum(timings.values()) / 60:.1f} min) |")
    return io.write_text(out / "report.md", "\n".join(lines) + "\n")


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
    self_share = _mean(rows, graph_name(grid.graph[0]), max(grid.sizes), "training_self_share")
    if self_share is not None:
        out.append(f"- {self_share:.0%} of the random walks' moves stay in their node (the paper: \"about half\"). "
                   "Under Fig. 5's reading n(A,C,B) / n(A,C) an action seen once from a node leads to its one "
                   "observed successor with probability 1; under the text's n(A,C,B) / n(A) it weighs as its "
                   "share of the node's visits, so rarely tried actions look less certain.")
    return out

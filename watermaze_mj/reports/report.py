"""report.md and run.json of a reproduction."""

from __future__ import annotations

import importlib.metadata
import platform
import subprocess
import sys
from pathlib import Path

from .. import io
from .. import methods as registry
from ..analysis.metrics import STRATEGIES
from .intervals import format_p
from .fig6 import CLAIM_RULES, MDP_TARGETS, PAPER_RANDOM_LIKE, Claim, Point, comparison_test, hybrid_check, mdp_check, paired, strategy_shares

PACKAGES = ("mujoco", "numpy", "scipy", "opencv-python-headless", "networkx", "matplotlib", "imageio",
            "imageio-ffmpeg", "tqdm", "gymnasium", "ray")


def versions() -> dict[str, str]:
    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for name in PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            pass
    return out


def tree_state(out: Path | None = None, root: Path | None = None) -> dict:
    """What made a run: ``commit`` (HEAD, or None outside git) and ``clean`` (True when ``git status``
    shows no change to a tracked file and no untracked file, the run's own folder ``out`` left out;
    None outside git), with up to 20 of the ``changes`` when not clean."""
    root = root or Path(__file__).resolve().parents[2]
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10)
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=root,
                                capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "clean": None}
    if sha.returncode or status.returncode:
        return {"commit": None, "clean": None}
    inside = None
    if out is not None:
        try:
            inside = Path(out).resolve().relative_to(root.resolve()).as_posix().rstrip("/") + "/"
        except ValueError:
            inside = None
    changes = [line[3:] for line in status.stdout.splitlines()
               if line[3:] and not (inside and (line[3:].strip('"') + "/").startswith(inside))]
    return {"commit": sha.stdout.strip(), "clean": not changes, **({"changes": changes[:20]} if changes else {})}


def provenance(before: dict, out: Path | None = None) -> dict:
    """The record of a run in its run.json: :func:`tree_state` at its end, clean only if the tree was
    clean at the start (``before``) too and HEAD did not move."""
    after = tree_state(out)
    if before["commit"] != after["commit"] or not before["clean"]:
        after = {**after, "clean": False if after["commit"] else None,
                 "changes": (before.get("changes", []) + after.get("changes", []))[:20]
                 or [f"HEAD moved from {before['commit']} during the run"]}
    return after


def _learners() -> tuple[str, ...]:
    """Every registered learner, in the registry's order (watermaze_mj/methods.py)."""
    return registry.names(learners=True)


def _in_order(points) -> list[str]:
    """The methods of ``points`` that are registered, learners first, then the baselines, in the registry's order."""
    return sorted({m for m, _ in points if m in registry.methods()}, key=registry.order_key)


def fig6_table(points: dict[tuple[str, int], Point]) -> str:
    learners = _learners()
    sizes = sorted({s for (m, s) in points if m in learners})
    methods = [m for m in _in_order(points) if m in learners]
    lines = ["| training size | " + " | ".join(f"{m}: mean moves [95 % CI]" for m in methods) + " |",
             "|---|" + "---|" * len(methods)]
    for s in sizes:
        cells = [f"{points[(m, s)].mean:.1f} [{points[(m, s)].low:.1f}, {points[(m, s)].high:.1f}]"
                 if (m, s) in points else "" for m in methods]
        lines.append(f"| {s:,} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_report(out: Path, *, cfg, scale: str, seeds: list[int], sim: str, camera: str, episodes: int,
                 points: dict[tuple[str, int], Point], claim_list: list[Claim], table1_md: str | None,
                 figures: dict[str, str], timings: dict[str, float], rows: list[dict] | None = None) -> Path:
    """Write ``out / report.md``; ``figures`` maps a caption to a file name in ``out``. The settings the
    text restates (the move cap, the SOFM's size and training poses) come from ``cfg``."""
    moves, sofm = cfg.episode.max_moves, cfg.sofm
    floor = points.get(("oracle", 0))
    rand = points.get(("random", 0))
    lines = [
        "# Reproduction of Busch et al. (ICRA 2007), *A Robot in a Water Maze*",
        "",
        f"Scale `{scale}`, seeds {seeds}, simulation `{sim}`, camera `{camera}`, {episodes} test episodes per point "
        f"(an episode fails after {moves} moves and then counts {moves}). "
        f"Wall time {sum(timings.values()) / 60:.1f} min.",
        "",
        "Training budgets are nested: for each seed, the graph at size N uses the first N transitions of one "
        "collection of random-action walks, and TD is checkpointed at each size during one training run, so a "
        "seed costs its largest size, not the sum. Each seed has its own SOFM "
        f"({sofm.rows} x {sofm.cols}, {sofm.train_samples:,} random poses), its own training data and its own "
        "test starts; within a seed every navigator and size meets the same test starts.",
        "",
        "## Fig. 6: moves per episode against training size",
        "",
        "![Fig. 6](fig6.png)",
        "",
        fig6_table(points),
        "",
    ]
    if rand:
        lines.append(f"Random policy: {rand.mean:.1f} [{rand.low:.1f}, {rand.high:.1f}] moves. ")
    if floor:
        lines.append(f"Oracle (knows its pose, steers at the platform with the same five actions; the floor): "
                     f"{floor.mean:.1f} [{floor.low:.1f}, {floor.high:.1f}] moves.")
    lines += ["", "## The paper's claims", "", CLAIM_RULES, "", "| claim | here | evidence |", "|---|---|---|"]
    lines += [f"| {c.text} | **{c.held}** | {c.evidence} |" for c in claim_list]
    lines += comparison_table(claim_list)
    lines += _baseline_lines(rows or []) + _diagnostics_section(rows or []) + _gaps(points, rows or [])
    lines += _observes_section(points)
    lines += _hybrid_section(points) + _mdp_section(points, rows or []) + _strategy_section(rows or [])
    if table1_md:
        lines += ["", "## Table I: SOFM size and node coverage", "", table1_md, "",
                  "Averages over the nodes that received vectors; a node with under 3 distinct (or only collinear) "
                  "positions has area 0. Areas grow with the number of poses evaluated, so they compare only at "
                  "equal counts."]
    if figures:
        lines += ["", "## Figures", ""]
        for caption, name in figures.items():
            target = f"[{caption}]({name})" if name.endswith(".mp4") else f"![{caption}]({name})"
            lines += [f"**{caption}**", "", target, ""]
    lines += ["", "## Timings", "", "| stage | seconds |", "|---|---|"]
    lines += [f"| {k} | {v:.1f} |" for k, v in timings.items()]
    return io.write_text(out / "report.md", "\n".join(lines) + "\n")


def comparison_table(claim_list: list[Claim]) -> list[str]:
    """Every comparison behind the claims, one row each: its size, the paired difference, the test and its
    p-value before and after Holm's correction, its verdict and the seeds it would need for 80 % power."""
    rows = [(k, c) for k, claim in enumerate(claim_list) for c in claim.comparisons if c.get("p_difference") is not None]
    if not rows:
        return []
    lines = ["", "Each comparison (moves; negative: the first method needs fewer; p: the claim's test, Holm: "
             "adjusted over the claim's comparisons; seeds for 80 % power at the observed effect and spread, "
             "none: out of reach):", "",
             "| claim | size | comparison | paired difference | test | p | Holm | verdict | seeds for 80 % power |",
             "|---|---|---|---|---|---|---|---|---|"]
    for k, c in rows:
        test, p, ph = comparison_test(c)
        power = "none" if c["seeds_for_power"] is None else str(c["seeds_for_power"])
        lines.append(f"| {k + 1} | {c['size']:,} | {c['a']} - {c['b']} | {c['mean']:+.1f} [{c['low']:+.1f}, "
                     f"{c['high']:+.1f}] ({c['seeds']} seeds) | {test} | {format_p(p)} | {format_p(ph)} | {c['verdict']} | {power} |")
    return lines


def _baseline_lines(rows: list[dict]) -> list[str]:
    """The learners against the random policy, paired, at 1000 samples (how far above chance they are)."""
    lines = []
    for m in _learners():
        d = paired(rows, (m, 1000), ("random", 0))
        if d is not None:
            lines.append(f"- {m} at 1000 samples minus the random policy: {d.text()} moves")
    return ["", "Against the random policy (paired):", "", *lines] if lines else []


DIAGNOSTICS = (("single_observation_share", "decisions on a once-seen (node, action)"),
               ("trapped_share", "trapped episodes (one (node, action) 5+ times)"),
               ("avoidance_share", "avoidance moves"), ("training_self_share", "self-transitions in the training data"))


def _diagnostics_section(rows: list[dict]) -> list[str]:
    """Per method and training size, the mean diagnostics across seeds (analysis/diagnostics.py)."""
    groups: dict = {}
    for r in rows:
        if "diagnostics" in r:
            groups.setdefault((r["method"], r["training_size"]), []).append(r["diagnostics"])
    if not groups:
        return []

    def cell(values):
        v = [x for x in values if x is not None]
        return f"{100 * sum(v) / len(v):.0f} %" if v else ""

    lines = ["", "## Diagnostics: why each point is where it is", "",
             "Means over the seeds (analysis/diagnostics.py): " + "; ".join(f"**{i + 1}** {text}"
                                                                            for i, (_, text) in enumerate(DIAGNOSTICS)) + ".",
             "", "| method | training size | " + " | ".join(str(i + 1) for i in range(len(DIAGNOSTICS))) + " |",
             "|---|---|" + "---|" * len(DIAGNOSTICS)]
    for (m, n), ds in sorted(groups.items(), key=lambda kv: (registry.order_key(kv[0][0]), kv[0][1])):
        lines.append(f"| {m} | {n:,} | " + " | ".join(cell([d.get(k) for d in ds]) for k, _ in DIAGNOSTICS) + " |")
    return lines


def _gaps(points, rows: list[dict]) -> list[str]:
    """The two gaps to the paper that stay open, measured."""
    rand = points.get(("random", 0))
    shares = [r["diagnostics"]["training_self_share"] for r in rows
              if r.get("method") == "graph" and r.get("diagnostics", {}).get("training_self_share") is not None
              and r["training_size"] == max(x["training_size"] for x in rows)]
    lines = ["", "## Gaps to the paper that stay open", ""]
    if rand:
        lines.append(f"- The random policy needs {rand.mean:.1f} moves here; the paper's untrained navigators, "
                     f"random-like, needed {PAPER_RANDOM_LIKE:.1f}: its room, robot and timeout differ in details the "
                     "paper does not give.")
    if shares:
        lines.append(f"- {100 * sum(shares) / len(shares):.0f} % of the graph's training moves stay in their node "
                     "with this SOFM; the paper says \"about half\" (Table I's self-transition column shows how the "
                     "share grows as the map shrinks).")
    return lines if len(lines) > 3 else []


def _hybrid_section(points) -> list[str]:
    checks = hybrid_check(points)
    if not checks:
        return []
    lines = ["", "## The hybrid navigator", "",
             "The graph's plan where its first move was seen at least `graph.hybrid_min_count` times, TD's greedy "
             "action where TD's values were updated in training, a random action elsewhere (navigation/hybrid.py); "
             "at size N its graph has the first N random-walk transitions and its TD the N-move checkpoint. Is it "
             "at or below the better of the two (its mean lower, or its 95 % interval reaching the better one's)?",
             "", "| training size | here | evidence |", "|---|---|---|"]
    lines += [f"| {s:,} | **{v}** | {ev} |" for s, v, ev in checks]
    held = sum(v == "held" for _, v, _ in checks)
    lines += ["", f"Held at {held} of {len(checks)} training sizes."]
    return lines


def _observes_section(points) -> list[str]:
    table = registry.methods()
    lines = ["", "## What each method observes", "", "| method | acts on | training size N is |", "|---|---|---|"]
    lines += [f"| {m} | {table[m].observes} | {table[m].budget} |" for m in _in_order(points)]
    return lines


def _mdp_section(points, rows: list[dict]) -> list[str]:
    checks = mdp_check(points, rows)
    if not checks:
        return []
    run = {s for s, _, _ in checks}
    targets = ", ".join(f"<= {v:g} moves at {k:,}" for k, v in MDP_TARGETS.items() if k in run)
    missing = [f"{k:,}" for k in MDP_TARGETS if k not in run]
    lines = ["", "## The mdp navigator (beyond the paper)", "",
             "The graph's counts read as a Markov decision process with a prior (`graph.alpha`) and solved by "
             "finite-horizon value iteration for the fewest expected moves (navigation/mdp.py). Is it at or below "
             "the best of graph, TD and hybrid at each size? Held when its mean is at or below the best's; not "
             "held when it is above by a paired t-test over the seeds (p < 0.05; with one seed: per-episode "
             "intervals apart); not distinguishable when above by less than that can tell"
             + (f"; and does it meet its targets ({targets})?" if targets else "?")
             + (f" (its targets at {', '.join(missing)} samples: not run at this scale)" if missing else ""),
             "", "| training size | here | evidence |", "|---|---|---|"]
    lines += [f"| {s:,} | **{v}** | {ev} |" for s, v, ev in checks]
    held = sum(v == "held" for _, v, _ in checks)
    lines += ["", f"Held at {held} of {len(checks)} training sizes."]
    return lines


def _strategy_section(rows: list[dict]) -> list[str]:
    shares = strategy_shares(rows)
    if not shares:
        return []
    n = max((r.get("strategy_episodes", 0) for r in rows), default=0)
    lines = ["", "## Search strategies by training size", "",
             f"The first {n} test episodes of each point and seed, classified by the Pathfinder-style rules of "
             "watermaze_mj/analysis/metrics.py (percent of episodes, mean over seeds; `strategies.csv` has "
             "every seed).", "",
             "| method | size | " + " | ".join(STRATEGIES) + " |", "|---|---|" + "---|" * len(STRATEGIES)]
    for (m, size), sh in shares.items():
        lines.append(f"| {m} | {size:,} | " + " | ".join(f"{100 * sh.get(s, 0):.0f}" for s in STRATEGIES) + " |")
    return lines

"""CSVs, figures and report.md of ``watermaze experiment reversal|probe|dmp|acquisition``."""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np

from .. import io
from .. import methods as registry
from ..experiments.protocols import reacquisition
from .intervals import difference_p, format_p, interval, paired_count_p, t_half_width


def _fmt(t, spec: str = ".2f") -> str:
    m, lo, hi, n = t
    if n == 0:
        return "n/a"
    return f"{m:{spec}}" if n < 2 else f"{m:{spec}} [{lo:{spec}}, {hi:{spec}}]"


def _write_csv(path: Path, rows: list[dict]) -> None:
    if not rows:
        return
    header = list(rows[0])
    io.write_csv(path, header, ([repr(r[k]) if isinstance(r[k], float) else r[k] for k in header] for r in rows))


def write_protocol_outputs(name: str, results: list[dict], out: Path, settings, max_moves: int = 50) -> dict:
    """CSVs, the figure and report.md of protocol ``name``; returns the summary across seeds
    (``max_moves``: the episodes' cap, the most moves an interval may reach)."""
    return {"reversal": _reversal, "probe": _probe, "dmp": _dmp, "acquisition": _acquisition}[name](
        results, Path(out), settings, max_moves)


def _plot(path: Path, draw) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    draw(ax)
    fig.tight_layout()
    try:
        io.save_figure(fig, path)
    finally:
        plt.close(fig)


def _report(out: Path, title: str, lines: list[str]) -> None:
    io.write_text(out / "report.md", "\n".join([f"# {title}", "", *lines]) + "\n")


# --------------------------------------------------------------------------- reversal


def _reversal(results: list[dict], out: Path, st, max_moves: int) -> dict:
    rows = [{"seed": r["seed"], **rec} for r in results for rec in r["records"]]
    _write_csv(out / "reversal.csv", rows)
    order = ["td", "graph (old + new)", "graph (new only)", "random"]
    navs = sorted(results[0]["episodes_to_reacquire"], key=lambda n: order.index(n) if n in order else len(order))
    reacq = [{"seed": r["seed"], "navigator": n, "pre_move_mean": r["pre_move_mean"][n],
              "episodes_to_reacquire": r["episodes_to_reacquire"][n]} for r in results for n in navs]
    _write_csv(out / "reacquisition.csv", reacq)
    summary = {}
    for n in navs:
        e = [r["episodes_to_reacquire"][n] for r in results]
        summary[n] = {"episodes_to_reacquire": interval(e, 1, st.after), "not_reacquired": sum(x is None for x in e),
                      "pre_move_mean": interval([r["pre_move_mean"][n] for r in results], 0, max_moves)}
    pre = {n: np.array([r["pre_move_mean"][n] for r in results], float) for n in navs}
    for n in navs:  # the criterion is relative to the pre-move mean: it means something only below random's
        if "random" in pre and n != "random":
            diff, p = _paired(pre[n], pre["random"])
            summary[n].update(pre_minus_random=diff, p_pre_vs_random=p,
                              learned=bool(p is not None and p < 0.05 and diff[0] < 0))
    after = {n: np.array([[rec["moves"] for rec in r["records"] if rec["navigator"] == n and rec["phase"] == "after"]
                          for r in results], float) for n in navs}
    colours = {"td": "#d62728", "graph (old + new)": "#1f77b4", "graph (new only)": "#17becf", "random": "#7f7f7f"}

    def draw(ax):
        w = st.window
        for n in navs:
            m = after[n]
            smooth = np.array([np.convolve(row, np.ones(w) / w, mode="valid") for row in m])
            x = np.arange(1, smooth.shape[1] + 1)
            mean = smooth.mean(axis=0)
            ax.plot(x, mean, color=colours.get(n), label=n)
            if len(m) > 1:
                half = t_half_width(smooth)
                ax.fill_between(x, mean - half, mean + half, color=colours.get(n), alpha=0.2)
            pre = summary[n]["pre_move_mean"][0]
            ax.axhline(st.criterion * pre, color=colours.get(n), ls=":", lw=1)
        ax.set_xlabel(f"episode after the move (mean of {w} from here)")
        ax.set_ylabel("moves per episode")
        ax.set_title(f"Reversal: platform moved to the opposite quadrant ({len(results)} seeds)")
        ax.legend(fontsize=8)

    _plot(out / "reversal.png", draw)
    p0, p1 = results[0]["platforms"]
    lines = [f"{len(results)} seeds; navigators trained on {st.train:,} samples; platform at ({p0[0]:g}, {p0[1]:g}), "
             f"then {st.baseline} episodes (learning on), then moved to ({p1[0]:g}, {p1[1]:g}) for {st.after} "
             f"episodes. Re-acquired: the first episode after which {st.window} episodes average at most "
             f"{st.criterion} x the pre-move mean (dotted lines). The criterion is relative: a navigator no better "
             "than the random policy before the move meets it at once, as the random policy does; where a "
             "navigator's pre-move mean is not below random's (paired over seeds, two-sided t-test, p < 0.05), "
             "its episodes to re-acquire are in brackets: they do not show re-learning.", "", "![reversal](reversal.png)", "",
             "| navigator | pre-move mean moves [95 % CI] | pre-move - random | p | episodes to re-acquire [95 % CI] "
             "| seeds not re-acquired |",
             "|---|---|---|---|---|---|"]
    for n in navs:
        s = summary[n]
        vs = (f"{_fmt(s['pre_minus_random'], '+.2f')} | {_p(s['p_pre_vs_random'])}" if "pre_minus_random" in s
              else " | ")
        episodes = _fmt(s["episodes_to_reacquire"])
        if not s.get("learned", False):
            episodes = f"({episodes}: {'the reference' if n == 'random' else 'not below random before the move'})"
        lines.append(f"| {n} | {_fmt(s['pre_move_mean'])} | {vs} | {episodes} | {s['not_reacquired']} of {len(results)} |")
    lines += ["", "The rebuilt graph is held to the old graph's pre-move mean. Seeds that never re-acquire within "
              f"{st.after} episodes are left out of the interval and counted in the last column.",
              "", "Files: `reversal.csv` (every episode), `reacquisition.csv`, `seed-S/trajectories-*.csv`."]
    _report(out, "Reversal learning", lines)
    return summary


# --------------------------------------------------------------------------- probe


def _probe(results: list[dict], out: Path, st, max_moves: int) -> dict:
    rows = [{"seed": r["seed"], **rec} for r in results for rec in r["records"]]
    _write_csv(out / "probe.csv", rows)
    navs = list(dict.fromkeys(rec["navigator"] for rec in rows))
    summary = {}
    for n in navs:
        per_seed = {k: [float(np.mean([rec[k] for rec in r["records"] if rec["navigator"] == n])) for r in results]
                    for k in ("target_share", "crossings", "proximity")}
        bounds = {"target_share": (0.0, 1.0), "crossings": (0.0, math.inf), "proximity": (0.0, math.inf)}
        summary[n] = {k: interval(v, *bounds[k]) for k, v in per_seed.items()}

    def draw(ax):
        x = np.arange(len(navs))
        means = [summary[n]["target_share"][0] * 100 for n in navs]
        err = [[(summary[n]["target_share"][0] - summary[n]["target_share"][1]) * 100 for n in navs],
               [(summary[n]["target_share"][2] - summary[n]["target_share"][0]) * 100 for n in navs]]
        ax.bar(x, means, yerr=np.nan_to_num(err), capsize=6, color=["#1f77b4", "#d62728", "#7f7f7f"][: len(navs)])
        ax.axhline(25, color="black", ls=":", lw=1, label="chance (25 %)")
        ax.set_xticks(x, navs)
        ax.set_ylabel("time in the target quadrant, %")
        ax.set_title(f"Probe trials: platform removed, N/E/S/W starts ({len(results)} seeds)")
        ax.legend()

    _plot(out / "probe.png", draw)
    gx, gy, gr = results[0]["former_platform"]
    lines = [f"{len(results)} seeds; navigators trained on {st.train:,} samples, learning off; the platform at "
             f"({gx:g}, {gy:g}) removed; one {st.probe_moves}-move trial from the middle of each wall (N, E, S, W), "
             "facing the centre. Per seed the mean of its four trials; 95 % t-intervals across seeds.", "",
             "![probe](probe.png)", "",
             "| navigator | time in target quadrant [95 % CI] | crossings of the former platform | "
             "mean distance to it, m |", "|---|---|---|---|"]
    for n in navs:
        s = summary[n]
        lines.append(f"| {n} | {_fmt(s['target_share'], '.1%')} | {_fmt(s['crossings'])} | {_fmt(s['proximity'])} |")
    lines += ["", "Files: `probe.csv` (every trial, with its quadrant shares and strategy), "
              "`seed-S/trajectories-*.csv`."]
    _report(out, "Probe trials", lines)
    return summary


# --------------------------------------------------------------------------- dmp


def _days(n: int) -> str:
    return f"{n} day" if n == 1 else f"{n} days"


def _dmp(results: list[dict], out: Path, st, max_moves: int) -> dict:
    rows = [{"seed": r["seed"], **rec} for r in results for rec in r["records"]]
    _write_csv(out / "dmp.csv", rows)
    navs = list(dict.fromkeys(rec["navigator"] for rec in rows))
    summary = {}
    late = st.days - st.days // 2  # the last half of the days (the later of them where the count is odd)
    for n in navs:
        savings, trials, second = [], [], []
        for r in results:
            recs = [rec for rec in r["records"] if rec["navigator"] == n]
            days = sorted({rec["day"] for rec in recs})
            m = np.array([[next(rec["moves"] for rec in recs if rec["day"] == d and rec["trial"] == t)
                           for t in range(1, st.trials + 1)] for d in days], float)
            savings.append(float(np.mean(m[:, 0] - m[:, -1])))
            second.append(float(np.mean(m[-late:, 0] - m[-late:, 1])))
            trials.append(m.mean(axis=0))
        d = np.asarray(second)
        summary[n] = {"savings": interval(savings),
                      "trial_means": [interval([t[k] for t in trials], 0, max_moves) for k in range(st.trials)],
                      "trial1_minus_trial2_late": interval(second),
                      "p_trial2_shorter": difference_p(d) if len(d) >= 2 and d.std() > 0 else None}
    colours = {"td": "#d62728", "graph": "#1f77b4", "random": "#7f7f7f"}

    def draw(ax):
        x = np.arange(1, st.trials + 1)
        for n in navs:
            t = summary[n]["trial_means"]
            ax.errorbar(x, [v[0] for v in t], yerr=np.nan_to_num([[v[0] - v[1] for v in t], [v[2] - v[0] for v in t]]),
                        marker="o", capsize=4, color=colours.get(n), label=n)
        ax.set_xticks(x)
        ax.set_xlabel("trial of the day")
        ax.set_ylabel("moves per episode")
        ax.set_title(f"Delayed matching-to-place: a new platform every day ({len(results)} seeds)")
        ax.legend()

    _plot(out / "dmp.png", draw)
    trained = (f"navigators trained on {st.train:,} samples at the config's platform" if st.train else
               "naive navigators (no training: their memory empty, each seed's SOFM trained first)")
    lines = [f"{len(results)} seeds; {trained}, then "
             f"{st.days} days of {st.trials} trials (learning on), the platform at a new place each day. Savings: "
             f"trial 1 minus trial {st.trials} moves, mean over days; one-trial learning: trial 1 minus trial 2 "
             f"over the last {_days(late)}, paired over seeds (the two-sided t-test); 95 % t-intervals across seeds.",
             "", "![dmp](dmp.png)", "", "| navigator | " + " | ".join(f"trial {k + 1}" for k in range(st.trials)) +
             f" | savings [95 % CI] | trial 1 - trial 2, last {_days(late)} | p |", "|---|" + "---|" * (st.trials + 3)]
    for n in navs:
        s = summary[n]
        p = _p(s["p_trial2_shorter"])
        lines.append(f"| {n} | " + " | ".join(f"{v[0]:.1f}" for v in s["trial_means"]) + f" | {_fmt(s['savings'])} | "
                     f"{_fmt(s['trial1_minus_trial2_late'])} | {p} |")
    lines += ["", "Files: `dmp.csv` (every trial with its day's platform), `seed-S/trajectories-*.csv`."]
    _report(out, "Delayed matching-to-place", lines)
    return summary


# --------------------------------------------------------------------------- acquisition

CRITERION = 2.0
"""Acquisition: a day is "at criterion" when its mean moves are within this factor of the oracle's."""
ANCHORS = (
    "Rats, the standard protocol (4 trials a day from four release points, e.g. Vorhees & Williams, Nature "
    "Protocols 2006): escape latencies fall near their floor within about 5 days, some 20 trials.",
    "Darwin X, a brain-based device in a dry version of the maze (Krichmar et al., PNAS 2005): about 8 trials.")
"""The cited anchors the acquisition report sets beside its curve (trials, not moves: other rooms)."""


def criterion_day(day_means, floor: float, factor: float = CRITERION) -> int | None:
    """The first day (from 1) whose mean moves are at most ``factor`` x ``floor``; None if none is."""
    for d, m in enumerate(day_means):
        if m <= factor * floor:
            return d + 1
    return None


def _commonest(labels: list[str]) -> tuple[str, float]:
    """The commonest label and its share; tied labels all named, in the order first seen (the same on
    every run, whatever the string hashing)."""
    if not labels:
        return "", 0.0
    counts = Counter(labels).most_common()
    top = counts[0][1]
    return " / ".join(label for label, k in counts if k == top), top / len(labels)


def reacquisition_trial(moves, floor: float, window: int, factor: float = CRITERION) -> int | None:
    """After a reversal: the first trial t (from 1) such that trials t .. t + window - 1 average at most
    ``factor`` x ``floor`` moves (the acquisition's criterion over one day's worth of trials); None if none.
    The trained reversal's rule (experiments/protocols.py ``reacquisition``), held to the oracle's floor."""
    return reacquisition(moves, floor, window, factor)


def _paired(a: np.ndarray, b: np.ndarray) -> tuple[tuple, float | None]:
    """The mean difference a - b with its 95 % interval across seeds, and the paired t-test's p (None
    where it cannot be had: fewer than two seeds)."""
    d = np.asarray(a, float) - np.asarray(b, float)
    return interval(d), (difference_p(d) if len(d) >= 2 else None)


def _acquisition(results: list[dict], out: Path, st, max_moves: int) -> dict:
    rows = [{"seed": r["seed"], **rec} for r in results for rec in r["records"]]
    _write_csv(out / "acquisition.csv", rows)
    navs = list(dict.fromkeys(rec["navigator"] for rec in rows))
    n_trials = st.days * st.trials

    def per_seed(n, phase="acquisition"):  # (seeds, trials) moves, in trial order
        return np.array([[rec["moves"] for rec in sorted((x for x in r["records"] if x["navigator"] == n and
                                                           x.get("phase", "acquisition") == phase),
                                                          key=lambda x: x["index"])] for r in results], float)

    moves = {n: per_seed(n) for n in navs}
    days = {n: m.reshape(len(results), st.days, st.trials).mean(axis=2) for n, m in moves.items()}  # (seeds, days)
    floor = float(moves["oracle"].mean()) if "oracle" in moves else float("nan")
    summary = {}
    for n in navs:
        day_iv = [interval(days[n][:, d], 0, max_moves) for d in range(st.days)]
        seed_days = [criterion_day(row, floor) for row in days[n]]
        summary[n] = {"days": day_iv, "criterion_day": criterion_day([iv[0] for iv in day_iv], floor),
                      "seeds_at_criterion": sum(d is not None for d in seed_days),
                      "reached": [d is not None for d in seed_days],
                      "seed_criterion_days": interval([d for d in seed_days if d is not None], 1, st.days),
                      "first_trial": interval(moves[n][:, 0], 0, max_moves),
                      "last_day": day_iv[-1]}
    strategies = {}
    for n in navs:
        first = [rec["strategy"] for rec in rows if rec["navigator"] == n and rec["day"] == 1]
        last = [rec["strategy"] for rec in rows if rec["navigator"] == n and rec["day"] == st.days]
        strategies[n] = (*_commonest(first), *_commonest(last))
    for n in navs:  # McNemar's exact test of the seeds at criterion, paired with the random policy's
        summary[n]["p_reached_vs_random"] = (paired_count_p(summary[n]["reached"], summary["random"]["reached"])
                                             if "random" in summary and n != "random" else None)
    probe = _acquisition_probe(results, out, navs)
    reversal = _acquisition_reversal(results, st, navs, days, per_seed, max_moves) if st.reversal_days else {}
    for n in navs:
        summary[n]["probe"] = probe.get(n)
        summary[n]["reversal"] = reversal.get(n)

    def draw(ax):
        for n in navs:
            m = moves[n] if not reversal else np.hstack([moves[n], reversal[n]["moves"]])
            x = np.arange(1, m.shape[1] + 1)
            mean = m.mean(axis=0)
            ax.plot(x, mean, color=registry.colour(n), label=n, lw=1.2)
            if len(m) > 1:
                half = t_half_width(m)
                ax.fill_between(x, np.clip(mean - half, 0, max_moves), np.clip(mean + half, 0, max_moves),
                                color=registry.colour(n), alpha=0.08)
        ax.axhline(CRITERION * floor, color="black", ls=":", lw=1, label=f"{CRITERION:g} x the oracle")
        for d in range(1, st.days + st.reversal_days):
            ax.axvline(d * st.trials + 0.5, color="0.85", lw=0.8, zorder=0)
        if st.reversal_days:
            ax.axvline(n_trials + 0.5, color="black", ls="--", lw=1, zorder=0)
            ax.text(n_trials + 1, max_moves + 0.5, "probe, then the platform moved", fontsize=7, va="bottom")
        ax.set_xlabel(f"trial ({st.days} days of {st.trials}" +
                      (f", then {st.reversal_days} of reversal)" if st.reversal_days else ")"))
        ax.set_ylabel(f"moves to the platform (failure: {max_moves})")
        ax.set_ylim(0, max_moves + 4)
        ax.set_title(f"Acquisition by naive robots ({len(results)} seeds)")
        ax.legend(fontsize=7, ncol=5, loc="upper center", bbox_to_anchor=(0.5, -0.16))

    _plot(out / "acquisition.png", draw)
    lines = [f"{len(results)} seeds; naive robots: each seed's SOFM trained first from random poses, every "
             "navigator's memory empty; "
             f"{st.days} days of {st.trials} trials of at most {max_moves} moves at the config's platform, learning "
             "on; each day's trials start at the four release points (the middle of the N, E, S, W walls, 1 m "
             "from the wall, facing it) in a shuffled order. Day means over the day's trials; 95 % t-intervals "
             f"across seeds. At criterion: a day whose mean is within {CRITERION:g} x the oracle's "
             f"({CRITERION * floor:.1f} moves; the oracle knows its pose: {floor:.1f}); the seeds at criterion "
             "against the random policy's by McNemar's exact test (paired by seed). Then probe trials and "
             + (f"{_days(st.reversal_days)} of reversal (below)." if st.reversal_days else "no reversal days."), "",
             "![acquisition](acquisition.png)", "",
             "| navigator | trial 1 | " + " | ".join(f"day {d + 1}" for d in range(st.days)) +
             " | first day at criterion | seeds at criterion by the last day | p vs random |",
             "|---|---|" + "---|" * st.days + "---|---|---|"]
    for n in navs:
        s = summary[n]
        day = "not within " + f"{st.days} days" if s["criterion_day"] is None else \
            f"day {s['criterion_day']} (trials {(s['criterion_day'] - 1) * st.trials + 1}-{s['criterion_day'] * st.trials})"
        lines.append(f"| {n} | {_fmt(s['first_trial'], '.1f')} | " + " | ".join(_fmt(v, ".1f") for v in s["days"])
                     + f" | {day} | {s['seeds_at_criterion']} of {len(results)} | {_p(s['p_reached_vs_random'])} |")
    lines += ["", "Search strategies (the pathfinder rules), the most common on the first and on the last day:", "",
              "| navigator | day 1 | last day |", "|---|---|---|"]
    for n in navs:
        f, fs, l, ls = strategies[n]
        lines.append(f"| {n} | {f} ({100 * fs:.0f} %) | {l} ({100 * ls:.0f} %) |")
    lines += _probe_lines(probe, navs, st, results)
    if reversal:
        lines += _reversal_lines(reversal, navs, st, results)
    lines += ["", "Anchors (cited, not measured here; other rooms and other units):", ""] + [f"- {a}" for a in ANCHORS]
    lines += ["", "Files: `acquisition.csv` (every trial: phase, day, release point, moves, path length, seconds, "
              "strategy), `acquisition-probe.csv` (every probe trial: quadrant time, crossings, distance), "
              "`seed-S/trajectories-*.csv`."]
    _report(out, "Acquisition by naive robots", lines)
    for n in navs:
        if summary[n]["reversal"] is not None:
            summary[n]["reversal"] = {k: v for k, v in summary[n]["reversal"].items() if k != "moves"}
    return summary


def _p(p: float | None) -> str:
    return "" if p is None else format_p(p)


def _acquisition_probe(results: list[dict], out: Path, navs: list[str]) -> dict:
    """Probe trials after acquisition: per navigator the seeds' mean quadrant time, crossings and distance,
    and the quadrant time paired with the random policy's."""
    rows = [{"seed": r["seed"], **rec} for r in results for rec in r.get("probe", [])]
    if not rows:
        return {}
    _write_csv(out / "acquisition-probe.csv", rows)
    per = {n: {k: np.array([np.mean([x[k] for x in r["probe"] if x["navigator"] == n]) for r in results])
               for k in ("target_share", "crossings", "proximity")} for n in navs}
    out_ = {}
    for n in navs:
        d, p = _paired(per[n]["target_share"], per["random"]["target_share"]) if "random" in per else (None, None)
        out_[n] = {"target_share": interval(per[n]["target_share"], 0, 1), "minus_random": d, "p": p,
                   "crossings": interval(per[n]["crossings"], 0), "proximity": interval(per[n]["proximity"], 0)}
    return out_


def _probe_lines(probe: dict, navs: list[str], st, results) -> list[str]:
    if not probe:
        return []
    lines = ["", "## Probe trials after acquisition", "",
             f"Learning off, the platform removed; one {st.probe_moves}-move trial from each release point. Time in "
             "the former platform's quadrant (chance 25 %), paired over seeds with the random policy's "
             "(two-sided t-test); crossings of the platform's area; mean distance to it.", "",
             "| navigator | time in its quadrant | - random | p | crossings | distance, m |", "|---|---|---|---|---|---|"]
    for n in navs:
        s = probe[n]
        p = "" if n == "random" else _p(s["p"])
        d = "" if s["minus_random"] is None or n == "random" else _fmt(s["minus_random"], "+.1%")
        lines.append(f"| {n} | {_fmt(s['target_share'], '.1%')} | {d} | {p} | {_fmt(s['crossings'])} | "
                     f"{_fmt(s['proximity'])} |")
    return lines


def _acquisition_reversal(results: list[dict], st, navs: list[str], days: dict, per_seed, max_moves: int) -> dict:
    """Reversal after acquisition: day means, the first reversal day against the last day of acquisition
    (paired), and the trial of re-acquisition (:func:`reacquisition_trial`) against the oracle's new floor."""
    moves = {n: per_seed(n, "reversal") for n in navs}
    rdays = {n: m.reshape(len(results), st.reversal_days, st.trials).mean(axis=2) for n, m in moves.items()}
    floor = float(moves["oracle"].mean()) if "oracle" in moves else float("nan")
    out = {}
    trials = {n: [reacquisition_trial(row, floor, st.trials) for row in moves[n]] for n in navs}  # per seed
    back = {n: [t is not None for t in trials[n]] for n in navs}
    for n in navs:
        cost, p = _paired(rdays[n][:, 0], days[n][:, -1])
        out[n] = {"moves": moves[n], "days": [interval(rdays[n][:, d], 0, max_moves) for d in range(st.reversal_days)],
                  "first_day_minus_last_acquisition_day": cost, "p": p, "floor": floor,
                  "reacquisition_trial": reacquisition_trial(moves[n].mean(axis=0), floor, st.trials),
                  "seeds_reacquired": sum(back[n]),
                  "p_reacquired_vs_random": (paired_count_p(back[n], back["random"])
                                             if "random" in back and n != "random" else None),
                  "seed_reacquisition_trials": interval([t for t in trials[n] if t is not None], 1)}
    return out


def _reversal_lines(rev: dict, navs: list[str], st, results) -> list[str]:
    floor = next(iter(rev.values()))["floor"]
    lines = ["", "## Reversal after the probe", "",
             f"The platform in the opposite quadrant for {_days(st.reversal_days)} of the same trials, learning on (the "
             f"oracle told the new place: {floor:.1f} moves). Re-acquired: the first reversal trial from which "
             f"{st.trials} trials average within {CRITERION:g} x the oracle's ({CRITERION * floor:.1f} moves); the "
             "cost of the move: the first reversal day minus the last day of acquisition, paired over seeds; the "
             "seeds re-acquired against the random policy's by McNemar's exact test.", "",
             "| navigator | " + " | ".join(f"reversal day {d + 1}" for d in range(st.reversal_days)) +
             " | day 1 - last acquisition day | p | re-acquired at trial (mean curve) | seeds re-acquired | p vs random |",
             "|---|" + "---|" * st.reversal_days + "---|---|---|---|---|"]
    for n in navs:
        s = rev[n]
        t = "not within " + f"{st.reversal_days * st.trials} trials" if s["reacquisition_trial"] is None else \
            str(s["reacquisition_trial"])
        lines.append(f"| {n} | " + " | ".join(_fmt(v, ".1f") for v in s["days"]) +
                     f" | {_fmt(s['first_day_minus_last_acquisition_day'], '+.1f')} | {_p(s['p'])} | {t} | "
                     f"{s['seeds_reacquired']} of {len(results)} | {_p(s['p_reacquired_vs_random'])} |")
    return lines

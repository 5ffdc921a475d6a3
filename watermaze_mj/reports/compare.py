"""Fig. 6 of one reproduction beside another's, point by point (e.g. the default path, physics + rendered,
one seed, against the fast path's five seeds)::

    .venv/bin/python -m watermaze_mj.reports.compare A/fig6.csv B/fig6.csv [--seed 0] \\
        [--labels "default path" "fast path"] [--out comparison.md]

For every (method, training size) of A's seed ``--seed``: A's mean moves with its 95 % interval over the
test episodes, B's for the same seed and whether the two intervals overlap, and B's mean over all its
seeds with the 95 % t-interval over them and whether A's mean lies inside it. The two runs share the
seed's test starts but not their maps or data when their paths differ, so "inside B's seeds" is the
fairer question. Written as a markdown table with a summary line.

Given two ``acquisition.csv`` (``watermaze experiment acquisition``; e.g. physics + rendered on two seeds
against the fast path's ten), it compares the acquisition instead: per navigator, the mean moves of all
acquisition trials, of the last day and of the reversal trials, and (from ``acquisition-probe.csv`` beside
them) the probe's time in the former platform's quadrant; each as A's value per seed, B's on the same
seeds, and B's mean over all its seeds with its 95 % t-interval and its range of seeds; "typical" when
A's seed lies within B's range of seeds.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

from .. import io
from .fig6 import aggregate, read_fig6_csv
from .intervals import interval


def _num(v: float | None) -> float:
    return math.nan if v is None else float(v)


def compare(a_rows: list[dict], b_rows: list[dict], seed: int = 0, max_moves: int = 50) -> list[dict]:
    """One dict per (method, training size) of ``a_rows``' seed ``seed``, in A's order: ``a``, ``a_low``,
    ``a_high`` (A's seed), ``b``, ``b_low``, ``b_high`` (B's same seed, NaN if B lacks it), ``overlap``
    (the two per-episode intervals overlap; None if B lacks the point), ``b_seeds`` (B's mean over its
    seeds) with ``b_seeds_low``, ``b_seeds_high`` and ``n_seeds``, and ``inside`` (A's mean within that
    interval; None if B lacks the point or has one seed)."""
    b_same = {(r["method"], r["training_size"]): r for r in b_rows if r["seed"] == seed}
    b_points = aggregate(b_rows, max_moves)
    out = []
    for r in a_rows:
        if r["seed"] != seed:
            continue
        key = (r["method"], r["training_size"])
        row = {"method": key[0], "training_size": key[1], "a": r["mean_moves"], "a_low": _num(r["ci_low"]),
               "a_high": _num(r["ci_high"])}
        same = b_same.get(key)
        row["b"], row["b_low"], row["b_high"] = ((same["mean_moves"], _num(same["ci_low"]), _num(same["ci_high"]))
                                                 if same else (math.nan,) * 3)
        row["overlap"] = None if same is None else bool(row["a_low"] <= row["b_high"] and row["b_low"] <= row["a_high"])
        p = b_points.get(key)
        row["b_seeds"], row["b_seeds_low"], row["b_seeds_high"], row["n_seeds"] = (
            (p.mean, p.low, p.high, p.seeds) if p else (math.nan, math.nan, math.nan, 0))
        row["inside"] = (None if p is None or p.seeds < 2
                         else bool(p.low <= row["a"] <= p.high))
        out.append(row)
    out.sort(key=lambda x: (x["method"], x["training_size"]))
    return out


def _yes(v: bool | None) -> str:
    return "-" if v is None else ("yes" if v else "no")


def markdown(rows: list[dict], labels: tuple[str, str] = ("A", "B"), seed: int = 0) -> str:
    """The comparison as a markdown table and a summary line."""
    a, b = labels
    n_seeds = max((r["n_seeds"] for r in rows), default=0)
    lines = [f"| method | size | {a}, seed {seed} [95 % CI over episodes] | {b}, seed {seed} | overlap | "
             f"{b}, {n_seeds} seeds [95 % CI over seeds] | {a} inside |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['method']} | {r['training_size']:,} | {r['a']:.2f} [{r['a_low']:.2f}, {r['a_high']:.2f}] | "
                     f"{r['b']:.2f} [{r['b_low']:.2f}, {r['b_high']:.2f}] | {_yes(r['overlap'])} | "
                     f"{r['b_seeds']:.1f} [{r['b_seeds_low']:.1f}, {r['b_seeds_high']:.1f}] | {_yes(r['inside'])} |")
    judged = [r for r in rows if r["inside"] is not None]
    overl = [r for r in rows if r["overlap"] is not None]
    lines += ["", f"{len(rows)} points; {a}'s mean inside {b}'s interval over its seeds at "
                  f"{sum(r['inside'] for r in judged)} of {len(judged)}; the two seed-{seed} intervals overlap at "
                  f"{sum(r['overlap'] for r in overl)} of {len(overl)}."]
    return "\n".join(lines) + "\n"


ACQUISITION_MEASURES = (("all acquisition trials", "acquisition", None), ("last day of acquisition", "acquisition", "last"),
                        ("reversal trials", "reversal", None), ("probe: time in the quadrant", "probe", None))
"""What the acquisition comparison sets side by side: (name, phase, which days)."""


def _read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def acquisition_values(folder_csv: Path) -> dict:
    """``{(navigator, measure): {seed: value}}`` of an acquisition run (its ``acquisition.csv``, and the
    ``acquisition-probe.csv`` beside it where present)."""
    rows = _read_csv(folder_csv)
    if not rows or not {"navigator", "day", "moves", "seed"} <= set(rows[0]):
        raise ValueError("not an acquisition.csv: it needs the columns seed, navigator, day, moves")
    probe_csv = Path(folder_csv).with_name("acquisition-probe.csv")
    probe = _read_csv(probe_csv) if probe_csv.exists() else []
    last = max(int(r["day"]) for r in rows if r.get("phase", "acquisition") == "acquisition")
    out: dict = {}
    for name, phase, days in ACQUISITION_MEASURES:
        source = probe if phase == "probe" else [r for r in rows if r.get("phase", "acquisition") == phase and
                                                 (days is None or int(r["day"]) == last)]
        key = "target_share" if phase == "probe" else "moves"
        groups: dict = {}
        for r in source:
            groups.setdefault((r["navigator"], name), {}).setdefault(int(r["seed"]), []).append(float(r[key]))
        for k, per in groups.items():
            out[k] = {seed: float(np.mean(v)) for seed, v in per.items()}
    return out


def compare_acquisition(a: dict, b: dict) -> list[dict]:
    """One dict per (navigator, measure) of ``a`` (:func:`acquisition_values`): A's seeds and values, B's on
    those seeds, B's interval over all its seeds and its range, and how many of A's seeds lie in that range."""
    out = []
    for (nav, measure), per in a.items():
        other = b.get((nav, measure), {})
        values = list(other.values())
        lo, hi = (min(values), max(values)) if values else (math.nan, math.nan)
        seeds = sorted(per)
        out.append({"navigator": nav, "measure": measure, "seeds": seeds, "a": [per[s] for s in seeds],
                    "b_same": [other.get(s, math.nan) for s in seeds], "b": interval(values), "b_min": lo, "b_max": hi,
                    "typical": sum(lo <= per[s] <= hi for s in seeds) if values else None})
    return out


def acquisition_markdown(rows: list[dict], labels: tuple[str, str] = ("A", "B")) -> str:
    """The acquisition comparison as a markdown table and a summary line."""
    a, b = labels
    n_b = max((r["b"][3] for r in rows), default=0)
    pct = lambda r: r["measure"].startswith("probe")  # noqa: E731  (shares as percentages)
    f = lambda r, v: "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else (  # noqa: E731
        f"{100 * v:.1f} %" if pct(r) else f"{v:.1f}")
    seeds = rows[0]["seeds"] if rows else []
    lines = [f"| navigator | measure | {a}, seeds {', '.join(map(str, seeds))} | {b}, the same seeds | "
             f"{b}, {n_b} seeds [95 % CI] | {b}'s range of seeds | {a}'s seeds in it |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        m, lo, hi, _ = r["b"]
        typical = "-" if r["typical"] is None else f"{r['typical']} of {len(r['seeds'])}"
        lines.append(f"| {r['navigator']} | {r['measure']} | {' / '.join(f(r, v) for v in r['a'])} | "
                     f"{' / '.join(f(r, v) for v in r['b_same'])} | {f(r, m)} [{f(r, lo)}, {f(r, hi)}] | "
                     f"{f(r, r['b_min'])} to {f(r, r['b_max'])} | {typical} |")
    judged = [r for r in rows if r["typical"] is not None]
    lines += ["", f"{len(rows)} values; {sum(r['typical'] for r in judged)} of {sum(len(r['seeds']) for r in judged)} "
                  f"of {a}'s seed values lie within {b}'s range of seeds."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m watermaze_mj.reports.compare", description=__doc__.splitlines()[0])
    p.add_argument("a", type=Path, help="fig6.csv (or acquisition.csv) of the run to judge")
    p.add_argument("b", type=Path, help="fig6.csv (or acquisition.csv) to judge it against")
    p.add_argument("--seed", type=int, default=0, help="A's seed to compare (default 0; fig6.csv only)")
    p.add_argument("--labels", nargs=2, default=("A", "B"), metavar=("A", "B"))
    p.add_argument("--out", type=Path, help="write the table here (default: print only)")
    args = p.parse_args(argv)
    acquisition = args.a.name == "acquisition.csv"
    read, kind = (acquisition_values, "acquisition.csv") if acquisition else (read_fig6_csv, "fig6.csv")
    rows = {}
    for name in ("a", "b"):
        path = getattr(args, name)
        try:
            rows[name] = read(path)
        except (OSError, KeyError, ValueError) as exc:
            p.error(f"{name}: {path} is not a readable {kind} ({exc.__class__.__name__}: {exc})")
    if acquisition:
        text = acquisition_markdown(compare_acquisition(rows["a"], rows["b"]), tuple(args.labels))
        print(text, end="")
        if args.out:
            io.write_text(args.out, text)
        return 0
    table = compare(rows["a"], rows["b"], args.seed)
    if not table:
        p.error(f"--seed: {args.a} has no rows of seed {args.seed}")
    text = markdown(table, tuple(args.labels), args.seed)
    print(text, end="")
    if args.out:
        io.write_text(args.out, text)  # atomically
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The benchmark table of every stage: our time, the limit measured in the same run, the ratio and its
target, printed and written to docs/benchmarks.md (``make bench`` runs it).

    .venv/bin/python benchmarks/bench_table.py [--out docs/benchmarks.md] [--no-write]

Each stage's benchmark (``bench_sim.py``: physics moves and observe(); ``bench_fastpath.py``: the
analytic camera and the fast single environment; ``bench_perception.py``: perceive) measures its own
rows, ours and the limit interleaved in one run, through its ``table_rows()``; this script only
collects them, so a row's ratio never mixes two runs.
"""

from __future__ import annotations

import argparse
import datetime
import importlib
import os
import platform
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
if str(ROOT) not in sys.path:
    sys.path.insert(1, str(ROOT))

STAGES = ("bench_sim", "bench_fastpath", "bench_perception")


def _fmt(seconds: float) -> str:
    us = seconds * 1e6
    return f"{us / 1000:.2f} ms" if us >= 1000 else f"{us:.1f} us"


def collect() -> list[dict]:
    rows = []
    for name in STAGES:
        module = importlib.import_module(name)
        for row in module.table_rows():
            rows.append({**row, "ratio": row["ours_s"] / row["limit_s"], "source": f"benchmarks/{name}.py"})
    return rows


def markdown(rows: list[dict]) -> str:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [
        "# Benchmarks: every stage beside its limit",
        "",
        f"Written by `make bench` (`benchmarks/bench_table.py`) on {datetime.date.today().isoformat()}: "
        f"{os.cpu_count()} cores, {platform.python_implementation()} {platform.python_version()}, "
        f"load average {load:.2f} when it started. Each row's two times come from one run of its "
        "benchmark, measured in interleaved rounds, so that the machine's load falls on both; the ratio "
        "is what to compare across machines.",
        "",
        "| stage | ours | limit (same run) | ratio | target | the limit | measured by |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:  # a row without a target is there for comparison
        target = r.get("target")
        ok = "" if target is None or r["ratio"] <= target else " (over)"
        lines.append(f"| {r['stage']} | {_fmt(r['ours_s'])} | {_fmt(r['limit_s'])} | {r['ratio']:.2f}{ok} | "
                     f"{'-' if target is None else f'<= {target:g}'} | {r['limit']} | `{r['source']}` |")
    return "\n".join(lines) + "\n"


FLOOR_SECTION = "## Whole runs beside their floor"
"""The heading of ``benchmarks/bench_floor.py``'s section of the same file."""


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=str(ROOT / "docs" / "benchmarks.md"))
    p.add_argument("--no-write", action="store_true", help="print only")
    a = p.parse_args()
    text = markdown(collect())
    print(text)
    if not a.no_write:
        out = Path(a.out)
        old = out.read_text() if out.exists() else ""
        runs = old.find(FLOOR_SECTION)  # bench_floor.py's section, kept until it writes it again
        out.write_text(text + ("\n" + old[runs:] if runs >= 0 else ""))
        print(f"written to {a.out}")


if __name__ == "__main__":
    main()

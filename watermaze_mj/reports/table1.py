"""Table I's files: ``table1.csv`` (:data:`COLUMNS`), ``table1.md`` and the captions of its figures.

The rows come from :func:`watermaze_mj.analysis.coverage.table1_rows` (one per map, in order);
the definitions of the columns are in docs/table1.md.
"""

from __future__ import annotations

from pathlib import Path

from .. import io

COLUMNS = ("rows", "cols", "sigma_x", "sigma_y", "area_m2", "heading_spread_deg", "empty_share",
           "nodes_used", "vectors", "self_transitions")
"""The columns of ``table1.csv``; the first five are the paper's (docs/table1.md)."""


def write_table1(rows: list[dict], out_dir: Path) -> tuple[Path, Path]:
    """Write ``table1.csv`` (:data:`COLUMNS`) and ``table1.md`` into ``out_dir`` (atomically); return both paths."""
    out_dir = Path(out_dir)
    csv_path, md_path = out_dir / "table1.csv", out_dir / "table1.md"
    io.write_csv(csv_path, COLUMNS, ([_csv_value(row[k]) for k in COLUMNS] for row in rows))
    io.write_text(md_path, table1_markdown(rows))
    return csv_path, md_path


def _csv_value(v) -> str:
    return f"{v:.6f}" if isinstance(v, float) else str(v)


def table1_markdown(rows: list[dict]) -> str:
    """A Markdown table: the paper's columns, then ours (heading spread, empty nodes)."""
    lines = ["| SOFM size | σx (m) | σy (m) | Average area (m²) | heading spread (deg) | empty nodes | vectors | "
             "self-transitions (paper: about half) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['rows']} x {r['cols']} | {r['sigma_x']:.3f} | {r['sigma_y']:.3f} | {r['area_m2']:.3f} "
                     f"| {r['heading_spread_deg']:.1f} | {r['empty_share']:.1%} "
                     f"({r['rows'] * r['cols'] - r['nodes_used']}) | {r['vectors']:,} | "
                     f"{_share(r.get('self_transitions'))} |")
    return "\n".join(lines) + "\n"


def _share(v) -> str:
    return "" if v is None or v != v else f"{v:.0%}"


def figure_captions(small: tuple[int, int], large: tuple[int, int]) -> dict[str, str]:
    """{caption: file} of the figures beside Table I: Figs. 3 and 7 of the ``small`` map, Fig. 4 and
    the U-matrix of the ``large`` one (``watermaze_mj/reports/sofm_figures.py``)."""
    s, g = f"{small[0]} x {small[1]}", f"{large[0]} x {large[1]}"
    return {f"Fig. 3: one camera's segment of an {s} SOFM": "fig3.png",
            f"Fig. 4: the poses of one node of a {g} SOFM": "fig4.png",
            f"Fig. 7: the poses of one node of an {s} SOFM": "fig7.png",
            f"U-matrix of the {g} SOFM": "umatrix.png"}

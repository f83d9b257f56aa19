"""A sweep's per-point table: one row per point (its number, mode, varied values, status and
metrics), on the terminal and as ``OUT/results.csv``.

Columns: ``point`` (its folder ``runs/NNNN``), ``mode``, each varied key (on the terminal by
its last part, ``box_mass`` for ``components.plant.parameters.box_mass``; in the CSV by the
whole key), ``status``, then the metrics in the sweep file's order. A missing value (a
failed point's metrics) is empty in the CSV and ``-`` on the terminal.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path


def _columns(varied: list, metrics: list) -> list[str]:
    return ["point", "mode", *varied, "status", *metrics]


def _cell(row: dict, col: str):
    if col == "point":
        return f"{row['index']:04d}"
    return row.get(col)


def write_csv(rows: list[dict], varied: list, metrics: list, path: Path) -> None:
    cols = _columns(varied, metrics)
    tmp = path.with_name(path.name + ".part")
    with tmp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            w.writerow(["" if _cell(r, c) is None else _cell(r, c) for c in cols])
    tmp.replace(path)


def _text(v) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def table_lines(rows: list[dict], varied: list, metrics: list) -> list[str]:
    cols = _columns(varied, metrics)
    head = [c.rsplit(".", 1)[-1] for c in cols]
    cells = [head] + [[_text(_cell(r, c)) for c in cols] for r in rows]
    widths = [max(len(x[i]) for x in cells) for i in range(len(cols))]
    return ["  ".join(x.rjust(w) for x, w in zip(line, widths, strict=True)).rstrip()
            for line in cells]

"""The one table writer of runs, sweeps and studies: rows (dicts) as CSV (full precision)
and as Markdown (4 significant digits, or cells the caller formatted)."""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path

from .naming import fmt

__all__ = ["columns", "cell", "write_csv", "markdown_lines", "markdown_table", "write_tables", "study_table"]


def columns(rows: list[dict], first, last=(), skip=()) -> list[str]:
    """``first``, then every other key of the rows in the order met (less ``skip``), then ``last``."""
    cols = list(first)
    for r in rows:
        for k in r:
            if k not in cols and k not in skip and k not in last:
                cols.append(k)
    return cols + [k for k in last if k not in cols]


def cell(v, markdown: bool) -> str:
    """One cell: '' for None, true/false, floats full precision (CSV; 'nan') or to 4 significant
    digits (Markdown; '' for NaN), lists as a,b; one line; a | escaped in Markdown."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "" if markdown else "nan"
        return f"{v:.4g}" if markdown else repr(v)
    if isinstance(v, (list, dict)):
        return fmt(v)
    text = str(v).replace("\n", " ")
    return text.replace("|", "\\|") if markdown else text


def write_csv(rows: list[dict], path: str | os.PathLike, cols: list[str]) -> Path:
    """The rows as CSV with the columns ``cols`` (a missing key: an empty cell)."""
    path = Path(path)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([cell(r.get(c), False) for c in cols])
    return path


def markdown_lines(heads: list[str], cells: list[list[str]]) -> list[str]:
    """A Markdown table of cells already formatted: the heading, the rule and a line per row."""
    lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    return lines + ["| " + " | ".join(row) + " |" for row in cells]


def markdown_table(rows: list[dict], cols: list[str]) -> str:
    """The rows as a Markdown table of the columns ``cols`` (:func:`cell`)."""
    return "\n".join(markdown_lines(cols, [[cell(r.get(c), True) for c in cols] for r in rows]))


def write_tables(rows: list[dict], out: str | os.PathLike, first: list[str], stem: str = "summary",
                 title: str = "") -> tuple[Path, Path]:
    """Write ``OUT/<stem>.csv`` and ``OUT/<stem>.md``: the columns ``first``, every other key of
    the rows (not ``resumed``), and ``error`` last."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cols = columns(rows, first, last=("error",), skip=("resumed",))
    csv_path = write_csv(rows, out / f"{stem}.csv", cols)
    md_path = out / f"{stem}.md"
    md_path.write_text("\n".join(([f"# {title}", ""] if title else []) + [markdown_table(rows, cols)]) + "\n", encoding="utf-8")
    return csv_path, md_path


def study_table(rows: list[dict], table) -> str:
    """A study's rows as a Markdown table of ``table`` = ((row key, heading, format), ...)
    and a status column (a complete run that was not steady at t_end says so; a failed one
    gives its error); a value that is not a finite number is left blank."""
    import math

    out = []
    for r in rows:
        cells = []
        for key, _, fmt in table:
            v = r.get(key)
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            cells.append(fmt.format(v) if ok else "")
        status = r.get("status", "")
        if status == "complete" and not r.get("steady", True):
            status = "complete, not steady at t_end"
        if r.get("error"):
            status += f": {r['error']}"
        out.append(cells + [status])
    return "\n".join(markdown_lines([h for _, h, _ in table] + ["status"], out))


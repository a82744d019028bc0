"""``weirsph export``: a run's series and frames as CSV files, for a spreadsheet or another
tool.

``series.csv``: a header row of names, a row of units, then one row per sample.  A 1-D series
is one column; a probe's profile or nappe envelope (samples x points) one column per point,
named ``<series>[k]`` and described by the series' constants (``<probe>_z`` elevations [m],
``<probe>_X`` bins in units of h0), which follow as ``constants.csv`` (name, index, value).
``frames/frame_NNNNN.csv`` (with ``frames=True``): x, z, u, w, rho, p, kind of every particle,
the time in its first line's comment; the kind codes are those of run.h5's ``kind_codes``
attribute (:data:`weirsph.io.units.KIND_CODES`).  Each file is written to a temporary name and
renamed, so a file is there whole or not at all.
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path

import numpy as np

from .output import FRAME_FIELDS
from .units import KIND_CODES, series_unit

__all__ = ["export_csv"]

_FRAME_UNITS = {"x": "m", "z": "m", "u": "m/s", "w": "m/s", "rho": "kg/m^3", "p": "Pa", "kind": "-"}


def _write(path: Path, rows, comment: str | None = None) -> Path:
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        if comment:
            f.write(f"# {comment}\n")
        csv.writer(f).writerows(rows)
    os.replace(tmp, path)
    return path


def _cell(v: float) -> str:
    return repr(float(v)) if math.isfinite(v) else ""


def export_csv(result, out=None, frames: bool = False) -> list[Path]:
    """Write the run's series (and with ``frames`` its frames) as CSV into ``out`` (default the
    run's directory); returns the paths written."""
    d = Path(out) if out is not None else result.path.parent
    d.mkdir(parents=True, exist_ok=True)
    s = result.series
    names = ["time"] + [n for n in s if n != "time"]
    header, units, columns = [], [], []
    for n in names:
        a = np.asarray(s[n], dtype=float)
        unit = result.series_units.get(n) or series_unit(n, result.scene)
        if a.ndim == 1:
            header.append(n)
            units.append(unit)
            columns.append(a)
        else:
            for k in range(a.shape[1]):
                header.append(f"{n}[{k}]")
                units.append(unit)
                columns.append(a[:, k])
    n = min(c.size for c in columns) if columns else 0
    rows = [header, units] + [[_cell(c[i]) for c in columns] for i in range(n)]
    paths = [_write(d / "series.csv", rows)]
    if result.series_attrs:
        const = [["name", "index", "value", "unit"]]
        for name, v in result.series_attrs.items():
            unit = "m" if name.endswith("_z") else ("-" if name.endswith("_X") else "")
            for i, x in enumerate(np.atleast_1d(np.asarray(v, dtype=float))):
                const.append([name, i, _cell(x), unit])
        paths.append(_write(d / "constants.csv", const))
    if frames:
        fd = d / "frames"
        fd.mkdir(exist_ok=True)
        for k in range(len(result)):
            f = result.frame(k)
            cols = [getattr(f, fld) for fld in FRAME_FIELDS]
            rows = [list(FRAME_FIELDS), [_FRAME_UNITS[fld] for fld in FRAME_FIELDS]]
            rows += [[_cell(c[i]) if fld != "kind" else int(c[i]) for fld, c in zip(FRAME_FIELDS, cols)]
                     for i in range(f.x.size)]
            paths.append(_write(fd / f"frame_{k:05d}.csv", rows,
                                comment=f"t = {f.time!r} s, step {f.step}; kind: {KIND_CODES}"))
    return paths

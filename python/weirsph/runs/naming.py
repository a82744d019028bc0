"""Names of runs: directory names made from axis values, unique within a sweep, and the
short labels and value formatting that tables and progress lines use."""

from __future__ import annotations

import hashlib
import json
import re

__all__ = ["fmt", "run_name", "unique", "label"]


def fmt(v) -> str:
    """A value as it appears in run names, labels and table cells: true/false, %g, a,b for lists."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, list):
        return ",".join(fmt(a) for a in v)
    if isinstance(v, dict):
        return json.dumps(v, sort_keys=True)
    return str(v)


def run_name(values: dict) -> str:
    """Directory name of a run from its axis values: ``key=value_key=value`` in file-safe characters."""
    if not values:
        return "run"
    parts = [f"{k}={fmt(v)}" for k, v in values.items()]
    name = re.sub(r"[^A-Za-z0-9.,=+-]+", "_", "_".join(parts)).strip("_")
    if len(name) > 100:  # a long value: a readable head and a digest of the whole
        name = name[:80] + "-" + hashlib.sha1(name.encode()).hexdigest()[:10]
    return name


def unique(name: str, taken: set) -> str:
    """``name``, or ``name-2``, ``name-3``, ... if taken; the result is added to ``taken``."""
    k, out = 2, name
    while out in taken:
        out, k = f"{name}-{k}", k + 1
    taken.add(out)
    return out


def label(task) -> str:
    """A task's axis values as ``key = value, ...`` (its name if it has none)."""
    return ", ".join(f"{k} = {fmt(v)}" for k, v in task.values.items()) or task.name

"""Sweeps: one scene run over axes of its keys, on a Dask cluster or one run after another.

A sweep is data, a TOML file (or the same table in Python)::

    name = "tank_study"
    scene = "hydrostatic_tank"      # built-in scene or scene file (relative to the sweep file)
    combine = "product"             # every combination of the axes; "zip": i-th values together
    threads = 1                     # optional: OpenMP threads of every run (default below)

    [set]                           # fixed overrides of every run: any scene key, dotted
    t_end = 2.0

    [axes]                          # scene key -> the values it takes
    resolution = [20, 30]
    hydrostatic_correction = [true, false]
    "fluid[0].velocity" = [[0.0, 0.0], [0.1, 0.0]]

Keys are those of ``weirsph run --set`` (:func:`weirsph.scene.apply_overrides`): top-level
keys, bare effect names, dotted and indexed paths; a nested table under ``[axes]`` or
``[set]`` stands for dotted keys.  Every run's scene is validated before anything runs, so
a bad value is refused with the scene's message and nothing is written.

Each run writes ``OUT/<run>/run.h5`` (the run's name is made from its axis values, e.g.
``resolution=20_hydrostatic_correction=true``).  A run whose file has status 'complete'
for the same resolved scene is not run again, so a sweep stopped half-way and started
again runs only what is missing; a run that fails (unstable, or any error) is reported
with its error and does not stop the others.  ``OUT/summary.csv`` and ``OUT/summary.md``
hold one row per run (status, times, particles, steps, wall time, the mean of each gauge
and discharge probe over the last steady window, the E_pot drift, the error of a failed
run) and ``OUT/summary.png`` plots the numbers against the first axis.

Where the runs go: by default a Dask ``LocalCluster`` on this machine with one worker
process per core (at most one per run), each worker running one run at a time; a run of
20,000 particles or more uses the cores left per worker as OpenMP threads (fewer workers
with ``workers=`` leave more).  ``scheduler=ADDRESS`` submits to a running Dask cluster
instead (its workers need weirsph installed and the output directory on a shared file
system; start them with one thread each), and ``serial=True`` runs one after another in
this process without Dask.  Dask is an optional dependency: ``pip install weirsph[sweep]``.
"""

from __future__ import annotations

import copy
import itertools
import json
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..scene import EFFECTS, SceneError, TOP, set_key, builtin_scenes, parse_value, validate
from ..scene.load import read_text
from .executor import execute
from .naming import fmt, run_name, unique
from .table import columns, write_tables
from .task import Task

__all__ = ["Sweep", "sweep_from_dict", "is_sweep_file", "load_sweep", "parse_axis", "scene_table", "run_sweep",
           "SweepResult", "plot_summary", "SWEEP_KEYS"]

SWEEP_KEYS = ("name", "description", "scene", "combine", "threads", "set", "axes")


# ---------------------------------------------------------------------------- the sweep as data
@dataclass
class Sweep:
    """A base scene and the axes of its keys (see the module docstring).

    Attributes
    ----------
    scene : built-in scene name or path of a scene file
    axes : scene key -> list of values
    fixed : scene key -> value, applied to every run before the axes
    combine : "product" (every combination) or "zip" (the i-th value of every axis together)
    threads : OpenMP threads of every run (None: chosen per run, see :func:`cluster_shape`)
    """

    scene: str
    axes: dict[str, list]
    fixed: dict[str, Any] = field(default_factory=dict)
    combine: str = "product"
    name: str = "sweep"
    description: str = ""
    threads: int | None = None

    def points(self) -> list[dict]:
        """Axis values of every run, in order (the first axis varies slowest)."""
        keys = list(self.axes)
        if not keys:
            return [{}]
        if self.combine == "zip":
            return [dict(zip(keys, vals)) for vals in zip(*(self.axes[k] for k in keys))]
        return [dict(zip(keys, vals)) for vals in itertools.product(*(self.axes[k] for k in keys))]

    def to_dict(self) -> dict:
        return {"name": self.name, "description": self.description, "scene": self.scene, "combine": self.combine,
                **({"threads": self.threads} if self.threads else {}), "set": self.fixed, "axes": self.axes}

    def tasks(self, out: str | os.PathLike) -> list[Task]:
        """One task per run: its name, axis values, scene table (overrides applied) and output
        directory.  Every scene is validated here; the first invalid one raises SceneError."""
        base, source, origin = scene_table(self.scene)
        out = Path(out)
        tasks, names = [], set()
        for values in self.points():
            data = copy.deepcopy(base)
            for k, v in list(self.fixed.items()) + list(values.items()):
                set_key(data, k, copy.deepcopy(v))
            try:
                validate(copy.deepcopy(data), source=source, origin=origin)
            except SceneError as e:
                where = ", ".join(f"{k} = {fmt(v)}" for k, v in values.items()) or "every run"
                raise SceneError(f"sweep run ({where}): {e}") from None
            name = unique(run_name(values), names)
            tasks.append(Task(name, dict(values), data, source, origin, str(out / name), self.threads))
        return tasks


def _flatten(table: dict, prefix: str = "") -> dict:
    """{'effects': {'wall_repulsion': [...]}} -> {'effects.wall_repulsion': [...]}."""
    out = {}
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):
            out.update(_flatten(v, key))
        else:
            out[key] = v
    return out


def _check_key(key: str, where: str) -> None:
    head = key.split(".", 1)[0].split("[", 1)[0]
    if head not in TOP and not (key in EFFECTS and "." not in key):
        raise SceneError(f"{where}: unknown scene key '{key}'; top-level keys: {', '.join(sorted(TOP))}")


def sweep_from_dict(table: dict, base_dir: Path | None = None) -> Sweep:
    """A :class:`Sweep` from a sweep table, checked: SceneError names the key and value."""
    for k in table:
        if k not in SWEEP_KEYS:
            raise SceneError(f"sweep: unknown key '{k}' (value {table[k]!r}); allowed: {', '.join(SWEEP_KEYS)}")
    scene = table.get("scene")
    if not isinstance(scene, str):
        raise SceneError(f"sweep: 'scene' = {scene!r}: give a built-in scene name or a scene file")
    if scene not in builtin_scenes() and base_dir is not None and not Path(scene).is_absolute():
        scene = str(base_dir / scene)
    combine = table.get("combine", "product")
    if combine not in ("product", "zip"):
        raise SceneError(f"sweep: 'combine' = {combine!r}: must be 'product' or 'zip'")
    threads = table.get("threads")
    if threads is not None and (not isinstance(threads, int) or isinstance(threads, bool) or threads < 1):
        raise SceneError(f"sweep: 'threads' = {threads!r}: must be a whole number >= 1")
    for part in ("set", "axes"):
        if not isinstance(table.get(part, {}), dict):
            raise SceneError(f"sweep: '{part}' must be a table, got {table[part]!r}")
    fixed = _flatten(table.get("set", {}))
    axes = _flatten(table.get("axes", {}))
    for k in fixed:
        _check_key(k, "sweep.set")
    for k, v in axes.items():
        _check_key(k, "sweep.axes")
        if not isinstance(v, list) or not v:
            raise SceneError(f"sweep: axis '{k}' = {v!r}: must be a non-empty array of values")
    if combine == "zip" and len({len(v) for v in axes.values()}) > 1:
        lens = ", ".join(f"{k}: {len(v)}" for k, v in axes.items())
        raise SceneError(f"sweep: combine = 'zip' needs axes of one length ({lens})")
    return Sweep(scene=scene, axes=axes, fixed=fixed, combine=combine, name=str(table.get("name", "sweep")),
                 description=str(table.get("description", "")), threads=threads)


def is_sweep_file(path: str | os.PathLike) -> bool:
    """True for a TOML file that is a sweep (a 'scene' key and no fluid), not a scene."""
    p = Path(path)
    if not p.is_file() or p.suffix != ".toml":
        return False
    try:
        table = tomllib.loads(read_text(p))
    except (OSError, SceneError, tomllib.TOMLDecodeError):
        return False
    return isinstance(table.get("scene"), str) and "fluid" not in table


def load_sweep(path: str | os.PathLike) -> Sweep:
    """Read a sweep TOML file (scene paths in it are relative to the file)."""
    p = Path(path)
    try:
        table = tomllib.loads(read_text(p, "sweep file"))
    except OSError as e:
        raise SceneError(f"sweep file {p}: {e.strerror or e}") from None
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"sweep file {p}: not valid TOML: {e}") from None
    return sweep_from_dict(table, base_dir=p.parent)


def parse_axis(text: str) -> tuple[str, list]:
    """``KEY=V1,V2,...`` (the CLI's --axis) -> (key, values); values are TOML, bare words strings.

    ``resolution=20,30`` -> [20, 30]; ``domain.x=[-0.2,1.4],[-0.2,1.8]`` -> two pairs.
    """
    if "=" not in text:
        raise SceneError(f"--axis {text!r}: expected KEY=V1,V2,...")
    key, rhs = (s.strip() for s in text.split("=", 1))
    try:
        values = tomllib.loads(f"v = [{rhs}]")["v"]
    except tomllib.TOMLDecodeError:
        values = [parse_value(v.strip()) for v in rhs.split(",")]
    if not key or not values:
        raise SceneError(f"--axis {text!r}: expected KEY=V1,V2,...")
    return key, values


def scene_table(scene: str) -> tuple[dict, str, str]:
    """A built-in scene or scene file as a raw table (for overrides), its TOML text and its
    origin (as weirsph.load_scene has them)."""
    builtins = builtin_scenes()
    path = builtins.get(scene) if scene in builtins else Path(scene)
    if not path.is_file():
        raise SceneError(f"scene {scene!r}: no such file and no built-in scene of that name "
                         f"(built-in: {', '.join(sorted(builtins))})")
    source = read_text(path, "scene file")
    try:
        data = tomllib.loads(source)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"scene file {path}: not valid TOML: {e}") from None
    return data, source, scene if scene in builtins else str(path)


# ---------------------------------------------------------------------------- the summary
NOT_PLOTTED = ("particles", "steps", "time_s")


#: units of the columns every row has (the probes' come from the scene: weirsph.io.units)
ROW_UNITS = {"wall_s": "s", "steady_time_s": "s", "time_s": "s", "drift_percent": "%", "max_drho": "-",
             "resolution": "-", "courant": "-", "t_end": "s", "c0": "m/s", "nu": "m^2/s", "depth": "m"}


def column_unit(key: str, scene=None) -> str:
    """The unit of a summary column: the row's own (:data:`ROW_UNITS`), else a probe's series
    unit from the scene (a gauge m, a discharge m^2/s), else ''."""
    if key.split(".")[-1] in ROW_UNITS:
        return ROW_UNITS[key.split(".")[-1]]
    if scene is not None:
        from ..io.units import series_unit

        return series_unit(key, scene)
    return ""


def _label(key: str, scene=None) -> str:
    unit = column_unit(key, scene)
    return f"{key} [{unit}]" if unit else key


def plot_summary(rows: list[dict], axes: list[str], out: str | os.PathLike, title: str = "",
                 scene=None) -> Path | None:
    """``OUT/summary.png``: every numeric column of the complete runs against the first axis,
    one line per combination of the other axes (categories for non-numeric axis values); each
    axis labelled with its unit where known (:func:`column_unit`, the probes' from ``scene``)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    good = [r for r in rows if r.get("status") == "complete"]
    if not good:
        return None
    skip = set(axes) | {"run", "status", "error", "resumed"} | set(NOT_PLOTTED)
    metrics = [k for k in columns(good, [], last=("error",), skip=("resumed",)) if k not in skip
               and all(isinstance(r.get(k), (int, float)) and not isinstance(r.get(k), bool) for r in good)
               and any(math.isfinite(float(r[k])) for r in good)]
    if not metrics:
        return None
    xkey = axes[0] if axes else None
    xs = [r.get(xkey) for r in good] if xkey else [r["run"] for r in good]
    numeric = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in xs)
    cats = list(dict.fromkeys(fmt(x) for x in xs))
    groups: dict[str, list] = {}
    for r in good:
        g = ", ".join(f"{k} = {fmt(r.get(k))}" for k in axes[1:])
        groups.setdefault(g, []).append(r)
    ncol = min(3, len(metrics))
    nrow = math.ceil(len(metrics) / ncol)
    fig = Figure(figsize=(4.2 * ncol, 3.2 * nrow + 0.6), layout="constrained")
    for i, key in enumerate(metrics):
        ax = fig.add_subplot(nrow, ncol, i + 1)
        for g, rs in groups.items():
            x = [r.get(xkey) if numeric else cats.index(fmt(r.get(xkey) if xkey else r["run"])) for r in rs]
            order = np.argsort(x)
            ax.plot(np.asarray(x, dtype=float)[order], np.asarray([r[key] for r in rs], dtype=float)[order],
                    marker="o", label=g or None)
        if not numeric:
            ax.set_xticks(range(len(cats)), cats, rotation=30 if len(cats) > 3 else 0, fontsize=8)
        ax.set_xlabel(_label(xkey, scene) if xkey else "run")
        ax.set_ylabel(_label(key, scene), fontsize=8)
        ax.set_title(key, fontsize=9)
        ax.grid(True, alpha=0.3)
        if i == 0 and any(groups):
            ax.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    path = Path(out) / "summary.png"
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=120)
    return path


@dataclass
class SweepResult:
    """What a sweep left: its rows (task order), the table and figure files, the failed runs."""

    rows: list[dict]
    out: Path
    files: list[Path]

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.rows if r.get("status") != "complete"]


def run_sweep(sweep: Sweep | dict | str | os.PathLike, out: str | os.PathLike, scheduler: str | None = None,
              workers: int | None = None, serial: bool = False, client=None, progress: bool | None = None,
              stream=None) -> SweepResult:
    """Run a sweep (a :class:`Sweep`, its table or a sweep file) into ``out``; see the module docstring.

    Every run's scene is validated first (SceneError before anything is written).  Returns a
    :class:`SweepResult`; failed runs are in its rows with their error, never raised.
    """
    if isinstance(sweep, dict):
        sweep = sweep_from_dict(sweep)
    elif not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep)
    tasks = sweep.tasks(out)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep.json").write_text(json.dumps(sweep.to_dict(), indent=2) + "\n", encoding="utf-8")
    rows = execute(tasks, scheduler=scheduler, workers=workers, serial=serial, client=client, progress=progress,
                   stream=stream)
    axes = list(sweep.axes)
    title = sweep.name if sweep.name == sweep.scene else f"{sweep.name}: {sweep.scene}"
    files = list(write_tables(rows, out, ["run", *axes, "status"], title=f"Sweep {title}"))
    try:
        first = tasks[0].validated() if tasks else None
    except Exception:  # noqa: BLE001 - the units are a label's detail, never a sweep's failure
        first = None
    fig = plot_summary(rows, axes, out, title=title, scene=first)
    if fig is not None:
        files.append(fig)
    return SweepResult(rows=rows, out=out, files=files)

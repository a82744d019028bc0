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
import csv
import itertools
import json
import math
import os
import re
import sys
import threading
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .scene import EFFECTS, SceneError, TOP, _set_key, builtin_scenes, parse_value, validate

__all__ = ["Sweep", "load_sweep", "run_sweep", "execute", "run_task", "is_finished", "measure_run",
           "write_summary", "plot_summary", "cluster_shape", "parse_axis", "SweepResult", "TOPIC"]

#: Dask event topic of the per-run progress messages
TOPIC = "weirsph-progress"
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

    def tasks(self, out: str | os.PathLike) -> list[dict]:
        """One task per run: its name, axis values, scene table (overrides applied) and output
        directory.  Every scene is validated here; the first invalid one raises SceneError."""
        base, source, origin = _load_table(self.scene)
        out = Path(out)
        tasks, names = [], set()
        for values in self.points():
            data = copy.deepcopy(base)
            for k, v in list(self.fixed.items()) + list(values.items()):
                _set_key(data, k, copy.deepcopy(v))
            try:
                validate(copy.deepcopy(data), source=source, origin=origin)
            except SceneError as e:
                where = ", ".join(f"{k} = {_fmt(v)}" for k, v in values.items()) or "every run"
                raise SceneError(f"sweep run ({where}): {e}") from None
            name = _unique(run_name(values), names)
            tasks.append(_task(name, values, data, source, origin, out / name, self.threads))
        return tasks


def _task(name, values, data, source, origin, out, threads, measure="probes") -> dict:
    """A plain, picklable description of one run (what a Dask worker receives)."""
    return {"name": name, "values": dict(values), "scene": data, "source": source, "origin": origin,
            "out": str(out), "threads": threads, "omp": 1, "measure": measure}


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
        table = tomllib.loads(p.read_text())
    except (OSError, tomllib.TOMLDecodeError):
        return False
    return isinstance(table.get("scene"), str) and "fluid" not in table


def load_sweep(path: str | os.PathLike) -> Sweep:
    """Read a sweep TOML file (scene paths in it are relative to the file)."""
    p = Path(path)
    try:
        table = tomllib.loads(p.read_text())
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


def _load_table(scene: str) -> tuple[dict, str, str]:
    """The base scene as a raw table, its TOML text and its origin (as load_scene does)."""
    builtins = builtin_scenes()
    path = builtins.get(scene) if scene in builtins else Path(scene)
    if not path.is_file():
        raise SceneError(f"scene {scene!r}: no such file and no built-in scene of that name "
                         f"(built-in: {', '.join(sorted(builtins))})")
    source = path.read_text()
    try:
        data = tomllib.loads(source)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"scene file {path}: not valid TOML: {e}") from None
    return data, source, scene if scene in builtins else str(path)


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, list):
        return ",".join(_fmt(a) for a in v)
    if isinstance(v, dict):
        return json.dumps(v, sort_keys=True)
    return str(v)


def run_name(values: dict) -> str:
    """Directory name of a run from its axis values: ``key=value_key=value`` in file-safe characters."""
    if not values:
        return "run"
    parts = [f"{k}={_fmt(v)}" for k, v in values.items()]
    name = re.sub(r"[^A-Za-z0-9.,=+-]+", "_", "_".join(parts)).strip("_")
    if len(name) > 100:  # a long value: a readable head and a digest of the whole
        import hashlib

        name = name[:80] + "-" + hashlib.sha1(name.encode()).hexdigest()[:10]
    return name


def _unique(name: str, taken: set) -> str:
    k, out = 2, name
    while out in taken:
        out, k = f"{name}-{k}", k + 1
    taken.add(out)
    return out


# ---------------------------------------------------------------------------- one run (on a worker)
def is_finished(out: str | os.PathLike, scene) -> bool:
    """True if ``out/run.h5`` is a complete run of this very scene (same resolved TOML)."""
    from .output import RunFileError, open_run

    path = Path(out) / "run.h5"
    if not path.is_file():
        return False
    try:
        with open_run(path) as f:
            return str(f.attrs.get("status", "")) == "complete" and \
                str(f["scene"].attrs.get("resolved_toml", "")) == scene.to_toml()
    except (RunFileError, OSError, KeyError):
        return False


def _summary_numbers(summary: str) -> dict:
    m = re.search(r"(\d+) particles \((\d+) fluid\), (\d+) steps, ([\d.]+) s wall", summary)
    if not m:
        return {}
    return {"particles": int(m[1]), "steps": int(m[3]), "wall_s": float(m[4])}


def run_facts(result) -> dict:
    """Status, simulated time, steady-stop time, particles, steps and wall time of a run file."""
    from .output import open_run

    with open_run(result.path) as f:
        steady = float(f.attrs.get("steady_time", math.nan))
    t = result.series.get("time", np.zeros(0))
    row = {"status": result.status, "time_s": float(t[-1]) if t.size else math.nan, "steady_time_s": steady}
    row.update(_summary_numbers(result.summary))
    return row


def measure_run(result) -> dict:
    """Numbers of any run: the mean of every gauge and discharge probe over the last steady
    window (:func:`weirsph.plots.steady_window`), the final E_pot drift [%] and max |rho/rho0 - 1|."""
    from .analysis.series import steady_window

    s = result.series
    row = {}
    if s.get("time") is not None and s["time"].size:
        m = steady_window(result)
        for p in result.scene["probe"]:
            if p.get("type") in ("gauge", "discharge") and p["name"] in s:
                v = s[p["name"]][m]
                row[p["name"]] = float(np.nanmean(v)) if np.isfinite(v).any() else math.nan
        e = result.energy_drift()
        row["drift_percent"] = float(100.0 * e[-1]) if np.isfinite(e[-1]) else math.nan
        row["max_drho"] = float(np.nanmax(s["max_drho"]))
    return row


def _measure(name: str) -> Callable:
    if name == "rating":
        from .rating import measure_rating

        return measure_rating
    if name.startswith("study:"):  # the accuracy-cost study's cases (weirsph.study)
        from .study import MEASURES

        return MEASURES[name.split(":", 1)[1]]
    return measure_run


def _auto_threads(scene, omp: int) -> int:
    """OpenMP threads of a run given ``omp`` cores: 1 below SMALL_RUN particles (where a second
    thread gains little and waiting threads spin), else all ``omp``."""
    from .compile import compile_scene
    from .solver import SMALL_RUN

    if omp <= 1:
        return 1
    return omp if compile_scene(scene).store.n >= SMALL_RUN else 1


def _worker_reporter() -> Callable | None:
    """A function sending progress messages to the Dask client, when running in a Dask worker."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):
        return None
    return lambda msg: worker.log_event(TOPIC, msg)


def run_task(task: dict, report: Callable | None = None) -> dict:
    """Run one task (see :meth:`Sweep.tasks`) unless its run is already complete; never raises.

    Returns its summary row: the run's name and axis values, ``status`` ('complete',
    'unstable' or 'failed'), the numbers of :func:`run_facts` and of the task's measure, and
    ``error`` (the message of a failed run, else '').  ``resumed`` is True for a run found
    complete, which is not run again.  ``report`` (default: the Dask client, inside a worker)
    receives a dict {name, t, t_end, steps} at most every two seconds.
    """
    from .analysis import Result
    from .solver import InstabilityError, run

    report = report or _worker_reporter()
    out = Path(task["out"])
    row = {"run": task["name"], **task["values"]}
    start = time.perf_counter()
    try:
        scene = validate(copy.deepcopy(task["scene"]), source=task["source"], origin=task["origin"])
        resumed = is_finished(out, scene)
        if not resumed:
            threads = task["threads"] or _auto_threads(scene, task.get("omp", 1))
            hook = _throttled(report, task["name"], float(scene["t_end"])) if report is not None else None
            run(scene, out, progress=False, threads=threads, quiet=True, on_progress=hook)
    except InstabilityError as e:
        row.update(_facts_if_any(out), status="unstable", error=str(e), resumed=False)
        row.setdefault("wall_s", time.perf_counter() - start)
        return row
    except Exception as e:  # noqa: BLE001 - a failed run is reported, never raised
        row.update(_facts_if_any(out), status="failed", error=f"{type(e).__name__}: {e}", resumed=False)
        row["wall_s"] = row.get("wall_s", time.perf_counter() - start)
        return row
    result = Result(out)
    row.update(run_facts(result), resumed=resumed, error="")
    try:
        row.update(_measure(task["measure"])(result))
    except Exception as e:  # noqa: BLE001 - the run is complete; say why its numbers are missing
        row["error"] = f"measurement failed: {type(e).__name__}: {e}"
    return row


def _throttled(report: Callable, name: str, t_end: float, every: float = 2.0) -> Callable:
    """An on_progress hook of the solver that sends {name, t, t_end, steps} at most every
    ``every`` seconds of wall time (and once at the start)."""
    report({"name": name, "t": 0.0, "t_end": t_end, "steps": 0})
    last = [time.perf_counter()]

    def hook(t: float, steps: int) -> None:
        now = time.perf_counter()
        if now - last[0] >= every:
            last[0] = now
            report({"name": name, "t": t, "t_end": t_end, "steps": steps})

    return hook


def _facts_if_any(out: Path) -> dict:
    """run_facts of a run file that exists (a failed run keeps what it wrote), else {}."""
    from .analysis import Result
    from .output import RunFileError

    try:
        facts = run_facts(Result(out))
    except (RunFileError, OSError, KeyError):
        return {}
    facts.pop("status", None)
    return facts


# ---------------------------------------------------------------------------- running many
def cluster_shape(n_runs: int, workers: int | None = None, cores: int | None = None) -> tuple[int, int]:
    """(workers, cores per worker) of the LocalCluster for ``n_runs`` runs.

    One single-threaded worker per core, but no more workers than runs; the cores left over
    per worker (``cores // workers``) are the OpenMP threads a large run may use.
    """
    if cores is None:
        try:
            from dask.system import CPU_COUNT as cores  # cgroups and CPU affinity respected
        except ImportError:
            cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    cores = max(1, int(cores))
    if workers is None:
        workers = max(1, min(cores, n_runs))
    return workers, max(1, cores // workers)


class SweepProgress:
    """Progress of a sweep on stderr: a line per finished run and an overall line.

    The overall line (finished, failed, running runs with their simulated time t / t_end) is
    redrawn in place on a terminal and printed every ``interval`` seconds otherwise.
    """

    def __init__(self, tasks: list[dict], stream=None, live: bool | None = None, interval: float = 30.0):
        self.stream = stream or sys.stderr
        self.total = len(tasks)
        self.live = self.stream.isatty() if live is None else live
        self.interval = 0.5 if self.live else interval
        self.labels = {t["name"]: _label(t) for t in tasks}
        self.running: dict[str, tuple[float, float]] = {}
        self.done = 0
        self.failed = 0
        self.start = time.perf_counter()
        self.last = self.start
        self.lock = threading.Lock()
        self.enabled = True

    def event(self, msg: dict) -> None:
        with self.lock:
            if msg.get("name") in self.labels:
                self.running[msg["name"]] = (float(msg["t"]), float(msg["t_end"]))

    def dask_handler(self, event) -> None:
        """Handler of Client.subscribe_topic: events come as (timestamp, message)."""
        msg = event[1] if isinstance(event, tuple) else event
        if isinstance(msg, dict):
            self.event(msg)

    def finished(self, row: dict) -> None:
        with self.lock:
            self.running.pop(row["run"], None)
            self.done += 1
            ok = row["status"] == "complete"
            self.failed += not ok
            what = "finished before, not run again" if row.get("resumed") else row["status"]
            extra = ""
            if ok and not row.get("resumed"):
                steady = row.get("steady_time_s", math.nan)
                extra = f", {row.get('wall_s', math.nan):.3g} s wall, t = {row.get('time_s', math.nan):.3g} s" + \
                        (" (steady)" if isinstance(steady, float) and math.isfinite(steady) else "")
            if row.get("error"):
                extra += f": {row['error']}"
            self._clear()
            self.stream.write(f"[{self.done}/{self.total}] {self.labels.get(row['run'], row['run'])}: {what}{extra}\n")
            self.stream.flush()
            if self.live:
                self._draw()

    def tick(self) -> None:
        now = time.perf_counter()
        if now - self.last >= self.interval:
            with self.lock:
                self._draw()

    def line(self) -> str:
        runs = "; ".join(f"{self.labels[n]} t = {t:.3g}/{te:.3g} s" for n, (t, te) in sorted(self.running.items()))
        return (f"sweep: {self.done}/{self.total} done, {self.failed} failed, {len(self.running)} running"
                + (f" ({runs})" if runs else "") + f", {time.perf_counter() - self.start:.0f} s elapsed")

    def _draw(self) -> None:
        self.last = time.perf_counter()
        if not self.enabled:
            return
        if self.live:
            self.stream.write("\r" + self.line()[:200] + "\033[K")
        elif self.running:
            self.stream.write(self.line() + "\n")
        self.stream.flush()

    def _clear(self) -> None:
        if self.live and self.enabled:
            self.stream.write("\r\033[K")

    def close(self) -> None:
        if self.live and self.enabled:
            self.stream.write("\r\033[K")
            self.stream.flush()


def _label(task: dict) -> str:
    return ", ".join(f"{k} = {_fmt(v)}" for k, v in task["values"].items()) or task["name"]


def execute(tasks: list[dict], scheduler: str | None = None, workers: int | None = None, serial: bool = False,
            client=None, progress: bool | None = None, stream=None) -> list[dict]:
    """Run the tasks, skipping complete ones, and return their rows in task order.

    ``serial``: one after another in this process.  ``client``: a ``distributed.Client`` to
    use as it is.  ``scheduler``: the address of a running Dask scheduler.  Otherwise a
    ``LocalCluster`` shaped by :func:`cluster_shape`, closed at the end.  ``progress``:
    True/False forces the live progress line on or off (default: on a terminal).
    """
    stream = stream or sys.stderr
    show = SweepProgress(tasks, stream=stream, live=progress if progress is not None else None)
    if progress is False:
        show.enabled = False
    rows: dict[str, dict] = {}
    todo = []
    for t in tasks:  # complete runs need no worker: read them here (the worker would do the same)
        scene = validate(copy.deepcopy(t["scene"]), source=t["source"], origin=t["origin"])
        if is_finished(t["out"], scene):
            rows[t["name"]] = run_task(t)
            show.finished(rows[t["name"]])
        else:
            todo.append(t)
    if todo and serial:
        cores = cluster_shape(1)[1]  # one run at a time: a large one may use every core
        for t in todo:
            t = dict(t, omp=cores)
            rows[t["name"]] = run_task(t, report=lambda msg: (show.event(msg), show.tick()))
            show.finished(rows[t["name"]])
    elif todo:
        rows.update(_execute_dask(todo, show, scheduler, workers, client))
    show.close()
    return [rows[t["name"]] for t in tasks]


def _execute_dask(todo, show, scheduler, workers, client) -> dict:
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise SceneError("sweeps on Dask need the 'distributed' package: pip install 'weirsph[sweep]' "
                         "(or run one after another with --serial)") from None
    own_client, cluster = client is None, None
    if client is None:
        if scheduler:
            client = Client(scheduler)
            omp = 1
        else:
            import logging

            n, omp = cluster_shape(len(todo), workers)
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                   silence_logs=logging.ERROR)
            client = Client(cluster)
    else:
        omp = 1
    rows = {}
    futures = {}
    try:
        try:
            client.subscribe_topic(TOPIC, show.dask_handler)
        except (AttributeError, NotImplementedError):  # an old distributed: finish lines only
            pass
        for t in todo:
            t = dict(t, omp=omp)
            fut = client.submit(run_task, t, key=f"weirsph-run-{t['name']}-{time.time_ns()}", pure=False)
            futures[fut] = t
        pending = set(futures)
        while pending:
            for fut in [f for f in pending if f.done()]:
                pending.discard(fut)
                t = futures[fut]
                try:
                    row = fut.result()
                except Exception as e:  # noqa: BLE001 - a worker that died, a lost connection
                    row = {"run": t["name"], **t["values"], "status": "failed", "resumed": False,
                           "error": f"{type(e).__name__}: {e}"}
                rows[t["name"]] = row
                show.finished(row)
            show.tick()
            if pending:
                time.sleep(0.2)
    finally:
        try:
            client.unsubscribe_topic(TOPIC)
        except Exception:  # noqa: BLE001
            pass
        if own_client:
            for fut in futures:
                if not fut.done():
                    fut.cancel()
            client.close()
            if cluster is not None:
                cluster.close()
    return rows


# ---------------------------------------------------------------------------- tables and plots
def _columns(rows: list[dict], first: list[str]) -> list[str]:
    cols = list(first)
    for r in rows:
        for k in r:
            if k not in cols and k not in ("error", "resumed"):
                cols.append(k)
    return cols + ["error"]


def _cell(v, markdown: bool) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "" if markdown else "nan"
        return f"{v:.4g}" if markdown else repr(v)
    if isinstance(v, (list, dict)):
        return _fmt(v)
    text = str(v)
    return text.replace("|", "\\|").replace("\n", " ") if markdown else text


def write_summary(rows: list[dict], out: str | os.PathLike, first: list[str], stem: str = "summary",
                  title: str = "") -> tuple[Path, Path]:
    """Write ``OUT/<stem>.csv`` (full precision) and ``OUT/<stem>.md`` (4 significant digits)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cols = _columns(rows, first)
    csv_path, md_path = out / f"{stem}.csv", out / f"{stem}.md"
    with open(csv_path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([_cell(r.get(c), False) for c in cols])
    lines = ([f"# {title}", ""] if title else []) + ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(_cell(r.get(c), True) for c in cols) + " |" for r in rows]
    md_path.write_text("\n".join(lines) + "\n")
    return csv_path, md_path


def markdown_table(rows: list[dict], cols: list[str]) -> str:
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(_cell(r.get(c), True) for c in cols) + " |" for r in rows]
    return "\n".join(lines)


NOT_PLOTTED = ("particles", "steps", "time_s")


def plot_summary(rows: list[dict], axes: list[str], out: str | os.PathLike, title: str = "") -> Path | None:
    """``OUT/summary.png``: every numeric column of the complete runs against the first axis,
    one line per combination of the other axes (categories for non-numeric axis values)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    good = [r for r in rows if r.get("status") == "complete"]
    if not good:
        return None
    skip = set(axes) | {"run", "status", "error", "resumed"} | set(NOT_PLOTTED)
    metrics = [k for k in _columns(good, []) if k not in skip
               and all(isinstance(r.get(k), (int, float)) and not isinstance(r.get(k), bool) for r in good)
               and any(math.isfinite(float(r[k])) for r in good)]
    if not metrics:
        return None
    xkey = axes[0] if axes else None
    xs = [r.get(xkey) for r in good] if xkey else [r["run"] for r in good]
    numeric = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in xs)
    cats = list(dict.fromkeys(_fmt(x) for x in xs))
    groups: dict[str, list] = {}
    for r in good:
        g = ", ".join(f"{k} = {_fmt(r.get(k))}" for k in axes[1:])
        groups.setdefault(g, []).append(r)
    ncol = min(3, len(metrics))
    nrow = math.ceil(len(metrics) / ncol)
    fig = Figure(figsize=(4.2 * ncol, 3.2 * nrow + 0.6), layout="constrained")
    for i, key in enumerate(metrics):
        ax = fig.add_subplot(nrow, ncol, i + 1)
        for g, rs in groups.items():
            x = [r.get(xkey) if numeric else cats.index(_fmt(r.get(xkey) if xkey else r["run"])) for r in rs]
            order = np.argsort(x)
            ax.plot(np.asarray(x, dtype=float)[order], np.asarray([r[key] for r in rs], dtype=float)[order],
                    marker="o", label=g or None)
        if not numeric:
            ax.set_xticks(range(len(cats)), cats, rotation=30 if len(cats) > 3 else 0, fontsize=8)
        ax.set_xlabel(xkey or "run")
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
    (out / "sweep.json").write_text(json.dumps(sweep.to_dict(), indent=2) + "\n")
    rows = execute(tasks, scheduler=scheduler, workers=workers, serial=serial, client=client, progress=progress,
                   stream=stream)
    axes = list(sweep.axes)
    title = sweep.name if sweep.name == sweep.scene else f"{sweep.name}: {sweep.scene}"
    files = list(write_summary(rows, out, ["run", *axes, "status"], title=f"Sweep {title}"))
    fig = plot_summary(rows, axes, out, title=title)
    if fig is not None:
        files.append(fig)
    return SweepResult(rows=rows, out=out, files=files)

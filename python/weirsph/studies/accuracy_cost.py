"""Accuracy against cost: each benchmark case over resolutions, correction and integrator.

``weirsph study accuracy-cost`` (:func:`run_study`) runs every combination of

* a case of METHOD §7 (:data:`CASES`): ``tank`` (the still tank, §7.1), ``drain`` (the
  draining tank, §7.2) and ``weir`` (the sharp-crested weir with inflow, §7.4);
* its resolutions H/dx (defaults :attr:`Case.resolutions`: 20, 30, 40, 60 for the tank,
  20, 30, 40 for the draining tank, 40, 60, 80 for the weir);
* the hydrostatic correction Pi_ij of METHOD §3 on and off;
* the time integrator, ``rk4`` (four force sweeps a step) or ``symplectic`` (two), each at
  its default Courant number (:data:`weirsph.scene.INTEGRATORS`);

and measures each run's error and cost.  The errors (:data:`CASES`, ``Case.metrics``):

tank   E_pot drift [E_pot(t*) - E_pot(0)]/E_pot(0) at t* = t sqrt(g/H) (default 13, the end
       of the run), a fraction (signed in the CSV; its magnitude is the error).
drain  the time at which the sloshing-averaged head falls to 0.2 delta, relative to the
       Gamma solution's (:func:`drain_figures`), and the RMS of the sloshing-averaged head
       minus Gamma's h(t) over the run [m].
weir   the RMS of the time-averaged upper and lower nappes against the Lodomez polynomials
       [units of h0] and the discharge error q/0.203 - 1 through the approach section
       (:func:`weir_figures`), over the last second before the steady-state stop.

The cost is the CPU time of a run: the wall time of its time loop on one OpenMP thread
(every study run is single-threaded; on a machine shared with other jobs the wall time
includes the waits for a core).  The CPU time the process spent in the loop (run.h5
attribute ``cpu_seconds``, which leaves those waits out) is kept beside it as
``process_cpu_s``, a check on how much sharing the machine inflated the wall time.

The runs go through :func:`weirsph.runs.execute`: a Dask
LocalCluster by default, ``workers=N``, ``scheduler=ADDRESS`` or ``serial=True``.  Each run
writes ``OUT/<case>/<run>/run.h5``; a run already complete for the same scene is not run
again, so a stopped study restarts where it stopped.  The study writes

``OUT/study.csv``  one row per run and error metric: the case, H/dx, correction, integrator,
                   status, particles, steps, force sweeps, CPU and wall seconds, the metric's
                   name, signed value, error (its magnitude), unit and whether the run is on
                   the Pareto front of that metric;
``OUT/study.md``   a table per case, Pareto-optimal rows marked, and each front read both ways;
``OUT/study.png``  per case and metric: error against CPU time, log-log, one marker per
                   correction and integrator, the front as a step line, points labelled H/dx.

A point is on the Pareto front (:func:`pareto_front`) when no other run is at least as cheap
and at least as accurate and strictly better in one of the two.  For an error goal the
cheapest setting is the first front point (in order of cost) that meets it; for a time
budget the most accurate is the last front point within it.
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from ..analysis.series import running_mean, sample_count, time_average
from .weir import weir_measures
from ..hydraulics import G, draining_tank_head, draining_tank_time, nappe_rms, sloshing_period
from ..runs import Task, columns, execute, markdown_lines, scene_table, write_csv
from ..scene import INTEGRATORS, SceneError, set_key, validate

__all__ = ["CASES", "Case", "Metric", "DEFAULT_T_STAR", "study_tasks", "run_study", "StudyResult", "pareto_front",
           "study_rows", "write_study_csv", "study_markdown", "plot_study", "measure_tank", "measure_drain",
           "measure_weir", "drain_figures", "weir_figures"]

#: t* = t sqrt(g/H) at which the tank's E_pot drift is read (the end of its runs)
DEFAULT_T_STAR = 13.0
#: end time of the draining-tank runs [s] (Gamma reaches 0.2 delta at 4.27 s)
DRAIN_T_END = 8.0
#: the draining tank's head is compared with Gamma down to this fraction of delta
DRAIN_HEAD_FRACTION = 0.2
#: seconds before the weir's steady-state stop (or its end) over which its figures average
WEIR_WINDOW = 1.0
#: correction axis values and their names in file names and tables
CORRECTION_NAMES = {True: "on", False: "off"}


@dataclass(frozen=True)
class Metric:
    """One error of a case.

    key : column of the measured row holding the signed value
    name : short name in tables and legends
    unit : unit of the value in the CSV
    scale, shown_unit, fmt : how tables and plots show it (value * scale, in shown_unit)
    """

    key: str
    name: str
    unit: str
    scale: float = 1.0
    shown_unit: str = ""
    fmt: str = "{:.3g}"
    description: str = ""
    signed: bool = True  #: the value has a sign worth showing (a drift, an error); False for an RMS

    def number(self, value: float, signed: bool = False) -> str:
        """``value`` scaled and formatted, without the unit ('' for NaN or None)."""
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return ""
        return (self.fmt.replace("{:", "{:+") if signed else self.fmt).format(value * self.scale)

    def show(self, value: float, signed: bool = False) -> str:
        """``value`` scaled, formatted and followed by its shown unit."""
        text = self.number(value, signed)
        return f"{text} {self.shown_unit}".strip() if text else ""


@dataclass(frozen=True)
class Case:
    """A benchmark case of the study: its scene, default resolutions and error metrics."""

    name: str
    scene: str
    title: str
    resolutions: tuple[float, ...]
    metrics: tuple[Metric, ...]
    measure: str  #: name of its measure function in :data:`MEASURES`
    fixed: dict = field(default_factory=dict)  #: scene keys set in every run of the case


CASES: dict[str, Case] = {
    "tank": Case(
        "tank", "hydrostatic_tank", "Hydrostatic tank (METHOD §7.1)", (20, 30, 40, 60),
        (Metric("epot_drift", "E_pot drift", "fraction", 100.0, "%", "{:.3g}",
                "[E_pot(t*) - E_pot(0)]/E_pot(0) at the end of the run"),),
        "tank"),
    "drain": Case(
        "drain", "draining_tank", "Draining tank against the Gamma solution (METHOD §7.2)", (20, 30, 40),
        (Metric("t_head_error", "t(h = 0.2 delta) error", "fraction", 100.0, "%", "{:.3g}",
                "time at which the sloshing-averaged head falls to 0.2 delta, SPH/Gamma - 1"),
         Metric("head_rms_m", "RMS of h - Gamma", "m", 1000.0, "mm", "{:.3g}",
                "RMS over the run of the sloshing-averaged head minus Gamma's h(t)", False)),
        "drain", {"t_end": DRAIN_T_END}),
    "weir": Case(
        "weir", "sharp_crested_weir", "Sharp-crested weir against Lodomez et al. (2014) (METHOD §7.4)", (40, 60, 80),
        (Metric("rms_upper", "upper nappe RMS", "h0", 1.0, "h0", "{:.3f}",
                "RMS of the time-averaged upper nappe against Lodomez, -1 < X < 2", False),
         Metric("rms_lower", "lower nappe RMS", "h0", 1.0, "h0", "{:.3f}",
                "RMS of the time-averaged lower nappe against Lodomez, 0 < X < 1.5", False),
         Metric("q_error", "discharge error", "fraction", 100.0, "%", "{:.3g}",
                "q through x = 1.0 m over the last second before the steady stop, / 0.203 - 1")),
        "weir"),
}


# ---------------------------------------------------------------------------- measurements
def _window_means(t, values, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Means over every whole window of ``seconds`` (a whole number of samples, at least one;
    the median spacing sets the count) and the times at their middles."""
    t = np.asarray(t, dtype=float)
    n = min(sample_count(t, seconds), max(t.size, 1))
    mean = running_mean(values, n, full=True)
    return t[n // 2: n // 2 + mean.size], mean


def drain_figures(result) -> dict:
    """The draining tank's head against the Gamma solution (METHOD §7.2).

    Gamma assumes a horizontal free surface; the release sets the tank sloshing, so the head
    (the ``level`` gauge minus the crest) is averaged over one period of the first sloshing
    mode, :func:`weirsph.hydraulics.sloshing_period` with k = pi/L over the depth w left at
    the end (1.23 s for L = 1 m, w = 0.4 m).  L is the length of the water block, delta its
    initial level above the crest.

    The averaging of Gamma's convex h(t) biases both errors a little: a run that followed Gamma
    exactly would show a time error of +0.6 % and an RMS of 0.5 mm (L = 1 m, delta = 0.1 m;
    tests/test_studies_accuracy_cost.py), the floor of what these errors can resolve.

    Returns
    -------
    dict
        ``t_head_sph`` and ``t_head_gamma``: times [s] at which the averaged head and Gamma's
        reach 0.2 delta (NaN if the run's head never does); ``t_head_sph_unaveraged``: the
        same for a 0.1 s running mean; ``t_head_error``: t_head_sph/t_head_gamma - 1;
        ``head_rms_m``: RMS of the averaged head minus Gamma's h(t) over the run (over the
        times at which a whole period can be averaged) [m]; ``head_end_m``: the mean of the
        averaged head over its last period of samples [m]; ``sloshing_period_s``, ``delta_m``.
    """
    sc = result.scene
    weir = sc["weir"]
    crest = float(weir["bed"]) + float(weir["height"])
    w = float(weir["height"])
    fluid = sc["fluid"][0]
    L = float(fluid["x"][1]) - float(fluid["x"][0])
    delta = float(fluid["z"][1]) - crest
    g = math.hypot(float(result.parameters["gx"]), float(result.parameters["gz"]))
    t = np.asarray(result.series["time"], dtype=float)
    h = np.asarray(result.series["level"], dtype=float) - crest
    period = float(sloshing_period(L, w, g))
    target = DRAIN_HEAD_FRACTION * delta

    def crossing(ts, hs):
        below = np.flatnonzero(hs <= target)
        return float(ts[below[0]]) if below.size else math.nan

    ts, hs = _window_means(t, h, period)
    t_sph = crossing(ts, hs)
    t_inst = crossing(*_window_means(t, h, 0.1))
    t_gamma = float(draining_tank_time(target, L, w, delta, g))
    ok = np.isfinite(hs)
    rms = float(np.sqrt(np.mean((hs[ok] - draining_tank_head(ts[ok], L, w, delta, g)) ** 2))) if ok.any() else math.nan
    k = sample_count(t, period)
    return {
        "t_head_sph": t_sph, "t_head_sph_unaveraged": t_inst, "t_head_gamma": t_gamma,
        "t_head_error": t_sph / t_gamma - 1.0, "head_rms_m": rms, "head_end_m": float(np.mean(hs[-k:])),
        "sloshing_period_s": period, "delta_m": delta,
    }


def weir_figures(result, seconds: float = WEIR_WINDOW, q_target: float | None = None) -> dict:
    """Steady figures of a sharp_crested_weir run (METHOD §7.4): averages over the last
    ``seconds`` before the steady-state stop (or before the end if it did not fire), from
    :func:`weirsph.studies.weir.weir_measures`.

    Returns
    -------
    dict
        ``steady_time_s`` (NaN: no steady stop), ``q_up`` and ``q_out`` (probes at x = 1.0 and
        2.6 m) [m^2/s], ``q_error`` = q_up/q_target - 1 (q_target: the inflow discharge,
        0.203 m^2/s), ``balance`` = q_out/q_target - 1, ``h_far_m`` and ``h_up_m`` (levels) [m],
        ``rms_upper`` and ``rms_lower``: RMS of the time-averaged nappes against the Lodomez
        polynomials [units of h0], ``apex_X``, ``apex_Z`` and ``pool_m``.
    """
    m = weir_measures(result, seconds)
    if q_target is None:
        q_target = m["q_in"]
    return {
        "steady_time_s": m["steady_time_s"], "q_up": m["q_up"], "q_out": m["q_out"],
        "q_error": m["q_up"] / q_target - 1.0, "balance": m["q_out"] / q_target - 1.0,
        "h_far_m": m["h_far"], "h_up_m": m["h_up"], "rms_upper": m["rms_upper"], "rms_lower": m["rms_lower"],
        "apex_X": m["apex_X"], "apex_Z": m["apex_Z"], "pool_m": m["pool_m"],
    }


def _run_numbers(result) -> dict:
    """Settings and counts of any study run: the resolved integrator and Courant number, the
    force sweeps and the process CPU seconds of the time loop (run.h5 attributes; NaN in files
    written before weirsph recorded it), fluid particles at the start and the t* reached."""
    prm = result.parameters
    t_star = result.t_star
    return {"sweeps": result.sweeps if result.sweeps is not None else math.nan, "process_cpu_s": result.cpu_seconds,
            "fluid_particles": int(prm["n_fluid"]),
            "t_star_reached": float(t_star[-1]) if t_star.size else math.nan,
            "integrator_run": str(prm.get("integrator", "")), "courant": float(prm["courant"])}


def measure_tank(result) -> dict:
    """E_pot drift at the end of a hydrostatic_tank run (fraction, signed) and its largest magnitude."""
    e = result.energy_drift()
    return {**_run_numbers(result), "epot_drift": float(e[-1]), "max_abs_epot_drift": float(np.nanmax(np.abs(e)))}


def measure_drain(result) -> dict:
    """:func:`drain_figures` of a draining_tank run."""
    return {**_run_numbers(result), **drain_figures(result)}


def measure_weir(result) -> dict:
    """:func:`weir_figures` of a sharp_crested_weir run."""
    return {**_run_numbers(result), **weir_figures(result)}


#: the measure functions of the study's cases (each task carries its case's)
MEASURES: dict[str, Callable] = {"tank": measure_tank, "drain": measure_drain, "weir": measure_weir}


# ---------------------------------------------------------------------------- the runs
def tank_t_end(t_star: float, depth: float = 0.5, g: float = G) -> float:
    """End time [s] of a tank run to t* = t sqrt(g/H)."""
    return float(t_star) / math.sqrt(g / depth)


def _resolution_name(r: float) -> str:
    return f"{r:g}".replace(".", "p")


def run_dir_name(resolution: float, correction: bool, integrator: str) -> str:
    """``res20_correction-on_rk4``: the directory of one run inside its case's directory."""
    return f"res{_resolution_name(resolution)}_correction-{CORRECTION_NAMES[correction]}_{integrator}"


def _check_choices(cases, resolutions, corrections, integrators, t_star) -> tuple[list, dict, list, list]:
    """Normalise and check the study's axes; SceneError names the bad argument."""
    cases = list(dict.fromkeys(cases))
    if not cases:
        raise SceneError("study: no case given; cases: " + ", ".join(CASES))
    for c in cases:
        if c not in CASES:
            raise SceneError(f"study: unknown case {c!r}; cases: {', '.join(CASES)}")
    res = {}
    resolutions = resolutions or {}
    for c in resolutions:
        if c not in cases:
            raise SceneError(f"study: resolutions given for case {c!r}, which is not among the cases run "
                             f"({', '.join(cases)})")
    for c in cases:
        values = resolutions.get(c) or CASES[c].resolutions
        out = []
        for r in values:
            if isinstance(r, bool) or not isinstance(r, (int, float)) or not math.isfinite(r) or r <= 0:
                raise SceneError(f"study: resolution (H/dx) {r!r} of case {c!r}: must be a number > 0")
            if float(r) not in out:
                out.append(float(r))
        res[c] = out
    corrections = list(dict.fromkeys(corrections))
    if not corrections or any(not isinstance(v, bool) for v in corrections):
        raise SceneError(f"study: corrections {corrections!r}: give True (on) and/or False (off)")
    integrators = list(dict.fromkeys(integrators))
    for i in integrators or [None]:
        if i not in INTEGRATORS:
            raise SceneError(f"study: integrator {i!r}: must be one of {', '.join(INTEGRATORS)}")
    if not (isinstance(t_star, (int, float)) and math.isfinite(t_star) and t_star > 0):
        raise SceneError(f"study: t* = {t_star!r}: must be a number > 0")
    return cases, res, corrections, integrators


def study_tasks(out, cases=tuple(CASES), resolutions: dict | None = None, corrections=(True, False),
                integrators=tuple(INTEGRATORS), t_star: float = DEFAULT_T_STAR) -> list[Task]:
    """Tasks (:class:`weirsph.runs.Task`) of every run of the study, each single-threaded.

    ``resolutions`` maps a case to its H/dx values (default :attr:`Case.resolutions`).  Every
    scene is validated here: the first that cannot run raises SceneError naming the run.
    """
    cases, res, corrections, integrators = _check_choices(cases, resolutions, corrections, integrators, t_star)
    tasks = []
    for c in cases:
        case = CASES[c]
        base, source, origin = scene_table(case.scene)
        fixed = dict(case.fixed)
        if c == "tank":
            depth = float(base["depth"])
            g = math.hypot(*base.get("gravity", (0.0, -G)))
            t_end = tank_t_end(t_star, depth, g)
            fixed.update(t_end=t_end, output_interval=t_end / 4.0, series_interval=min(0.02, t_end / 100.0))
        for r in res[c]:
            for corr in corrections:
                for integ in integrators:
                    data = copy.deepcopy(base)
                    values = {**fixed, "resolution": r, "hydrostatic_correction": corr, "integrator": integ}
                    for k, v in values.items():
                        set_key(data, k, v)
                    label = {"case": c, "resolution": r, "correction": corr, "integrator": integ}
                    try:
                        validate(copy.deepcopy(data), source=source, origin=origin)
                    except SceneError as e:
                        raise SceneError(f"study run ({c}, H/dx = {r:g}, correction {CORRECTION_NAMES[corr]}, "
                                         f"{integ}): {e}") from None
                    name = f"{c}/{run_dir_name(r, corr, integ)}"
                    tasks.append(Task(name, label, data, source, origin, str(Path(out) / name), 1,
                                      measure=MEASURES[case.measure]))
    return tasks


# ---------------------------------------------------------------------------- Pareto front
def pareto_front(costs, errors) -> np.ndarray:
    """Which points are Pareto-optimal when both cost and error are to be small.

    A point is on the front when no other point has cost <= its cost and error <= its error
    with at least one of the two strictly smaller.  Equal points are all on the front (none
    beats the other); a point with a NaN (or infinite) cost or error is never on it, nor
    does it exclude another.

    Returns
    -------
    ndarray of bool, one per point.
    """
    c = np.asarray(costs, dtype=float)
    e = np.asarray(errors, dtype=float)
    if c.shape != e.shape:
        raise ValueError(f"costs and errors differ in shape: {c.shape} and {e.shape}")
    ok = np.isfinite(c) & np.isfinite(e)
    front = ok.copy()
    for i in np.flatnonzero(ok):
        others = ok.copy()
        others[i] = False
        dominated = others & (c <= c[i]) & (e <= e[i]) & ((c < c[i]) | (e < e[i]))
        front[i] = not dominated.any()
    return front


# ---------------------------------------------------------------------------- rows, tables, figure
#: columns of study.csv, in order (case-specific measurements follow)
CSV_FIRST = ("case", "resolution", "correction", "integrator", "status", "particles", "fluid_particles", "steps",
             "sweeps", "cpu_s", "wall_s", "process_cpu_s", "threads", "time_s", "t_star", "metric", "value", "error",
             "unit", "pareto", "run", "message")
#: run-row keys not copied into study.csv (the sweep machinery's bookkeeping)
_DROPPED = ("resumed", "values", "error", "integrator_run")


def study_rows(run_rows: list[dict], t_star: float | None = None) -> list[dict]:
    """One row per run and metric of its case, with the error (|value|) and the Pareto flag
    of that metric among the runs of the same case (cost: ``cpu_s``)."""
    out = []
    for r in run_rows:
        case = CASES[r["case"]]
        base = {k: v for k, v in r.items() if k not in _DROPPED and k not in {m.key for m in case.metrics}}
        base["message"] = r.get("error", "")
        base["threads"] = 1
        base["cpu_s"] = r.get("wall_s", math.nan)  # the wall time of a single-threaded run
        base["t_star"] = t_star if r["case"] == "tank" else math.nan
        ok = r.get("status") == "complete"
        for m in case.metrics:
            v = r.get(m.key, math.nan) if ok else math.nan
            v = float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan
            out.append({**base, "metric": m.key, "value": v, "error": abs(v), "unit": m.unit, "pareto": False})
    for c in CASES:
        for m in CASES[c].metrics:
            rows = [row for row in out if row["case"] == c and row["metric"] == m.key]
            if rows:
                front = pareto_front([row["cpu_s"] for row in rows], [row["error"] for row in rows])
                for row, f in zip(rows, front):
                    row["pareto"] = bool(f)
    return out


def write_study_csv(rows: list[dict], path) -> Path:
    """``study.csv``: the columns of :data:`CSV_FIRST`, then every other key of the rows."""
    return write_csv(rows, path, columns(rows, CSV_FIRST))


def _setting(r: dict) -> str:
    return f"H/dx {r['resolution']:g}, correction {CORRECTION_NAMES[bool(r['correction'])]}, {r['integrator']}"


def _seconds(v) -> str:
    return f"{v:.3g}" if isinstance(v, (int, float)) and math.isfinite(v) else ""


def _count(v) -> str:
    return f"{int(v):,}" if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) else ""


def case_note(case: str, rows: list[dict], t_star: float | None) -> str:
    """What a case's numbers mean (the first lines under its heading in study.md); ``rows``
    are the case's study rows (their simulated times are stated)."""
    ends = sorted({round(r["time_s"], 3) for r in rows
                   if isinstance(r.get("time_s"), float) and math.isfinite(r["time_s"])})
    until = ", ".join(f"{t:g}" for t in ends) or "?"
    if case == "tank":
        return (f"Still water H = 0.5 m in a 1 m tank, run to t* = t sqrt(g/H) = {t_star:g} "
                f"(t = {tank_t_end(t_star):.4g} s); error: the E_pot drift at t* = {t_star:g}, "
                "[E_pot(t*) - E_pot(0)]/E_pot(0) (its magnitude ranks the runs).")
    if case == "drain":
        t_gamma = float(draining_tank_time(DRAIN_HEAD_FRACTION * 0.1, 1.0, 0.4, 0.1))
        period = float(sloshing_period(1.0, 0.4))
        return (f"The tank draining over a weir w = 0.4 m from delta = 0.1 m, run to t = {until} s; errors: "
                f"the time at which the head, averaged over one sloshing period ({period:.3g} s), "
                f"falls to {DRAIN_HEAD_FRACTION:g} delta, against Gamma's ({t_gamma:.3g} s), and the RMS of that head "
                "minus Gamma's h(t) over the run. n/a: the head did not fall that far within the run.")
    return ("q = 0.203 m^2/s over w = 0.3 m from the Rehbock start, to the steady-state stop "
            f"(runs ended at t = {until} s); averages over the last {WEIR_WINDOW:g} s before the stop (or the end): "
            "RMS of the time-averaged nappes against Lodomez [units of h0] and q through x = 1.0 m against "
            "0.203 m^2/s.")


def study_markdown(rows: list[dict], t_star: float | None = DEFAULT_T_STAR) -> str:
    """``study.md``: per case a table (runs by CPU time; Pareto-optimal values in bold) and
    each metric's front read both ways."""
    lines = ["# Accuracy against cost", "",
             "CPU time: the wall time of the run's time loop on one thread (every run single-threaded); "
             "process CPU: the CPU time the run's process spent in it, which leaves out the waits for a "
             "core on a shared machine. "
             "**Bold**: on the Pareto front of that error (no other run of the case is both at least as "
             "cheap and at least as accurate). For an error goal, the cheapest setting is the first front "
             "entry that meets it; for a time budget, the most accurate is the last entry within it.", ""]
    for c, case in CASES.items():
        crows = [r for r in rows if r["case"] == c]
        if not crows:
            continue
        runs: dict[str, dict] = {}
        for r in crows:
            runs.setdefault(r["run"], {"base": r, "metrics": {}})["metrics"][r["metric"]] = r
        order = sorted(runs.values(), key=lambda x: (not math.isfinite(x["base"]["cpu_s"]), x["base"]["cpu_s"]))
        title = case.title + (f", t* = {t_star:g}" if c == "tank" else "")
        lines += [f"## {title}", "", case_note(c, crows, t_star), ""]
        with_process = any(math.isfinite(r.get("process_cpu_s", math.nan)) for r in crows)
        heads = ["H/dx", "correction", "integrator", "particles", "steps", "force sweeps", "CPU [s]"]
        heads += ["process CPU [s]"] if with_process else []
        heads += [f"{m.name} [{m.shown_unit}]" if m.shown_unit else m.name for m in case.metrics]
        heads += ["status"]
        table = []
        for run in order:
            b = run["base"]
            cells = [f"{b['resolution']:g}", CORRECTION_NAMES[bool(b["correction"])], b["integrator"],
                     _count(b.get("particles")), _count(b.get("steps")), _count(b.get("sweeps")), _seconds(b["cpu_s"])]
            cells += [_seconds(b.get("process_cpu_s", math.nan))] if with_process else []
            for m in case.metrics:
                r = run["metrics"].get(m.key, {})
                text = m.number(r.get("value", math.nan), signed=m.signed)
                if text and r.get("pareto"):
                    text = f"**{text}**"
                elif not text and b.get("status") == "complete":
                    text = "n/a"
                cells.append(text)
            status = b.get("status", "")
            if b.get("message"):
                status += ": " + " ".join(str(b["message"]).split()).replace("|", "/")
            cells.append(status)
            table.append(cells)
        lines += markdown_lines(heads, table)
        lines.append("")
        for m in case.metrics:
            front = sorted((r for r in crows if r["metric"] == m.key and r["pareto"]), key=lambda r: r["cpu_s"])
            if not front:
                continue
            steps = "; ".join(f"{_seconds(r['cpu_s'])} s: {m.show(r['error'])} ({_setting(r)})" for r in front)
            lines += [f"Pareto front of |{m.name}| (CPU time: error): {steps}.", ""]
    return "\n".join(lines).rstrip() + "\n"


def _tick(v, _pos=None) -> str:
    return f"{v:g}"


def _minor_tick(v, _pos=None) -> str:
    """Label the minor ticks 2, 3 and 5 of a decade, leave the others blank."""
    if v <= 0:
        return ""
    lead = v / 10 ** math.floor(math.log10(v) + 1e-9)
    return f"{v:g}" if round(lead, 6) in (2.0, 3.0, 5.0) else ""


#: marker of each (correction, integrator): shape by integrator, filled with the correction on
_SHAPES = {"rk4": "o", "symplectic": "^"}
_COLOURS = {("rk4", True): "tab:blue", ("symplectic", True): "tab:orange",
            ("rk4", False): "tab:green", ("symplectic", False): "tab:red"}


def plot_study(rows: list[dict], path, t_star: float | None = DEFAULT_T_STAR) -> Path | None:
    """``study.png``: per case and metric, |error| against CPU time (log-log), one marker per
    correction and integrator, the Pareto front as a step line, each point labelled with H/dx.
    Points with an error of zero or none (a failed run) are left out.  None if nothing to draw."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import FuncFormatter

    panels = []
    for c, case in CASES.items():
        for m in case.metrics:
            pts = [r for r in rows if r["case"] == c and r["metric"] == m.key
                   and math.isfinite(r["error"]) and r["error"] > 0 and math.isfinite(r["cpu_s"]) and r["cpu_s"] > 0]
            if pts:
                panels.append((c, case, m, pts))
    if not panels:
        return None
    ncol = min(3, len(panels))
    nrow = math.ceil(len(panels) / ncol)
    fig = Figure(figsize=(4.6 * ncol, 3.6 * nrow + 0.4), layout="constrained")
    legend: dict = {}
    for k, (c, case, m, pts) in enumerate(panels):
        ax = fig.add_subplot(nrow, ncol, k + 1)
        for integ in INTEGRATORS:
            for corr in (True, False):
                sel = [r for r in pts if r["integrator"] == integ and bool(r["correction"]) == corr]
                if not sel:
                    continue
                colour = _COLOURS.get((integ, corr), "k")
                ax.plot([r["cpu_s"] for r in sel], [r["error"] * m.scale for r in sel], linestyle="none",
                        marker=_SHAPES.get(integ, "s"), markersize=6.5, color=colour,
                        markerfacecolor=colour if corr else "none",
                        label=f"{integ}, correction {CORRECTION_NAMES[corr]}")
                for r in sel:
                    ax.annotate(f"{r['resolution']:g}", (r["cpu_s"], r["error"] * m.scale), fontsize=7,
                                xytext=(4, 3), textcoords="offset points")
        front = sorted((r for r in pts if r["pareto"]), key=lambda r: r["cpu_s"])
        if front:
            xs = [r["cpu_s"] for r in front] + [max(r["cpu_s"] for r in pts) * 1.3]
            ys = [r["error"] * m.scale for r in front] + [front[-1]["error"] * m.scale]
            ax.step(xs, ys, where="post", color="0.3", linewidth=1.0, linestyle="--", label="Pareto front", zorder=0)
        ax.set_xscale("log")
        ax.set_yscale("log")
        for axis, values in ((ax.xaxis, [r["cpu_s"] for r in pts]), (ax.yaxis, [r["error"] for r in pts])):
            # plain numbers, not 4x10^1; within half a decade every minor tick is labelled
            every = math.log10(max(values) / min(values)) < 0.5
            axis.set_major_formatter(FuncFormatter(_tick))
            axis.set_minor_formatter(FuncFormatter(_tick if every else _minor_tick))
        ax.set_xlabel("CPU time [s] (wall, one thread)")
        ax.set_ylabel(f"|{m.name}| [{m.shown_unit}]" if m.shown_unit else f"|{m.name}|")
        title = {"tank": f"Still tank: |E_pot drift| at t* = {t_star:g}" if t_star else "Still tank",
                 "drain": "Draining tank", "weir": "Sharp-crested weir"}[c]
        ax.set_title(title if c == "tank" else f"{title}: {m.name}", fontsize=9.5)
        ax.grid(True, which="both", alpha=0.25)
        for h, label in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(label, h)
    order = [f"{i}, correction {CORRECTION_NAMES[c]}" for i in INTEGRATORS for c in (True, False)] + ["Pareto front"]
    labels = [k for k in order if k in legend]
    fig.legend([legend[k] for k in labels], labels, loc="outside lower center", ncol=len(labels), fontsize=8,
               frameon=False)
    FigureCanvasAgg(fig)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    return path


# ---------------------------------------------------------------------------- the whole study
@dataclass
class StudyResult:
    """What a study left: the run rows (task order), the study rows (run x metric), the files."""

    runs: list[dict]
    rows: list[dict]
    out: Path
    files: list[Path]
    markdown: str = ""

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.runs if r.get("status") != "complete"]


def run_study(out, cases=tuple(CASES), resolutions: dict | None = None, corrections=(True, False),
              integrators=tuple(INTEGRATORS), t_star: float = DEFAULT_T_STAR, scheduler: str | None = None,
              workers: int | None = None, serial: bool = False, client=None, progress: bool | None = None,
              stream=None) -> StudyResult:
    """Run the accuracy-cost study into ``out`` (see the module docstring) and write
    ``study.csv``, ``study.md`` and ``study.png`` there.

    Every run is validated before anything is written (SceneError).  Runs already complete
    in ``out`` are read, not run again.  Failed runs are in the rows with their message.
    """
    tasks = study_tasks(out, cases, resolutions, corrections, integrators, t_star)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cases_run = list(dict.fromkeys(t.values["case"] for t in tasks))
    (out / "study.json").write_text(json.dumps({"accuracy_cost": {
        "cases": cases_run, "resolutions": {c: sorted({t.values["resolution"] for t in tasks
                                                        if t.values["case"] == c}) for c in cases_run},
        "corrections": list(dict.fromkeys(t.values["correction"] for t in tasks)),
        "integrators": list(dict.fromkeys(t.values["integrator"] for t in tasks)),
        "t_star": t_star if "tank" in cases_run else None, "threads": 1}}, indent=2) + "\n", encoding="utf-8")
    run_rows = execute(tasks, scheduler=scheduler, workers=workers, serial=serial, client=client, progress=progress,
                       stream=stream)
    ts = t_star if "tank" in cases_run else None
    rows = study_rows(run_rows, ts)
    files = [write_study_csv(rows, out / "study.csv")]
    md = study_markdown(rows, ts)
    (out / "study.md").write_text(md, encoding="utf-8")
    files.append(out / "study.md")
    fig = plot_study(rows, out / "study.png", ts)
    if fig is not None:
        files.append(fig)
    return StudyResult(runs=run_rows, rows=rows, out=out, files=files, markdown=md)

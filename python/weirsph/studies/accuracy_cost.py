"""Accuracy against cost: each benchmark case over resolutions, correction, integrator and effects.

``weirsph study accuracy-cost --out DIR`` (:func:`run_study`) runs the benchmark cases of
METHOD §7 (the still tank, the draining tank, the sharp-crested weir) over their resolutions,
the hydrostatic correction on and off, both integrators and, if asked, optional effects
(``--effects default shifting``), each run single-threaded into
``DIR/<case>/<run>/``, measures each run's error and cost, and writes ``DIR/study.csv``,
``DIR/study.md``, ``DIR/study.png`` and ``DIR/study.json`` (the settings); the command prints
the Markdown and the files.  (With ``--scene`` the same command runs the user's own scene
over resolutions instead: :mod:`weirsph.studies.scene_ladder`.)

The study runs every combination of

* a case of METHOD §7 (:data:`CASES`): ``tank`` (the still tank, §7.1), ``drain`` (the
  draining tank, §7.2) and ``weir`` (the sharp-crested weir with inflow, §7.4);
* its resolutions H/dx (defaults :attr:`Case.resolutions`: 20, 30, 40, 60 for the tank,
  20, 30, 40 for the draining tank, 40, 60, 80 for the weir);
* the hydrostatic correction Pi_ij of METHOD §3 on and off;
* the time integrator, ``rk4`` (four force sweeps a step) or ``symplectic`` (two), each at
  its default Courant number (:data:`weirsph.scene.INTEGRATORS`);
* the optional effects switched on (:data:`EFFECT_CHOICES`): ``default`` (the scene's own
  effects) and any of ``shifting``, ``tensile``, ``mdbc``, ``wall_curvature``,
  ``wall_suction``, ``sps`` (the closure with no length to choose: the mixing length
  needs one, which the cases do not have) and ``no_repulsion``, alone or joined by
  ``+`` (``shifting+tensile``), so that a term's accuracy is read against its cost beside
  the resolution's;

and measures each run's error and cost.  The errors (:data:`CASES`, ``Case.metrics``):

``tank``
    E_pot drift [E_pot(t*) - E_pot(0)]/E_pot(0) at t* = t sqrt(g/H) (default 13, the end
    of the run), a fraction (signed in the CSV; its magnitude is the error).
``drain``
    the time at which the sloshing-averaged head falls to 0.2 delta, relative to the
    Gamma solution's (:func:`drain_figures`), and the RMS of the sloshing-averaged head
    minus Gamma's h(t) over the run [m].
``weir``
    the RMS of the time-averaged upper and lower nappes against the Lodomez polynomials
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

``OUT/study.csv``
    one row per run and error metric: the case, H/dx, correction, integrator, effects, status,
    particles, steps, force sweeps, CPU and wall seconds, the metric's name, signed value,
    error (its magnitude), unit and whether the run is on the Pareto front of that metric;
``OUT/study.md``
    a table per case, Pareto-optimal rows marked, and each front read both ways;
``OUT/study.png``
    per case and metric: error against CPU time, log-log, one marker per correction and
    integrator (and effects variant), the front as a step line, points labelled H/dx.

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

__all__ = ["CASES", "Case", "Metric", "DEFAULT_T_STAR", "EFFECT_CHOICES", "effect_keys", "effects_name", "study_tasks", "run_study", "StudyResult", "pareto_front",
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
#: the effects axis: each name the study takes and the scene keys it sets (a variant is
#: ``default``, setting none, or names joined by '+', which set all of theirs)
EFFECT_CHOICES = {
    "shifting": {"effects.particle_shifting": True},
    "tensile": {"effects.tensile_instability_control": True},
    "mdbc": {"effects.mdbc": True},
    "wall_curvature": {"effects.wall_curvature": True},
    "wall_suction": {"effects.wall_suction": True},
    "sps": {"effects.turbulence": "sps"},
    "no_repulsion": {"effects.wall_repulsion": False},
}
#: the effects variant that sets nothing: the scene's own effects
DEFAULT_EFFECTS = "default"


@dataclass(frozen=True)
class Metric:
    """One error of a case.

    Attributes
    ----------
    key : str
        Column of the measured row holding the signed value.
    name : str
        Short name in tables and legends.
    unit : str
        Unit of the value in the CSV.
    scale, shown_unit, fmt : float, str, str
        How tables and plots show it (value * scale, in shown_unit, formatted by fmt);
        default 1.0, '' and '{:.3g}'.
    description : str
        What the error is, in words; default ''.
    signed : bool
        The value has a sign worth showing (a drift, an error); False for an RMS; default
        True.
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
        """Format ``value`` scaled, without the unit ('' for NaN or None).

        Parameters
        ----------
        value : float
            The value, in :attr:`unit`.
        signed : bool, default False
            Show its sign (+ or -).

        Returns
        -------
        str
            ``fmt`` of value * scale; '' for a value that is not a finite number.
        """
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return ""
        return (self.fmt.replace("{:", "{:+") if signed else self.fmt).format(value * self.scale)

    def show(self, value: float, signed: bool = False) -> str:
        """Format ``value`` scaled, followed by its shown unit.

        Parameters
        ----------
        value : float
            The value, in :attr:`unit`.
        signed : bool, default False
            Show its sign (+ or -).

        Returns
        -------
        str
            :meth:`number` and the shown unit; '' for a value that is not a finite number.
        """
        text = self.number(value, signed)
        return f"{text} {self.shown_unit}".strip() if text else ""


@dataclass(frozen=True)
class Case:
    """A benchmark case of the study: its scene, default resolutions and error metrics.

    Attributes
    ----------
    name : str
        The case's name (``tank``, ``drain``, ``weir``): its key in :data:`CASES`.
    scene : str
        The built-in scene it runs.
    title : str
        Its heading in ``study.md``.
    resolutions : tuple of float
        Default H/dx values.
    metrics : tuple of Metric
        Its errors.
    measure : str
        Name of its measure function in :data:`MEASURES`.
    fixed : dict
        Scene keys set in every run of the case (the draining tank's ``t_end``).
    """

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
                "[E_pot(t*) - E_pot(0)]/E_pot(0) at the end of the run"),
         Metric("largest_speed", "largest speed", "sqrt(gH)", 1.0, "sqrt(gH)", "{:.3g}",
                "the largest speed of the water at the end of the run, in units of sqrt(g H)", False)),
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
    """Measure the draining tank's head against the Gamma solution (METHOD §7.2).

    Gamma assumes a horizontal free surface; the release sets the tank sloshing, so the head
    (the ``level`` gauge minus the crest) is averaged over one period of the first sloshing
    mode, :func:`weirsph.hydraulics.sloshing_period` with k = pi/L over the depth w left at
    the end (1.23 s for L = 1 m, w = 0.4 m).  L is the length of the water block, delta its
    initial level above the crest.

    The averaging of Gamma's convex h(t) biases both errors a little: a run that followed Gamma
    exactly would show a time error of +0.6 % and an RMS of 0.5 mm (L = 1 m, delta = 0.1 m;
    tests/test_studies_accuracy_cost.py), the floor of what these errors can resolve.

    Parameters
    ----------
    result : Result
        A ``draining_tank`` run (its ``level`` gauge, its ``[weir]`` and first fluid block).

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
    """Give the steady figures of a sharp_crested_weir run (METHOD §7.4).

    Averages over the last ``seconds`` before the steady-state stop (or before the end if it
    did not fire), from :func:`weirsph.studies.weir.weir_measures`.

    Parameters
    ----------
    result : Result
        A ``sharp_crested_weir`` run.
    seconds : float, default 1.0
        The window's length [s] (:data:`WEIR_WINDOW`).
    q_target : float, optional
        The discharge [m^2/s] the errors are taken against; default the inflow's.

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
    """Measure the E_pot drift at the end of a hydrostatic_tank run and its largest magnitude.

    Parameters
    ----------
    result : Result
        A ``hydrostatic_tank`` run.

    Returns
    -------
    dict
        ``epot_drift`` (:meth:`weirsph.Result.energy_drift` at the last sample),
        ``max_abs_epot_drift`` [-], ``largest_speed`` (the water's largest speed in the last
        frame over sqrt(g H), H the scene's depth; still water has none) and
        ``largest_speed_time`` [s], that frame's time, with the run's settings and counts:
        ``sweeps``, ``process_cpu_s`` [s], ``fluid_particles``, ``t_star_reached``,
        ``integrator_run`` and ``courant``.
    """
    e = result.energy_drift()
    frame = result.frame(-1)
    water = frame.kind == 0
    g = math.hypot(*result.scene["gravity"])
    speed = float(np.sqrt(frame.u[water] ** 2 + frame.w[water] ** 2).max()) if water.any() else math.nan
    return {**_run_numbers(result), "epot_drift": float(e[-1]), "max_abs_epot_drift": float(np.nanmax(np.abs(e))),
            "largest_speed": speed / math.sqrt(g * result.reference_depth), "largest_speed_time": float(frame.time)}


def measure_drain(result) -> dict:
    """Measure a draining_tank run: :func:`drain_figures`.

    Parameters
    ----------
    result : Result
        A ``draining_tank`` run.

    Returns
    -------
    dict
        :func:`drain_figures`' figures with the run's settings and counts (as
        :func:`measure_tank`'s).
    """
    return {**_run_numbers(result), **drain_figures(result)}


def measure_weir(result) -> dict:
    """Measure a sharp_crested_weir run: :func:`weir_figures`.

    Parameters
    ----------
    result : Result
        A ``sharp_crested_weir`` run.

    Returns
    -------
    dict
        :func:`weir_figures`' figures with the run's settings and counts (as
        :func:`measure_tank`'s).
    """
    return {**_run_numbers(result), **weir_figures(result)}


#: the measure functions of the study's cases (each task carries its case's)
MEASURES: dict[str, Callable] = {"tank": measure_tank, "drain": measure_drain, "weir": measure_weir}


# ---------------------------------------------------------------------------- the runs
def tank_t_end(t_star: float, depth: float = 0.5, g: float = G) -> float:
    """Give the end time [s] of a tank run to t* = t sqrt(g/H).

    Parameters
    ----------
    t_star : float
        The dimensionless end time t* [-].
    depth : float, default 0.5
        H [m].
    g : float, default 9.81
        Gravity [m/s^2].

    Returns
    -------
    float
        t = t* / sqrt(g/H) [s].
    """
    return float(t_star) / math.sqrt(g / depth)


def effect_keys(variant: str) -> dict:
    """Give the scene keys an effects variant sets.

    Parameters
    ----------
    variant : str
        ``default`` or names of :data:`EFFECT_CHOICES` joined by '+' (``shifting+tensile``).

    Returns
    -------
    dict
        Dotted scene key -> value; empty for ``default``.

    Raises
    ------
    SceneError
        If a name is not one of :data:`EFFECT_CHOICES`, is given twice, or two names set the
        same key.
    """
    if not isinstance(variant, str) or not variant.strip():
        raise SceneError(f"study: effects {variant!r}: give 'default' or names joined by '+' "
                         f"({', '.join(EFFECT_CHOICES)})")
    if variant.strip() == DEFAULT_EFFECTS:
        return {}
    keys: dict = {}
    seen = []
    for name in (n.strip() for n in variant.split("+")):
        if name not in EFFECT_CHOICES:
            raise SceneError(f"study: unknown effect {name!r} in effects {variant!r}; effects: "
                             f"{DEFAULT_EFFECTS}, {', '.join(EFFECT_CHOICES)} (joined by '+')")
        if name in seen:
            raise SceneError(f"study: effect {name!r} given twice in effects {variant!r}")
        for k, v in EFFECT_CHOICES[name].items():
            if k in keys:
                other = next(n for n in seen if k in EFFECT_CHOICES[n])
                raise SceneError(f"study: effects {variant!r}: {other!r} and {name!r} both set {k}")
            keys[k] = v
        seen.append(name)
    return keys


def effects_name(variant: str) -> str:
    """Give an effects variant's canonical name: its names in :data:`EFFECT_CHOICES`' order.

    Parameters
    ----------
    variant : str
        ``default`` or names joined by '+', in any order and with spaces.

    Returns
    -------
    str
        ``default`` or the names joined by '+' in the table's order (``tensile+shifting``
        gives ``shifting+tensile``).

    Raises
    ------
    SceneError
        As :func:`effect_keys`.
    """
    effect_keys(variant)
    if variant.strip() == DEFAULT_EFFECTS:
        return DEFAULT_EFFECTS
    names = {n.strip() for n in variant.split("+")}
    return "+".join(n for n in EFFECT_CHOICES if n in names)


def _key_name(key: str) -> str:
    """A scene key as :func:`weirsph.scene.set_key` reads it: a bare effect name is
    ``effects.<name>``."""
    from ..scene.schema import EFFECTS, TOP

    key = str(key).strip()
    return f"effects.{key}" if "." not in key and key not in TOP and key in EFFECTS else key


def _check_overrides(overrides, cases, effects) -> list[tuple[str, object]]:
    """The overrides as (key, value) pairs; SceneError for a key the study sets itself (its
    axes, an effects variant's keys, a case's fixed keys), which would run a scene other
    than the one its row and directory name."""
    if overrides is None:
        return []
    if isinstance(overrides, dict):
        overrides = list(overrides.items())
    pairs = []
    for item in overrides:
        if isinstance(item, str) or not hasattr(item, "__len__") or len(item) != 2:
            raise SceneError(f"study: override {item!r}: give (key, value) pairs or a mapping")
        pairs.append((str(item[0]), item[1]))
    own = {"resolution": "the resolutions", "effects.hydrostatic_correction": "the corrections",
           "integrator": "the integrators"}
    for v in effects:
        for k in effect_keys(v):
            own.setdefault(k, f"the effects variant {v!r}")
    for c in cases:
        for k in CASES[c].fixed:
            own.setdefault(_key_name(k), f"the {c} case")
        if c == "tank":
            for k in ("t_end", "output_interval", "series_interval"):
                own.setdefault(k, "the tank's t*")
    for k, _ in pairs:
        if _key_name(k) in own:
            raise SceneError(f"study: --set {k}: the study sets it itself ({own[_key_name(k)]}); "
                             "change it there, not by an override")
    return pairs


def _resolution_name(r: float) -> str:
    return f"{r:g}".replace(".", "p")


def run_dir_name(resolution: float, correction: bool, integrator: str, effects: str = DEFAULT_EFFECTS) -> str:
    """Name the directory of one run inside its case's directory: ``res20_correction-on_rk4``.

    A run with effects other than the default has them at the end:
    ``res20_correction-on_rk4_effects-shifting+tensile``.

    Parameters
    ----------
    resolution : float
        H/dx (a '.' written 'p').
    correction : bool
        The hydrostatic correction on or off.
    integrator : str
        The integrator.
    effects : str, default 'default'
        The effects variant (:func:`effects_name`).

    Returns
    -------
    str
        The name.
    """
    name = f"res{_resolution_name(resolution)}_correction-{CORRECTION_NAMES[correction]}_{integrator}"
    effects = effects_name(effects)
    return name if effects == DEFAULT_EFFECTS else f"{name}_effects-{effects}"


def _check_choices(cases, resolutions, corrections, integrators, t_star,
                   effects=(DEFAULT_EFFECTS,)) -> tuple[list, dict, list, list, list]:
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
    if effects is None:
        raise SceneError(f"study: effects None: give {DEFAULT_EFFECTS!r} and/or names of {', '.join(EFFECT_CHOICES)}")
    if isinstance(effects, str):
        effects = [effects]
    effects = list(dict.fromkeys(effects_name(v) for v in effects))
    if not effects:
        raise SceneError(f"study: no effects variant given; give {DEFAULT_EFFECTS!r} and/or names of "
                         f"{', '.join(EFFECT_CHOICES)}")
    return cases, res, corrections, integrators, effects


def study_tasks(out, cases=tuple(CASES), resolutions: dict | None = None, corrections=(True, False),
                integrators=tuple(INTEGRATORS), t_star: float = DEFAULT_T_STAR,
                effects=(DEFAULT_EFFECTS,), overrides=()) -> list[Task]:
    """Make the tasks (:class:`weirsph.runs.Task`) of every run of the study, each single-threaded.

    Every scene is validated here: the first that cannot run raises SceneError naming the
    run.  The tank's runs end at t* (``t_end`` = t*/sqrt(g/H), 4 frames, series every
    min(0.02 s, t_end/100)).

    Parameters
    ----------
    out : str or os.PathLike
        The study's directory; each run goes into ``out/<case>/<run>``
        (:func:`run_dir_name`).
    cases : sequence of str, default all of CASES
        The cases run (``tank``, ``drain``, ``weir``).
    resolutions : dict, optional
        Case -> its H/dx values; default :attr:`Case.resolutions` for every case not
        given.
    corrections : sequence of bool, default (True, False)
        The hydrostatic correction on (True) and/or off (False).
    integrators : sequence of str, default all of INTEGRATORS
        The integrators (``rk4``, ``symplectic``).
    t_star : float, default 13
        t* = t sqrt(g/H) [-] the tank's runs go to (:data:`DEFAULT_T_STAR`).
    effects : sequence of str, default ('default',)
        The effects variants (:func:`effect_keys`): ``default`` and/or names of
        :data:`EFFECT_CHOICES` joined by '+'.
    overrides : sequence of (key, value) or mapping, optional
        Scene keys set in every run after the study's own (``--set``), e.g.
        ``[("stability.max_density_deviation", 0.08)]``; not a key the study sets itself
        (the resolution, the correction, the integrator, an effects variant's keys, a case's
        fixed keys: SceneError).

    Returns
    -------
    list of Task
        Case by case, then resolution, correction, integrator and effects.

    Raises
    ------
    SceneError
        If a case, resolution, correction, integrator, effects variant or t* is not one the
        study takes (naming it), or a run's scene does not validate.
    """
    cases, res, corrections, integrators, effects = _check_choices(cases, resolutions, corrections, integrators,
                                                                   t_star, effects)
    overrides = _check_overrides(overrides, cases, effects)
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
                    for eff in effects:
                        data = copy.deepcopy(base)
                        values = {**fixed, "resolution": r, "hydrostatic_correction": corr, "integrator": integ,
                                  **effect_keys(eff)}
                        for k, v in (*values.items(), *overrides):
                            set_key(data, k, v)
                        label = {"case": c, "resolution": r, "correction": corr, "integrator": integ,
                                 "effects": eff}
                        try:
                            validate(copy.deepcopy(data), source=source, origin=origin)
                        except SceneError as e:
                            with_effects = "" if eff == DEFAULT_EFFECTS else f", effects {eff}"
                            raise SceneError(f"study run ({c}, H/dx = {r:g}, correction {CORRECTION_NAMES[corr]}, "
                                             f"{integ}{with_effects}): {e}") from None
                        name = f"{c}/{run_dir_name(r, corr, integ, eff)}"
                        tasks.append(Task(name, label, data, source, origin, str(Path(out) / name), 1,
                                          measure=MEASURES[case.measure]))
    return tasks


# ---------------------------------------------------------------------------- Pareto front
def pareto_front(costs, errors) -> np.ndarray:
    """Tell which points are Pareto-optimal when both cost and error are to be small.

    A point is on the front when no other point has cost <= its cost and error <= its error
    with at least one of the two strictly smaller.  Equal points are all on the front (none
    beats the other); a point with a NaN (or infinite) cost or error is never on it, nor
    does it exclude another.

    Parameters
    ----------
    costs : array_like
        Cost of each point (CPU seconds in the study).
    errors : array_like
        Error of each point, of the same shape.

    Returns
    -------
    ndarray of bool
        One per point: on the front.

    Raises
    ------
    ValueError
        If ``costs`` and ``errors`` differ in shape.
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
CSV_FIRST = ("case", "resolution", "correction", "integrator", "effects", "status", "particles", "fluid_particles", "steps",
             "sweeps", "cpu_s", "wall_s", "process_cpu_s", "threads", "time_s", "t_star", "metric", "value", "error",
             "unit", "pareto", "run", "message")
#: run-row keys not copied into study.csv (the sweep machinery's bookkeeping)
_DROPPED = ("resumed", "values", "error", "integrator_run")


def study_rows(run_rows: list[dict], t_star: float | None = None) -> list[dict]:
    """Make the study's rows: one per run and metric of its case.

    Each with the error (``|value|``) and the Pareto flag of that metric among the runs of the
    same case (cost: ``cpu_s``, the wall time of the single-threaded run).

    Parameters
    ----------
    run_rows : list of dict
        The runs' rows (:func:`weirsph.runs.execute`), each with its ``case``.
    t_star : float, optional
        The tank's t* [-], recorded in the tank's rows (NaN in the others').

    Returns
    -------
    list of dict
        The rows: the run's keys (less the sweep's bookkeeping), ``metric``, ``value``
        (signed; NaN for a failed run), ``error``, ``unit``, ``pareto``, ``cpu_s``,
        ``threads`` (1), ``t_star`` and ``message`` (the run's error).
    """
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
    """Write ``study.csv``: the columns of :data:`CSV_FIRST`, then every other key of the rows.

    Parameters
    ----------
    rows : list of dict
        The study's rows (:func:`study_rows`).
    path : str or os.PathLike
        The file to write.

    Returns
    -------
    Path
        The file.
    """
    return write_csv(rows, path, columns(rows, CSV_FIRST))


def _effects_of(r: dict) -> str:
    return r.get("effects") or DEFAULT_EFFECTS


def _setting(r: dict) -> str:
    text = f"H/dx {r['resolution']:g}, correction {CORRECTION_NAMES[bool(r['correction'])]}, {r['integrator']}"
    return text if _effects_of(r) == DEFAULT_EFFECTS else f"{text}, {_effects_of(r)}"


def _seconds(v) -> str:
    return f"{v:.3g}" if isinstance(v, (int, float)) and math.isfinite(v) else ""


def _count(v) -> str:
    return f"{int(v):,}" if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) else ""


def case_note(case: str, rows: list[dict], t_star: float | None) -> str:
    """Say what a case's numbers mean (the first lines under its heading in study.md).

    Parameters
    ----------
    case : str
        The case's name.
    rows : list of dict
        The case's study rows (their simulated times are stated).
    t_star : float or None
        The tank's t* [-].

    Returns
    -------
    str
        The note.
    """
    ends = sorted({round(r["time_s"], 3) for r in rows
                   if isinstance(r.get("time_s"), float) and math.isfinite(r["time_s"])})
    until = ", ".join(f"{t:g}" for t in ends) or "?"
    if case == "tank":
        return (f"Still water H = 0.5 m in a 1 m tank, run to t* = t sqrt(g/H) = {t_star:g} "
                f"(t = {tank_t_end(t_star):.4g} s); errors: the E_pot drift at t* = {t_star:g}, "
                "[E_pot(t*) - E_pot(0)]/E_pot(0) (its magnitude ranks the runs), and the water's "
                "largest speed then, in units of sqrt(g H) (still water has none).")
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
    """Write the text of ``study.md``: per case a table and each metric's front read both ways.

    The table lists the runs by CPU time, Pareto-optimal values in bold.

    Parameters
    ----------
    rows : list of dict
        The study's rows (:func:`study_rows`).
    t_star : float or None, default 13
        The tank's t* [-], for its heading.

    Returns
    -------
    str
        The Markdown.
    """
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
        with_effects = any(_effects_of(r) != DEFAULT_EFFECTS for r in rows)
        heads = ["H/dx", "correction", "integrator"] + (["effects"] if with_effects else [])
        heads += ["particles", "steps", "force sweeps", "CPU [s]"]
        heads += ["process CPU [s]"] if with_process else []
        heads += [f"{m.name} [{m.shown_unit}]" if m.shown_unit else m.name for m in case.metrics]
        heads += ["status"]
        table = []
        for run in order:
            b = run["base"]
            cells = [f"{b['resolution']:g}", CORRECTION_NAMES[bool(b["correction"])], b["integrator"]]
            cells += [_effects_of(b)] if with_effects else []
            cells += [_count(b.get("particles")), _count(b.get("steps")), _count(b.get("sweeps")), _seconds(b["cpu_s"])]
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
#: with several effects variants, the shape is the variant's (in order of appearance) and the
#: colour tells the integrator and the correction
_EFFECT_SHAPES = ("o", "s", "D", "v", "P", "X", "<", ">", "h", "*")
_COLOURS = {("rk4", True): "tab:blue", ("symplectic", True): "tab:orange",
            ("rk4", False): "tab:green", ("symplectic", False): "tab:red"}


def plot_study(rows: list[dict], path, t_star: float | None = DEFAULT_T_STAR) -> Path | None:
    """Plot ``study.png``: per case and metric, ``|error|`` against CPU time (log-log).

    One marker per correction and integrator (and effects variant, where there are several:
    then the shape is the variant's), the Pareto front as a step line, each point labelled
    with H/dx.  Points with an error of zero or none (a failed run) are left out.

    Parameters
    ----------
    rows : list of dict
        The study's rows (:func:`study_rows`).
    path : str or os.PathLike
        The PNG to write (its directory is created).
    t_star : float or None, default 13
        The tank's t* [-], for its panel's title.

    Returns
    -------
    Path or None
        ``path``; None if there is nothing to draw (nothing is written).
    """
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
    variants = list(dict.fromkeys(_effects_of(r) for r in rows))
    several = len(variants) > 1

    def label_of(integ, corr, eff):
        text = f"{integ}, correction {CORRECTION_NAMES[corr]}"
        return f"{text}, {eff}" if several else text

    # the legend: one entry a marker and the front; with several variants as many columns as panels
    entries = len({(r["integrator"], bool(r["correction"]), _effects_of(r)) for r in rows}) + 1
    legend_cols = ncol if several else entries
    legend_rows = math.ceil(entries / legend_cols)
    fig = Figure(figsize=(4.6 * ncol, 3.6 * nrow + 0.2 + 0.2 * legend_rows), layout="constrained")
    legend: dict = {}
    for k, (c, case, m, pts) in enumerate(panels):
        ax = fig.add_subplot(nrow, ncol, k + 1)
        for integ in INTEGRATORS:
            for corr in (True, False):
                for k_eff, eff in enumerate(variants):
                    sel = [r for r in pts if r["integrator"] == integ and bool(r["correction"]) == corr
                           and _effects_of(r) == eff]
                    if not sel:
                        continue
                    colour = _COLOURS.get((integ, corr), "k")
                    shape = _EFFECT_SHAPES[k_eff % len(_EFFECT_SHAPES)] if several else _SHAPES.get(integ, "s")
                    ax.plot([r["cpu_s"] for r in sel], [r["error"] * m.scale for r in sel], linestyle="none",
                            marker=shape, markersize=6.5, color=colour, markerfacecolor=colour if corr else "none",
                            label=label_of(integ, corr, eff))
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
        title = {"tank": f"Still tank: |{m.name}| at t* = {t_star:g}" if t_star else f"Still tank: |{m.name}|",
                 "drain": "Draining tank", "weir": "Sharp-crested weir"}[c]
        ax.set_title(title if c == "tank" else f"{title}: {m.name}", fontsize=9.5)
        ax.grid(True, which="both", alpha=0.25)
        for h, label in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(label, h)
    order = [label_of(i, c, e) for e in variants for i in INTEGRATORS for c in (True, False)] + ["Pareto front"]
    labels = [k for k in order if k in legend]
    fig.legend([legend[k] for k in labels], labels, loc="outside lower center",
               ncol=max(1, min(len(labels), legend_cols)), fontsize=8, frameon=False)
    FigureCanvasAgg(fig)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    return path


# ---------------------------------------------------------------------------- the whole study
@dataclass
class StudyResult:
    """What a study left: the run rows (task order), the study rows (run x metric), the files.

    Attributes
    ----------
    runs : list of dict
        One row per run, in task order.
    rows : list of dict
        The study's rows, one per run and metric (:func:`study_rows`).
    out : Path
        The study's directory.
    files : list of Path
        ``study.csv``, ``study.md`` and, if anything was drawn, ``study.png``.
    markdown : str
        The text of ``study.md``.
    """

    runs: list[dict]
    rows: list[dict]
    out: Path
    files: list[Path]
    markdown: str = ""

    @property
    def failed(self) -> list[dict]:
        """The runs that did not complete.

        Returns
        -------
        list of dict
            Their rows, with their status and error.
        """
        return [r for r in self.runs if r.get("status") != "complete"]


def run_study(out, cases=tuple(CASES), resolutions: dict | None = None, corrections=(True, False),
              integrators=tuple(INTEGRATORS), t_star: float = DEFAULT_T_STAR, effects=(DEFAULT_EFFECTS,),
              overrides=(), scheduler: str | None = None,
              workers: int | None = None, serial: bool = False, client=None, progress: bool | None = None,
              stream=None) -> StudyResult:
    """Run the accuracy-cost study into ``out`` and write its table and figure there.

    What ``weirsph study accuracy-cost --out DIR`` runs (see the module docstring); it writes
    ``study.csv``, ``study.md`` and ``study.png``.  Every run is validated before
    anything is written (SceneError).  Runs already complete in ``out`` are read, not run
    again.  Failed runs are in the rows with their message.  The settings are written to
    ``out/study.json``.

    Parameters
    ----------
    out : str or os.PathLike
        The study's directory (created if needed).
    cases : sequence of str, default all of CASES
        The cases run (``tank``, ``drain``, ``weir``).
    resolutions : dict, optional
        Case -> its H/dx values; default :attr:`Case.resolutions`.
    corrections : sequence of bool, default (True, False)
        The hydrostatic correction on (True) and/or off (False).
    integrators : sequence of str, default all of INTEGRATORS
        The integrators (``rk4``, ``symplectic``).
    t_star : float, default 13
        t* = t sqrt(g/H) [-] the tank's runs go to and its drift is read at.
    effects : sequence of str, default ('default',)
        The effects variants (:func:`effect_keys`): ``default`` (the scene's own effects)
        and/or names of :data:`EFFECT_CHOICES` joined by '+', e.g. ``("default",
        "shifting")`` for particle shifting off and on.
    overrides : sequence of (key, value), optional
        Scene keys set in every run after the study's own (``--set KEY=VALUE``); a study
        with other overrides is other scenes, so its runs are run again.
    scheduler : str, optional
        Address of a running Dask scheduler to run on.
    workers : int, optional
        Workers of the Dask LocalCluster started otherwise; default one per core, no more
        than there are runs to do.
    serial : bool, default False
        Run one after another in this process (no Dask).
    client : distributed.Client, optional
        A Dask client to use as it is.
    progress : bool, optional
        Force the live progress line on stderr on or off; default on when it is a terminal.
    stream : file-like, optional
        Where the progress goes; default ``sys.stderr``.

    Returns
    -------
    StudyResult
        The run rows, the study rows, the directory, the files and the Markdown.

    Raises
    ------
    SceneError
        If a case, resolution, correction, integrator, effects variant or t* is not one the
        study takes, a run's scene does not validate, or Dask is asked for and not installed.

    Examples
    --------
    >>> from weirsph.studies.accuracy_cost import run_study
    >>> study = run_study("runs/study", cases=["tank"], resolutions={"tank": [20, 30]},
    ...                   serial=True)
    >>> print(study.markdown)
    """
    tasks = study_tasks(out, cases, resolutions, corrections, integrators, t_star, effects, overrides)
    overrides = _check_overrides(overrides, [], [])
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cases_run = list(dict.fromkeys(t.values["case"] for t in tasks))
    (out / "study.json").write_text(json.dumps({"accuracy_cost": {
        "cases": cases_run, "resolutions": {c: sorted({t.values["resolution"] for t in tasks
                                                        if t.values["case"] == c}) for c in cases_run},
        "corrections": list(dict.fromkeys(t.values["correction"] for t in tasks)),
        "integrators": list(dict.fromkeys(t.values["integrator"] for t in tasks)),
        "effects": {e: effect_keys(e) for e in dict.fromkeys(t.values["effects"] for t in tasks)},
        "t_star": t_star if "tank" in cases_run else None, "threads": 1,
        "set": {k: v for k, v in overrides}}}, indent=2) + "\n", encoding="utf-8")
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

"""The standard figures of a run, drawn with matplotlib's Agg backend as PNG files.

``pressure_snapshot``
    Particles of a frame coloured by p/(rho0 g H) (paper Fig. 3): fluid particles as discs,
    wall (dummy) particles as outlined squares, one dx across, equal aspect, with a colourbar
    and the time t and t* = t sqrt(g/H) in the title.
``energy_drift``
    [E_pot(t) - E_pot(0)] / E_pot(0) in % against t* for one or several runs overlaid, each
    labelled by its resolution H/dx and whether the hydrostatic correction was on (paper Fig. 4).
``head_history``
    Draining tank (METHOD §7.2, paper Fig. 5): head h(t) = level - w of one or several runs
    against the Gamma solution, with the times to reach h = 0.2 delta.
``nappe_profiles``
    Time-averaged upper and lower nappe envelopes in X = x/h0, Z = z/h0 about the crest against
    the Lodomez et al. (2014) fits, with their RMS misfits (METHOD §7.4, paper Fig. 9).
``weir_profiles``
    U/sqrt(2 g h0) over z/H_m at the lower-nappe apex and p/(rho0 g H_w) over z/H_w at the crest,
    time-averaged (paper Fig. 10).
``streamlines``
    Streamlines of the SPH-interpolated velocity over the particles coloured by pressure (Fig. 7).
``discharges``
    Every discharge probe against time (raw and running mean) with the imposed, Rehbock and
    orifice reference discharges.
``animate`` (not a scene figure: ``weirsph animate``)
    A GIF of the pressure-coloured particles, one image per output frame.

Steady figures average over the last ``steady_stop.window`` seconds of the run (1 s without a
steady stop), see :func:`weirsph.analysis.series.steady_window`.  The figures draw what
:mod:`weirsph.analysis` measures; nothing here measures or re-derives the scene.

Modules: :mod:`.snapshots` (pressure_snapshot, streamlines), :mod:`.tank` (energy_drift),
:mod:`.drain` (head_history), :mod:`.weir` (nappe_profiles, weir_profiles, discharges),
:mod:`.animation` (animate), :mod:`.common` (what they share).

Every figure function takes :class:`weirsph.Result` objects and returns the paths of the PNG
files it wrote, and raises where it cannot draw a run.  :func:`draw_figures` (what ``weirsph plot``
draws) draws every figure it can for several runs and reports the ones it skipped, with the
reason (:func:`not_drawable` says when each figure applies).  Every axis and colour bar is
labelled with its unit in brackets, ``[-]`` for a dimensionless quantity.  Files go next to the
run file unless ``out_dir`` is given.  Nothing here touches pyplot's global state, so plotting
is safe inside scripts and servers without a display.
"""

from __future__ import annotations

import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path


def _matplotlib_config_dir() -> None:
    """Give Matplotlib a writable configuration and cache directory where the home is read-only
    (a container, a cluster node): otherwise every figure command prints Matplotlib's warning
    about it before its own lines, and Matplotlib rebuilds its font cache on every import.
    A directory set in MPLCONFIGDIR is left alone."""
    if "MPLCONFIGDIR" in os.environ:
        return
    base = os.environ.get("XDG_CONFIG_HOME") or os.path.join(os.path.expanduser("~"), ".config")
    default = os.path.join(base, "matplotlib")
    try:
        os.makedirs(default, exist_ok=True)
        if os.access(default, os.W_OK):
            return
    except OSError:
        pass
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    os.environ["MPLCONFIGDIR"] = os.path.join(tempfile.gettempdir(), f"weirsph-matplotlib-{uid}")


_matplotlib_config_dir()

from ..io.output import RunFileError  # noqa: E402
from .animation import animate  # noqa: E402
from .common import color_limits, run_label  # noqa: E402
from .drain import head_history  # noqa: E402
from .snapshots import pressure_snapshot, streamlines  # noqa: E402
from .tank import energy_drift  # noqa: E402
from .weir import discharges, nappe_profiles, weir_profiles  # noqa: E402

__all__ = [
    "pressure_snapshot", "energy_drift", "head_history", "nappe_profiles", "weir_profiles", "streamlines",
    "discharges", "animate", "run_label", "draw_figures", "FigureReport", "draw_standard_figures", "FIGURES",
    "OVERLAID", "color_limits", "not_drawable",
]


FIGURES = {"pressure_snapshot": pressure_snapshot, "energy_drift": energy_drift, "head_history": head_history,
           "nappe_profiles": nappe_profiles, "weir_profiles": weir_profiles, "streamlines": streamlines,
           "discharges": discharges}
#: figures drawn once with every run that lists them (the runs overlaid); the others once per run
OVERLAID = ("energy_drift", "head_history")
#: the errors a figure raises for a run it cannot draw (RunFileError is a ValueError); anything
#: else is a bug and propagates
_CANNOT_DRAW = (ValueError, KeyError, IndexError, RunFileError)


@dataclass
class FigureReport:
    """What :func:`draw_figures` did: the PNG files it wrote, in drawing order, and the figures it
    skipped as (figure name, run path as text, the reason in words)."""

    paths: list[Path] = field(default_factory=list)
    skipped: list[tuple[str, str, str]] = field(default_factory=list)

    def skipped_lines(self) -> list[str]:
        """One line of text per skipped figure: ``<figure> not drawn for <run>: <reason>``."""
        return [f"{name} not drawn for {run}: {reason}" for name, run, reason in self.skipped]


def not_drawable(name: str, result) -> str | None:
    """Why figure ``name`` cannot be drawn for ``result`` (a reason in words), or None if it applies.

    Decided from the run's scene and series before drawing:

    - pressure_snapshot, streamlines: the run holds a particle frame;
    - energy_drift: a closed scene (no [inflow], no [outflow] (free or tailwater), no [[sink]])
      whose run holds the E_pot series: with water coming in or going out the drift measures
      the water that crossed the boundaries, not the scheme;
    - head_history: a draining tank: a [weir], no [inflow] and a level gauge (the probe 'level',
      the steady stop's level gauge or the first gauge); :func:`draw_figures` also asks
      :func:`weirsph.analysis.measures.head_times` (the initial level above the crest, ...);
    - nappe_profiles: a [weir], a nappe probe and a particle frame;
    - weir_profiles: a [weir] and a u or p profile probe;
    - discharges: a discharge probe whose series the run holds.
    """
    from ..analysis import geometry as geo

    scene = result.scene
    if name in ("pressure_snapshot", "streamlines", "nappe_profiles") and len(result) == 0:
        return "the run holds no particle frame"
    if name == "energy_drift":
        open_parts = [what for what, there in (
            ("an inflow", scene["inflow"]),
            ("a tailwater" if scene["outflow"] and scene["outflow"]["depth"] is not None else "an outflow",
             scene["outflow"]),
            ("a sink", scene["sink"]),
        ) if there]
        if open_parts:
            parts = open_parts[0] if len(open_parts) == 1 else (
                ", ".join(open_parts[:-1]) + " and " + open_parts[-1])
            return f"energy drift is drawn only for closed scenes (this one has {parts})"
        e = result.series.get("E_pot")
        if e is None or e.size == 0:
            return "the run has no E_pot series"
        return None
    if name == "head_history":
        if geo.weir(result) is None:
            return "head history is drawn only for a draining tank, and the scene has no [weir]"
        if scene["inflow"]:
            return "head history is drawn only for a draining tank (this scene has an inflow)"
        if geo.level_gauge(result) is None:
            return "head history needs a level gauge, and the scene has no gauge probe"
        return None
    if name == "nappe_profiles":
        if not geo.probes(result, "nappe"):
            return "the scene has no nappe probe"
        if geo.weir(result) is None:
            return "the scene has no [weir]"
        return None
    if name == "weir_profiles":
        if not [p for p in geo.probes(result, "profile") if p.get("quantity", "u") in ("u", "p")]:
            return "the scene has no profile probe of u or p"
        if geo.weir(result) is None:
            return "the scene has no [weir]"
        return None
    if name == "discharges":
        if not geo.probes(result, "discharge"):
            return "the scene has no discharge probe"
        if not any(p["name"] in result.series for p in geo.probes(result, "discharge")):
            return "the run holds no discharge-probe series"
        return None
    return None


def _reason(error: BaseException, result) -> str:
    """The message of a figure's error, without the run path it starts with (the report names it)."""
    text = str(error) if not isinstance(error, KeyError) else f"missing {error}"
    head = f"{result.path}: "
    return text[len(head):] if text.startswith(head) else (text or type(error).__name__)


def _selected(results, figures) -> dict[str, list]:
    """{figure name: the runs to draw it for}, in the order the names are met; unknown names raise."""
    wanted: dict[str, list] = {}
    if figures is None:
        for r in results:
            for name in r.scene["figures"]:
                if name not in FIGURES:
                    raise RunFileError(f"unknown figure {name!r} in the scene of {r.path}; "
                                       f"known: {', '.join(FIGURES)}")
                wanted.setdefault(name, []).append(r)
        return wanted
    if isinstance(figures, str):
        figures = [figures]
    unknown = [name for name in figures if name not in FIGURES]
    if unknown:
        raise RunFileError(f"unknown figure{'s' if len(unknown) > 1 else ''} "
                           f"{', '.join(repr(n) for n in unknown)}; known: {', '.join(FIGURES)}")
    return {name: list(results) for name in dict.fromkeys(figures)}


def draw_figures(results, out_dir: str | os.PathLike | None = None, time: float | None = None,
                 figures=None) -> FigureReport:
    """Draw every figure that can be drawn for the runs, skip (and report) those that cannot.

    Parameters
    ----------
    results : a weirsph.Result or a list of them.
    out_dir : directory of the PNG files (default: next to each run file; next to the first run of
        an overlaid figure).  With ``out_dir`` and several runs, the single-run figures' files are
        prefixed by their run directory's name.
    time : also draw the pressure snapshot of the frame nearest to this time [s].
    figures : None: each run's scene's ``figures`` list; else a list of figure names (of
        :data:`FIGURES`) drawn for every run, whatever its scene lists.  An unknown name raises a
        RunFileError naming the known ones, before anything is drawn.

    ``energy_drift`` and ``head_history`` are drawn once with all the runs they apply to (overlaid),
    the other figures once per run.  Whether a figure applies to a run is decided up front
    (:func:`not_drawable`); a figure that still fails with a ValueError, KeyError, IndexError or
    RunFileError is skipped with its error's message as the reason.

    Returns
    -------
    FigureReport: ``paths`` (the files written) and ``skipped`` ((figure, run path, reason), ...).
    """
    from ..analysis.measures import head_times

    if not isinstance(results, (list, tuple)):
        results = [results]
    results = list(results)
    wanted = _selected(results, figures)
    prefixes = _prefixes(results) if out_dir is not None and len(results) > 1 else {}
    report = FigureReport()

    def skip(name, r, reason):
        report.skipped.append((name, str(r.path), reason))

    for name, runs in wanted.items():
        fig = FIGURES[name]
        drawable = []
        for r in runs:
            why = not_drawable(name, r)
            if why is None and name == "head_history":
                try:  # the draining tank's own checks (an initial level above the crest, ...)
                    head_times(r)
                except _CANNOT_DRAW as e:
                    why = _reason(e, r)
            if why is None:
                drawable.append(r)
            else:
                skip(name, r, why)
        if name in OVERLAID:
            if not drawable:
                continue
            try:
                report.paths += fig(drawable, out_dir=out_dir)
            except _CANNOT_DRAW as e:
                for r in drawable:
                    skip(name, r, _reason(e, r))
            continue
        for r in drawable:
            kwargs = {"out_dir": out_dir, "prefix": prefixes.get(id(r), "")}
            if name == "pressure_snapshot":
                kwargs["time"] = time
            try:
                report.paths += fig(r, **kwargs)
            except _CANNOT_DRAW as e:
                skip(name, r, _reason(e, r))
    return report


def draw_standard_figures(results, out_dir: str | os.PathLike | None = None,
                          time: float | None = None) -> list[Path]:
    """Every figure listed in the runs' scenes (their ``figures`` key) that can be drawn: the paths
    of :func:`draw_figures` (which also says which figures it skipped, and why)."""
    return draw_figures(results, out_dir=out_dir, time=time).paths


def _prefixes(results) -> dict:
    """File-name prefixes that tell runs apart in one output directory."""
    out, seen = {}, set()
    for k, r in enumerate(results):
        base = re.sub(r"[^0-9a-zA-Z._-]", "_", r.path.parent.name or r.path.stem) or "run"
        tag = base if base not in seen else f"{base}_{k}"
        seen.add(tag)
        out[id(r)] = f"{tag}_"
    return out

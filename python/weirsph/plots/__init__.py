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

Every function takes :class:`weirsph.Result` objects and returns the paths of the PNG files
it wrote.  Files go next to the run file unless ``out_dir`` is given.  Nothing here touches
pyplot's global state, so plotting is safe inside scripts and servers without a display.
"""

from __future__ import annotations

import os
import re
import tempfile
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
    "discharges", "animate", "run_label", "draw_standard_figures", "FIGURES", "OVERLAID", "color_limits",
]


FIGURES = {"pressure_snapshot": pressure_snapshot, "energy_drift": energy_drift, "head_history": head_history,
           "nappe_profiles": nappe_profiles, "weir_profiles": weir_profiles, "streamlines": streamlines,
           "discharges": discharges}
#: figures drawn once with every run that lists them (the runs overlaid); the others once per run
OVERLAID = ("energy_drift", "head_history")


def draw_standard_figures(results, out_dir: str | os.PathLike | None = None,
                          time: float | None = None) -> list[Path]:
    """Every figure listed in the runs' scenes (their ``figures`` key): what ``weirsph plot`` draws.

    ``pressure_snapshot`` and the other single-run figures are drawn once per run, ``energy_drift``
    and ``head_history`` once with all runs that list them.
    With ``out_dir`` and several runs, snapshot files are prefixed by their run directory's name.
    """
    if not isinstance(results, (list, tuple)):
        results = [results]
    wanted = {}
    for r in results:
        for name in r.scene["figures"]:
            wanted.setdefault(name, []).append(r)
    prefixes = _prefixes(results) if out_dir is not None and len(results) > 1 else {}
    paths: list[Path] = []
    for name, runs in wanted.items():
        if name == "pressure_snapshot":
            for r in runs:
                paths += pressure_snapshot(r, out_dir=out_dir, time=time, prefix=prefixes.get(id(r), ""))
        elif name in OVERLAID:
            paths += FIGURES[name](runs, out_dir=out_dir)
        elif name in FIGURES:
            for r in runs:
                paths += FIGURES[name](r, out_dir=out_dir, prefix=prefixes.get(id(r), ""))
        else:
            raise RunFileError(f"unknown figure {name!r} in the scene of {runs[0].path}; known: {', '.join(FIGURES)}")
    return paths


def _prefixes(results) -> dict:
    """File-name prefixes that tell runs apart in one output directory."""
    out, seen = {}, set()
    for k, r in enumerate(results):
        base = re.sub(r"[^0-9a-zA-Z._-]", "_", r.path.parent.name or r.path.stem) or "run"
        tag = base if base not in seen else f"{base}_{k}"
        seen.add(tag)
        out[id(r)] = f"{tag}_"
    return out

"""The standard figures of a run, drawn with matplotlib's Agg backend as PNG files.

``pressure_snapshot``
    Particles of a frame coloured by p/(rho0 g H) (paper Fig. 3): fluid particles as discs,
    wall (dummy) particles as outlined squares, one dx across, equal aspect, with a colourbar
    and the time t and t* = t sqrt(g/H) in the title.
``energy_drift``
    [E_pot(t) - E_pot(0)] / E_pot(0) in % against t* for one or several runs overlaid, each
    labelled by its resolution H/dx and whether the hydrostatic correction was on (paper Fig. 4).

Every function takes :class:`weirsph.Result` objects and returns the paths of the PNG files
it wrote.  Files go next to the run file unless ``out_dir`` is given.  Nothing here touches
pyplot's global state, so plotting is safe inside scripts and servers without a display.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection, PolyCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from .output import RunFileError
from .particles import WALL, WALL_FIRST

__all__ = ["pressure_snapshot", "energy_drift", "run_label", "draw_standard_figures", "FIGURES"]

DPI = 150


# ---------------------------------------------------------------------------- helpers
def _gravity(result) -> float:
    return math.hypot(float(result.parameters["gx"]), float(result.parameters["gz"]))


def run_label(result) -> str:
    """Legend label of a run: its resolution H/dx and whether the hydrostatic correction was on."""
    prm = result.parameters
    on = "on" if bool(prm.get("hydrostatic_correction", False)) else "off"
    return f"H/dx = {float(prm['resolution']):g}, correction {on}"


def _out_dir(result, out_dir) -> Path:
    d = Path(out_dir) if out_dir is not None else result.path.parent
    d.mkdir(parents=True, exist_ok=True)
    return d


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)  # attach the Agg canvas explicitly: no pyplot, no display needed
    fig.savefig(path, dpi=DPI)
    return path


def _time_tag(t: float) -> str:
    return re.sub(r"[^0-9a-zA-Z.+-]", "_", f"{t:.6g}")


# ---------------------------------------------------------------------------- figures
def pressure_snapshot(result, out_dir: str | os.PathLike | None = None, time: float | None = None,
                      prefix: str = "") -> list[Path]:
    """Particles coloured by p/(rho0 g H) at the last frame, and at ``time`` if given.

    Parameters
    ----------
    result : weirsph.Result
    out_dir : directory for the PNG files (default: the run file's directory).
    time : also draw the frame nearest to this time [s] (file ``pressure_snapshot_t<time>s.png``).
    prefix : prepended to the file names (to keep several runs apart in one directory).

    Returns
    -------
    list of Path: ``<prefix>pressure_snapshot.png`` (last frame) and, with ``time``, the second file.
    """
    if len(result) == 0:
        raise RunFileError(f"{result.path}: the run holds no frame to draw")
    d = _out_dir(result, out_dir)
    last = len(result) - 1
    jobs = [(last, d / f"{prefix}pressure_snapshot.png")]
    if time is not None:
        k = int(np.argmin(np.abs(result.frame_times - float(time))))
        jobs.append((k, d / f"{prefix}pressure_snapshot_t{_time_tag(float(result.frame_times[k]))}s.png"))
    return [_draw_snapshot(result, k, path) for k, path in jobs]


def _draw_snapshot(result, k: int, path: Path) -> Path:
    prm = result.parameters
    fr = result.frame(k)
    dx = float(prm["dx"])
    H = float(prm["depth"])
    g = _gravity(result)
    scale = float(prm["rho0"]) * g * H
    if scale > 0:
        pstar, clabel = fr.p / scale, r"$p\,/\,(\rho_0\, g\, H)$"
    else:  # no gravity: plain pressure
        pstar, clabel = fr.p, "p [Pa]"
    wall = (fr.kind == WALL) | (fr.kind == WALL_FIRST)
    fluid = ~wall

    # colour range from the fluid; dummy pressures outside it saturate
    ref = pstar[fluid] if fluid.any() else pstar
    vmin = min(0.0, float(ref.min())) if ref.size else 0.0
    vmax = float(ref.max()) if ref.size else 1.0
    if not vmax > vmin:
        vmax = vmin + 1.0
    norm = Normalize(vmin, vmax)
    cmap = "jet"

    x0, x1 = float(fr.x.min()) - dx, float(fr.x.max()) + dx
    z0, z1 = float(fr.z.min()) - dx, float(fr.z.max()) + dx
    aspect = (z1 - z0) / max(x1 - x0, 1e-12)
    width = 8.0
    fig = Figure(figsize=(width, min(max(width * aspect * 0.9 + 1.2, 3.0), 12.0)), layout="constrained")
    ax = fig.add_subplot()

    # walls: outlined squares of side dx (drawn first, under the fluid)
    if wall.any():
        h = 0.5 * dx
        xs, zs = fr.x[wall], fr.z[wall]
        verts = np.stack(
            [np.column_stack([xs - h, zs - h]), np.column_stack([xs + h, zs - h]),
             np.column_stack([xs + h, zs + h]), np.column_stack([xs - h, zs + h])], axis=1,
        )
        walls = PolyCollection(verts, cmap=cmap, norm=norm, edgecolors="0.25", linewidths=0.3)
        walls.set_array(pstar[wall])
        ax.add_collection(walls)
    # fluid (and any open-boundary) particles: discs of diameter dx, in data units
    if fluid.any():
        n = int(fluid.sum())
        discs = EllipseCollection(
            np.full(n, dx), np.full(n, dx), np.zeros(n), units="xy",
            offsets=np.column_stack([fr.x[fluid], fr.z[fluid]]), offset_transform=ax.transData,
            cmap=cmap, norm=norm, linewidths=0,
        )
        discs.set_array(pstar[fluid])
        ax.add_collection(discs)
    mappable = discs if fluid.any() else walls
    ax.set_xlim(x0, x1)
    ax.set_ylim(z0, z1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    cb = fig.colorbar(mappable, ax=ax, shrink=0.9)
    cb.set_label(clabel)
    t = fr.time
    tstar = t * math.sqrt(g / H) if g > 0 and H > 0 else float("nan")
    ax.set_title(
        f"{result.scene_name}: t = {t:.4g} s, t* = t$\\sqrt{{g/H}}$ = {tstar:.3g}\n"
        f"{run_label(result)}; {int(fluid.sum())} fluid, {int(wall.sum())} wall particles (squares)",
        fontsize=10,
    )
    return _save(fig, path)


def energy_drift(results, out_dir: str | os.PathLike | None = None,
                 filename: str = "energy_drift.png") -> list[Path]:
    """[E_pot - E_pot(0)]/E_pot(0) in % against t* = t sqrt(g/H), the runs overlaid.

    Parameters
    ----------
    results : a weirsph.Result or a list of them.
    out_dir : directory of the PNG (default: next to the first run file).

    Returns
    -------
    list with the one Path written.
    """
    if not isinstance(results, (list, tuple)):
        results = [results]
    if not results:
        raise ValueError("energy_drift: no runs given")
    labels = [run_label(r) for r in results]
    if len({(r.scene_name, lab) for r, lab in zip(results, labels)}) < len(results) or len(
        {r.scene_name for r in results}
    ) > 1:
        # keep identical-looking runs apart: add the scene and the run directory
        labels = [f"{lab} ({r.scene_name}, {r.path.parent.name})" for r, lab in zip(results, labels)]
    fig = Figure(figsize=(7.5, 4.5), layout="constrained")
    ax = fig.add_subplot()
    ax.axhline(0.0, color="0.6", linewidth=0.8)
    for r, lab in zip(results, labels):
        e = r.series.get("E_pot")
        if e is None or e.size == 0 or e[0] == 0:
            lab += " (no E_pot data)"
            ax.plot([], [], label=lab)
            continue
        n = min(e.size, r.series["time"].size)  # equal unless a run was killed mid-write
        ax.plot(r.t_star[:n], 100.0 * r.energy_drift()[:n], label=lab + ("" if r.status == "complete" else f" [{r.status}]"))
    ax.set_xlabel(r"$t^* = t\,\sqrt{g/H}$")
    ax.set_ylabel(r"$(E_{pot} - E_{pot,0})\,/\,E_{pot,0}$ [%]")
    names = sorted({r.scene_name for r in results})
    ax.set_title(f"Potential-energy drift: {', '.join(names)}", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return [_save(fig, _out_dir(results[0], out_dir) / filename)]


FIGURES = {"pressure_snapshot": pressure_snapshot, "energy_drift": energy_drift}


def draw_standard_figures(results, out_dir: str | os.PathLike | None = None,
                          time: float | None = None) -> list[Path]:
    """Every figure listed in the runs' scenes (their ``figures`` key): what ``weirsph plot`` draws.

    ``pressure_snapshot`` is drawn once per run, ``energy_drift`` once with all runs that list it.
    With ``out_dir`` and several runs, snapshot files are prefixed by their run directory's name.
    """
    if not isinstance(results, (list, tuple)):
        results = [results]
    wanted = {}
    for r in results:
        for name in r.scene.get("figures", []):
            wanted.setdefault(name, []).append(r)
    prefixes = _prefixes(results) if out_dir is not None and len(results) > 1 else {}
    paths: list[Path] = []
    for name, runs in wanted.items():
        if name == "pressure_snapshot":
            for r in runs:
                paths += pressure_snapshot(r, out_dir=out_dir, time=time, prefix=prefixes.get(id(r), ""))
        elif name == "energy_drift":
            paths += energy_drift(runs, out_dir=out_dir)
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

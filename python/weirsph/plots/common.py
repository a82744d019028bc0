"""What the figures share: the Agg canvas and PNG writing, the run label, the pressure colouring
and the particles drawn as wall squares and water discs, robust colour limits."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection, PolyCollection
from matplotlib.figure import Figure

from ..analysis import estimators
from ..analysis import geometry as geo
from ..particles import GHOST, WALL, WALL_FIRST

__all__ = ["DPI", "run_label", "output_dir", "save", "time_tag", "pressure_scale", "draw_particles", "is_wall",
           "water_mask", "color_limits", "window_label"]

DPI = 150


def run_label(result) -> str:
    """Legend label of a run: its resolution H/dx and whether the hydrostatic correction was on."""
    prm = result.parameters
    on = "on" if bool(prm.get("hydrostatic_correction", False)) else "off"
    return f"H/dx = {float(prm['resolution']):g}, correction {on}"


def output_dir(result, out_dir) -> Path:
    d = Path(out_dir) if out_dir is not None else result.path.parent
    d.mkdir(parents=True, exist_ok=True)
    return d


def save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)  # attach the Agg canvas explicitly: no pyplot, no display needed
    fig.savefig(path, dpi=DPI)
    return path


def time_tag(t: float) -> str:
    return re.sub(r"[^0-9a-zA-Z.+-]", "_", f"{t:.6g}")


def pressure_scale(result):
    """(scale, colour-bar label) of the pressure colouring: p/(rho0 g H), or plain p without gravity."""
    prm = result.parameters
    scale = float(prm["rho0"]) * geo.gravity(result) * result.reference_depth
    if scale > 0:
        return scale, r"$p\,/\,(\rho_0\, g\, H)$ [-]"
    return 1.0, "p [Pa]"


def draw_particles(ax, fr, dx: float, pstar: np.ndarray, norm, cmap, fluid_size: float | None = None,
                   solids=None):
    """Wall particles as outlined squares of side dx, water particles as discs of diameter
    ``fluid_size`` (default dx), both coloured by ``pstar``; returns the mappable for a colourbar.
    With ``solids`` that include one whose dummies follow the walls' boundary, not the lattice
    (:attr:`weirsph.scene.geometry.Solid.follows_boundary`), the dummies are discs too and
    each solid's outline is drawn (:meth:`weirsph.scene.geometry.Solid.outline`)."""
    wall = (fr.kind == WALL) | (fr.kind == WALL_FIRST)
    fluid = ~wall & (fr.kind != GHOST)   # a thin plate's ghosts stand in the water: not drawn
    walls = discs = None
    solids = list(solids or ())
    if wall.any() and any(s.follows_boundary for s in solids):
        n = int(wall.sum())
        walls = EllipseCollection(
            np.full(n, dx), np.full(n, dx), np.zeros(n), units="xy",
            offsets=np.column_stack([fr.x[wall], fr.z[wall]]), offset_transform=ax.transData,
            cmap=cmap, norm=norm, edgecolors="0.25", linewidths=0.3,
        )
        walls.set_array(pstar[wall])
        ax.add_collection(walls)
        for s in solids:
            line = s.outline()
            if line is not None:
                ax.plot(*line, color="k", lw=0.8)
    # walls: outlined squares of side dx (drawn first, under the fluid)
    elif wall.any():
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
        size = dx if fluid_size is None else fluid_size
        discs = EllipseCollection(
            np.full(n, size), np.full(n, size), np.zeros(n), units="xy",
            offsets=np.column_stack([fr.x[fluid], fr.z[fluid]]), offset_transform=ax.transData,
            cmap=cmap, norm=norm, linewidths=0,
        )
        discs.set_array(pstar[fluid])
        ax.add_collection(discs)
    return discs if discs is not None else walls


def is_wall(fr) -> np.ndarray:
    return (fr.kind == WALL) | (fr.kind == WALL_FIRST)


def color_limits(values, low: float = 1.0, high: float = 99.0) -> tuple[float, float]:
    """Robust colour range of pressures: (min(0, P_low), P_high), the percentiles of the finite values.

    Always a proper interval (vmax > vmin); (0, 1) without data.
    """
    v = np.asarray(values, dtype=float).ravel()
    v = v[np.isfinite(v)]
    if v.size == 0:
        return 0.0, 1.0
    vmin = min(0.0, float(np.percentile(v, low)))
    vmax = float(np.percentile(v, high))
    if not vmax > vmin:
        vmax = vmin + max(abs(vmin), 1.0)
    return vmin, vmax


def window_label(result, mask) -> str:
    t = result.series["time"][np.asarray(mask, dtype=bool)]
    return f"mean over t = {t.min():.3g}-{t.max():.3g} s" if t.size else "no samples"


def water_mask(fr) -> np.ndarray:
    """Mask of a frame's water particles (fluid and the buffers)."""
    return estimators.water(fr.kind)

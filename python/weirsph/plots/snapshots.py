"""Particle pictures of one run: the pressure snapshot (paper Fig. 3) and the streamlines of
the interpolated velocity over the particles (paper Fig. 7)."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from ..analysis import geometry as geo
from ..analysis.interpolate import shepard_grid
from ..io.output import RunFileError
from ..particles import GHOST
from .common import (
    color_limits, draw_particles, is_wall, output_dir, pressure_scale, run_label, save, time_tag, water_mask,
)

__all__ = ["pressure_snapshot", "streamlines"]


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
    d = output_dir(result, out_dir)
    last = len(result) - 1
    jobs = [(last, d / f"{prefix}pressure_snapshot.png")]
    if time is not None:
        k = int(np.argmin(np.abs(result.frame_times - float(time))))
        jobs.append((k, d / f"{prefix}pressure_snapshot_t{time_tag(float(result.frame_times[k]))}s.png"))
    return [_draw_snapshot(result, k, path) for k, path in jobs]


def _draw_snapshot(result, k: int, path: Path) -> Path:
    prm = result.parameters
    fr = result.frame(k)
    dx = float(prm["dx"])
    H = result.reference_depth
    g = geo.gravity(result)
    scale, clabel = pressure_scale(result)
    pstar = fr.p / scale
    wall = is_wall(fr)
    fluid = ~wall & (fr.kind != GHOST)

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
    mappable = draw_particles(ax, fr, dx, pstar, norm, cmap, solids=result.scene.solids(fr.time))
    ax.set_xlim(x0, x1)
    ax.set_ylim(z0, z1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    cb = fig.colorbar(mappable, ax=ax, shrink=0.9)
    cb.set_label(clabel)
    t = fr.time
    tstar = t * math.sqrt(g / H) if g > 0 and H > 0 else float("nan")
    shapes = "discs" if any(s.follows_boundary for s in result.scene.solids(t)) else "squares"
    ax.set_title(
        f"{result.scene_name}: t = {t:.4g} s, t* = t$\\sqrt{{g/H}}$ = {tstar:.3g}\n"
        f"{run_label(result)}; {int(fluid.sum())} fluid, {int(wall.sum())} wall particles ({shapes})",
        fontsize=10,
    )
    return save(fig, path)


def streamlines(result, out_dir: str | os.PathLike | None = None, prefix: str = "", frames: int | None = None,
                spacing: float | None = None, min_fill: float = 0.3) -> list[Path]:
    """Streamlines of the velocity field over the particles coloured by p/(rho0 g H) (paper Fig. 7).

    The water velocities are interpolated on a regular grid of ``spacing`` (default 1.5 dx) by
    :func:`weirsph.analysis.interpolate.shepard_grid`, averaged over the last ``frames`` frames (default: 5 for a scene with an
    inflow, i.e. a steady flow, else the last frame only), and cells whose mean fill fraction is
    below ``min_fill`` are masked as dry (0.3: about half a spacing beyond a free surface, and
    a jet one particle thick, fill ~0.56, still counts as water).  The colour range is the 1-99 %
    range of the water pressures (:func:`weirsph.plots.common.color_limits`), so that one splash does not wash out
    the colours.  Particle volumes are taken as dx^2 (frames carry no mass; exact within the
    weak compressibility).  With a [weir] in the scene a second file zooms on the weir.

    Returns
    -------
    list of Path: ``<prefix>streamlines.png`` and, with a weir, ``<prefix>streamlines_weir.png``.
    """
    if len(result) == 0:
        raise RunFileError(f"{result.path}: the run holds no frame to draw")
    prm = result.parameters
    dx = float(prm["dx"])
    if frames is None:
        frames = 5 if result.scene["inflow"] else 1
    ks = list(range(max(0, len(result) - int(frames)), len(result)))
    last = result.frame(-1)
    water = water_mask(last)
    if not water.any():
        raise RunFileError(f"{result.path}: the last frame holds no water particle")
    step = 1.5 * dx if spacing is None else float(spacing)
    wx, wz = last.x[water], last.z[water]
    xg = np.arange(wx.min() - dx, wx.max() + dx + 0.5 * step, step)
    zg = np.arange(wz.min() - dx, wz.max() + dx + 0.5 * step, step)
    acc = np.zeros((zg.size, xg.size, 2))
    cnt = np.zeros((zg.size, xg.size))
    fill = np.zeros((zg.size, xg.size))
    for k in ks:
        fr = last if k == len(result) - 1 else result.frame(k)
        m = water_mask(fr)
        f, fl = shepard_grid(fr.x[m], fr.z[m], np.column_stack([fr.u[m], fr.w[m]]), np.full(int(m.sum()), dx * dx),
                             xg, zg, dx)
        ok = np.isfinite(f[..., 0])
        acc += np.where(ok[..., None], f, 0.0)
        cnt += ok
        fill += fl
    fill /= len(ks)
    with np.errstate(invalid="ignore", divide="ignore"):
        vel = acc / cnt[..., None]
    dry = (fill < min_fill) | (cnt == 0)
    U = np.ma.masked_array(vel[..., 0], mask=dry)
    W = np.ma.masked_array(vel[..., 1], mask=dry)

    scale, clabel = pressure_scale(result)
    pstar = last.p / scale
    norm = Normalize(*color_limits(pstar[water]))
    avg = f"{len(ks)} frames, t = {result.frame_times[ks[0]]:.3g}-{result.frame_times[ks[-1]]:.3g} s" if len(ks) > 1 \
        else f"t = {last.time:.3g} s"
    speed_max = float(np.nanmax(np.hypot(U.filled(np.nan), W.filled(np.nan)))) if (~dry).any() else 0.0

    views = [("streamlines.png", (xg[0], xg[-1]), (zg[0], zg[-1]), 1.5)]
    weir = geo.weir(result)
    if weir is not None:
        w = weir["height"]
        views.append(("streamlines_weir.png", (weir["x"] - w, weir["x"] + 1.5 * w),
                      (max(weir["bed"], zg[0]), min(weir["bed"] + 2.0 * w, zg[-1])), 2.0))
    paths = []
    for fname, (x0, x1), (z0, z1), density in views:
        aspect = (z1 - z0) / max(x1 - x0, 1e-12)
        wide = aspect < 0.35  # a long flume: colour bar below, not beside
        width = 8.0
        height = width * aspect * (1.0 if wide else 0.85) + (2.2 if wide else 1.3)
        fig = Figure(figsize=(width, min(max(height, 2.6), 12.0)), layout="constrained")
        ax = fig.add_subplot()
        sel = (last.x > x0 - 2 * dx) & (last.x < x1 + 2 * dx) & (last.z > z0 - 2 * dx) & (last.z < z1 + 2 * dx)
        sub = type(last)(time=last.time, step=last.step, **{k: getattr(last, k)[sel] for k in
                                                            ("x", "z", "u", "w", "rho", "p", "kind")})
        mappable = draw_particles(ax, sub, dx, pstar[sel], norm, "jet")
        ix = (xg >= x0 - step) & (xg <= x1 + step)
        iz = (zg >= z0 - step) & (zg <= z1 + step)
        if (~dry[np.ix_(iz, ix)]).sum() >= 4 and ix.sum() >= 2 and iz.sum() >= 2:
            # about the same line spacing in x and z: density per direction in proportion to its extent
            big = max(x1 - x0, z1 - z0)
            dens = (max(density * (x1 - x0) / big, 0.3), max(density * (z1 - z0) / big, 0.3))
            ax.streamplot(xg[ix], zg[iz], U[np.ix_(iz, ix)], W[np.ix_(iz, ix)], density=dens,
                          color="k", linewidth=0.6, arrowsize=0.6, broken_streamlines=True)
        ax.set_xlim(x0, x1)
        ax.set_ylim(z0, z1)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("z [m]")
        if wide:
            cb = fig.colorbar(mappable, ax=ax, orientation="horizontal", shrink=0.5, aspect=40, extend="both")
        else:
            cb = fig.colorbar(mappable, ax=ax, shrink=0.9, extend="both")
        cb.set_label(clabel)
        ax.set_title(f"{result.scene_name}: streamlines of the interpolated velocity "
                     f"({avg}; max |u| = {speed_max:.3g} m/s)\n{run_label(result)}; "
                     f"particles at t = {last.time:.3g} s coloured by pressure", fontsize=9)
        paths.append(save(fig, output_dir(result, out_dir) / f"{prefix}{fname}"))
    return paths

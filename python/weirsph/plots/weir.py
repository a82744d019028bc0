"""Figures of a weir run: the nappe envelopes against Lodomez et al. (2014) (METHOD §7.4,
paper Fig. 9), the velocity and pressure profiles at the weir (paper Fig. 10) and the
discharge probes against their references."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..analysis import geometry as geo
from ..analysis.measures import surface_at
from ..analysis.free_surface import envelope_statistics
from ..analysis.series import running_mean, steady_window, time_average, window_frames
from ..compile import lattice_crest
from ..hydraulics import (
    LODOMEZ_LOWER_RANGE, LODOMEZ_UPPER_RANGE, lodomez_lower, lodomez_upper, lower_nappe_apex, nappe_rms,
    orifice_discharge, rehbock_discharge,
)
from ..io.output import RunFileError
from ..particles import GHOST
from ..scene import table_value
from .common import is_wall, output_dir, run_label, save, window_label

__all__ = ["nappe_profiles", "weir_profiles", "discharges"]


def nappe_profiles(result, out_dir: str | os.PathLike | None = None, prefix: str = "",
                   window: float | None = None) -> list[Path]:
    """Time-averaged upper and lower nappe envelopes against the Lodomez et al. (2014) fits.

    METHOD §7.4, paper Fig. 9: in X = (x - x_crest)/h0, Z = (z - z_crest)/h0 about the crest
    as the lattice builds it, the envelopes of each nappe probe
    (:func:`weirsph.analysis.free_surface.nappe_envelopes`) over ``window`` (see
    :func:`weirsph.analysis.series.steady_window`): their mean per bin with a band of one
    frame-to-frame standard deviation and their median, the RMS misfit of the mean
    (:func:`weirsph.hydraulics.nappe_rms`) in the legend, over the particles of the last frame.
    The title says where h0 comes from (:func:`weirsph.analysis.geometry.nappe_h0`): the probe's
    own h0, or else the Rehbock head of the imposed inflow discharge at t = 0, an estimate the
    probe's bins were scaled by during the run and not a measured head; the head the level gauge
    measured over the window (level - crest) is given beside it.

    Returns
    -------
    list of Path: ``<prefix>nappe_profiles.png`` (``..._<probe>.png`` for probes not named 'nappe').
    """
    probes = geo.probes(result, "nappe")
    if not probes:
        raise RunFileError(f"{result.path}: figure 'nappe_profiles' needs a nappe probe in the scene")
    weir = geo.need_weir(result, "nappe_profiles")
    if len(result) == 0:
        raise RunFileError(f"{result.path}: the run holds no frame to draw")
    mask = steady_window(result, window)
    fr = result.frame(-1)
    dx = float(result.parameters["dx"])
    paths = []
    for probe in probes:
        name = probe["name"]
        up = geo.need_series(result, name + "_upper", "nappe_profiles")
        lo = geo.need_series(result, name + "_lower", "nappe_profiles")
        X = result.series_attrs.get(name + "_X")
        if X is None:
            raise RunFileError(f"{result.path}: the series attribute {name + '_X'!r} (nappe bins) is missing")
        X = np.asarray(X, dtype=float)
        m = mask[: up.shape[0]]
        su, sl = envelope_statistics(np.asarray(up)[m]), envelope_statistics(np.asarray(lo)[m])
        Zu, Zl = su["mean"], sl["mean"]
        h0 = geo.nappe_h0(result, probe)
        rms_u, rms_l = nappe_rms(X, Zu, "upper"), nappe_rms(X, Zl, "lower")
        crest_x, crest_z = lattice_crest(result.scene)

        fig = Figure(figsize=(8.0, 6.0), layout="constrained")
        ax = fig.add_subplot()
        xlo, xhi = float(X.min()) - 0.25, float(X.max()) + 0.25
        zlo = -weir["height"] / h0 - 0.1
        zhi = max(1.3, float(np.nanmax(Zu)) + 0.2) if np.isfinite(Zu).any() else 1.3
        Xp, Zp = (fr.x - crest_x) / h0, (fr.z - crest_z) / h0
        near = (Xp > xlo) & (Xp < xhi) & (Zp > zlo) & (Zp < zhi)
        wall = is_wall(fr)
        dot = (72.0 * 6.0 * (dx / h0) / (zhi - zlo)) ** 2 * 0.5  # marker area [pt^2] of about 0.7 dx across
        ax.scatter(Xp[near & ~wall & (fr.kind != GHOST)], Zp[near & ~wall & (fr.kind != GHOST)], s=dot, color="tab:blue", alpha=0.25, linewidths=0,
                   label=f"water particles at t = {fr.time:.3g} s", rasterized=True)
        ax.scatter(Xp[near & wall], Zp[near & wall], s=dot, marker="s", color="0.3", alpha=0.35, linewidths=0,
                   label="wall particles", rasterized=True)
        Xu = np.linspace(*LODOMEZ_UPPER_RANGE, 200)
        Xl = np.linspace(*LODOMEZ_LOWER_RANGE, 200)
        ax.plot(Xu, lodomez_upper(Xu), color="k", linestyle="--", linewidth=1.3, label="Lodomez et al. (2014), upper")
        ax.plot(Xl, lodomez_lower(Xl), color="k", linestyle="-.", linewidth=1.3, label="Lodomez et al. (2014), lower")
        for st, colour, which, rms in ((su, "tab:red", "upper", rms_u), (sl, "tab:orange", "lower", rms_l)):
            ax.fill_between(X, st["mean"] - st["spread"], st["mean"] + st["spread"], color=colour, alpha=0.25,
                            linewidth=0)
            ax.plot(X, st["mean"], color=colour, linewidth=1.8,
                    label=f"SPH {which} envelope, mean (band: frame-to-frame s.d.): RMS = {rms:.3f}")
            ax.plot(X, st["median"], color=colour, linewidth=0.9, linestyle=":", label=f"SPH {which} envelope, median")
        Xa, Za = lower_nappe_apex()
        ax.plot([Xa], [Za], marker="^", color="k", markersize=5, linestyle="none",
                label=f"apex of the lower fit (X = {Xa:.2f}, Z = {Za:.2f})")
        ax.axhline(0.0, color="0.6", linewidth=0.6)
        ax.set_xlim(xlo, xhi)
        ax.set_ylim(zlo, zhi)
        ax.set_aspect("equal")
        ax.set_xlabel(r"$X = (x - x_{crest})\,/\,h_0$ [-]")
        ax.set_ylabel(r"$Z = (z - z_{crest})\,/\,h_0$ [-]")
        source, estimated = _h0_source(result, probe)
        measured = _measured_head(result, mask, weir)
        note = "(an estimate that the probe's bins were scaled by, not the head the run measured)\n" if estimated else ""
        if measured:
            note += f"measured head: {measured[0]} - crest = {measured[1]:.4g} m over the window; "
        ax.set_title(f"{result.scene_name}: nappe envelopes ({window_label(result, m)})\n"
                     f"X, Z scaled by h0 = {h0:.4g} m, {source}\n{note}"
                     f"{run_label(result)}, dx/h0 = {dx / h0:.3g}; RMS in units of h0", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
        fname = f"{prefix}nappe_profiles.png" if name == "nappe" else f"{prefix}nappe_profiles_{name}.png"
        paths.append(save(fig, output_dir(result, out_dir) / fname))
    return paths


def _h0_source(result, probe: dict | None) -> tuple[str, bool]:
    """Where the h0 of the nappe units comes from (:func:`weirsph.analysis.geometry.nappe_h0`), in
    words, and whether it is an estimate: the probe's own h0 (given), else the Rehbock head of the
    imposed inflow discharge at t = 0 over the weir, which the scene implies and the run never measured."""
    if probe is not None and probe["h0"] is not None:
        return "the nappe probe's h0 given in the scene", False
    inflow, weir = result.scene["inflow"], result.scene["weir"]
    if not inflow or inflow["discharge"] is None or not weir:
        return "the nappe probe's h0", False
    q = table_value(inflow["discharge"], 0.0)  # as scene.nappe_h0: the scene's weir height, not the lattice's
    return f"the Rehbock head of the inflow q = {q:.4g} m$^2$/s at t = 0 over w = {float(weir['height']):.4g} m", True


def _measured_head(result, mask, weir) -> tuple[str, float] | None:
    """(level gauge, mean level - crest [m] over ``mask``), or None without a gauge or samples."""
    name = geo.level_gauge(result)
    level = result.series.get(name) if name else None
    if level is None or level.size == 0:
        return None
    sel = np.asarray(mask[: level.size], dtype=bool)
    vals = np.asarray(level, dtype=float)[: sel.size][sel]
    if not np.isfinite(vals).any():
        return None
    return name, float(np.nanmean(vals)) - weir["crest_z"]


def _pick_profile(result, quantity: str, preferred: str) -> dict | None:
    cands = [p for p in geo.probes(result, "profile") if p.get("quantity", "u") == quantity]
    for p in cands:
        if p["name"] == preferred:
            return p
    return cands[0] if cands else None


def weir_profiles(result, out_dir: str | os.PathLike | None = None, prefix: str = "",
                  window: float | None = None) -> list[Path]:
    """Velocity and pressure profiles at the weir (METHOD §7.4, paper Fig. 10), two panels.

    Left: U/sqrt(2 g h0) over z/H_m from the u profile probe (``u_apex``: the section through the
    lower-nappe apex), z above the bed, H_m the local depth there.  Right: p/(rho0 g H_w) over
    z/H_w from the p profile probe (``p_crest``), z above the crest, H_w the water depth above the
    crest at that section, with the hydrostatic line 1 - z/H_w.  Profiles are averaged over
    ``window`` (:func:`weirsph.analysis.series.steady_window`).  The depths are the mean free-surface elevation at the
    section (:func:`weirsph.analysis.estimators.free_surface_level`) over the frames of the window, minus the
    bed or crest: the highest point with interpolated data lies up to 3 dx (the kernel support)
    above the surface, so it would overstate them; it is the fallback when no frame has water there.

    Returns
    -------
    list with ``<prefix>weir_profiles.png``.
    """
    weir = geo.need_weir(result, "weir_profiles")
    pu = _pick_profile(result, "u", "u_apex")
    pp = _pick_profile(result, "p", "p_crest")
    if pu is None and pp is None:
        raise RunFileError(f"{result.path}: figure 'weir_profiles' needs a u or p profile probe in the scene")
    mask = steady_window(result, window)
    ks = window_frames(result, mask)
    g = geo.gravity(result)
    rho0 = float(result.parameters["rho0"])
    h0 = geo.nappe_h0(result, (geo.probes(result, "nappe") or [None])[0])

    fig = Figure(figsize=(9.0, 5.0), layout="constrained")
    axes = fig.subplots(1, 2)
    notes = []
    for ax, probe, what in ((axes[0], pu, "u"), (axes[1], pp, "p")):
        if probe is None:
            ax.text(0.5, 0.5, f"no {what} profile probe", ha="center", va="center", transform=ax.transAxes)
            ax.set_axis_off()  # an empty panel: no axes to label
            continue
        name = probe["name"]
        data = geo.need_series(result, name, "weir_profiles")
        z = np.asarray(result.series_attrs.get(name + "_z", np.linspace(*probe["z"], data.shape[1])), dtype=float)
        prof = time_average(data, mask[: data.shape[0]])
        x0 = float(probe["x"])
        base = weir["bed"] if what == "u" else weir["crest_z"]
        surface = surface_at(result, x0, ks)
        depth = surface - base
        source = "free surface"
        if not (depth > 0):
            has = np.isfinite(prof)
            depth = float(z[has].max() - base) if has.any() else math.nan
            source = "highest point with data"
        X = (x0 - weir["x"]) / h0
        inside = (z - base) / depth <= 1.0 + 1e-9  # above the mean surface: kernel extrapolation only
        if what == "u":
            U = prof / math.sqrt(2.0 * g * h0)
            zz = (z - base) / depth
            ax.plot(U[inside], zz[inside], color="tab:blue", linewidth=1.6, marker=".", markersize=3,
                    label=f"SPH, {name} (x = {x0:.4g} m, X = {X:.2f})")
            if (~inside).any():
                k0 = max(int(np.flatnonzero(~inside)[0]) - 1, 0)
                ax.plot(U[k0:], zz[k0:], color="tab:blue", linewidth=1.0, linestyle=":", alpha=0.6,
                        label="above the mean surface (kernel reach)")
            zc = (weir["crest_z"] - base) / depth
            ax.axhline(zc, color="0.3", linewidth=0.9, linestyle="-.", label=f"crest, z/$H_m$ = {zc:.2f}")
            E_up = _energy_head(result, mask, g)
            if math.isfinite(E_up):  # a free surface at height z moves at sqrt(2 g (E - z)) (Bernoulli, p = 0)
                zb = np.linspace(weir["crest_z"], min(E_up, base + depth), 60)
                ax.plot(np.sqrt(np.clip(E_up - zb, 0.0, None) / h0), (zb - base) / depth, color="k", linestyle="--",
                        linewidth=1.0, label=f"free-surface speed, Bernoulli from E = {E_up:.4g} m upstream")
            ax.axvline(0.0, color="0.6", linewidth=0.8)
            ax.set_xlabel(r"$U\,/\,\sqrt{2 g h_0}$ [-]")
            ax.set_ylabel(r"$z\,/\,H_m$ [-] (z above the bed)")
            ax.set_title(f"velocity: $H_m$ = {depth:.4g} m ({source})", fontsize=10)
            notes.append(f"H_m = {depth:.4g} m")
        else:
            keep = z >= base - 1e-12
            P_ = prof / (rho0 * g * depth)
            zz = (z - base) / depth
            ax.plot(P_[keep & inside], zz[keep & inside], color="tab:red", linewidth=1.6, marker=".", markersize=3,
                    label=f"SPH, {name} (x = {x0:.4g} m, X = {X:.2f})")
            if (keep & ~inside).any():
                k0 = max(int(np.flatnonzero(keep & ~inside)[0]) - 1, 0)
                ax.plot(P_[k0:], zz[k0:], color="tab:red", linewidth=1.0, linestyle=":", alpha=0.6,
                        label="above the mean surface (kernel reach)")
            zl = np.linspace(0.0, 1.0, 50)
            ax.plot(1.0 - zl, zl, color="k", linestyle="--", linewidth=1.0, label="hydrostatic, 1 - z/$H_w$")
            ax.axvline(0.0, color="0.6", linewidth=0.8)
            ax.set_xlabel(r"$p\,/\,(\rho_0\, g\, H_w)$ [-]")
            ax.set_ylabel(r"$z\,/\,H_w$ [-] (z above the crest)")
            ax.set_title(f"pressure: $H_w$ = {depth:.4g} m ({source})", fontsize=10)
        for k, (pz0, pz1) in enumerate(geo.plates_at(result, x0)):
            a, b = (max(pz0, base) - base) / depth, (pz1 - base) / depth
            if b > a:
                ax.axhspan(a, b, color="0.85", zorder=0,
                           label="inside the weir plate (values from water within 3 dx)" if k == 0 else None)
        ax.axhline(1.0, color="0.6", linewidth=0.8, linestyle=":")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    source, estimated = _h0_source(result, (geo.probes(result, "nappe") or [None])[0])
    fig.suptitle(f"{result.scene_name}: profiles at the weir ({window_label(result, mask)}); {run_label(result)}\n"
                 f"U scaled by h0 = {h0:.4g} m, {source}" + (" (an estimate, not the run's head)" if estimated else ""),
                 fontsize=9)
    return [save(fig, output_dir(result, out_dir) / f"{prefix}weir_profiles.png")]


def _energy_head(result, mask, g) -> float:
    """Upstream energy head E = h + V^2/(2 g) [m], V = q_in/(h - bed), from the level gauge and the
    imposed discharge averaged over ``mask`` (NaN without either)."""
    name = geo.level_gauge(result)
    weir = geo.weir(result)
    if name is None or weir is None:
        return math.nan
    t = np.asarray(result.series["time"], dtype=float)
    level = np.asarray(result.series[name], dtype=float)
    q = geo.inflow_discharge(result, t[: level.size])
    sel = mask[: level.size]
    if q is None or not sel.any():
        return math.nan
    h = float(np.nanmean(level[sel]))
    V = float(np.nanmean(q[sel])) / (h - weir["bed"]) if h > weir["bed"] else math.nan
    return h + V * V / (2.0 * g)


def discharges(result, out_dir: str | os.PathLike | None = None, prefix: str = "",
               smooth: float | None = None, window: float | None = None) -> list[Path]:
    """Every discharge-probe series against time, raw (light) and as a running mean, with references.

    References (dashed): the imposed inflow discharge; for a weir with gate openings built from
    plates (METHOD §7.3) the Rehbock overflow for h = level - crest and the orifice discharge
    0.6 a sqrt(2 g (level - z_centre)) of each opening, from the level gauge; for a [weir] the
    Rehbock discharge for the measured head (level gauge - crest).  A reference is drawn in the
    colour of the probe whose z-range it concerns.  ``smooth`` [s] is the running-mean width
    (default 1/20 of the run, at least 5 samples); the legend gives each mean over the last
    ``window`` seconds (:func:`weirsph.analysis.series.steady_window`).

    Returns
    -------
    list with ``<prefix>discharges.png``.
    """
    probes = [p for p in geo.probes(result, "discharge") if p["name"] in result.series]
    if not probes:
        raise RunFileError(f"{result.path}: figure 'discharges' needs a discharge probe in the scene")
    t = result.series["time"]
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    span = float(t[-1] - t[0]) if t.size > 1 else 0.0
    smooth = max(span / 20.0, 5 * dt) if smooth is None else float(smooth)
    n = max(1, int(round(smooth / dt)))
    mask = steady_window(result, window)
    steady = bool(result.scene["inflow"])  # a steady flow: give the means over the last window
    g = geo.gravity(result)

    fig = Figure(figsize=(8.0, 4.8), layout="constrained")
    ax = fig.add_subplot()
    colours = {}
    for k, p in enumerate(probes):
        q = result.series[p["name"]]
        tt = t[: q.size]
        c = f"C{k}"
        colours[p["name"]] = c
        ax.plot(tt, q, color=c, linewidth=0.7, alpha=0.35)
        zr = f", z = {p['z'][0]:g}-{p['z'][1]:g} m" if p.get("z") else ""
        mean = float(np.nanmean(q[mask[: q.size]])) if mask[: q.size].any() else math.nan
        label = f"{p['name']} (x = {p['x']:g} m{zr})"
        if steady:
            label += f"; last-window mean {mean:.4g} m$^2$/s"
        ax.plot(tt, running_mean(q, n), color=c, linewidth=1.6, label=label)

    def colour_for(zc):
        for p in probes:
            if p.get("z") and p["z"][0] <= zc <= p["z"][1]:
                return colours[p["name"]]
        return "k" if len(probes) > 1 else colours[probes[0]["name"]]

    refs = []  # (label, t, q, colour, style)
    q_in = geo.inflow_discharge(result, t)
    if q_in is not None and np.isfinite(q_in).any():
        const = np.nanmax(q_in) - np.nanmin(q_in) < 1e-12
        lab = f"imposed inflow q = {q_in[0]:.4g} m$^2$/s" if const else "imposed inflow q(t)"
        refs.append((lab, t, q_in, "k", "--"))
    level_name = geo.level_gauge(result)
    level = result.series.get(level_name) if level_name else None
    gate = geo.gate_geometry(result)
    weir = geo.weir(result)
    if level is not None:
        tl = t[: level.size]
        if gate is not None:
            h = np.clip(level - gate["crest_z"], 0.0, None)
            refs.append((f"Rehbock over the crest, h = {level_name} - {gate['crest_z']:g} m, w = {gate['height']:g} m",
                         tl, rehbock_discharge(h, gate["height"], g), colour_for(gate["crest_z"] + 1e-9), "--"))
            for z0, z1 in gate["openings"]:
                zc, a = 0.5 * (z0 + z1), z1 - z0
                refs.append((f"orifice 0.6 a $\\sqrt{{2g({level_name} - {zc:g})}}$, a = {a:g} m",
                             tl, orifice_discharge(np.clip(level - zc, 0.0, None), a, 0.6, g), colour_for(zc), ":"))
        elif weir is not None and result.scene["inflow"]:
            h = np.clip(level - weir["crest_z"], 0.0, None)
            q_r = rehbock_discharge(h, weir["height"], g)
            mean = float(np.nanmean(q_r[mask[: q_r.size]])) if mask[: q_r.size].any() else math.nan
            refs.append((f"Rehbock q for the head at {level_name} (last-window mean {mean:.4g})", tl, q_r, "0.35", ":"))
    for lab, tt, q, c, ls in refs:
        ax.plot(tt, q, color=c, linestyle=ls, linewidth=1.3, label=lab)
    ax.set_xlim(float(t[0]), float(t[-1]) if t.size > 1 else float(t[0]) + 1.0)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"q [m$^2$/s]")
    ax.set_title(f"{result.scene_name}: discharge per unit width (light: raw, bold: running mean over {smooth:.2g} s)\n"
                 + run_label(result) + (f"; last window: {window_label(result, mask)}" if steady else ""),
                 fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7.5, loc="best")
    return [save(fig, output_dir(result, out_dir) / f"{prefix}discharges.png")]

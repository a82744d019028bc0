"""Measurements of whole runs from their series and frames: the draining tank's head and
its times (METHOD §7.2) and the mean free-surface elevation at a section over frames."""

from __future__ import annotations

import math

import numpy as np

from ..hydraulics import draining_tank_time
from ..io.output import RunFileError
from .estimators import free_surface_level
from .geometry import fluid_extent, gravity, level_gauge, need_series, need_weir
from .series import first_crossing

__all__ = ["head_times", "surface_at"]


def head_times(result, fraction: float = 0.2) -> dict:
    """Head of the draining tank (METHOD §7.2) and the times to fall to ``fraction`` delta.

    h(t) = level - crest elevation from the ``level`` gauge; delta = h at t = 0 (initial
    level minus w); L = the x extent of the scene's fluid.  Returns a dict with t, h [s, m],
    L, w, delta [m], h_target = fraction delta [m], t_sph (first crossing of h_target by the
    SPH head, NaN if not reached) and t_gamma = Gamma(h_target) - Gamma(delta) [s].
    """
    weir = need_weir(result, "head_history")
    name = level_gauge(result)
    if name is None:
        raise RunFileError(f"{result.path}: figure 'head_history' needs a level gauge; the run has none")
    level = need_series(result, name, "head_history")
    t = result.series["time"][: level.size]
    h = level - weir["crest_z"]
    x0, x1, _, _ = fluid_extent(result)
    L = x1 - x0
    delta = float(h[0])
    if not delta > 0:
        raise RunFileError(f"{result.path}: the initial level {level[0]:.4g} m is not above the crest "
                           f"({weir['crest_z']:.4g} m): no draining tank")
    g = gravity(result)
    target = fraction * delta
    return {"t": t, "h": h, "L": L, "w": weir["height"], "delta": delta, "h_target": target, "g": g,
            "t_sph": first_crossing(t, h, target),
            "t_gamma": float(draining_tank_time(target, L, weir["height"], delta, g))}


def surface_at(result, x0: float, frames) -> float:
    """Mean free-surface elevation [m] at the section x0 over the frames of index ``frames``
    (:func:`weirsph.analysis.estimators.free_surface_level`); NaN where no frame has water there."""
    dx = float(result.parameters["dx"])
    levels = []
    for k in frames:
        fr = result.frame(int(k))
        levels.append(free_surface_level(fr.x, fr.z, fr.kind, x0, dx))
    levels = np.asarray(levels, dtype=float)
    return float(np.nanmean(levels)) if np.isfinite(levels).any() else math.nan

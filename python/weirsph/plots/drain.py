"""The draining tank's head against the Gamma solution (METHOD §7.2, paper Fig. 5)."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..analysis.measures import head_times
from ..hydraulics import draining_tank_head
from .common import output_dir, run_label, save

__all__ = ["head_history"]


def head_history(results, out_dir: str | os.PathLike | None = None, filename: str = "head_history.png",
                 fraction: float = 0.2) -> list[Path]:
    """Head h(t) = level - w of the draining tank, the runs overlaid, against the Gamma solution.

    METHOD §7.2, paper Fig. 5: t = Gamma(h) - Gamma(delta) with L the tank length (the x extent
    of the fluid block), w the weir height and delta the initial head.  The times at which SPH
    and Gamma reach h = ``fraction`` delta are marked and given in the legend.

    Returns
    -------
    list with the one Path written (next to the first run unless ``out_dir``).
    """
    if not isinstance(results, (list, tuple)):
        results = [results]
    if not results:
        raise ValueError("head_history: no runs given")
    infos = [head_times(r, fraction) for r in results]
    labels = [run_label(r) for r in results]
    if len(set(labels)) < len(labels):
        labels = [f"{lab} ({r.path.parent.name})" for r, lab in zip(results, labels)]
    fig = Figure(figsize=(7.5, 4.8), layout="constrained")
    ax = fig.add_subplot()
    t_max = max(float(np.nanmax(i["t"])) for i in infos)
    done = set()
    for i in infos:
        key = (round(i["L"], 9), round(i["w"], 9), round(i["delta"], 9), round(i["g"], 9))
        if key in done:
            continue
        done.add(key)
        tt = np.linspace(0.0, t_max, 400)
        ax.plot(tt, draining_tank_head(tt, i["L"], i["w"], i["delta"], i["g"]), color="k", linestyle="--",
                linewidth=1.2, zorder=3,
                label=(f"$\\Gamma$ solution (L = {i['L']:.3g} m, w = {i['w']:.3g} m, $\\delta$ = {i['delta']:.3g} m): "
                       f"t({fraction:g}$\\delta$) = {i['t_gamma']:.3g} s"))
        if i["t_gamma"] <= t_max:
            ax.plot([i["t_gamma"]], [i["h_target"]], "o", color="k", markerfacecolor="none", zorder=4)
    for r, i, lab in zip(results, infos, labels):
        reached = (f"t({fraction:g}$\\delta$) = {i['t_sph']:.3g} s" if math.isfinite(i["t_sph"])
                   else f"{fraction:g}$\\delta$ not reached by t = {float(np.nanmax(i['t'])):.3g} s")
        status = "" if r.status == "complete" else f" [{r.status}]"
        (line,) = ax.plot(i["t"], i["h"], linewidth=1.3, label=f"SPH {lab}{status}: {reached}")
        if math.isfinite(i["t_sph"]):
            ax.plot([i["t_sph"]], [i["h_target"]], "o", color=line.get_color(), zorder=4)
    targets = sorted({round(i["h_target"], 12) for i in infos})
    for tgt in targets:
        ax.axhline(tgt, color="0.5", linewidth=0.8, linestyle=":")
    ax.axhline(0.0, color="0.6", linewidth=0.8)
    ax.set_xlim(0.0, t_max)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("h = level - w [m]")
    ax.set_title(f"Draining tank: head over the weir crest ({', '.join(sorted({r.scene_name for r in results}))}); "
                 f"dotted: h = {fraction:g}$\\delta$", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7.5, loc="best")
    return [save(fig, output_dir(results[0], out_dir) / filename)]

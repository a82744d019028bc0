"""The potential-energy drift of one or several runs against t* (paper Fig. 4)."""

from __future__ import annotations

import os
from pathlib import Path

from matplotlib.figure import Figure

from .common import output_dir, run_label, save

__all__ = ["energy_drift"]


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
    ax.set_xlabel(r"$t^* = t\,\sqrt{g/H}$ [-]")
    ax.set_ylabel(r"$(E_{pot} - E_{pot,0})\,/\,E_{pot,0}$ [%]")
    names = sorted({r.scene_name for r in results})
    ax.set_title(f"Potential-energy drift: {', '.join(names)}", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return [save(fig, output_dir(results[0], out_dir) / filename)]

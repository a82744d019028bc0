"""RK4 against the symplectic scheme on the hydrostatic tank: E_pot drift, sweeps, wall time.

The still tank (METHOD §7.1) with the hydrostatic correction at H/dx = --resolution to
t* = t sqrt(g/H) = --t-star, once per integrator at its default Courant number (or
--courant), one thread.  Prints one JSON line per run and a Markdown table.

    python benchmarks/integrators.py --resolution 20 --t-star 13
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

import weirsph
from weirsph.particles import FLUID
from weirsph.scene import INTEGRATORS


def one_run(integrator: str, resolution: float, t_star: float, courant: float | None, out: str,
            threads: int, correction: bool) -> dict:
    scene = weirsph.load_scene("hydrostatic_tank")
    H = scene["depth"]
    g = math.hypot(*scene["gravity"])
    t_end = t_star / math.sqrt(g / H)
    values = dict(resolution=resolution, t_end=t_end, output_interval=t_end / 4, series_interval=t_end / 500,
                  hydrostatic_correction=correction, integrator=integrator)
    if courant is not None:
        values["courant"] = courant
    scene = scene.with_values(**values)
    tag = f"{out}/{integrator}_res{resolution:g}"
    start = time.perf_counter()
    event = ""
    try:
        weirsph.run(scene, out=tag, threads=threads, quiet=True, overwrite=True)
    except weirsph.InstabilityError as e:
        event = str(e)
    wall = time.perf_counter() - start
    res = weirsph.Result(tag)
    drift = res.energy_drift()
    last = res.frame(-1)
    fl = last.kind == FLUID
    steps = int(res.series["step"][-1])
    row = {
        "integrator": integrator,
        "courant": float(res.parameters["courant"]),
        "resolution": resolution,
        "n_total": int(res.series["n_total"][-1]),
        "t_star_reached": float(res.t_star[-1]),
        "steps": steps,
        "sweeps": steps * int(res.parameters["sweeps_per_step"]),
        "drift_percent": 100 * float(drift[-1]),
        "max_abs_drift_percent": 100 * float(np.abs(drift).max()),
        "max_drho_percent": 100 * float(res.series["max_drho"].max()),
        "max_speed_end": float(np.hypot(last.u[fl], last.w[fl]).max()),
        "wall_s": wall,
        "status": res.status,
        "event": event,
    }
    print(json.dumps(row), flush=True)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=float, default=20, help="H/dx (default 20)")
    ap.add_argument("--t-star", type=float, default=13.0, help="end time t sqrt(g/H) (default 13)")
    ap.add_argument("--integrators", nargs="+", choices=sorted(INTEGRATORS), default=list(INTEGRATORS))
    ap.add_argument("--courant", type=float, default=None, help="one Cr for all (default: each integrator's)")
    ap.add_argument("--correction", choices=["on", "off"], default="on")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default="runs/integrators")
    a = ap.parse_args()
    rows = [one_run(i, a.resolution, a.t_star, a.courant, a.out, a.threads, a.correction == "on")
            for i in a.integrators]
    base = next((r for r in rows if r["integrator"] == "rk4"), rows[0])
    print()
    print(f"Hydrostatic tank, H/dx = {a.resolution:g}, t* = {a.t_star:g}, correction {a.correction}, "
          f"{a.threads} thread(s)")
    print()
    print("| integrator | Cr | steps | sweeps | E_pot drift at end | max abs drift | max abs(rho/rho0 - 1) | "
          "max speed at end [m/s] | wall s | wall vs " + base["integrator"] + " | status |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['integrator']} | {r['courant']:g} | {r['steps']} | {r['sweeps']} | {r['drift_percent']:+.4f} % | "
            f"{r['max_abs_drift_percent']:.4f} % | {r['max_drho_percent']:.3f} % | {r['max_speed_end']:.4f} | "
            f"{r['wall_s']:.1f} | {r['wall_s'] / base['wall_s']:.2f} | {r['status']} |"
        )


if __name__ == "__main__":
    main()

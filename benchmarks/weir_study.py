"""Figures of the weir cases (METHOD §7.2-7.4), printed as JSON lines and a Markdown table.

    python benchmarks/weir_study.py weir --resolutions 40 80 --start rehbock still
    python benchmarks/weir_study.py drain --resolutions 20 40
    python benchmarks/weir_study.py cost --resolutions 40      # correction on/off CPU time
    python benchmarks/weir_study.py analyse runs/weir_study/*/run.h5   # figures of finished runs

weir:  steady discharge (approach section x = 1.0 m) against q = 0.203 m^2/s, upstream level
       far from the weir (x = 0.3 m) against 0.52 m, RMS of Z between the time-averaged SPH
       nappes and the Lodomez polynomials, time to the steady-state stop.
drain: time for the draining tank's head to fall to 0.2 delta, SPH against Gamma.
cost:  wall time of weir_gate and sharp_crested_weir with the correction on and off,
       run back to back, as a ratio.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import weirsph
from weirsph.studies.accuracy_cost import drain_figures, weir_figures


def settled_time(t, q, level, q_target=0.203, q_tol=0.01, level_tol=0.005, window=1.0):
    """First time after which the running mean over `window` of the discharge stays within
    q_tol of q_target and that of the level within level_tol of its mean over the last
    window: when the flow has settled, however the steady-state stop judged it."""
    t, q, level = (np.asarray(a, dtype=float) for a in (t, q, level))
    final = level[t > t[-1] - window].mean()
    ok = np.zeros(t.size, dtype=bool)
    for k in range(t.size):
        w = (t > t[k] - window) & (t <= t[k])
        if t[k] < window:
            continue
        ok[k] = abs(q[w].mean() / q_target - 1) <= q_tol and abs(level[w].mean() - final) <= level_tol
    bad = np.flatnonzero(~ok)
    if bad.size == 0:
        return float(t[0])
    if bad[-1] == t.size - 1:
        return float("nan")
    return float(t[bad[-1] + 1])


def weir(resolution, start, out, threads, t_end, tolerance=None, plate_layers=None):
    values = {"fluid[0].start": start}
    if tolerance is not None:
        values["steady_stop.tolerance"] = tolerance
    if plate_layers is not None:
        values["plate[0].layers"] = plate_layers
    scene = weirsph.load_scene("sharp_crested_weir", resolution=resolution, t_end=t_end, **values)
    t0 = time.perf_counter()
    tag = f"weir_res{resolution:g}_{start}" + (f"_tol{tolerance:g}" if tolerance is not None else "")
    tag += f"_plate{plate_layers}" if plate_layers is not None else ""
    r = weirsph.run(scene, out=f"{out}/{tag}", threads=threads)
    row = weir_row(r, time.perf_counter() - t0)
    print(json.dumps(row), flush=True)
    return row


def weir_row(r, wall=float("nan")):
    """The figures of one sharp_crested_weir run (averages over the last second before
    the steady-state stop, or before the end: :func:`weirsph.studies.accuracy_cost.weir_figures`)."""
    f = weir_figures(r)
    s = r.series
    scene = r.scene
    return {
        "case": "sharp_crested_weir", "resolution": scene["resolution"], "start": scene["fluid"][0].get("start"),
        "tolerance": scene["steady_stop"]["tolerance"], "plate_layers": scene["plate"][0].get("layers"),
        "steady_time_s": f["steady_time_s"], "settled_s": settled_time(s["time"], s["q_up"], s["h_far"]),
        "q_up": f["q_up"], "q_out": f["q_out"], "q_error_percent": 100 * f["q_error"],
        "h_far_m": f["h_far_m"], "h_up_m": f["h_up_m"], "rms_upper": f["rms_upper"], "rms_lower": f["rms_lower"],
        "particles": int(s["n_total"][-1]), "steps": int(s["step"][-1]), "wall_s": wall,
    }


def weir_table(rows):
    print("\n| H/dx | plate | start | steady stop at [s] | settled at [s] | q [m^2/s] (err) | q downstream | level x=0.3 m [m] | RMS upper | RMS lower | particles | steps | wall [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['resolution']:g} | {r['plate_layers']} dx | {r['start']} | {r['steady_time_s']:.2f} | {r['settled_s']:.2f} | {r['q_up']:.4f} ({r['q_error_percent']:+.1f} %) | "
              f"{r['q_out']:.4f} | {r['h_far_m']:.4f} | {r['rms_upper']:.3f} | {r['rms_lower']:.3f} | {r['particles']} | {r['steps']} | {r['wall_s']:.0f} |")


def drain(resolution, correction, out, threads):
    scene = weirsph.load_scene("draining_tank", resolution=resolution, t_end=8.0, hydrostatic_correction=correction)
    t0 = time.perf_counter()
    r = weirsph.run(scene, out=f"{out}/drain_res{resolution:g}_{'corr' if correction else 'nocorr'}", threads=threads)
    wall = time.perf_counter() - t0
    # Gamma assumes a horizontal surface; the release starts the tank sloshing, so the head is
    # averaged over one period of the first sloshing mode (weirsph.studies.accuracy_cost.drain_figures)
    f = drain_figures(r)
    row = {"case": "draining_tank", "resolution": resolution, "correction": correction,
           "t_0.2delta_sph": f["t_head_sph"], "t_0.2delta_sph_unaveraged": f["t_head_sph_unaveraged"],
           "t_0.2delta_gamma": f["t_head_gamma"], "error_percent": 100 * f["t_head_error"],
           "h_rms_m": f["head_rms_m"], "h_end": f["head_end_m"], "wall_s": wall}
    print(json.dumps(row), flush=True)
    return row


def cost(resolution, out, threads):
    rows = []
    for name, kw in (("weir_gate", {}), ("sharp_crested_weir", {"resolution": resolution, "t_end": 1.0, "steady_stop": None})):
        walls, per = {}, {}
        for corr in (True, False, True, False):
            scene = weirsph.load_scene(name, hydrostatic_correction=corr, **kw)
            t0 = time.perf_counter()
            r = weirsph.run(scene, out=f"{out}/cost_{name}_{corr}", threads=threads, quiet=True)
            wall = time.perf_counter() - t0
            # the two runs differ in steps and particles (the physics differs), so the cost of
            # the term itself is the time per particle-step
            s = r.series
            particle_steps = float(np.trapezoid(s["n_total"], s["step"]))
            walls.setdefault(corr, []).append(wall)
            per.setdefault(corr, []).append(wall / particle_steps)
        on, off = min(walls[True]), min(walls[False])
        pon, poff = min(per[True]), min(per[False])
        row = {"case": name, "wall_on_s": on, "wall_off_s": off, "wall_ratio_percent": 100 * (on / off - 1),
               "us_per_particle_step_on": 1e6 * pon, "us_per_particle_step_off": 1e6 * poff,
               "overhead_percent": 100 * (pon / poff - 1)}
        print(json.dumps(row), flush=True)
        rows.append(row)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["weir", "analyse", "drain", "cost"])
    ap.add_argument("runs", nargs="*", help="analyse: run.h5 files of sharp_crested_weir runs")
    ap.add_argument("--resolutions", type=float, nargs="+", default=[40])
    ap.add_argument("--start", nargs="+", default=["rehbock"], choices=["rehbock", "still"])
    ap.add_argument("--t-end", type=float, default=8.0)
    ap.add_argument("--tolerance", type=float, default=None, help="steady-stop tolerance (scene default 0.01)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--plate-layers", type=int, default=None, help="weir plate thickness in lattice columns (scene default)")
    ap.add_argument("--out", default="runs/weir_study")
    a = ap.parse_args()
    if a.what == "weir":
        rows = [weir(r, s, a.out, a.threads, a.t_end, a.tolerance, a.plate_layers) for r in a.resolutions for s in a.start]
        weir_table(rows)
    elif a.what == "analyse":
        rows = [weir_row(weirsph.Result(p)) for p in a.runs]
        for row in rows:
            print(json.dumps(row), flush=True)
        weir_table(rows)
    elif a.what == "drain":
        rows = [drain(r, c, a.out, a.threads) for r in a.resolutions for c in (True, False)]
        print("\n| H/dx | correction | t(h = 0.2 delta), SPH sloshing-averaged [s] | SPH 0.1 s mean [s] | Gamma [s] | error | h at t = 8 s [m] | wall [s] |")
        print("|---|---|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['resolution']:g} | {'on' if r['correction'] else 'off'} | {r['t_0.2delta_sph']:.2f} | {r['t_0.2delta_sph_unaveraged']:.2f} | "
                  f"{r['t_0.2delta_gamma']:.2f} | {r['error_percent']:+.1f} % | {r['h_end']:.4f} | {r['wall_s']:.0f} |")
    else:
        rows = [x for r in a.resolutions for x in cost(r, a.out, a.threads)]
        print("\n| case | wall, correction on [s] | off [s] | wall ratio | us/particle-step on | off | overhead per particle-step |")
        print("|---|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['case']} | {r['wall_on_s']:.1f} | {r['wall_off_s']:.1f} | {r['wall_ratio_percent']:+.1f} % | "
                  f"{r['us_per_particle_step_on']:.3f} | {r['us_per_particle_step_off']:.3f} | {r['overhead_percent']:+.1f} % |")


if __name__ == "__main__":
    main()

"""E_pot drift of the hydrostatic tank at t* = t sqrt(g/H), with and without the correction.

Paper (METHOD §7.1), with the correction, at t* = 100: about -0.2 %, -0.12 %, -0.11 %,
-0.09 % for H/dx = 20, 30, 40, 60.  Prints one JSON line per run and a Markdown table.

    python benchmarks/tank_drift.py --resolutions 20 30 40 --correction on off --t-star 100
"""

from __future__ import annotations

import argparse
import json
import math
import time

import weirsph


def one_run(resolution: float, correction: bool, t_star: float, out: str, threads: int,
            energy_check: bool = False, values: dict | None = None) -> dict:
    scene = weirsph.load_scene("hydrostatic_tank")
    H = scene["depth"]
    g = math.hypot(*scene["gravity"])
    t_end = t_star / math.sqrt(g / H)
    scene = scene.with_values(
        resolution=resolution, t_end=t_end, output_interval=t_end / 20, series_interval=t_end / 1000,
        hydrostatic_correction=correction,
        # the drift is what is measured: the detector's energy check would stop an
        # uncorrected tank at 2 % (`--energy-check` keeps it on, to see when it fires)
        **({} if energy_check else {"stability.max_energy_growth": 0}),
        **(values or {}),
    )
    tag = f"{out}/res{resolution:g}_{'corr' if correction else 'nocorr'}"
    start = time.perf_counter()
    event = ""
    try:
        weirsph.run(scene, out=tag, threads=threads, overwrite=True)
    except weirsph.InstabilityError as e:
        event = str(e)
    wall = time.perf_counter() - start
    res = weirsph.Result(tag)
    drift = res.energy_drift()
    ts = res.t_star
    n = int(res.series["n_total"][-1])
    steps = int(res.series["step"][-1])
    row = {
        "resolution": resolution,
        "correction": correction,
        "n_fluid": int(res.parameters["n_fluid"]),
        "n_total": n,
        "steps": steps,
        "t_star_reached": float(ts[-1]),
        "drift_percent": 100 * float(drift[-1]),
        "max_abs_drift_percent": 100 * float(abs(drift).max()),
        "max_drho_percent": 100 * float(res.series["max_drho"].max()),
        "wall_s": wall,
        "particle_steps_per_s": n * steps / wall,
        "status": res.status,
        "event": event,
    }
    print(json.dumps(row), flush=True)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolutions", type=float, nargs="+", default=[20, 30, 40])
    ap.add_argument("--correction", nargs="+", choices=["on", "off"], default=["on", "off"])
    ap.add_argument("--energy-check", action="store_true",
                    help="keep the instability detector's energy check (off by default here)")
    ap.add_argument("--t-star", type=float, default=100.0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default="runs/tank_drift")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="any other scene value, as weirsph run --set (e.g. cell_order_interval=0)")
    a = ap.parse_args()
    from weirsph.scene import parse_value

    values = {}
    for item in a.set:
        key, sep, value = item.partition("=")
        if not sep:
            ap.error(f"--set {item!r}: expected KEY=VALUE")
        values[key.strip()] = parse_value(value.strip())
    rows = [one_run(r, c == "on", a.t_star, a.out, a.threads, a.energy_check, values)
            for r in a.resolutions for c in a.correction]
    print()
    print("| H/dx | correction | fluid particles | steps | t* reached | drift at end | max |drift| | max |drho|/rho0 | wall s | particle-steps/s | status |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['resolution']:g} | {'on' if r['correction'] else 'off'} | {r['n_fluid']} | {r['steps']} | "
            f"{r['t_star_reached']:.1f} | {r['drift_percent']:+.3f} % | {r['max_abs_drift_percent']:.3f} % | "
            f"{r['max_drho_percent']:.2f} % | {r['wall_s']:.0f} | {r['particle_steps_per_s']:.3g} | {r['status']} |"
        )


if __name__ == "__main__":
    main()

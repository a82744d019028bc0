"""What each optional effect costs: runs with the effect on and off, interleaved, from the
same initial state, timed per RK4 step (the physics differs little over a few hundred
steps, so the particle counts and neighbour sets are the same).  Paper: the hydrostatic
correction costs about +2.6 %.

    python benchmarks/correction_overhead.py --resolution 100 --steps 200 --repeats 5
"""

from __future__ import annotations

import argparse
import json
import time

import weirsph


CASES = {
    "hydrostatic_correction": ("hydrostatic_tank", {"hydrostatic_correction": True}, {"hydrostatic_correction": False}),
    "wall_repulsion": ("hydrostatic_tank", {"wall_repulsion": True}, {"wall_repulsion": False}),
}


def time_steps(scene, steps: int) -> float:
    sim = weirsph.Simulation(weirsph.compile_scene(scene))
    sim.step(1.0)  # warm-up
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step(1.0)
    return (time.perf_counter() - t0) / steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=float, default=100)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    weirsph.set_threads(a.threads)
    rows = []
    for effect, (name, on, off) in CASES.items():
        t_on, t_off = [], []
        for _ in range(a.repeats):  # interleaved, so drifts of the machine hit both
            t_on.append(time_steps(weirsph.load_scene(name, resolution=a.resolution, **on), a.steps))
            t_off.append(time_steps(weirsph.load_scene(name, resolution=a.resolution, **off), a.steps))
        row = {"effect": effect, "scene": name, "resolution": a.resolution, "steps": a.steps,
               "s_per_step_on": min(t_on), "s_per_step_off": min(t_off),
               "overhead_percent": 100 * (min(t_on) / min(t_off) - 1)}
        print(json.dumps(row), flush=True)
        rows.append(row)
    print("\n| effect | scene | H/dx | s/step on | s/step off | overhead (min of repeats) |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['effect']} | {r['scene']} | {r['resolution']:g} | {r['s_per_step_on']:.4f} | {r['s_per_step_off']:.4f} | {r['overhead_percent']:+.1f} % |")


if __name__ == "__main__":
    main()

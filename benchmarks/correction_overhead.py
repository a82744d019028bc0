"""What each optional effect costs: two simulations of the same scene from the same initial
state, one with the effect on and one with it off, stepped alternately, one RK4 step each
in turn (which goes first alternates too), each step timed.  Neighbouring steps see the same
machine, so a shared machine whose speed drifts by tens of percent over seconds (this one)
still gives a steady ratio; the physics differs little over a few hundred steps, so the
particle counts and neighbour sets are the same.  Paper: the hydrostatic correction costs
about +2.6 %.

    python benchmarks/correction_overhead.py --resolution 100 --steps 400

Per effect: the median step time on and off, their ratio, and the median and quartiles of
the ratio of each pair of neighbouring steps.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import weirsph


CASES = {
    "hydrostatic_correction": ("hydrostatic_tank", {"hydrostatic_correction": True}, {"hydrostatic_correction": False}),
    "wall_repulsion": ("hydrostatic_tank", {"wall_repulsion": True}, {"wall_repulsion": False}),
}


def paired_steps(scene_on, scene_off, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Step times (s) of the two scenes, stepped alternately."""
    sims = [weirsph.Simulation(weirsph.compile_scene(sc)) for sc in (scene_on, scene_off)]
    for sim in sims:
        sim.step(1.0)  # warm-up
    times = np.zeros((2, steps))
    for k in range(steps):
        for which in ((0, 1) if k % 2 == 0 else (1, 0)):
            t0 = time.perf_counter()
            sims[which].step(1.0)
            times[which, k] = time.perf_counter() - t0
    return times[0], times[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=float, default=100)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--effects", nargs="+", choices=sorted(CASES), default=list(CASES))
    a = ap.parse_args()
    weirsph.set_threads(a.threads)
    rows = []
    for effect in a.effects:
        name, on, off = CASES[effect]
        t_on, t_off = paired_steps(weirsph.load_scene(name, resolution=a.resolution, **on),
                                   weirsph.load_scene(name, resolution=a.resolution, **off), a.steps)
        ratio = t_on / t_off
        q1, qm, q3 = np.percentile(ratio, [25, 50, 75])
        row = {"effect": effect, "scene": name, "resolution": a.resolution, "steps": a.steps, "threads": a.threads,
               "s_per_step_on": float(np.median(t_on)), "s_per_step_off": float(np.median(t_off)),
               "overhead_percent": 100 * (float(np.median(t_on) / np.median(t_off)) - 1),
               "paired_overhead_percent": 100 * (qm - 1), "paired_quartiles_percent": [100 * (q1 - 1), 100 * (q3 - 1)]}
        print(json.dumps(row), flush=True)
        rows.append(row)
    print("\n| effect | scene | H/dx | steps | median s/step on | off | overhead (ratio of medians) | "
          "overhead (median of paired steps) | quartiles of paired steps |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        q1, q3 = r["paired_quartiles_percent"]
        print(f"| {r['effect']} | {r['scene']} | {r['resolution']:g} | {r['steps']} | {r['s_per_step_on']:.4f} | "
              f"{r['s_per_step_off']:.4f} | {r['overhead_percent']:+.1f} % | {r['paired_overhead_percent']:+.1f} % | "
              f"{q1:+.1f} % to {q3:+.1f} % |")


if __name__ == "__main__":
    main()

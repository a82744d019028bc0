"""The cost of the wall index per step, paired: the mixing length's wall damping seen beyond the
kernel's support (the nearest wall particle from the wall index, fortran/wall_distance.f90)
against the same run with no index (the damping seen within the support only, as before it).

    python benchmarks/wall_index_cost.py --resolution 20 --steps 40 --rounds 7 --threads 1 2

The rough channel (its mixing length 9 mm reaches l_max/kappa + dx/2 = 24 mm past the wall, 4.9
dx at h/dx = 20) built twice, one of the two with its index taken away, stepped in turn round
after round; the median step of each, its ratio, the CPU and the core's build target. Each with
its closure walked in every sweep and, with ``--update step``, once a step.
"""

from __future__ import annotations

import argparse
import statistics

import weirsph
import weirsph.core
from paired import machine, paired_step_times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=float, default=20)
    ap.add_argument("--update", default="sweep", choices=("sweep", "step"))
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--warmup", type=int, default=20)
    ap.add_argument("--threads", type=int, nargs="+", default=[1])
    a = ap.parse_args()
    scene = weirsph.load_scene("rough_channel", resolution=a.resolution, t_end=100.0, output_interval=100.0,
                               turbulence_update=a.update)
    sims = {}
    for name in ("with the wall index", "without"):
        sim = weirsph.Simulation(weirsph.compile_scene(scene))
        if name == "without":
            sim.wall_index = weirsph.core.NO_WALL_INDEX
        for _ in range(a.warmup):
            sim.step(1.0)
        sims[name] = sim
    index = sims["with the wall index"].wall_index
    print(f"rough_channel at h/dx {a.resolution:g}, closure every {a.update}: {sims['without'].store.n} particles, "
          f"{index.n} wall particles in {index.ncx} x {index.ncz} cells of {1e3 * index.cell_size:.1f} mm; "
          f"{a.rounds} rounds of {a.steps} steps; {machine()}")
    for threads in a.threads:
        weirsph.core.threads(threads)
        times = paired_step_times(sims, a.steps, a.rounds)
        base = statistics.median(times["without"])
        by_round = statistics.median(t / b for t, b in zip(times["with the wall index"], times["without"]))
        print(f"{threads} thread(s): step {1e3 * statistics.median(times['with the wall index']):.3f} ms with the "
              f"index, {1e3 * base:.3f} ms without; ratio of medians "
              f"{statistics.median(times['with the wall index']) / base:.4f}, median of the rounds' ratios "
              f"{by_round:.4f}")


if __name__ == "__main__":
    main()

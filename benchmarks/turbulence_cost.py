"""The cost of the turbulence closure per step, paired: the jump without it, with the SPS
closure, with the mixing length and with a constant eddy viscosity, each walked in every
sweep, the SPS and mixing-length closures held over the step (turbulence_update = "step"), and
the mixing length held over 2 and 4 steps (turbulence_interval).

    python benchmarks/turbulence_cost.py --resolution 4 --steps 100 --rounds 7 --threads 1 2

Builds the scene once per closure, steps each by the same number of steps in turn, round
after round (so that the machine's drift falls on all alike), on each thread count given,
and prints the median time of a step of each and its ratio to the one without the closure,
with the CPU and the core's build target. The flows drift apart (the closure changes them),
so the step and particle counts are the same but not the particles' paths.
"""

from __future__ import annotations

import argparse
import statistics

import weirsph
import weirsph.core
from paired import machine, paired_step_times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="hydraulic_jump")
    ap.add_argument("--resolution", type=float, default=4)
    ap.add_argument("--integrator", default="symplectic", choices=("rk4", "symplectic"))
    ap.add_argument("--mixing-length", type=float, default=0.019, help="l_max of the mixing length [m]")
    ap.add_argument("--steps", type=int, default=100, help="steps of each variant per round")
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--warmup", type=int, default=50, help="steps of each variant before timing")
    ap.add_argument("--threads", type=int, nargs="+", default=[1])
    ap.add_argument("--intervals", type=int, nargs="*", default=[2, 4],
                    help="turbulence_interval of the mixing length's held rows")
    a = ap.parse_args()
    variants = {
        "none": {"turbulence": "none"},
        "sps": {"turbulence": "sps"},
        "mixing_length": {"turbulence": "mixing_length", "mixing_length": a.mixing_length},
        "constant": {"turbulence": "constant", "eddy_viscosity": 1e-3},
        "sps, held over the step": {"turbulence": "sps", "turbulence_update": "step"},
        "mixing_length, held over the step": {"turbulence": "mixing_length", "mixing_length": a.mixing_length,
                                              "turbulence_update": "step"},
    }
    for k in a.intervals:
        variants[f"mixing_length, held over {k} steps"] = {
            "turbulence": "mixing_length", "mixing_length": a.mixing_length, "turbulence_update": "step",
            "turbulence_interval": k}
    sims = {}
    for name, over in variants.items():
        scene = weirsph.load_scene(a.scene, resolution=a.resolution, t_end=100.0, output_interval=100.0,
                                   integrator=a.integrator, **over)
        sim = weirsph.Simulation(weirsph.compile_scene(scene))
        for _ in range(a.warmup):
            sim.step(1.0)
        sims[name] = sim
    print(f"{a.scene} at resolution {a.resolution:g}, {a.integrator}: {sims['none'].store.n} particles, "
          f"{a.rounds} rounds of {a.steps} steps each; {machine()}")
    for threads in a.threads:
        weirsph.core.threads(threads)
        times = paired_step_times(sims, a.steps, a.rounds)
        base = statistics.median(times["none"])
        print(f"\n{threads} thread(s)\n")
        print("| closure | median step [ms] | against none, ratio of medians | against none, median of the rounds' "
              "ratios | share of steps that walk |")
        print("|---|---|---|---|---|")
        for name in variants:
            med = statistics.median(times[name])
            by_round = statistics.median(t / b for t, b in zip(times[name], times["none"]))
            sim = sims[name]
            walks = f"{sim.closure_walks / sim.steps:.3f}" if sim.physics.on("turbulence") else "-"
            print(f"| {name} | {1e3 * med:.3f} | {med / base:.3f} | {by_round:.3f} | {walks} |")


if __name__ == "__main__":
    main()

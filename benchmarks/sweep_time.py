"""Time of one force sweep (``Simulation.sweep``) on a built-in scene at a moment of its flow,
for comparing two builds of the core side by side (issue 27).

    OMP_NUM_THREADS=1 taskset -c 0 python benchmarks/sweep_time.py dam_break 30 0.3

The scene (name, resolution, time [s] to step it to first) is stepped to that time, then 100
sweeps are timed in each of 7 rounds; prints the median and the best round's time per sweep.
Run two builds at once, one pinned to each core, then swapped: a machine whose speed drifts
slows both alike (benchmarks/README.md, "One neighbour walk").
"""

import statistics
import sys
import time

import weirsph

name, res, t0 = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
sim = weirsph.Simulation(weirsph.compile_scene(weirsph.load_scene(name, resolution=res)))
while sim.t < t0:
    sim.step(1.0)
ts = []
for r in range(7):
    a = time.perf_counter()
    for _ in range(100):
        sim.sweep()
    ts.append((time.perf_counter() - a) / 100)
print(f"{name} n={sim.store.n} sweep median {statistics.median(ts)*1e3:.3f} ms min {min(ts)*1e3:.3f}")

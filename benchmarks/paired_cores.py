"""Two builds of the Fortran core timed in one process, sweep against sweep, on the same state:
this checkout's (``weirsph._core``) and another build's extension module, given by its path.

    OMP_NUM_THREADS=1 taskset -c 0 python benchmarks/paired_cores.py OTHER.so dam_break 30 0.3
    python benchmarks/paired_cores.py build/targets/x86-64-v3/site/weirsph/_core*.so sharp_crested_weir 40 2

The scene (name, resolution, time [s] to step it to first, with this build) is stepped to
that time; then the two cores take turns, ``--sweeps`` force sweeps each per turn, for
``--rounds`` rounds, the one to go first alternating. A force sweep reads the state and
writes the rates, the aux fields and the boundary particles' values from it alone, so both
cores sweep the same state. Prints each core's median time per sweep, the ratio of the
medians and the median (and quartiles) of the rounds' own ratios: on a shared machine whose
speed drifts, the paired ratio is the figure to trust (benchmarks/README.md).

Both cores must have the same layout (``core_sizes``, ``weirsph.core.LAYOUT_ENTRIES``
entries): a build of this checkout's code or of one with the same store and records, not of
an older layout.
"""

import argparse
import importlib.util
import statistics
import sys
import time

import numpy as np

import weirsph
import weirsph.core as wcore
from weirsph.cli import _study_overrides


def load_other(path):
    spec = importlib.util.spec_from_file_location("weirsph._core", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def sizes(core):
    s = np.zeros(wcore.LAYOUT_ENTRIES, dtype=np.int32)
    core.core_sizes(s)
    return s


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("other", help="path of the other build's _core extension module")
    ap.add_argument("--this", dest="this", metavar="PATH",
                    help="a third build's module in place of this checkout's (which still steps to t0)")
    ap.add_argument("scene")
    ap.add_argument("resolution", type=float)
    ap.add_argument("t0", type=float, help="time [s] to step the scene to before timing")
    ap.add_argument("--sweeps", type=int, default=20, help="sweeps per core per round")
    ap.add_argument("--rounds", type=int, default=30)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a scene key set as 'weirsph run --set' sets it (e.g. turbulence=sps), repeatable")
    a = ap.parse_args(argv)

    mine = wcore._core
    other = load_other(a.other)
    first = load_other(a.this) if a.this else mine
    if not (np.array_equal(sizes(mine), sizes(other)) and np.array_equal(sizes(mine), sizes(first))):
        sys.exit(f"paired_cores: the layouts differ ({sizes(mine)} here, {sizes(other)} there)")
    overrides = dict(_study_overrides(a.set))
    sim = weirsph.Simulation(weirsph.compile_scene(weirsph.load_scene(a.scene, resolution=a.resolution, **overrides)))
    while sim.t < a.t0:
        sim.step(1.0)

    cores = {"this": first, "other": other}
    times = {"this": [], "other": []}
    for r in range(a.rounds):
        turn = ("this", "other") if r % 2 == 0 else ("other", "this")
        for name in turn:
            wcore._core = cores[name]
            t = time.perf_counter()
            for _ in range(a.sweeps):
                sim.sweep()
            times[name].append((time.perf_counter() - t) / a.sweeps)
    wcore._core = mine
    med = {k: statistics.median(v) for k, v in times.items()}
    ratios = sorted(t / o for t, o in zip(times["this"], times["other"]))
    q = statistics.quantiles(ratios, n=4)
    print(f"{a.scene} at resolution {a.resolution:g}, n = {sim.store.n}, t = {sim.t:.3f} s, "
          f"{wcore.threads(0)} thread(s), {a.rounds} rounds of {a.sweeps} sweeps")
    print(f"  this build  {med['this'] * 1e3:8.3f} ms a sweep (median)  {a.this or 'this checkout'}")
    print(f"  other build {med['other'] * 1e3:8.3f} ms a sweep (median)  {a.other}")
    print(f"  this/other: ratio of medians {med['this'] / med['other']:.3f}, "
          f"paired median {statistics.median(ratios):.3f} (quartiles {q[0]:.3f} to {q[2]:.3f})")


if __name__ == "__main__":
    main()

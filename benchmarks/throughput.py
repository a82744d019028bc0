"""Throughput of the time step on the hydrostatic tank (issue: performance).

For each target particle count the tank's resolution is chosen (fluid = 2 (H/dx)^2) and one
subprocess compiles the scene, takes a few warm-up steps, then times ``Simulation.step``
(the whole per-step path a user gets: the Fortran step and the Python around it) for every
thread count, **interleaved step by step** on one Simulation per thread count: a thread
count's steps are taken next to the others', so a machine shared with other work (here:
two cores and other people's simulations) slows all of them alike and the ratios hold.
Each thread count's Simulation starts from the same state and takes the same steps, so at
the end their stores are compared bit for bit: thread-count independence checked on every run.

    python benchmarks/throughput.py --particles 5000 20000 100000 1000000 --threads 1 2 --steps 20
    python benchmarks/throughput.py --state states/weir40/checkpoint.h5 --particles 20000 --threads 1 2

With ``--state CHECKPOINT`` (repeatable; made by ``benchmarks/make_states.py``) the steps are
timed from that state of a real flow, whose particles are not on a lattice and whose buffers
inject and delete particles: one Simulation per thread count is restored from the
checkpoint (its store put in cell order, as the run keeps it with the scene's
``cell_order_interval``) and they are stepped in turn, so that each keeps its own store and effects; at the
end their stores are compared bit for bit.  ``--particles`` then times the tank beside it in
the same run, for the ratio.

Figures per run (one JSON line, then a Markdown table):
  particle-steps/s   = particles x steps / s, from the median step time (and from the best)
  particle-sweeps/s  = particles x force sweeps / s (4 per RK4 step, 2 per symplectic step)
  pair interactions/s = (sum over fluid particles of neighbours inside the support) x sweeps / s
  peak RSS B/particle = the process's peak resident memory, scene compiler and warm-up steps
                       included, taken before the benchmark builds the other thread counts'
                       Simulations, over the particle count
  speedup            = median (and best) step time on the first thread count over each other
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time

import numpy as np


def pair_count(sim) -> int:
    """Ordered fluid-neighbour pairs inside the support (what one sweep evaluates)."""
    from weirsph import core
    from weirsph.particles import FLUID

    s, g = sim.store, sim.c.grid
    n = s.n
    counts = np.zeros(n, dtype=np.int32)
    cell_of = np.zeros(n, dtype=np.int32)
    order = np.zeros(n, dtype=np.int32)
    cell_start = np.zeros(g.ncell + 1, dtype=np.int32)
    status = core.neighbour_counts(np.ascontiguousarray(s.x), np.ascontiguousarray(s.z), core.KAPPA * sim.c.dx,
                                   g, cell_of, cell_start, order, counts)
    if status != 0:
        raise RuntimeError(f"neighbour_counts: status {status}")
    return int(counts[s.kinds == FLUID].sum(dtype=np.int64))


def measure(target: int, threads: list[int], steps: int, warmup: int, integrator: str) -> list[dict]:
    """One particle count, every thread count interleaved; a dict per thread count.

    One Simulation per thread count, built from the same compiled scene and stepped in turn,
    so each keeps its own store: the store re-orders itself by cell every
    ``cell_order_interval`` steps, which state copies swapped into one Simulation would not
    all see."""
    import weirsph

    resolution = max(10, round(math.sqrt(target / 2.0)))
    compiled = weirsph.compile_scene(
        weirsph.load_scene("hydrostatic_tank", resolution=resolution, integrator=integrator))
    sims = {}
    rss = 0.0
    for th in threads:
        weirsph.set_threads(th)
        sims[th] = weirsph.Simulation(compiled)
        for _ in range(warmup):
            sims[th].step(1.0)
        if not rss:  # one Simulation's worth, before the others are built
            rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    n = sims[threads[0]].store.n
    # (the tank has no time-dependent input: t only counts steps here)
    times, _, sweeps_per_step, identical = step_in_turn(sims, steps, 1.0)
    return figures(sims[threads[0]], times, {th: n for th in threads}, sweeps_per_step, identical, rss,
                   {"particles": n, "resolution": resolution, "steps": steps})


def step_in_turn(sims: dict, steps: int, t_end: float):
    """Step each thread count's Simulation (sims: thread count -> Simulation) in turn, one
    step each, alternating which goes first so that neither always follows the other; returns
    each one's step times and particle counts, the sweeps a step, and whether each store
    ended bitwise equal to the first thread count's."""
    import weirsph

    threads = list(sims)
    times = {th: [] for th in threads}
    sizes = {th: [] for th in threads}
    sweeps_per_step = 0
    for k in range(steps):
        for th in (threads if k % 2 == 0 else threads[::-1]):
            sim = sims[th]
            weirsph.set_threads(th)
            sweeps0 = sim.sweeps
            sizes[th].append(sim.store.n)
            t0 = time.perf_counter()
            sim.step(t_end)
            times[th].append(time.perf_counter() - t0)
            sweeps_per_step = sim.sweeps - sweeps0
    first = sims[threads[0]].store
    identical = {th: sims[th].store.n == first.n and all(
        np.array_equal(getattr(first, name)[:first.n], getattr(sims[th].store, name)[:first.n])
        for name in ("state", "rates")) for th in threads}
    return times, sizes, sweeps_per_step, identical


def figures(sim, times: dict, sizes: dict, sweeps_per_step: int, identical: dict, rss: float, common: dict) -> list[dict]:
    """The rows of one state: per thread count its step times' median and best, the rates they
    give at its (mean) particle count, the pairs of the state, the speedup over the first thread
    count, whether it stayed bitwise equal to the first, and the peak memory a particle."""
    from weirsph.particles import FLUID

    pairs = pair_count(sim)
    fluid = sim.store.count(FLUID)
    threads = list(times)
    t_first = np.array(times[threads[0]])
    rows = []
    for th in threads:
        t, n = np.array(times[th]), sizes[th]
        med, best = float(np.median(t)), float(t.min())
        rows.append(common | {
            "fluid": fluid, "threads": th,
            "sweeps_per_step": sweeps_per_step, "seconds": float(t.sum()), "median_step_s": med, "best_step_s": best,
            "particle_steps_per_s": n / med, "particle_steps_per_s_best": n / best,
            "particle_sweeps_per_s": n * sweeps_per_step / med,
            "neighbours_per_fluid": pairs / max(1, fluid),
            "pair_interactions_per_s": pairs * sweeps_per_step / med,
            "speedup": float(np.median(t_first)) / med, "speedup_best": float(t_first.min()) / best,
            "bitwise_identical_to_first": bool(identical[th]),
            "peak_rss_bytes_per_particle": rss / n,
        })
    return rows


def measure_state(path: str, threads: list[int], steps: int, warmup: int) -> list[dict]:
    """Steps from a checkpoint: one Simulation per thread count, stepped in turn."""
    import weirsph
    from weirsph.io import checkpoint

    ckpt = checkpoint.load(path)
    scene = ckpt.scene()
    compiled = weirsph.compile_scene(scene)
    sims = {}
    for th in threads:
        sim = weirsph.Simulation(compiled)
        checkpoint.restore(ckpt, sim)
        # a run keeps its store in cell order (cell_order_interval): a checkpoint written
        # before that existed, or between two re-orderings, is timed as the run would step it
        if scene["cell_order_interval"] > 0:
            sim.order_by_cell()
        sims[th] = sim
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    t_end = float(scene["t_end"]) + 1e9     # the states' clock runs on past their scene's end
    for th in threads:
        weirsph.set_threads(th)
        for _ in range(warmup):
            sims[th].step(t_end)
    times, sizes, sweeps_per_step, identical = step_in_turn(sims, steps, t_end)
    n_mean = {th: float(np.mean(sizes[th])) for th in threads}
    rows = figures(sims[threads[0]], times, n_mean, sweeps_per_step, identical, rss,
                   {"state": str(path), "scene": scene.name, "t": ckpt.t, "resolution": scene["resolution"],
                    "steps": steps})
    for r, th in zip(rows, threads):
        r["particles"] = int(round(n_mean[th]))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, nargs="+", default=[5000, 20000, 100000])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--steps", type=int, default=20, help="timed steps per thread count")
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--integrator", default="rk4", choices=["rk4", "symplectic"])
    ap.add_argument("--state", action="append", default=[], metavar="CHECKPOINT",
                    help="time steps from this checkpoint (benchmarks/make_states.py); repeatable")
    ap.add_argument("--one", action="store_true", help=argparse.SUPPRESS)  # the per-count subprocess
    a = ap.parse_args()
    if a.one:
        rows = measure_state(a.state[0], a.threads, a.steps, a.warmup) if a.state else \
            measure(a.particles[0], a.threads, a.steps, a.warmup, a.integrator)
        for r in rows:
            print(json.dumps(r), flush=True)
        return
    rows = []
    jobs = [["--state", st] for st in a.state] + [["--particles", str(p)] for p in
                                                   (a.particles if not a.state or "--particles" in sys.argv else [])]
    for job in jobs:
        # a fresh process per particle count or state: its peak memory is that run's alone
        cmd = [sys.executable, __file__, "--one", *job, "--threads", *map(str, a.threads),
               "--steps", str(a.steps), "--warmup", str(a.warmup), "--integrator", a.integrator]
        # OpenBLAS's own thread pool would compete with the OpenMP threads timed here
        env = {**os.environ, "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "1")}
        out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout
        for line in out.splitlines():
            if line.startswith("{"):
                print(line, flush=True)
                rows.append(json.loads(line))
    print("\n| state | particles | threads | steps | median step s | particle-steps/s (best) | particle-sweeps/s | "
          "neighbours | pair interactions/s | speedup (best) | bitwise = 1 thread | peak RSS B/particle |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        state = f"{r['scene']} H/dx = {r['resolution']:g}, t = {r['t']:.3g} s" if "state" in r else "tank (lattice)"
        print(f"| {state} | {r['particles']:,} | {r['threads']} | {r['steps']} | {r['median_step_s']:.4f} | "
              f"{r['particle_steps_per_s']:.3g} ({r['particle_steps_per_s_best']:.3g}) | {r['particle_sweeps_per_s']:.3g} | "
              f"{r['neighbours_per_fluid']:.1f} | {r['pair_interactions_per_s']:.3g} | "
              f"{r['speedup']:.2f} ({r['speedup_best']:.2f}) | {'yes' if r['bitwise_identical_to_first'] else 'NO'} | "
              f"{r['peak_rss_bytes_per_particle']:.0f} |")


if __name__ == "__main__":
    main()

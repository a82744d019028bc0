"""Where the time of one step goes, on the hydrostatic tank or any built-in scene (issue: performance).

Times, round by round (so a busy machine slows all of a round's pieces alike), the pieces a
step is made of:

  cell list      ``core.cell_list``: binning and counting sort (the neighbour search)
  force sweep    ``Simulation.sweep``: cell list + EOS + dummy-wall and inflow pressure + pair sums
  step           ``Simulation.step``: the Fortran step (``core.step``: ``rk4_step`` or
                 ``symplectic_step``, timed inside it) + the Python around it (status and
                 thin-plate checks, each of the scene's effects, timed on its own)

and prints each part (ms) and its share of their sum, from the medians over the rounds of
  neighbour search = sweeps x cell list
  EOS, wall pressure and pair sums = sweeps x (force sweep - cell list)
  stage updates, copies, dt = Fortran step - sweeps x force sweep
  Python = step - Fortran step
With ``--perf`` (Linux ``perf`` installed) it also samples the step loop and splits the sums
by Fortran routine (pair sums, EOS, wall extrapolation, stage updates, ...).

    python benchmarks/profile_step.py --particles 20000 1000000 --rounds 10 [--perf]
    python benchmarks/profile_step.py --scene open_channel --resolution 40 --t-start 0.5 --perf

Any built-in scene with ``--scene`` (and ``--resolution``; ``--t-start`` lets a flow develop
first): each of its Python effects (inflow and outflow buffers, gates, sinks, probes, ...) is
timed on its own inside the step, so what an effect a scene asks for costs is printed too.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

#: Fortran symbols (substrings) -> the part of the step they belong to, for --perf
PERF_GROUPS = [
    ("pair sums (fluid_rates)", "sweep_MOD_fluid_rates"),
    ("pair sums (fluid_rates)", "pair_terms_MOD"),
    ("pair sums (fluid_rates)", "neighbour_blocks_MOD_pair_block"),
    ("neighbours' fields packed in cell order", "neighbour_blocks_MOD_pack_neighbours"),
    ("dummy-wall and inflow pressure", "boundary_pressure_MOD"),
    ("EOS", "sweep_MOD_fluid_eos"),
    ("EOS", "eos_MOD"),
    ("cell list", "cell_list_MOD"),
    ("stage updates, copies, dt", "time_stages_MOD"),
    ("thin-plate visibility", "thin_plates_MOD"),
    ("neighbour walk (lists of visible neighbours)", "neighbour_walk_MOD"),
    ("memory copies (libc)", "memmove"),
    ("memory copies (libc)", "memcpy"),
]


def build(target: int, integrator: str, scene: str = "hydrostatic_tank", resolution: float | None = None,
          t_start: float = 0.0):
    """The scene compiled and stepped 3 times (and on to t_start, for a flow to develop)."""
    import weirsph

    if resolution is None:  # the tank: fluid = 2 (H/dx)^2
        resolution = max(10, round(math.sqrt(target / 2.0)))
    sim = weirsph.Simulation(weirsph.compile_scene(
        weirsph.load_scene(scene, resolution=resolution, integrator=integrator)))
    for _ in range(3):
        sim.step(1.0)
    while sim.t < t_start:
        sim.step(1.0)
    return sim


def timings(target: int, rounds: int, integrator: str, threads: int, scene: str = "hydrostatic_tank",
            resolution: float | None = None, t_start: float = 0.0) -> dict:
    import weirsph
    from weirsph import core

    weirsph.set_threads(threads)
    sim = build(target, integrator, scene, resolution, t_start)
    s, g = sim.store, sim.c.grid
    sweeps = sim.integrator.sweeps
    cell_start = np.zeros(g.ncell + 1, dtype=np.int32)
    t = {"cell list": [], "force sweep": [], "step": [], "Fortran step": []}
    routine = core.step

    def timed_routine(*args):  # the Fortran call inside Simulation.step, timed on its own
        t0 = time.perf_counter()
        out = routine(*args)
        t["Fortran step"].append(time.perf_counter() - t0)
        return out

    core.step = timed_routine  # Simulation.step calls core.step; restored below
    # each Python effect's after_step (buffers, gates, probes, ...), timed inside Simulation.step
    effect_times: dict[str, list[float]] = {e.name: [] for e in sim.effects}
    for e in sim.effects:
        def timed_effect(sim_, _run=e.after_step, _times=effect_times[e.name]):
            t0 = time.perf_counter()
            _run(sim_)
            _times.append(time.perf_counter() - t0)
        e.after_step = timed_effect
    # a round: the cell list and a force sweep on the current state (neither moves a
    # particle), then one ordinary step, which the scene's effects follow as in a run
    for _ in range(rounds):
        n = s.n
        cell_of, order = np.zeros(n, dtype=np.int32), np.zeros(n, dtype=np.int32)
        x, z = s.state[:n, 0], s.state[:n, 1]  # contiguous columns of the F-ordered state
        t0 = time.perf_counter()
        core.cell_list(x, z, g, cell_of, cell_start, order)
        t1 = time.perf_counter()
        sim.sweep()
        t2 = time.perf_counter()
        sim.step(1.0)
        t3 = time.perf_counter()
        t["cell list"].append(t1 - t0)
        t["force sweep"].append(t2 - t1)
        t["step"].append(t3 - t2)
    core.step = routine
    a = {k: np.array(v) for k, v in t.items()}
    # each part from the same round's pieces (taken back to back), then the median over rounds:
    # on a machine whose speed drifts, differences of separate medians can even come out negative
    parts = {
        "neighbour search (cell list)": float(np.median(sweeps * a["cell list"])),
        "EOS, wall pressure, pair sums": float(np.median(sweeps * (a["force sweep"] - a["cell list"]))),
        "stage updates, copies, dt": float(np.median(a["Fortran step"] - sweeps * a["force sweep"])),
        "Python around the step": float(np.median(a["step"] - a["Fortran step"])),
    }
    med = {k: float(np.median(v)) for k, v in a.items()}
    effects = {name: float(np.median(v)) for name, v in effect_times.items() if v}
    return {"particles": n, "scene": scene, "threads": threads, "sweeps_per_step": sweeps, "rounds": rounds,
            "t": sim.t, "median_s": med, "parts_s": parts, "effects_s": effects, "step_s": med["step"]}


def perf_split(target: int, steps: int, integrator: str, threads: int, extra: list[str]) -> dict | None:
    """Sample `steps` steps with perf; share of the samples per PERF_GROUPS group."""
    if shutil.which("perf") is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "perf.data")
        cmd = ["perf", "record", "-q", "-o", data, sys.executable, __file__, "--loop", str(steps),
               "--particles", str(target), "--integrator", integrator, "--threads", str(threads), *extra]
        if subprocess.run(cmd, capture_output=True).returncode != 0:
            return None
        rep = subprocess.run(["perf", "report", "-i", data, "--no-children", "--sort", "symbol", "--stdio"],
                             capture_output=True, text=True).stdout
    shares: dict[str, float] = {}
    for line in rep.splitlines():
        # "    49.79%  [.] __weirsph_sweep_MOD_fluid_rates._omp_fn.0   ..."
        hit = re.match(r"\s*([\d.]+)%\s+\[.\]\s+(\S+)", line)
        if not hit:
            continue
        pct, sym = float(hit.group(1)), hit.group(2)
        group = next((g for g, key in PERF_GROUPS if key in sym), None)
        if group is None:
            group = "exp (libm)" if "exp" in sym and "MOD" not in sym else "other (Python, numpy, OpenMP runtime, kernel)"
        shares[group] = shares.get(group, 0.0) + pct
    return dict(sorted(shares.items(), key=lambda kv: -kv[1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, nargs="+", default=[20000])
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--integrator", default="rk4", choices=["rk4", "symplectic"])
    ap.add_argument("--perf", action="store_true", help="also split the time by Fortran routine with perf")
    ap.add_argument("--scene", default="hydrostatic_tank", help="a built-in scene (default: the still tank)")
    ap.add_argument("--resolution", type=float, help="the scene's resolution (default: from --particles, for the tank)")
    ap.add_argument("--t-start", type=float, default=0.0, help="step the scene to this time first [s]")
    ap.add_argument("--loop", type=int, help=argparse.SUPPRESS)  # the process perf samples
    a = ap.parse_args()
    if a.loop:
        import weirsph
        weirsph.set_threads(a.threads)
        sim = build(a.particles[0], a.integrator, a.scene, a.resolution, a.t_start)
        for _ in range(a.loop):
            sim.step(1.0)
        return
    for target in a.particles:
        r = timings(target, a.rounds, a.integrator, a.threads, a.scene, a.resolution, a.t_start)
        extra = ["--scene", a.scene, "--t-start", str(a.t_start)] + (["--resolution", str(a.resolution)] if a.resolution else [])
        if a.perf:
            # enough steps that start-up (imports, scene compiler: about a second) is a small part
            r["perf_percent"] = perf_split(target, max(10, round(4e6 / r["particles"])), a.integrator, a.threads, extra)
        print(json.dumps(r), flush=True)
        step = r["step_s"]
        print(f"\n{a.scene} at t = {r['t']:.3f} s, {r['particles']:,} particles, {a.threads} thread(s), {a.integrator}: "
              f"median step {step * 1e3:.1f} ms ({r['particles'] / step:.3g} particle-steps/s)")
        print("| part of the step | ms | share |")
        print("|---|---|---|")
        total = sum(r["parts_s"].values())
        for k, v in r["parts_s"].items():
            print(f"| {k} | {v * 1e3:.2f} | {100 * v / total:.1f} % |")
        for name, v in r["effects_s"].items():
            print(f"| (of the Python: effect {name}) | {v * 1e3:.3f} | {100 * v / total:.1f} % |")
        if r.get("perf_percent"):
            print("\nperf samples of the step loop (start-up included):")
            print("| routine group | samples |")
            print("|---|---|")
            for k, v in r["perf_percent"].items():
                print(f"| {k} | {v:.1f} % |")


if __name__ == "__main__":
    main()

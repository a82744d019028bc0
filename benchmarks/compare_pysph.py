"""weirsph against PySPH 1.0b2 on the hydrostatic tank, one thread (issue: performance, item 3).

    python benchmarks/compare_pysph.py --install-only            # PySPH into /work/pysph-venv (4 to 10 min)
    python benchmarks/compare_pysph.py --particles 5000 20000    # the comparison
    python benchmarks/compare_pysph.py --install --particles 5000 --venv /tmp/pysph-venv

PySPH is an optional extra for this benchmark only, never a dependency of weirsph: it lives
in its own virtual environment (``--venv``, default ``$WEIRSPH_PYSPH_VENV`` or
/work/pysph-venv) and runs in a subprocess.  ``--install`` (or ``--install-only``) creates
that environment and installs, from PyPI, PySPH's build requirements (Cython, numpy >= 2,
mako, cyarray, compyle, pytools, Beaker; PySPH 1.0b2's pyproject.toml asks for numpy >= 2)
and then ``pysph==1.0b2`` without build isolation (so cyarray and compyle are built once);
the log goes to VENV/install-pysph.log and a failure is reported with its last lines.

The PySPH case is not PySPH's shipped ``examples/hydrostatic_tank.py`` (a 2 x 0.9 m tank,
g = 1, no size option) but a small application written from its equations (its
formulation 1, Adami, Hu & Adams 2012) for weirsph's tank: water 1 m x 0.5 m, g = 9.81,
c0 = 10 sqrt(2 g H), quintic spline with h = 1.2 dx (support 3h = 3.6 dx), Tait EOS
(gamma = 7), Adami wall pressure (SolidWallPressureBC), continuity, pressure gradient,
artificial viscosity (alpha = 0.24, as the example) and XSPH with eps = 0 (the example's;
it sets the advection velocity), WCSPHStep in PySPH's ``PECIntegrator``, LinkedListNNPS
(PySPH's default), no neighbour cache, no output.  The particles are weirsph's lattice
exactly: cell centres ((i + 1/2) dx, (k + 1/2) dx), four wall layers below and beside the
water, the side walls up to z = 2H, so both codes step the same particle count
(checked).  The water starts hydrostatic (density from the Tait EOS, mass rho dx^2), so no
gravity ramp is needed.

Force sweeps per step (one evaluation of every right-hand side, PySPH's
``Integrator.compute_accelerations``), from ``pysph/sph/integrator.py`` 1.0b2:
``PECIntegrator`` 1 (predict with the previous step's rates, evaluate once, correct),
``EPECIntegrator`` 2, ``TVDRK3Integrator`` 3, ``PEFRLIntegrator`` 4; the application also
counts the calls during the timed steps and the script checks the count against this.
weirsph: 4 a step with RK4, 2 with ``--integrator symplectic``.  Both codes are timed on
the same number of sweeps: ``--steps`` weirsph steps, and as many PySPH steps as give the
same sweep count (``--pysph-steps`` overrides).

What is timed: weirsph, ``Simulation.step`` over ``--steps`` steps after ``--warmup``
steps (as benchmarks/throughput.py); PySPH, the wall time from the end of step
``--warmup`` to the end of the last step, measured inside the solver loop by a post-step
callback (so start-up, code generation and compilation, particle creation and the initial
acceleration are not timed; the per-step work of the solver loop is).  PySPH compiles
generated code on the first run of a configuration (20 to 30 s), so each particle count
runs PySPH once to fill its code cache and then ``--repeats`` times timed, each timed
PySPH run right after a weirsph run; the table takes each code's best repeat (wall time),
gives the ratios of the median repeats too, and the per-sweep ratio from each process's
CPU time (``time.process_time``, one thread: less sensitive to a shared core).  Both run
with OMP_NUM_THREADS=1 (PySPH's neighbour search is OpenMP code even without --openmp)
and weirsph with ``set_threads(1)``.

Figures: particle-sweeps/s = all particles (fluid and wall) x sweeps / s; neighbours =
per fluid particle, all particles (fluid and wall, not itself) strictly inside the
support (3 dx for weirsph, 3.6 dx for PySPH), from weirsph's ``core.neighbour_pairs``
and PySPH's own NNPS (``get_nearest_particles``) on the final state; pair interactions/s
= that sum over fluid particles x sweeps / s (as throughput.py).  Wall particles' pairs
with the fluid (each code's wall-pressure extrapolation) are reported in the JSON as
``wall_fluid_pairs`` but not counted.  PySPH's loops also visit each particle itself
(one more pair per particle, not counted).  Prints one JSON line per run and code and a
Markdown table with the ratios weirsph / PySPH.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PYSPH_VERSION = "1.0b2"
# PySPH 1.0b2's build requirements (its pyproject.toml), installed first so that pysph
# builds without isolation against them
PYSPH_BUILD_REQUIREMENTS = ["Cython>=0.20", "numpy>=2.0,<3", "mako", "cyarray", "compyle>=0.8", "pytools",
                            "Beaker", "setuptools>=42.0.0", "wheel>=0.29.0"]
# compute_accelerations calls per step of PySPH 1.0b2's integrators (pysph/sph/integrator.py)
PYSPH_SWEEPS_PER_STEP = {"pec": 1, "epec": 2, "tvdrk3": 3}
DEFAULT_VENV = os.environ.get("WEIRSPH_PYSPH_VENV", "/work/pysph-venv")

# The PySPH application: written to the work directory and run with the venv's python.
PYSPH_APP = r'''
"""Hydrostatic tank for PySPH 1.0b2, written by weirsph's benchmarks/compare_pysph.py.

Water 1 m x 0.5 m at rest in a tank (Adami, Hu & Adams 2012 walls, as PySPH's
examples/hydrostatic_tank.py formulation 1), g = 9.81, quintic spline, h/dx = 1.2, Tait
EOS, WCSPHStep; particles on weirsph's lattice.  Times --timed-steps steps after
--warmup-steps inside the solver loop and writes a JSON result to --result.
"""
import argparse, json, sys, time
import numpy as np
from cyarray.api import UIntArray
from pysph.base.utils import get_particle_array_wcsph as gpa
from pysph.base.kernels import QuinticSpline
from pysph.solver.application import Application
from pysph.solver.solver import Solver
from pysph.sph.equation import Group
from pysph.sph.integrator import PECIntegrator, EPECIntegrator, TVDRK3Integrator
from pysph.sph.integrator_step import WCSPHStep
from pysph.sph.wc.basic import TaitEOS
from pysph.sph.basic_equations import XSPHCorrection
from pysph.sph.wc.transport_velocity import (VolumeFromMassDensity, ContinuityEquation,
    MomentumEquationPressureGradient, MomentumEquationArtificialViscosity, SolidWallPressureBC)

ap = argparse.ArgumentParser()
ap.add_argument("--resolution", type=int, required=True, help="H/dx")
ap.add_argument("--warmup-steps", type=int, default=3)
ap.add_argument("--timed-steps", type=int, default=20)
ap.add_argument("--integrator", default="pec", choices=["pec", "epec", "tvdrk3"])
ap.add_argument("--layers", type=int, default=4)
ap.add_argument("--result", required=True)
args, rest = ap.parse_known_args()

L, H, g, rho0, gamma, hdx = 1.0, 0.5, 9.81, 1000.0, 7.0, 1.2
dx = H / args.resolution
h = hdx * dx
c0 = 10.0 * np.sqrt(2.0 * g * H)
B = rho0 * c0**2 / gamma
dt = 0.75 * min(0.25 * h / (c0 + np.sqrt(2.0 * g * H)), 0.25 * np.sqrt(h / g))
INTEGRATORS = {"pec": PECIntegrator, "epec": EPECIntegrator, "tvdrk3": TVDRK3Integrator}


class Tank(Application):
    def create_particles(self):
        nx, nz, nl = round(L / dx), round(H / dx), args.layers
        i, k = np.meshgrid(np.arange(-nl, nx + nl), np.arange(-nl, 2 * nz))
        i, k = i.ravel(), k.ravel()
        water = (i >= 0) & (i < nx) & (k >= 0) & (k < nz)
        wall = (k < 0) | (i < 0) | (i >= nx)
        x, y = (i + 0.5) * dx, (k + 0.5) * dx
        rho = rho0 * (1.0 + rho0 * g * (H - y[water]) / B) ** (1.0 / gamma)
        fluid = gpa(name="fluid", x=x[water], y=y[water], rho=rho, m=rho * dx * dx, h=h)
        solid = gpa(name="solid", x=x[wall], y=y[wall], rho=rho0, m=rho0 * dx * dx, h=h)
        for pa in (fluid, solid):
            pa.add_property("V")
            pa.V[:] = 1.0 / (dx * dx)
            pa.rho0[:] = rho0
        solid.add_property("wij")
        for name in ("auhat", "avhat", "awhat"):
            fluid.add_property(name)
        return [fluid, solid]

    def create_solver(self):
        integrator = INTEGRATORS[args.integrator](fluid=WCSPHStep())
        return Solver(kernel=QuinticSpline(dim=2), dim=2, integrator=integrator, tf=1e9, dt=dt)

    def create_equations(self):
        return [
            Group(equations=[VolumeFromMassDensity(dest="fluid", sources=None)]),
            Group(equations=[TaitEOS(dest="fluid", sources=None, rho0=rho0, c0=c0, gamma=gamma)]),
            Group(equations=[SolidWallPressureBC(dest="solid", sources=["fluid"], b=1.0, gy=-g,
                                                 rho0=rho0, p0=B)]),
            Group(equations=[
                ContinuityEquation(dest="fluid", sources=["fluid", "solid"]),
                MomentumEquationPressureGradient(dest="fluid", sources=["fluid", "solid"], pb=0.0,
                                                 gy=-g, tdamp=0.0),
                MomentumEquationArtificialViscosity(dest="fluid", sources=["fluid", "solid"],
                                                    alpha=0.24, c0=c0),
                XSPHCorrection(dest="fluid", sources=["fluid"], eps=0.0),
            ]),
        ]

    def post_step(self, solver):
        # solver.count is the index of the step just taken (incremented after this call)
        if solver.count == args.warmup_steps - 1:
            self.t0, self.cpu0, self.evals0 = time.perf_counter(), time.process_time(), self.evals
        elif solver.count == args.warmup_steps + args.timed_steps - 1:
            self.t1, self.cpu1, self.evals1 = time.perf_counter(), time.process_time(), self.evals


def neighbours(nnps, dst, src, n, skip_self):
    nbrs, total = UIntArray(), 0
    for i in range(n):
        nnps.get_nearest_particles(src, dst, i, nbrs)
        total += nbrs.length
        if skip_self and i in nbrs.get_npy_array():
            total -= 1
    return total


app = Tank(output_dir=None)
app.evals = 0
app.setup(rest + ["--disable-output", "-q", "--max-steps", str(args.warmup_steps + args.timed_steps)])
integ = app.solver.integrator
_compute = integ.compute_accelerations


def counted(index=0, update_nnps=True):
    app.evals += 1
    return _compute(index, update_nnps)


integ.compute_accelerations = counted   # the compiled integrator calls it through this attribute
t_solve = time.perf_counter()
app.solve()
t_solve = time.perf_counter() - t_solve
fluid, solid = app.particles
nf, ns = fluid.get_number_of_particles(), solid.get_number_of_particles()
nnps = app.nnps
nnps.update()
ff = neighbours(nnps, 0, 0, nf, True)
fs = neighbours(nnps, 0, 1, nf, False)
sf = neighbours(nnps, 1, 0, ns, False)
sec = app.t1 - app.t0
res = {
    "pysph_version": __import__("pysph").__version__, "resolution": args.resolution, "dx": dx, "h": h,
    "dt": dt, "fluid": nf, "wall": ns, "particles": nf + ns, "integrator": type(integ).__name__,
    "nnps": type(nnps).__name__, "warmup_steps": args.warmup_steps, "steps": args.timed_steps,
    "sweeps": app.evals1 - app.evals0, "seconds": sec, "cpu_seconds": app.cpu1 - app.cpu0,
    "solve_seconds": t_solve,
    "fluid_fluid_pairs": ff, "fluid_wall_pairs": fs, "wall_fluid_pairs": sf,
    "support": 3.0 * h, "max_abs_v": float(np.abs(np.r_[fluid.u, fluid.v]).max()),
    "max_rel_drho": float(np.abs(fluid.rho / rho0 - 1.0).max()),
}
with open(args.result, "w", encoding="utf-8") as f:
    json.dump(res, f)
'''


# --------------------------------------------------------------------------- install

def venv_python(venv: Path) -> Path:
    return venv / "bin" / "python"


def pysph_installed(venv: Path) -> str | None:
    """PySPH's version in the venv, or None."""
    py = venv_python(venv)
    if not py.exists():
        return None
    r = subprocess.run([str(py), "-c", "import pysph, pysph.base.nnps, cyarray.api, compyle; print(pysph.__version__)"],
                       capture_output=True, text=True)
    return r.stdout.strip() if r.returncode == 0 else None


def install(venv: Path) -> None:
    """Create venv (if missing) and install pysph==PYSPH_VERSION into it; exit 2 on failure."""
    have = pysph_installed(venv)
    if have == PYSPH_VERSION:
        print(f"install: PySPH {have} already in {venv}", file=sys.stderr)
        return
    for tool in ("cc", "c++"):
        if shutil.which(tool) is None:
            sys.exit(f"install: no '{tool}' on PATH: PySPH builds C++ extensions when installed and compiles generated "
                     f"code when run (Debian: apt-get install g++)")
    log = venv / "install-pysph.log"
    if not venv_python(venv).exists():
        print(f"install: creating {venv}", file=sys.stderr)
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = str(venv_python(venv))
    steps = [
        ("pip, setuptools, wheel", [py, "-m", "pip", "install", "--upgrade", "pip", "setuptools", "wheel"]),
        ("PySPH's build requirements", [py, "-m", "pip", "install", *PYSPH_BUILD_REQUIREMENTS]),
        (f"pysph=={PYSPH_VERSION} (compiles its Cython extensions: about 5 minutes on a quiet core)",
         [py, "-m", "pip", "install", "--no-build-isolation", f"pysph=={PYSPH_VERSION}"]),
    ]
    with open(log, "a", encoding="utf-8") as f:
        for what, cmd in steps:
            print(f"install: {what} ... (log: {log})", file=sys.stderr, flush=True)
            t0 = time.perf_counter()
            f.write(f"\n$ {' '.join(cmd)}\n")
            f.flush()
            r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
            if r.returncode != 0:
                f.flush()
                tail = [ln for ln in log.read_text(errors="replace").splitlines() if "is ignored" not in ln][-40:]
                print("\n".join(tail), file=sys.stderr)
                sys.exit(f"install: FAILED at '{what}' (exit status {r.returncode}); last lines above, whole log in {log}")
            print(f"install: done in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    have = pysph_installed(venv)
    if have != PYSPH_VERSION:
        sys.exit(f"install: pip finished but 'import pysph' in {venv} gives {have!r}, not {PYSPH_VERSION}; see {log}")
    print(f"install: PySPH {have} ready in {venv}", file=sys.stderr)


# --------------------------------------------------------------------------- runs

def resolution_for(target: int) -> int:
    """H/dx for about `target` fluid particles (fluid = 2 (H/dx)^2), as throughput.py."""
    return max(10, round(math.sqrt(target / 2.0)))


def weirsph_neighbours(sim) -> tuple[int, int]:
    """(fluid-to-any, wall-to-fluid) ordered pairs strictly inside the support (3 dx)."""
    import numpy as np
    from weirsph import core
    from weirsph.particles import FLUID

    s, g = sim.store, sim.c.grid
    n = s.n
    max_pairs = 40 * n
    pi = np.zeros(max_pairs, dtype=np.int32)
    pj = np.zeros(max_pairs, dtype=np.int32)
    cell_of = np.zeros(n, dtype=np.int32)
    order = np.zeros(n, dtype=np.int32)
    cell_start = np.zeros(g.ncell + 1, dtype=np.int32)
    npairs, status = core.neighbour_pairs(np.ascontiguousarray(s.x), np.ascontiguousarray(s.z), core.KAPPA * sim.c.dx,
                                          g, cell_of, cell_start, order, pi, pj)
    if status != 0 or npairs > max_pairs:
        raise RuntimeError(f"neighbour_pairs: status {status}, {npairs} pairs for {max_pairs} slots")
    fluid = s.kinds == FLUID
    fi, fj = fluid[pi[:npairs] - 1], fluid[pj[:npairs] - 1]
    return int(np.count_nonzero(fi)), int(np.count_nonzero(~fi & fj))


def run_weirsph(resolution: int, steps: int, warmup: int, integrator: str) -> dict:
    import weirsph
    from weirsph.particles import FLUID

    weirsph.set_threads(1)
    scene = weirsph.load_scene("hydrostatic_tank", resolution=resolution, integrator=integrator)
    sim = weirsph.Simulation(weirsph.compile_scene(scene))
    for _ in range(warmup):
        sim.step(1.0)
    sweeps0 = sim.sweeps
    t0, cpu0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        sim.step(1.0)
    sec, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    fluid_pairs, wall_pairs = weirsph_neighbours(sim)
    return {"resolution": resolution, "fluid": sim.store.count(FLUID), "particles": sim.store.n,
            "integrator": integrator, "steps": steps, "sweeps": sim.sweeps - sweeps0, "seconds": sec, "cpu_seconds": cpu,
            "fluid_pairs": fluid_pairs, "wall_fluid_pairs": wall_pairs, "support_over_dx": 3.0}


def run_pysph(venv: Path, workdir: Path, resolution: int, steps: int, warmup: int, integrator: str, tag: str) -> dict:
    app = workdir / "pysph_hydrostatic_tank.py"
    result = workdir / f"result_{resolution}_{tag}.json"
    result.unlink(missing_ok=True)
    cmd = [str(venv_python(venv)), str(app), "--resolution", str(resolution), "--warmup-steps", str(warmup),
           "--timed-steps", str(steps), "--integrator", integrator, "--result", str(result),
           "-d", str(workdir / f"out_{resolution}")]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=env, cwd=workdir, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    (workdir / f"log_{resolution}_{tag}.txt").write_text(r.stdout + r.stderr, encoding="utf-8")
    if r.returncode != 0 or not result.exists():
        tail = "\n".join((r.stdout + r.stderr).splitlines()[-30:])
        raise RuntimeError(f"PySPH run failed (exit status {r.returncode}): {' '.join(cmd)}\n{tail}")
    out = json.loads(result.read_text(encoding="utf-8"))
    out["process_seconds"] = wall
    expected = PYSPH_SWEEPS_PER_STEP[integrator] * steps
    if out["sweeps"] != expected:
        raise RuntimeError(f"PySPH counted {out['sweeps']} sweeps in {steps} steps, expected {expected}")
    return out


def summarise(code: str, runs: list[dict], pair_key: str) -> dict:
    """Best repeat (shortest time) of one code, with the figures of the table."""
    best = min(runs, key=lambda r: r["seconds"])
    n, fluid, sweeps, pairs = best["particles"], best["fluid"], best["sweeps"], best[pair_key]
    rates = [r["particles"] * r["sweeps"] / r["seconds"] for r in runs]
    return {
        "code": code, "particles": n, "fluid": fluid, "resolution": best["resolution"],
        "integrator": best["integrator"], "steps": best["steps"], "sweeps": sweeps,
        "sweeps_per_step": sweeps / best["steps"], "seconds": best["seconds"],
        "repeats_seconds": [round(r["seconds"], 4) for r in runs],
        "repeats_cpu_seconds": [round(r["cpu_seconds"], 4) for r in runs],
        "particle_sweeps_per_cpu_s": max(r["particles"] * r["sweeps"] / r["cpu_seconds"] for r in runs),
        "particle_sweeps_per_s": n * sweeps / best["seconds"],
        "particle_sweeps_per_s_median": statistics.median(rates),
        "neighbours_per_fluid": pairs / fluid, "pair_interactions_per_s": pairs * sweeps / best["seconds"],
        "wall_fluid_pairs": best["wall_fluid_pairs"], "threads": 1,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--install", action="store_true", help="install PySPH into --venv first if it is not there")
    ap.add_argument("--install-only", action="store_true", help="install PySPH and stop")
    ap.add_argument("--venv", type=Path, default=Path(DEFAULT_VENV), help=f"PySPH's venv (default {DEFAULT_VENV})")
    ap.add_argument("--particles", type=int, nargs="+", default=[5000, 20000],
                    help="target fluid particle counts (H/dx = sqrt(N/2), as throughput.py)")
    ap.add_argument("--steps", type=int, default=20, help="weirsph steps timed")
    ap.add_argument("--warmup", type=int, default=3, help="steps before the timing, each code")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs of each code, interleaved; the best counts")
    ap.add_argument("--integrator", default="rk4", choices=["rk4", "symplectic"], help="weirsph's integrator")
    ap.add_argument("--pysph-integrator", default="pec", choices=sorted(PYSPH_SWEEPS_PER_STEP))
    ap.add_argument("--pysph-steps", type=int, help="PySPH steps timed (default: the same number of sweeps)")
    ap.add_argument("--workdir", type=Path, help="where the PySPH script, its logs and results go (default: a temp dir)")
    a = ap.parse_args()

    if a.install or a.install_only:
        install(a.venv)
        if a.install_only:
            return
    have = pysph_installed(a.venv)
    if have != PYSPH_VERSION:
        sys.exit(f"PySPH {PYSPH_VERSION} is not installed in {a.venv} (found {have!r}): "
                 f"run with --install (or --venv PATH to another one)")
    if os.environ.get("OMP_NUM_THREADS") != "1":
        os.environ["OMP_NUM_THREADS"] = "1"  # before weirsph's OpenMP runtime starts; set_threads(1) as well
    workdir = a.workdir or Path(tempfile.mkdtemp(prefix="compare_pysph_"))
    workdir.mkdir(parents=True, exist_ok=True)
    (workdir / "pysph_hydrostatic_tank.py").write_text(PYSPH_APP, encoding="utf-8")
    print(f"# PySPH {have} in {a.venv}; work directory {workdir}", file=sys.stderr)

    w_sweeps_per_step = {"rk4": 4, "symplectic": 2}[a.integrator]
    p_sweeps_per_step = PYSPH_SWEEPS_PER_STEP[a.pysph_integrator]
    p_steps = a.pysph_steps or max(1, round(a.steps * w_sweeps_per_step / p_sweeps_per_step))
    rows = []
    for target in a.particles:
        res = resolution_for(target)
        t0 = time.perf_counter()
        first = run_pysph(a.venv, workdir, res, p_steps, a.warmup, a.pysph_integrator, "first")
        print(f"# H/dx = {res}: PySPH's first run (code generation and compilation when not cached) took "
              f"{time.perf_counter() - t0:.1f} s, its timed steps {first['seconds']:.2f} s (not used)",
              file=sys.stderr, flush=True)
        w_runs, p_runs = [], []
        for _ in range(a.repeats):
            w_runs.append(run_weirsph(res, a.steps, a.warmup, a.integrator))
            p_runs.append(run_pysph(a.venv, workdir, res, p_steps, a.warmup, a.pysph_integrator, "timed"))
        w = summarise("weirsph", w_runs, "fluid_pairs")
        for r in p_runs:
            r["fluid_pairs"] = r["fluid_fluid_pairs"] + r["fluid_wall_pairs"]
        p = summarise("pysph", p_runs, "fluid_pairs")
        p.update(pysph_version=have, nnps=p_runs[0]["nnps"], pysph_integrator=p_runs[0]["integrator"],
                 h_over_dx=1.2, first_run_process_seconds=round(first["process_seconds"], 1),
                 max_abs_v=max(r["max_abs_v"] for r in p_runs), max_rel_drho=max(r["max_rel_drho"] for r in p_runs))
        w["support_over_dx"], p["support_over_dx"] = 3.0, 3.6
        if w["particles"] != p["particles"] or w["fluid"] != p["fluid"]:
            print(f"# warning: particle counts differ: weirsph {w['particles']} ({w['fluid']} fluid), "
                  f"PySPH {p['particles']} ({p['fluid']} fluid)", file=sys.stderr)
        for r in (w, p):
            print(json.dumps(r), flush=True)
        rows.append((w, p))

    print(f"\nWall time, best of {a.repeats} repeats each (the ratios of the median repeats in parentheses); "
          f"last column: the same from each process's CPU time (best repeat); one thread.")
    print("\n| particles (fluid) | code | sweeps/step | neighbours per fluid particle | particle-sweeps/s "
          "| pair interactions/s | weirsph/PySPH per sweep (medians) | per pair (medians) | per sweep, CPU time |")
    print("|---|---|---|---|---|---|---|---|---|")
    for w, p in rows:
        rs = w["particle_sweeps_per_s"] / p["particle_sweeps_per_s"]
        rp = w["pair_interactions_per_s"] / p["pair_interactions_per_s"]
        # the same ratios from each code's median repeat
        rs_med = w["particle_sweeps_per_s_median"] / p["particle_sweeps_per_s_median"]
        rp_med = rs_med * (w["neighbours_per_fluid"] * w["fluid"] / w["particles"]) / (
            p["neighbours_per_fluid"] * p["fluid"] / p["particles"])
        rs_cpu = w["particle_sweeps_per_cpu_s"] / p["particle_sweeps_per_cpu_s"]
        for r, ratios in ((w, f"**{rs:.2f}** ({rs_med:.2f}) | **{rp:.2f}** ({rp_med:.2f}) | {rs_cpu:.2f}"),
                          (p, "| |")):
            label = "weirsph " + r["integrator"] if r is w else f"PySPH {have} {p['pysph_integrator']}"
            print(f"| {r['particles']:,} ({r['fluid']:,}) | {label} | {r['sweeps_per_step']:g} | "
                  f"{r['neighbours_per_fluid']:.1f} | {r['particle_sweeps_per_s']:.3g} | "
                  f"{r['pair_interactions_per_s']:.3g} | {ratios} |")


if __name__ == "__main__":
    main()

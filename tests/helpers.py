"""Small shared helpers of the test suite: particle sets, grids and one force-sweep call."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from weirsph import core
from weirsph.particles import FLUID, INFLOW, OUTFLOW, WALL, WALL_FIRST, ParticleStore

KAPPA = core.KAPPA


@dataclass
class Grid:
    xmin: float
    zmin: float
    cell_size: float
    ncx: int
    ncz: int

    def args(self):
        return (self.xmin, self.zmin, self.cell_size, self.ncx, self.ncz)

    @property
    def ncell(self):
        return self.ncx * self.ncz


def grid_around(x, z, cell_size, pad=None):
    """A cell grid of square cells of side cell_size covering every point with margin pad."""
    pad = cell_size if pad is None else pad
    x = np.asarray(x)
    z = np.asarray(z)
    xmin = float(x.min()) - pad
    zmin = float(z.min()) - pad
    ncx = int(math.ceil((float(x.max()) + pad - xmin) / cell_size)) + 1
    ncz = int(math.ceil((float(z.max()) + pad - zmin) / cell_size)) + 1
    return Grid(xmin, zmin, cell_size, ncx, ncz)


@dataclass
class Physics:
    """Named physics of a test sweep; :meth:`record` gives the core's record and flag word."""

    dx: float = 0.02
    rho0: float = 1000.0
    c0: float = 20.0
    gx: float = 0.0
    gz: float = -9.81
    repulsion_d: float = 5.0
    correction: float = 1.0
    wall_repulsion: int = 1
    inflow: int = 0
    nu: float = 0.0  #: kinematic viscosity [m^2/s]; > 0 switches the laminar viscosity on
    suction: int = 0  #: wall_suction: the dummies' pressure not clipped at zero
    mdbc: int = 0  #: the walls' modified dynamic boundary condition (the store's ``ghost`` says where from)
    wall_curvature: int = 0  #: the centripetal wall pressure (the store's ``ghost`` holds the curvature)
    tensile_control: int = 0  #: tensile_instability_control (the store's ``surface`` says where)
    #: the turbulence closure (fortran/turbulence.f90): on with ``turbulence``, nu_t = eddy_nu0 +
    #: min(eddy_length, eddy_kappa y)^2 |S|, the isotropic stress's C_I eddy_ci
    turbulence: int = 0
    turbulence_held: int = 0  #: the closure's acceleration kept in the work array's held columns
    turbulence_reuse: int = 0  #: every sweep adds the held acceleration (a step between walks)
    eddy_interval: float = 1.0  #: steps the held acceleration serves (the step limit's factor)
    eddy_nu0: float = 0.0
    eddy_length: float = 0.0
    eddy_kappa: float = 0.0
    eddy_ci: float = 0.0
    #: the log-law wall function (with turbulence): the walls' roughness ks [m] (0: free slip) and its kappa
    wall_roughness: float = 0.0
    wall_kappa: float = 0.0
    #: the sweep takes the wall index (core.wall_index) where the physics reaches past the
    #: support (core.wall_reach): the mixing length sees walls beyond it
    wall_index: int = 0
    #: thin plates: (4, MAX_THIN_PLATES) Fortran-order array of mid-plane x, bottom z, top z, reach [m]
    plates: np.ndarray = field(default_factory=lambda: core.no_plates()[1])
    n_plates: int = 0

    def record(self) -> core.Physics:
        """The record and flag word, built by the function the solver uses."""
        flags = {
            "hydrostatic_correction": self.correction != 0.0,
            "wall_repulsion": bool(self.wall_repulsion),
            "inflow_pressure": bool(self.inflow),
            "laminar_viscosity": self.nu > 0,
            "wall_suction": bool(self.suction),
            "mdbc": bool(self.mdbc),
            "wall_curvature": bool(self.wall_curvature),
            "tensile_instability_control": bool(self.tensile_control),
            "turbulence": bool(self.turbulence),
            "turbulence_held": bool(self.turbulence_held),
            "turbulence_reuse": bool(self.turbulence_reuse),
        }
        return core.physics(vars(self), [name for name, on in flags.items() if on])

    def plate_args(self) -> tuple:
        """The core's thin-plate argument: (count, geometry)."""
        return self.n_plates, self.plates

    def ref_kwargs(self):
        return dict(
            dx=self.dx,
            rho0=self.rho0,
            c0=self.c0,
            gx=self.gx,
            gz=self.gz,
            repulsion_d=self.repulsion_d,
            correction=self.correction,
            wall_repulsion=bool(self.wall_repulsion),
            inflow=bool(self.inflow),
            nu=self.nu,
            suction=bool(self.suction),
            mdbc=bool(self.mdbc),
            wall_curvature=bool(self.wall_curvature),
            plates=self.plates[:, : self.n_plates].T.copy(),
            turbulence=(dict(nu0=self.eddy_nu0, length=self.eddy_length, kappa=self.eddy_kappa, ci=self.eddy_ci,
                             ks=self.wall_roughness, wall_kappa=self.wall_kappa, far_walls=bool(self.wall_index))
                        if self.turbulence else None),
        )


def sweep(store: ParticleStore, phys: Physics, grid: Grid | None = None):
    """Call core.force_sweep on the store's own arrays; returns (status, cell_start)."""
    if grid is None:
        grid = grid_around(store.x, store.z, KAPPA * phys.dx)
    cell_start = np.zeros(grid.ncell + 1, dtype=np.int32)
    status = core.force_sweep(store, phys.record(), grid, cell_start, phys.plate_args(), walls_of(store, phys, grid))
    return status, cell_start


def walls_of(store: ParticleStore, phys: Physics, grid: Grid) -> core.WallIndex:
    """The wall index of the store's walls where ``phys.wall_index`` asks for one, else none."""
    if not phys.wall_index:
        return core.NO_WALL_INDEX
    walls = (store.kinds == WALL) | (store.kinds == WALL_FIRST)
    return core.wall_index(store.x[walls], store.z[walls], core.wall_reach(phys.record()), grid)


def random_scene(rng: np.random.Generator, phys: Physics, nx=14, nz=10, jitter=0.25, buffers=True):
    """A jittered fluid block on a walled corner (bottom and left walls, 4 dummy layers).

    Fluid sits on the lattice (i dx, k dx), i, k >= 1, jittered by up to +-jitter dx, with
    densities within +-1 % of rho0, random velocities and masses within +-2 % of rho0 dx^2.
    The first dummy layer lies on x = 0 and z = 0, so jittered fluid comes closer than dx to
    it and the repulsion acts.  With ``buffers``, a few outflow particles sit near the bed
    beyond the block (they are fluid sources of the wall extrapolation) and a few inflow
    particles beyond those (they are not); the bed runs on so that its last dummies see
    inflow particles only.
    """
    dx, rho0 = phys.dx, phys.rho0
    store = ParticleStore(64)
    ii, kk = np.meshgrid(np.arange(1, nx + 1), np.arange(1, nz + 1), indexing="ij")
    x = ii.ravel() * dx + rng.uniform(-jitter, jitter, ii.size) * dx
    z = kk.ravel() * dx + rng.uniform(-jitter, jitter, ii.size) * dx
    nf = x.size
    store.add(
        x, z,
        rng.uniform(-0.5, 0.5, nf), rng.uniform(-0.5, 0.5, nf),
        rho0 * (1.0 + 0.01 * rng.uniform(-1, 1, nf)),
        rho0 * dx * dx * (1.0 + 0.02 * rng.uniform(-1, 1, nf)),
        FLUID,
    )
    if buffers:
        xo = (nx + np.array([1.0, 2.0, 1.0, 2.0])) * dx + rng.uniform(-0.2, 0.2, 4) * dx
        zo = np.array([1.0, 1.0, 2.0, 2.0]) * dx + rng.uniform(-0.2, 0.2, 4) * dx
        store.add(xo, zo, 0.4 + 0.1 * rng.uniform(-1, 1, 4), 0.05 * rng.uniform(-1, 1, 4),
                  rho0 * (1.0 + 0.01 * rng.uniform(-1, 1, 4)), rho0 * dx * dx, OUTFLOW)
        xi = (nx + np.array([4.0, 5.0, 4.0, 5.0])) * dx + rng.uniform(-0.2, 0.2, 4) * dx
        zi = np.array([1.0, 1.0, 2.0, 2.0]) * dx + rng.uniform(-0.2, 0.2, 4) * dx
        store.add(xi, zi, 0.3, 0.0, rho0 * (1.0 + 0.01 * rng.uniform(-1, 1, 4)), rho0 * dx * dx, INFLOW)
    x_end = nx + (8 if buffers else 3)
    # bed: columns -3 .. x_end, layers z = 0 (first), -dx, -2dx, -3dx
    cols = np.arange(-3, x_end + 1)
    for layer in range(4):
        kind = WALL_FIRST if layer == 0 else WALL
        store.add(cols * dx, np.full(cols.size, -layer * dx), 0.0, 0.0, rho0, rho0 * dx * dx, kind)
    # left wall: x = 0 (first), -dx, -2dx, -3dx, for z = dx .. (nz+1) dx
    zs = np.arange(1, nz + 2) * dx
    for layer in range(4):
        kind = WALL_FIRST if layer == 0 else WALL
        store.add(np.full(zs.size, -layer * dx), zs, 0.0, 0.0, rho0, rho0 * dx * dx, kind)
    return store


def hydrostatic_block(phys: Physics, nx: int, nz: int, balanced: bool):
    """A still fluid block on the lattice x = (i + 1/2) dx, z = (k + 1/2) dx, surface H = nz dx.

    balanced=False: rho from the Tait EOS with p = rho0 g (H - z), as compile.py starts runs.
    balanced=True : the exact hydrostatic solution of dp/dz = -rho g for the Tait EOS,
                    rho = rho0 (1 + 6 g (H - z)/c0^2)^(1/6)  (integrate (1 + p/B)^(-1/7) dp).
    Masses rho dx^2, so every particle has volume dx^2 (as compile.py).
    """
    dx, rho0, c0 = phys.dx, phys.rho0, phys.c0
    g = math.hypot(phys.gx, phys.gz)
    ii, kk = np.meshgrid(np.arange(nx), np.arange(nz), indexing="ij")
    x = (ii.ravel() + 0.5) * dx
    z = (kk.ravel() + 0.5) * dx
    depth = nz * dx - z
    if balanced:
        rho = rho0 * (1.0 + 6.0 * g * depth / c0**2) ** (1.0 / 6.0)
    else:
        p = rho0 * g * depth
        rho = np.empty_like(p)
        core.eos_density(p, rho0, c0, rho)
    store = ParticleStore(64)
    store.add(x, z, 0.0, 0.0, rho, rho * dx * dx, FLUID)
    return store


# --------------------------------------------------------------------------- open boundaries
def assert_bookkeeping_exact(series) -> None:
    """Particles injected less deleted equal those present less those at the start, at every
    series sample: an open boundary neither loses nor invents a particle."""
    np.testing.assert_array_equal(series["n_injected"] - series["n_deleted"],
                                  series["n_present"] - series["n_present"][0])


# --------------------------------------------------------------------------- OpenMP threads
def omp_thread_limit() -> int | None:
    """The environment's OMP_THREAD_LIMIT, the most OpenMP threads the process may run at once;
    None where it is unset or not a positive integer (then the runtime sets no limit)."""
    text = os.environ.get("OMP_THREAD_LIMIT", "").strip()
    try:
        limit = int(text)
    except ValueError:
        return None
    return limit if limit > 0 else None


def require_omp_threads(k: int) -> None:
    """Skip the calling test, saying why, where the environment's OpenMP limit forbids ``k``
    threads (OMP_THREAD_LIMIT below ``k``).  core.threads(k) may still report ``k`` then (it
    is the count asked for, omp_get_max_threads; the limit acts when a parallel region
    starts), so a comparison of one thread with ``k`` would compare one thread with itself."""
    import pytest

    limit = omp_thread_limit()
    if limit is not None and limit < k:
        pytest.skip(f"OMP_THREAD_LIMIT={limit} allows fewer than the {k} OpenMP threads this test compares")


# --------------------------------------------------------------------------- the command line
#: environment of CLI subprocesses: the suite shares its cores, never oversubscribe OpenMP
ENV = dict(os.environ, OMP_NUM_THREADS="1")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def weirsph_cmd() -> list[str]:
    """The installed console script (next to this interpreter), else ``python -m weirsph.cli``."""
    script = Path(sys.executable).with_name("weirsph")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "weirsph.cli"]


def run_cli(*args, timeout=120) -> subprocess.CompletedProcess:
    """Run ``weirsph ARGS`` and capture its output."""
    return subprocess.run(weirsph_cmd() + [str(a) for a in args], capture_output=True, text=True, env=ENV,
                          timeout=timeout)


def signals_as_from_a_terminal() -> None:
    """In the child: SIGINT and SIGTERM at their defaults.  A test suite started in the
    background of a non-interactive shell (``cmd &``) inherits SIGINT ignored, and a weirsph
    run then rightly ignores it too (as it does under nohup), which is not what the signal
    tests send it for."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def start_cli(*args) -> subprocess.Popen:
    """Start ``weirsph ARGS`` in the background (stdout and stderr captured), with SIGINT and
    SIGTERM at their defaults whatever the test process inherited."""
    return subprocess.Popen(weirsph_cmd() + [str(a) for a in args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=ENV, preexec_fn=signals_as_from_a_terminal)


#: a run script (python -c SCRIPT DIR) killed mid-run, for the resume tests
KILL_AT_A_FRAME = textwrap.dedent("""
    # a checkpoint at step {step}, then SIGKILL right after frame {frame} (and its index entry) is
    # written: the run file and the index hold frames and series rows the checkpoint does not count
    import os, signal, sys
    import weirsph
    from weirsph.io import output
    from weirsph.solver import orchestration

    orchestration._Loop.checkpoint_due = lambda self: self.sim.steps == {step}
    write = output.RunWriter.write_frame

    def write_frame(self, t, step, store):
        write(self, t, step, store)
        if len(self.frames) == {frame} + 1:
            os.kill(os.getpid(), signal.SIGKILL)

    output.RunWriter.write_frame = write_frame
    scene = weirsph.load_scene({scene!r}, **{values!r})
    weirsph.run(scene, sys.argv[1], threads=1, quiet=True, checkpoint_every=1e6)
""")


#: a scene meant to fail: water thrown upwards at 4 m/s in a tank without a lid leaves the
#: domain (an instability)
FOUNTAIN = textwrap.dedent("""
    # water thrown upwards at 4 m/s in a tank without a lid leaves the domain
    name = "fountain"
    depth = 0.5
    resolution = 10
    t_end = 1.0
    output_interval = 0.02
    [domain]
    x = [-0.2, 1.2]
    z = [-0.2, 0.7]
    [[fluid]]
    x = [0.0, 1.0]
    z = [0.0, 0.5]
    velocity = [0.0, 4.0]
    [[wall]]
    x = [-0.2, 1.2]
    z = [-0.2, 0.0]
    [[wall]]
    x = [-0.2, 0.0]
    z = [-0.2, 0.7]
    [[wall]]
    x = [1.0, 1.2]
    z = [-0.2, 0.7]
""")


#: the tiny 2 x 2 sweep of the runs tests: the tank at H/dx = 10 and 12, correction on and off, 0.05 s
TINY_SWEEP = {
    "name": "tiny",
    "scene": "hydrostatic_tank",
    "set": {"t_end": 0.05, "output_interval": 0.025},
    "axes": {"resolution": [10, 12], "hydrostatic_correction": [True, False]},
}
#: columns that differ between two runs of the same scene (wall-clock time) or say how a row was had
VOLATILE = ("wall_s", "resumed")


def same_rows(rows_a, rows_b):
    """Two sweeps' summary rows agree in every column but the volatile ones (NaN = NaN)."""
    assert [r["run"] for r in rows_a] == [r["run"] for r in rows_b]
    for a, b in zip(rows_a, rows_b):
        ka = {k: v for k, v in a.items() if k not in VOLATILE}
        kb = {k: v for k, v in b.items() if k not in VOLATILE}
        assert ka.keys() == kb.keys()
        for k in ka:
            if isinstance(ka[k], float) and math.isnan(ka[k]):
                assert math.isnan(kb[k]), k
            else:
                assert ka[k] == kb[k], (a["run"], k, ka[k], kb[k])

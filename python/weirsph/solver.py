"""The time loop: integrator steps in Fortran, effects and output in Python.

One call of ``core.step`` (``rk4_step``: four force sweeps, ``symplectic_step``: two), as
the scene's ``integrator`` says, advances every particle by one step; Python only samples
the series, writes frames and runs the scene's effects (:mod:`weirsph.effects`) between
steps.  All arrays are allocated before the loop.

A :class:`Simulation` owns the run state: the particle store (a copy of the compiled
scene's particles at t = 0), the thin plates present and the wall cores.  The compiled
scene is never changed; effects act on the simulation only through its public attributes
and methods, and the loop asks them everything through the :class:`weirsph.effects.Effect`
protocol.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely

from . import core, portable
from .io import checkpoint
from .compile import Compiled, ProblemSize, compile_scene, estimate_problem, size_text, wall_dummies
from .io.output import RunFileError, RunWriter, WriteFailed
from .io.rundir import RunDirectory
from .effects import build_effects
from .particles import FLUID, INFLOW, OUTFLOW, WALL, WALL_FIRST
from .progress import ProgressBar
from .scene import INTEGRATORS, RESERVED_SERIES, Scene
from .scene.geometry import PolygonSolid, built_line

SMALL_RUN = 20000  #: particles below which a run defaults to one OpenMP thread

SERIES = ("time", "step", "dt", "E_pot", "E_kin", "max_drho", "n_fluid", "n_total", "n_present", "n_injected", "n_deleted")
assert set(SERIES) <= set(RESERVED_SERIES)


class InstabilityError(RuntimeError):
    """The run went unstable; the message names the time, the quantity and the particle."""

    def __init__(self, message: str, time: float, quantity: str, particle: int):
        super().__init__(message)
        self.time = time
        self.quantity = quantity
        self.particle = particle


class RunInterrupted(KeyboardInterrupt):
    """Raised on SIGINT/SIGTERM after the output has been closed cleanly."""


def set_threads(threads: int | None) -> int:
    """Set the OpenMP thread count of the Fortran core (None: leave as is); returns it."""
    return core.threads(threads)


class Simulation:
    """A compiled scene and its state, advanced step by step.

    Attributes
    ----------
    c : Compiled
        The compiled scene (never changed).
    store : ParticleStore
        The particles now (a checkpoint's restore replaces it).
    plates : tuple
        (number, (4, 16) array) of the thin plates present now (a gate may remove one).
    effects : list of Effect
        The scene's effects, in the order they run.
    """

    def __init__(self, compiled: Compiled):
        self.c = compiled
        self.store = compiled.store.copy()
        self.plates = (compiled.plates[0], compiled.plates[1].copy(order="F"))
        self.cell_start = np.zeros(compiled.grid.ncell + 1, dtype=np.int32)  # cell-list work array
        self.t = 0.0
        self.steps = 0
        self.sweeps = 0  #: force sweeps taken by steps (the extra sweeps before frames not counted)
        sc = compiled.scene
        self.integrator = INTEGRATORS[sc["integrator"]]
        self.courant = float(sc["courant"])
        self.cell_order_interval = int(sc["cell_order_interval"])
        self._settling = False
        self.last_dt = 0.0
        self.refresh_walls()
        self.datum = float(sc["datum_z"])
        self.effects = build_effects(compiled)
        #: wall-clock seconds of the steps since this object was built (the profile): the
        #: Fortran core's step (neighbour search, sweeps, integration) and each effect's hook
        self.core_seconds = 0.0
        self.effect_seconds = {e.name: 0.0 for e in self.effects}
        # the record's entries by name: those every sweep reads from the resolved parameters,
        # a term's own from the effect that switches it on; the flag word from their terms
        shared = {k: v for k, v in compiled.parameters().items() if core.OWNER.get(k) is None}
        values = shared | {k: v for e in self.effects for k, v in e.record().items()}
        self.physics = core.physics(values, sorted(self.terms & set(core.FLAGS)))
        for e in self.effects:
            e.start(self)
        self.n_present0 = self.n_present()
        self.limits = dict(sc["stability"])
        # energy enters only through an inflow (outflow buffers and sinks only take it away)
        self.closed = not any(e.adds_energy for e in self.effects)
        self.energy0, self.energy_ref = self._energy_reference()

    #: the settling's damping time, in units of its length (settle): the water's velocity decays
    #: by e within a tenth of it where nothing drives it
    SETTLE_DAMPING = 0.1

    def settle(self, seconds: float) -> int:
        """Let the water settle into its walls before t = 0 (the scene's ``settle``): the
        scheme runs for ``seconds`` with every water particle's velocity damped by
        exp(-dt/tau) each step (tau = SETTLE_DAMPING seconds), so that the water placed on the
        lattice and on the row along a sloped or curved wall closes the staircase between them
        and comes to rest in hydrostatic balance with its dummies; then the clock, the step
        count and the energy reference start again from that state, with the blocks' own
        velocities.  Returns the steps taken.  Closed scenes only (the validation's check)."""
        s = self.store
        fl = s.mask(FLUID)
        u0, w0 = s.u[fl].copy(), s.w[fl].copy()
        s.u[fl] = 0.0
        s.w[fl] = 0.0
        tau = self.SETTLE_DAMPING * seconds
        taken = 0
        # a closed scene neither injects nor deletes, and the store is not re-ordered while it
        # settles: the water's rows stay where they are
        self._settling = True
        try:
            while self.t < seconds * (1 - 1e-12):
                dt = self.step(seconds - self.t)
                taken += 1
                f = portable.exp(-dt / tau)
                s.u[fl] *= f
                s.w[fl] *= f
        finally:
            self._settling = False
        s.u[fl] = u0
        s.w[fl] = w0
        self.t, self.steps, self.sweeps, self.last_dt = 0.0, 0, 0, 0.0
        self.energy0, self.energy_ref = self._energy_reference()
        self.core_seconds = 0.0
        self.effect_seconds = {k: 0.0 for k in self.effect_seconds}
        return taken

    #: scalars of the loop that change during a run (state_dict); the store and the effects are saved apart
    STATE_KEYS = ("t", "steps", "sweeps", "last_dt", "n_present0", "wall_cores", "energy0", "energy_ref")

    def state_dict(self) -> dict:
        return {
            "t": self.t,
            "steps": self.steps,
            "sweeps": self.sweeps,
            "last_dt": self.last_dt,
            "n_present0": self.n_present0,
            "wall_cores": np.array(self._wall_cores, dtype=float).reshape(-1, 4),
            "energy0": self.energy0,
            "energy_ref": self.energy_ref,
        }

    def load_state_dict(self, state: dict) -> None:
        missing = sorted(set(self.STATE_KEYS) - set(state))
        if missing:
            raise ValueError(f"simulation state lacks {', '.join(missing)}")
        self.t = float(state["t"])
        self.steps = int(state["steps"])
        self.sweeps = int(state["sweeps"])
        self.last_dt = float(state["last_dt"])
        self.n_present0 = int(state["n_present0"])
        self.energy0 = float(state["energy0"])
        self.energy_ref = float(state["energy_ref"])
        cores = np.asarray(state["wall_cores"], dtype=float).reshape(-1, 4)
        self._wall_cores = [tuple(float(v) for v in row) for row in cores]
        self._refresh_polygon_core()
        if self.c.scene.removal_times():
            # the thin plates present at the checkpoint's time (a gate may have gone since t = 0)
            self.plates = wall_dummies(self.c.scene, self.t)[5]

    def refresh_walls(self) -> None:
        """Walls present now, for the containment check (a fluid particle past the first
        dummy layer has leaked)."""
        dx = self.c.dx
        half = 0.5 * dx
        ox, oz = self.c.scene.lattice_origin
        # each rectangle as the lattice builds it (its edges on the nearest lattice lines)
        self._wall_cores = [(built_line(r.x0, dx, ox) + half, built_line(r.x1, dx, ox) - half,
                             built_line(r.z0, dx, oz) + half, built_line(r.z1, dx, oz) - half)
                            for r in (s.bounds() for s in self.c.scene.solids(self.t) if not isinstance(s, PolygonSolid))]
        self._refresh_polygon_core()

    def _refresh_polygon_core(self) -> None:
        """The polygon walls present now shrunk by dx/2 (behind their first dummy layer), or
        None: the containment check's region for them (not kept in checkpoints: it follows
        from the scene and the time)."""
        polys = [s.polygon for s in self.c.scene.solids(self.t) if isinstance(s, PolygonSolid)]
        self._polygon_core = None
        if polys:
            core = shapely.union_all(polys).buffer(-0.5 * self.c.dx, join_style="mitre", mitre_limit=10.0)
            if not core.is_empty:
                shapely.prepare(core)
                self._polygon_core = core

    @property
    def wall_cores(self) -> tuple:
        """(x0, x1, z0, z1) of each wall present now, shrunk by dx/2: the region behind its
        first dummy layer [m]."""
        return tuple(self._wall_cores)

    def rebuild_walls(self) -> None:
        """Rebuild the dummy particles, the thin plates and the wall cores from the walls
        present at the current time (a gate has just removed one)."""
        c = self.c
        s = self.store
        s.delete(np.flatnonzero((s.kinds == WALL) | (s.kinds == WALL_FIRST)))
        x, z, kind, face, _, plates = wall_dummies(c.scene, self.t)
        s.add(x, z, 0.0, 0.0, c.rho0, c.rho0 * c.dx * c.dx, kind, face)
        self.plates = plates
        self.refresh_walls()

    def n_present(self) -> int:
        """Fluid and buffer particles: what open boundaries inject and delete."""
        k = self.store.kinds
        return int(np.count_nonzero((k == FLUID) | (k == INFLOW) | (k == OUTFLOW)))

    @property
    def injected(self) -> int:
        return sum(e.injected for e in self.effects)

    @property
    def deleted(self) -> int:
        return sum(e.deleted for e in self.effects)

    @property
    def terms(self) -> frozenset[str]:
        """The Fortran terms the effects switch on (:data:`weirsph.effects.TERMS`)."""
        return frozenset().union(*(e.terms for e in self.effects))

    @property
    def series_widths(self) -> dict:
        return {k: v for e in self.effects for k, v in e.series_widths.items()}

    @property
    def series_constants(self) -> dict:
        return {k: v for e in self.effects for k, v in e.constants.items()}

    def observe(self, row: dict) -> None:
        """Show a /series row that has passed every check to the effects."""
        for e in self.effects:
            e.observe(self, row)

    def stop_requested(self) -> bool:
        """Whether an effect asks the run to end now (the steady stop)."""
        return any(e.stop_requested() for e in self.effects)

    def run_attributes(self) -> dict:
        """What the effects add to the run file's attributes when the run ends."""
        return {k: v for e in self.effects for k, v in e.run_attributes().items()}

    @property
    def series_names(self) -> list[str]:
        names = list(SERIES)
        for e in self.effects:
            names += list(e.series_names)
        return names

    def sweep(self) -> None:
        """One force sweep on the current state (rates in store.rates, p in store.aux)."""
        s, g = self.store, self.c.grid
        status = core.force_sweep(s, self.physics, g, self.cell_start, self.plates)
        self._check_status(-1 if status < 0 else min(status, 1), status)

    def step(self, dt_max: float) -> float:
        s, g = self.store, self.c.grid
        t0 = time.perf_counter()
        dt, status, bad = core.step(self.integrator.routine, s, self.physics, g, self.cell_start, self.courant, dt_max,
                                    self.plates)
        self.core_seconds += time.perf_counter() - t0
        self._check_status(status, bad)
        if self.plates[0]:
            self._check_thin_plates()
        self.t += dt
        self.steps += 1
        self.sweeps += self.integrator.sweeps
        self.last_dt = dt
        for e in self.effects:
            t0 = time.perf_counter()
            e.after_step(self)
            self.effect_seconds[e.name] += time.perf_counter() - t0
        if self.cell_order_interval and not self._settling and self.steps % self.cell_order_interval == 0:
            t0 = time.perf_counter()
            self.order_by_cell()
            self.core_seconds += time.perf_counter() - t0
        return dt

    def order_by_cell(self) -> bool:
        """Re-order the store's rows by neighbour-search cell (the cell list's own order: cells
        in turn, rows ascending within each), so that the particles a pair loop visits
        together lie together in memory; as the flow moves them, the store's order decays
        (the scene's ``cell_order_interval``).  Returns whether any row moved.  Every
        per-particle array moves with its row (ParticleStore.permute); nothing else holds a
        row between steps.  The cell list is that of the positions now, which the next
        step's first sweep rebuilds in the new rows: that sweep is the one of the old order,
        bit for bit (a stable sort keeps each cell's rows in their order); later sums run in
        the new order."""
        s = self.store
        n = s.n
        status = core.cell_list(s.x, s.z, self.c.grid, s.cell_of[:n], self.cell_start, s.order[:n])
        if status != 0:   # a particle off the grid: the next step's checks name it
            return False
        perm = s.order[:n].astype(np.int64) - 1
        if np.array_equal(perm, np.arange(n)):
            return False
        s.permute(perm)
        s.order[:n] = np.arange(1, n + 1, dtype=np.int32)
        return True

    def _check_thin_plates(self) -> None:
        """Raise if a fluid particle crossed a thin plate during the step just taken: its
        path from the step's start (the RK4 work array y0) crosses the plate's mid-plane
        below the crest.  Checked every step, as a thin plate is crossed within a few."""
        s = self.store
        n = s.n
        x0, z0 = s.y0[:n, 0], s.y0[:n, 1]
        x1, z1 = s.state[:n, 0], s.state[:n, 1]
        count, geometry = self.plates
        for p in range(count):
            xm, zb, zt = geometry[:3, p]
            crossed = ((x0 - xm) * (x1 - xm) < 0) & (s.kinds == FLUID)
            if not crossed.any():
                continue
            rows = np.flatnonzero(crossed)
            zc = z0[rows] + (z1[rows] - z0[rows]) * (xm - x0[rows]) / (x1[rows] - x0[rows])
            bad = rows[(zc >= zb) & (zc <= zt)]
            if bad.size:
                i = int(bad[0])
                raise InstabilityError(
                    f"unstable at t = {self.t:.6g} s: fluid particle {i} (x = {x1[i]:.4g} m, z = {z1[i]:.4g} m) "
                    f"passed through the thin plate at x = {xm:.4g} m",
                    self.t, "position", i,
                )

    def check_bookkeeping(self) -> None:
        """injected - deleted = present - initial, exactly (open boundaries)."""
        lhs = self.injected - self.deleted
        rhs = self.n_present() - self.n_present0
        if lhs != rhs:
            raise RuntimeError(
                f"particle bookkeeping broken at t = {self.t:.6g} s: injected - deleted = {lhs} "
                f"but present - initial = {rhs}"
            )

    def next_event(self) -> float:
        """Earliest time an effect must be stepped to exactly (a gate opening)."""
        return min((e.next_event() for e in self.effects), default=math.inf)

    def _check_status(self, status: int, bad: int) -> None:
        if status == 0:
            return
        if status < 0:
            raise RuntimeError("internal error: workspace arrays too small for the particle count")
        i = int(bad) - 1
        s = self.store
        where = f"particle {i} (x = {s.state[i, 0]:.4g} m, z = {s.state[i, 1]:.4g} m)"
        if status == 1:
            raise InstabilityError(
                f"unstable at t = {self.t:.6g} s: {where} left the domain", self.t, "position", i
            )
        raise InstabilityError(
            f"unstable at t = {self.t:.6g} s: velocity or acceleration of {where} is not finite",
            self.t, "acceleration", i,
        )

    def sample(self, dt: float) -> dict:
        """Scalar diagnostics of the current state (one row of /series)."""
        s = self.store
        fl = s.mask(FLUID)
        m = s.masses[fl]
        g = self.c.g
        z = s.z[fl]
        rho = s.rho[fl]
        return {
            "time": self.t,
            "step": float(self.steps),
            "dt": dt,
            "E_pot": self._potential(m, s.x[fl], z),
            "E_kin": 0.5 * portable.dot(m, s.u[fl] ** 2 + s.w[fl] ** 2),
            "max_drho": float(np.max(np.abs(rho / self.c.rho0 - 1.0))) if rho.size else 0.0,
            "n_fluid": float(fl.sum()),
            "n_total": float(s.n),
            "n_present": float(self.n_present()),
            "n_injected": float(self.injected),
            "n_deleted": float(self.deleted),
        } | {k: v for e in self.effects for k, v in e.sample(self).items()}

    def _energy_reference(self) -> tuple[float, float]:
        """Total mechanical energy of the water now, and its potential energy above its
        lowest particle (the scale of the energy-growth check, independent of datum_z)."""
        s = self.store
        fl = s.mask(FLUID)
        if not fl.any():
            return 0.0, 0.0
        m, z = s.masses[fl], s.z[fl]
        g = self.c.g
        energy = self._potential(m, s.x[fl], z) + 0.5 * portable.dot(m, s.u[fl] ** 2 + s.w[fl] ** 2)
        gx, gz = self.c.gravity
        if gx == 0.0:
            return energy, g * portable.dot(m, z - z.min())
        h = -(gx * s.x[fl] + gz * z) / g          # height along -g
        return energy, g * portable.dot(m, h - h.min())

    def _potential(self, m, x, z) -> float:
        """E_pot of water of masses m at (x, z): |g| m (z - datum_z) under a vertical gravity;
        under a tilted one, -m g . (x, z - datum_z) (the height along -g)."""
        gx, gz = self.c.gravity
        if gx == 0.0:
            return self.c.g * portable.dot(m, z - self.datum)
        return -gz * portable.dot(m, z - self.datum) - gx * portable.dot(m, x)

    def check_health(self, row: dict) -> None:
        """The instability detector, run at every /series sample: raise
        :class:`InstabilityError` naming the time, the quantity and the particle when the
        density deviation, the Mach number or (closed scenes) the growth of total energy
        exceeds the scene's ``[stability]`` limits."""
        s = self.store
        fl = np.flatnonzero(s.mask(FLUID))
        if fl.size == 0:
            return
        lim = self.limits
        t = self.t

        def where(i):
            return f"particle {i} (x = {s.x[i]:.4g} m, z = {s.z[i]:.4g} m)"

        dev = np.abs(s.rho[fl] / self.c.rho0 - 1.0)
        k = int(np.argmax(dev))
        if dev[k] > lim["max_density_deviation"]:
            i = int(fl[k])
            raise InstabilityError(
                f"unstable at t = {t:.6g} s: density of {where(i)} deviates {100 * dev[k]:.3g} % from rho0 "
                f"(limit {100 * lim['max_density_deviation']:.3g} %, stability.max_density_deviation): the flow "
                f"is too compressible for c0 = {self.c.c0:.4g} m/s (raise c0) or the step is unstable",
                t, "density", i,
            )
        speed = portable.hypot(s.u[fl], s.w[fl])
        k = int(np.argmax(speed))
        if speed[k] > lim["max_mach"] * self.c.c0:
            i = int(fl[k])
            raise InstabilityError(
                f"unstable at t = {t:.6g} s: speed of {where(i)} is {speed[k]:.4g} m/s = {speed[k] / self.c.c0:.3g} c0 "
                f"(limit {lim['max_mach']:g} c0, stability.max_mach)",
                t, "velocity", i,
            )
        if self.closed and lim["max_energy_growth"] > 0 and self.energy_ref > 0:
            growth = (row["E_pot"] + row["E_kin"] - self.energy0) / self.energy_ref
            if growth > lim["max_energy_growth"]:
                g = self.c.g
                specific = g * s.z[fl] + 0.5 * speed**2
                i = int(fl[int(np.argmax(specific))])
                raise InstabilityError(
                    f"unstable at t = {t:.6g} s: total energy of the scene (no inflow) grew by {100 * growth:.3g} % of its "
                    f"initial potential energy (limit {100 * lim['max_energy_growth']:.3g} %, "
                    f"stability.max_energy_growth); the scheme is adding energy (without the hydrostatic correction "
                    f"water at rest swells); {where(i)} carries the most energy",
                    t, "energy", i,
                )

    def check_containment(self) -> None:
        """Raise if a fluid particle has passed the first dummy layer of a wall."""
        s = self.store
        fl = s.mask(FLUID)
        x, z = s.x, s.z
        cores = [fl & (x > x0) & (x < x1) & (z > z0) & (z < z1) for x0, x1, z0, z1 in self._wall_cores]
        if self._polygon_core is not None:
            inside = np.zeros(fl.size, dtype=bool)
            inside[fl] = shapely.contains_xy(self._polygon_core, x[fl], z[fl])
            cores.append(inside)
        for through in cores:
            bad = np.flatnonzero(through)
            if bad.size:
                i = int(bad[0])
                raise InstabilityError(
                    f"unstable at t = {self.t:.6g} s: fluid particle {i} (x = {x[i]:.4g} m, z = {z[i]:.4g} m) "
                    f"passed through a wall",
                    self.t, "position", i,
                )


@dataclass
class RunSummary:
    particles: int
    fluid: int
    steps: int
    wall_seconds: float
    status: str
    sweeps: int = 0  #: force sweeps of the steps (4 per RK4 step, 2 per symplectic step)
    #: the time loop's seconds apart from its output (frames, series, checkpoints); NaN unknown
    loop_seconds: float = float("nan")
    #: the steps of this segment of the run (a resumed run's later part), for loop_seconds
    segment_steps: int = 0

    @property
    def particle_steps_per_second(self) -> float:
        return self.particles * self.steps / self.wall_seconds if self.wall_seconds > 0 else float("nan")

    @property
    def loop_particle_steps_per_second(self) -> float:
        """The time loop's throughput apart from set-up and output: what the stepping costs."""
        if not self.loop_seconds > 0:
            return float("nan")
        return self.particles * self.segment_steps / self.loop_seconds

    @property
    def particle_sweeps_per_second(self) -> float:
        """Throughput comparable across integrators (a step costs a different number of sweeps)."""
        return self.particles * self.sweeps / self.wall_seconds if self.wall_seconds > 0 else float("nan")

    def line(self) -> str:
        return (
            f"weirsph: {self.status}: {self.particles} particles ({self.fluid} fluid), {self.steps} steps, "
            f"{self.wall_seconds:.2f} s wall, {self.particle_steps_per_second:.3g} particle-steps/s; "
            f"time loop {self.loop_seconds:.2f} s apart from output, {self.loop_particle_steps_per_second:.3g} "
            f"particle-steps/s"
        )


def _checkpoint_interval(value) -> float | None:
    if value is None:
        return None
    v = float(value)
    if not (math.isfinite(v) and v >= 0):
        raise ValueError(f"checkpoint_every = {value!r}: must be a number of seconds >= 0 (0: after every step)")
    return v


def _use_threads(threads: int | None, n_particles: int) -> int:
    """Set the run's OpenMP threads; returns the count in use before, to restore."""
    previous = set_threads(None)
    if threads:
        set_threads(threads)
    elif "OMP_NUM_THREADS" not in os.environ and n_particles < SMALL_RUN:
        # below ~20k particles the OpenMP fork/join of each loop costs more than a second
        # thread gains (1.36x at 22k on 2 cores), and waiting threads spin: on a busy
        # machine a 2-thread small run can be many times slower than a 1-thread one
        set_threads(1)
    return previous


def _check_scene_round_trip(scene: Scene) -> None:
    """A checkpoint stores the scene as TOML: refuse, before the first step, a scene that
    would come back different."""
    import tomllib

    from .scene import SceneError, validate

    again = validate(tomllib.loads(scene.to_toml()), source=scene.source, origin=scene.origin).data
    if again != scene.data:
        key = next(k for k in scene.data if again.get(k) != scene.data[k])
        raise SceneError(f"key '{key}' = {scene.data[key]!r}: does not survive the scene's TOML form "
                         f"({again.get(key)!r}), so a checkpoint could not restore it")


def meminfo_available(text: str) -> float:
    """MemAvailable of /proc/meminfo's text [bytes] (inf if it has none)."""
    for line in text.splitlines():
        if line.startswith("MemAvailable:"):
            return int(line.split()[1]) * 1024   # the kernel writes kB
    return math.inf


def cgroup_room(limit: str, current: str) -> float:
    """What a cgroup v2 memory limit leaves [bytes]: memory.max less memory.current (inf for
    "max")."""
    limit = limit.strip()
    if limit == "max":
        return math.inf
    return int(limit) - int(current.strip())


def address_space_room(limit: int, status: str) -> float:
    """What an address-space limit (RLIMIT_AS, ``ulimit -v``) of ``limit`` bytes leaves the
    process whose /proc/self/status is ``status`` [bytes]: the limit less its VmSize (inf
    for no limit)."""
    import resource

    if limit == resource.RLIM_INFINITY or limit < 0:
        return math.inf
    used = 0
    for line in status.splitlines():
        if line.startswith("VmSize:"):
            used = int(line.split()[1]) * 1024
            break
    return limit - used


def memory_limits() -> dict[str, float]:
    """The limits on the memory this process may still take [bytes], by name: MemAvailable,
    the cgroup's memory.max and the address-space limit (``ulimit -v``), each that applies."""
    out = {}
    try:
        out["available memory (MemAvailable)"] = meminfo_available(Path("/proc/meminfo").read_text(encoding="utf-8"))
    except (OSError, ValueError, IndexError):
        pass
    try:
        out["the cgroup's memory limit (memory.max)"] = cgroup_room(Path("/sys/fs/cgroup/memory.max").read_text(encoding="utf-8"),
                                                                    Path("/sys/fs/cgroup/memory.current").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        pass
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        status = Path("/proc/self/status").read_text(encoding="utf-8") if Path("/proc/self/status").exists() else ""
        out["the address-space limit (ulimit -v)"] = address_space_room(soft, status)
    except (ImportError, OSError, ValueError):
        pass
    return {k: v for k, v in out.items() if v != math.inf}


def available_memory() -> tuple[int, str]:
    """Bytes of memory this process may still take, the least of :func:`memory_limits`, and
    that limit's name (2^62 and "available memory" where none applies, as off Linux)."""
    limits = memory_limits()
    if not limits:
        return 2**62, "available memory"
    name = min(limits, key=limits.get)
    return int(max(limits[name], 0)), name


def check_problem_size(scene: Scene, out: str | os.PathLike | None = None, memory: int | None = None) -> ProblemSize:
    """The scene's :class:`weirsph.compile.ProblemSize`; a :class:`weirsph.scene.SceneError`
    naming the numbers and the key to change if it needs more memory than is available
    (``memory`` [bytes], default :func:`available_memory`) or more disk than ``out``'s file
    system has free."""
    from .scene import SceneError

    size = estimate_problem(scene)
    which = "available"
    if memory is None:
        memory, name = available_memory()
        which = f"that {name} leaves"
    if size.memory_bytes > memory:
        (x0, x1), (z0, z1) = scene["domain"]["x"], scene["domain"]["z"]
        raise SceneError(
            f"resolution = {scene['resolution']:g}, depth = {scene['depth']:g} m, domain {x1 - x0:.3g} x "
            f"{z1 - z0:.3g} m: the run needs about {size_text(size.memory_bytes)} of memory ({size.lattice_cells:.3g} "
            f"lattice cells at dx = depth/resolution = {size.dx:.3g} m, about {size.particles:.3g} particles), "
            f"more than the {size_text(memory)} {which}; lower 'resolution' or shrink 'domain'"
        )
    if out is not None:
        import shutil

        probe = Path(out)
        while not probe.exists() and probe != probe.parent:
            probe = probe.parent
        try:
            free = shutil.disk_usage(probe).free
        except OSError:
            free = None
        reserve = _reserve_bytes(size)   # the run's own reserve file, kept for closing after a full disk
        if free is not None and size.output_bytes + reserve > free:
            raise SceneError(
                f"output_interval = {scene['output_interval']:g} s: {size.frames:,} frames of about "
                f"{size.particles:,} particles need about {size_text(size.output_bytes)} in {out}, and the run "
                f"keeps {size_text(reserve)} in reserve, more than the {size_text(free)} free there; raise "
                f"'output_interval', shorten 't_end' or write elsewhere"
            )
    return size


def _reserve_bytes(size: ProblemSize) -> int:
    """Space set aside for closing a run whose disk filled: a checkpoint of the last good
    state (about 250 B a particle, twice for growth) and 1 MiB for the run file's close."""
    return int(min(max(4 << 20, (1 << 20) + 2 * 250 * size.particles), 256 << 20))


def run(scene: Scene, out: str | os.PathLike, progress: bool | None = None, threads: int | None = None,
        quiet: bool = False, checkpoint_every: float | None = None, on_progress=None, overwrite: bool = False,
        profile: bool = False):
    """Run a scene to its t_end, writing ``out/run.h5`` and ``out/run.xdmf``.

    The summary line printed at the end (and kept in the run file) gives the wall time and the
    time loop's throughput apart from set-up and output; ``profile`` prints after it where the
    loop's time went (the Fortran core, each effect, samples and checks, output).

    ``on_progress(t, steps)``, if given, is called after every step with the time [s] and
    the step count (a sweep reports its runs' progress through it; keep it cheap).

    With ``checkpoint_every`` (wall-clock seconds; 0: after every step) the run also
    writes ``out/checkpoint.h5`` that often, at the end and when interrupted, and
    :func:`resume` continues it.  Returns a :class:`weirsph.analysis.Result`.  Raises
    :class:`InstabilityError` if the run goes unstable (the file keeps every frame written
    before, with status 'unstable' and the message, and ``out/checkpoint.h5`` holds the
    last good state: that of the last /series sample, which passed every check) and
    :class:`RunInterrupted` on Ctrl-C or SIGTERM (status 'interrupted'; with checkpoints,
    ``out/checkpoint.h5`` holds the state of the last sample).

    The directory is claimed first (:class:`weirsph.io.rundir.RunDirectory`): a run in
    progress there, or (without ``overwrite``) a run there already, raises
    :class:`weirsph.io.rundir.RunDirectoryError` and nothing is touched; the problem size is
    checked before anything is allocated (:func:`check_problem_size`).  A write that fails
    (disk full, quota) raises :class:`weirsph.io.output.WriteFailed` after closing the run
    file with status 'failed' and checkpointing the last good state where space allows.
    """
    every = _checkpoint_interval(checkpoint_every)
    if every is not None:
        _check_scene_round_trip(scene)
    size = check_problem_size(scene, out)  # before anything is allocated or written
    claim = RunDirectory.claim(out, overwrite=overwrite, reserve_bytes=_reserve_bytes(size))
    try:
        compiled = compile_scene(scene)
        previous_threads = _use_threads(threads, compiled.store.n)
        try:
            sim = Simulation(compiled)
            if float(scene["settle"]) > 0:
                sim.settle(float(scene["settle"]))
            claim.clear_previous()  # the run built: only now is the run it replaces removed
            writer = RunWriter(out, compiled, sim.series_names, sim.series_widths, sim.series_constants)
        except BaseException:
            set_threads(previous_threads)
            raise
        if not quiet:
            print(f"weirsph: {scene.name}: {size.line()} in {claim.path}", flush=True)
        loop = _Loop(sim, writer, every, next_series=float(compiled.scene["series_interval"]),
                     on_progress=on_progress, claim=claim)
        loop.print_profile = profile
        return loop.execute(fresh=True, progress=progress, quiet=quiet, previous_threads=previous_threads)
    finally:
        claim.release()


def _run_lattice_origin(path: Path) -> tuple[float, float]:
    """The lattice origin a run was built on, from its run file's parameters: (0, 0) for a
    file written before the origin followed the structures (or none to read)."""
    from .io.output import open_run

    try:
        with open_run(path) as f:
            v = f["parameters"].attrs.get("lattice_origin")
    except (OSError, KeyError, RunFileError):
        v = None
    return (0.0, 0.0) if v is None else (float(v[0]), float(v[1]))


def resume(directory: str | os.PathLike, t_end: float | None = None, progress: bool | None = None,
           threads: int | None = None, quiet: bool = False, checkpoint_every: float | None = None,
           profile: bool = False):
    """Continue the run in ``directory`` from its ``checkpoint.h5``, appending to its ``run.h5``.

    Frames and /series rows that the run wrote after the checkpoint (it was killed) are
    removed first, so the file reads as if the run had never stopped; on the same thread
    count the result is bitwise that of an uninterrupted run.  ``t_end`` [s] replaces the
    scene's end time (to continue a complete run or to stop earlier); ``checkpoint_every``
    defaults to the interval the run was started with.  Everything is checked before
    anything is written: a missing, corrupt or foreign checkpoint or run file raises
    :class:`weirsph.io.output.RunFileError` and leaves the directory as it was.
    """
    directory = Path(directory)
    if directory.name in ("run.h5", checkpoint.NAME) and not directory.is_dir():
        directory = directory.parent  # the run's files name their directory too
    ckpt = checkpoint.load(directory)
    scene = ckpt.scene()
    if t_end is not None:
        scene = scene.with_values(t_end=float(t_end))
    scene.built_origin = _run_lattice_origin(directory / "run.h5")
    out_dt = float(scene["output_interval"])
    new_end = float(scene["t_end"])
    if ckpt.t >= new_end - 1e-9 * out_dt:
        what = f"t_end = {t_end:g} s" if t_end is not None else f"its t_end = {new_end:g} s"
        raise RunFileError(
            f"{ckpt.path}: the checkpoint is at t = {ckpt.t:.9g} s, not before {what}; "
            f"give a later end time (--t-end T) to continue the run"
        )
    every = _checkpoint_interval(checkpoint_every) if checkpoint_every is not None else ckpt.checkpoint_every
    size = check_problem_size(scene)
    claim = RunDirectory.claim(directory, resume=True, reserve_bytes=_reserve_bytes(size))
    try:
        compiled = compile_scene(scene)
        previous_threads = _use_threads(threads, compiled.store.n)  # the default of the run's start
        try:
            sim = Simulation(compiled)
            checkpoint.restore(ckpt, sim)
            if ckpt.reason == "end" and sim.stop_requested():
                if t_end is None:
                    raise RunFileError(
                        f"{ckpt.path}: the run stopped at steady state at t = {ckpt.t:.6g} s; give a later end "
                        "time (--t-end T) to run on and average longer"
                    )
                for e in sim.effects:  # run on past the steady stop, which stays recorded
                    e.release_stop()
            checkpoint.check_run_file(directory, ckpt, sim.series_names, sim.series_widths)
            writer = RunWriter.append_to(directory, compiled, ckpt.run_id, ckpt.loop["n_frames"],
                                         ckpt.loop["n_series"])
        except BaseException:
            set_threads(previous_threads)
            raise
        checkpoint.discard_temporary(directory)
        loop = _Loop(sim, writer, every, next_series=ckpt.loop["next_series"], wall_before=ckpt.wall_seconds,
                     claim=claim)
        loop.print_profile = profile
        return loop.execute(fresh=False, progress=progress, quiet=quiet, previous_threads=previous_threads)
    finally:
        claim.release()


class _Loop:
    """The time loop of one run segment (a fresh run, or a resumed one), its output and checkpoints."""

    def __init__(self, sim: Simulation, writer: RunWriter, checkpoint_every: float | None, next_series: float,
                 wall_before: float = 0.0, on_progress=None, claim: RunDirectory | None = None):
        self.sim = sim
        self.claim = claim
        self.write_failed = False
        if claim is not None:
            # run.h5 keeps its own closing room where the file system can (RunWriter._room);
            # elsewhere the reserve is freed at once for it
            writer.on_write_failure = lambda: writer.keeps_room or claim.free_reserve()
        self.on_progress = on_progress
        self.writer = writer
        self.every = checkpoint_every
        self.next_series = next_series
        self.wall_before = wall_before
        self.output_seconds = 0.0   #: frames, series blocks and checkpoints written by this segment
        self.check_seconds = 0.0    #: series samples and the checks run on them
        self.start = time.perf_counter()
        self.last_checkpoint = time.monotonic()
        self.resumed = False
        self.scene_text = checkpoint.scene_text_of(sim.c.scene)

    def wall(self) -> float:
        return self.wall_before + time.perf_counter() - self.start

    def capture(self, pending_rows: int, reason: str = "periodic", message: str = ""):
        w = self.writer
        return checkpoint.capture(
            self.sim, run_id=w.run_id, n_frames=len(w.frames), n_series=w.n_series + pending_rows,
            next_series=self.next_series, last_frame_time=w.last_frame_time, wall_seconds=self.wall(),
            checkpoint_every=self.every, reason=reason, message=message, scene_text=self.scene_text,
        )

    def save(self, ckpt) -> None:
        self.writer.sync()  # the rows the checkpoint counts are on disk before it is
        # after a failed write the last good state goes through the reserve's blocks: the
        # disk is full, and space freed now could be taken by whatever filled it
        into = self.claim.fill_reserve if self.write_failed and self.claim is not None else None
        try:
            if into is None:
                checkpoint.save(self.writer.dir, ckpt)
            else:
                checkpoint.save(self.writer.dir, ckpt, into=into)
        except OSError as e:
            checkpoint.discard_temporary(self.writer.dir)
            raise WriteFailed(f"{self.writer.dir}: writing checkpoint.h5 failed: {e.strerror or e}") from e
        self.last_checkpoint = time.monotonic()

    def checkpoint_due(self) -> bool:
        return self.every is not None and time.monotonic() - self.last_checkpoint >= self.every

    def execute(self, fresh: bool, progress: bool | None, quiet: bool, previous_threads: int):
        from .analysis import Result

        sim, writer = self.sim, self.writer
        compiled = sim.c
        sc = compiled.scene
        t_end = float(sc["t_end"])
        out_dt = float(sc["output_interval"])
        ser_dt = float(sc["series_interval"])
        bar = ProgressBar(t_end, label=sc.name, enabled=progress)

        guard = _SignalGuard()
        guard.install()
        status = "running"
        message = ""
        rows = {k: [] for k in sim.series_names}
        good = None  # the state at the last series sample, which passed every check
        self.start = time.perf_counter()
        cpu_start = time.process_time()
        self.last_checkpoint = time.monotonic()
        self.resumed = not fresh
        self.steps0 = sim.steps
        core0, effects0 = sim.core_seconds, dict(sim.effect_seconds)
        self._since = (core0, effects0)
        try:
            if fresh:
                sim.sweep()  # pressures of the initial state, for frame 0
                for k, v in sim.sample(0.0).items():
                    rows[k].append(v)
                t_out = time.perf_counter()
                with guard.writing():
                    writer.write_frame(0.0, 0, sim.store)
                self.output_seconds += time.perf_counter() - t_out
                self.next_series = ser_dt
            n_frame = len(writer.frames)
            eps = 1e-9 * out_dt
            with guard.writing():
                good = self.capture(len(rows["time"]))
            while sim.t < t_end - eps:
                next_out = min(n_frame * out_dt, t_end)
                dt = sim.step(min(next_out, sim.next_event()) - sim.t)
                stop_now = False
                sampled = False
                t_checks = time.perf_counter()
                if sim.t >= self.next_series - eps or sim.t >= next_out - eps:
                    row = sim.sample(dt)
                    for k, v in row.items():
                        rows[k].append(v)
                    self.next_series = (math.floor(sim.t / ser_dt + 1e-9) + 1) * ser_dt
                    sim.check_containment()
                    sim.check_health(row)
                    sampled = True
                    sim.observe(row)
                    if sim.stop_requested():
                        stop_now = True
                        next_out = sim.t
                t_out = time.perf_counter()
                self.check_seconds += t_out - t_checks
                if sim.t >= next_out - eps:
                    sim.check_bookkeeping()
                    sim.sweep()  # pressures and volumes of the state written, new particles included
                    with guard.writing():
                        writer.append_series(rows)
                        rows = {k: [] for k in sim.series_names}
                        writer.write_frame(sim.t, sim.steps, sim.store)
                    n_frame += 1
                bar.update(sim.t, f"step {sim.steps}")
                if self.on_progress is not None:
                    self.on_progress(sim.t, sim.steps)
                if stop_now:
                    self.output_seconds += time.perf_counter() - t_out
                    break
                if sampled:  # a state that has passed every check: the last good state
                    with guard.writing():
                        good = self.capture(len(rows["time"]))
                if self.checkpoint_due() and sim.t < t_end - eps:
                    with guard.writing():
                        writer.append_series(rows)  # the checkpoint counts rows on disk only
                        rows = {k: [] for k in sim.series_names}
                        self.save(self.capture(0))
                self.output_seconds += time.perf_counter() - t_out
            status = "complete"
        except InstabilityError as e:
            status = "unstable"
            message = str(e)
            raise
        except KeyboardInterrupt:
            status = "interrupted"
            message = "run interrupted; frames written so far are kept"
            raise RunInterrupted(message) from None
        except WriteFailed as e:
            status = "failed"
            message = str(e)
            self.write_failed = True
            raise
        except BaseException as e:
            status = "failed"
            message = f"{type(e).__name__}: {e}"
            raise
        finally:
            guard.fired = True  # from here on a signal is held back: the files are closed first
            wall = self.wall()
            bar.close()
            segment = time.perf_counter() - self.start
            summary = RunSummary(sim.store.n, sim.store.count(FLUID), sim.steps, wall, status, sim.sweeps,
                                 loop_seconds=segment - self.output_seconds, segment_steps=sim.steps - self.steps0)
            self.profile = self._profile(segment)
            try:
                with guard.writing(raise_pending=False):  # a second signal must not cut the close short
                    if self.write_failed or writer.broken:  # room to close the files
                        if self.claim is not None and not writer.keeps_room:
                            self.claim.free_reserve()
                        writer.recover()
                    try:
                        n_rows = min(len(v) for v in rows.values())  # a sample cut short by a signal is dropped
                        if n_rows:
                            writer.append_series({k: v[:n_rows] for k, v in rows.items()})
                    except WriteFailed:
                        writer.recover()  # the rows since the last frame are lost, not the file
                    self._final_checkpoint(status, message, good)
                    # CPU seconds of this process over the time loop (all its threads); a
                    # resumed run's earlier part is not known here: NaN
                    cpu = time.process_time() - cpu_start if fresh else float("nan")
                    extra = {"steps": sim.steps, "sweeps": sim.sweeps, "cpu_seconds": cpu,
                             "particles": summary.particles, "wall_seconds": wall,
                             "loop_seconds": summary.loop_seconds} | sim.run_attributes()
                    try:
                        writer.close(status, summary.line(), extra, message=message)
                    except WriteFailed as e:
                        print(f"weirsph: warning: {e}", file=sys.stderr, flush=True)
            finally:
                if self.claim is not None:  # before the handlers come back: a signal cannot skip it
                    self.claim.release()
                guard.restore()
                set_threads(previous_threads)
                if not quiet:
                    print(summary.line(), flush=True)
                    if self.print_profile:
                        print(self.profile_text(), flush=True)
        return Result(writer.path)

    print_profile = False   #: print where the time went after the summary line (--profile)

    def _profile(self, segment: float) -> dict:
        """Where this segment's wall-clock seconds went: the Fortran core's steps, each effect's
        hook, the series samples and their checks, the output, and the rest (the first sweep,
        the progress bar, the loop itself)."""
        core0, effects0 = self._since
        sim = self.sim
        effects = {k: v - effects0.get(k, 0.0) for k, v in sim.effect_seconds.items()}
        parts = {"core": sim.core_seconds - core0, "effects": sum(effects.values()), "checks": self.check_seconds,
                 "output": self.output_seconds}
        parts["other"] = max(segment - sum(parts.values()), 0.0)
        return {"segment": segment, "parts": parts, "effects": effects}

    def profile_text(self) -> str:
        p = self.profile
        seg = p["segment"]
        share = lambda v: f"{v:9.3f} s {100 * v / seg:5.1f} %" if seg > 0 else f"{v:9.3f} s"   # noqa: E731
        names = {"core": "core steps (Fortran: neighbour search, sweeps, integration)",
                 "effects": "effects (Python, after each step)", "checks": "series samples and checks",
                 "output": "output (frames, series, checkpoints)", "other": "other (first sweep, progress bar, the loop)"}
        lines = [f"weirsph: profile of the time loop ({seg:.3f} s wall):"]
        for k, v in p["parts"].items():
            lines.append(f"  {names[k]:<62s}{share(v)}")
            if k == "effects":
                for name, t in sorted(p["effects"].items(), key=lambda kv: -kv[1]):
                    lines.append(f"    {name:<60s}{share(t)}")
        return "\n".join(lines)

    def _final_checkpoint(self, status: str, message: str, good) -> None:
        """The end state of a complete run, or the last good state of an unstable or
        interrupted one: the state at its last series sample (or its start), which passed
        every check, and is a step boundary (a signal may land in the middle of a step)."""
        # a resumed run keeps its checkpoint current even without periodic ones: a stale one
        # would take a later resume back to it
        keep = self.every is not None or self.resumed
        if status == "complete":
            if keep:
                self.save(self.capture(0, reason="end"))
            return
        if good is None or status not in ("unstable", "interrupted", "failed"):
            return
        if status == "interrupted" and not keep:
            return
        if status == "failed" and not self.write_failed:
            return  # an internal error, not a write: nothing says the last sample's state is good
        good.reason, good.message = status, message
        try:
            self.save(good)
        except OSError as e:  # the run's own error is the one to report
            print(f"weirsph: warning: could not write the checkpoint: {e}", file=sys.stderr, flush=True)


class _SignalGuard:
    """SIGTERM (and a default SIGINT) raise KeyboardInterrupt in the time loop, never inside a write.

    A signal that arrives while a frame or series block is being written is held back until
    the write is complete, so an interrupted run file never holds a half-written frame.  Only
    the first signal interrupts: from then on signals are held back for good, so that a
    second Ctrl-C (however soon) cannot cut short the closing of the run file and the
    checkpoint of its last good state.
    """

    def __init__(self):
        self.critical = False
        self.pending = False
        self.fired = False  #: the first signal has interrupted the loop
        self.old: dict = {}

    def _handler(self, signum, frame):
        if self.critical or self.fired:
            self.pending = True
        else:
            self.fired = True
            raise KeyboardInterrupt

    def install(self) -> None:
        if not _main_thread():
            return
        self.old[signal.SIGTERM] = signal.signal(signal.SIGTERM, self._handler)
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # leave custom handlers alone
            self.old[signal.SIGINT] = signal.signal(signal.SIGINT, self._handler)

    def restore(self) -> None:
        for sig, old in self.old.items():
            signal.signal(sig, old)
        self.old.clear()

    @contextlib.contextmanager
    def writing(self, raise_pending: bool = True):
        self.critical = True
        try:
            yield
        finally:
            self.critical = False
        if self.pending and raise_pending and not self.fired:
            self.pending = False
            self.fired = True
            raise KeyboardInterrupt


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()

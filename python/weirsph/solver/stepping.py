"""The stepping: a :class:`Simulation` owns a run's state and advances it step by step.

One call of ``core.step`` (``rk4_step``: four force sweeps, ``symplectic_step``: two), as
the scene's ``integrator`` says, advances every particle by one step; Python only samples
the series and runs the scene's effects (:mod:`weirsph.effects`) between steps.  All arrays
are allocated before the loop.

A :class:`Simulation` owns the run state: the particle store (a copy of the compiled
scene's particles at t = 0), the thin plates present and the wall cores
(:mod:`weirsph.solver.walls`).  The compiled scene is never changed; effects act on the
simulation only through its public attributes and methods, and the simulation asks them
everything through the :class:`weirsph.effects.Effect` protocol.  The checks of its state
are :mod:`weirsph.solver.health`'s; the time loop, its output and checkpoints are
:mod:`weirsph.solver.orchestration`'s.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .. import core, portable
from ..compile import Compiled, wall_dummies
from ..effects import build_effects
from ..particles import FLUID, INFLOW, OUTFLOW, WALL, WALL_FIRST
from ..scene import INTEGRATORS, RESERVED_SERIES
from .health import check_bookkeeping, check_containment, check_health, check_status, check_thin_plates
from .walls import polygon_core, rectangle_cores

__all__ = ["Simulation", "SERIES"]

SERIES = ("time", "step", "dt", "E_pot", "E_kin", "max_drho", "n_fluid", "n_total", "n_present", "n_injected", "n_deleted")
assert set(SERIES) <= set(RESERVED_SERIES)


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
        self._wall_cores = rectangle_cores(self.c.scene, self.c.dx, self.t)
        self._refresh_polygon_core()

    def _refresh_polygon_core(self) -> None:
        """The polygon walls present now shrunk by dx/2 (behind their first dummy layer), or
        None: the containment check's region for them (not kept in checkpoints: it follows
        from the scene and the time)."""
        self._polygon_core = polygon_core(self.c.scene, self.c.dx, self.t)

    @property
    def wall_cores(self) -> tuple:
        """(x0, x1, z0, z1) of each wall present now, shrunk by dx/2: the region behind its
        first dummy layer [m]."""
        return tuple(self._wall_cores)

    @property
    def polygon_core(self):
        """The polygon walls present now shrunk by dx/2, a prepared shapely geometry, or None
        (:func:`weirsph.solver.walls.polygon_core`)."""
        return self._polygon_core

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
        check_status(self, -1 if status < 0 else min(status, 1), status)

    def step(self, dt_max: float) -> float:
        s, g = self.store, self.c.grid
        t0 = time.perf_counter()
        dt, status, bad = core.step(self.integrator.routine, s, self.physics, g, self.cell_start, self.courant, dt_max,
                                    self.plates)
        self.core_seconds += time.perf_counter() - t0
        check_status(self, status, bad)
        if self.plates[0]:
            check_thin_plates(self)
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

    def next_event(self) -> float:
        """Earliest time an effect must be stepped to exactly (a gate opening)."""
        return min((e.next_event() for e in self.effects), default=math.inf)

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
        """Raise :class:`weirsph.solver.InstabilityError` if the state of the /series row
        ``row`` exceeds the scene's ``[stability]`` limits
        (:func:`weirsph.solver.health.check_health`)."""
        check_health(self, row)

    def check_containment(self) -> None:
        """Raise :class:`weirsph.solver.InstabilityError` if a fluid particle has passed the
        first dummy layer of a wall (:func:`weirsph.solver.health.check_containment`)."""
        check_containment(self)

    def check_bookkeeping(self) -> None:
        """Raise if injected - deleted differs from present - initial
        (:func:`weirsph.solver.health.check_bookkeeping`)."""
        check_bookkeeping(self)
